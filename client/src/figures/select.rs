//! Which metrics and series a figure draws: the reader's choice, checked
//! against what the results carry, or the figure's own.
//!
//! A study may report a subset of its mechanism's metrics, so nothing here
//! assumes a metric exists: a name the reader asks for that no result
//! carries is refused with the list of those that are there, and a figure's
//! default takes what it finds.

use rmuq::Series;

use super::labels::Kind;
use crate::error::{Error, Result};
use crate::results::Results;

/// Every metric of `studies`, in first-seen order.
pub fn available(studies: &[&Results]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for name in studies.iter().flat_map(|r| &r.series).flat_map(|s| &s.names) {
        if !names.contains(name) {
            names.push(name.clone());
        }
    }
    names
}

/// Every series of `studies`, in [`Series`] order.
pub fn series_of(studies: &[&Results]) -> Vec<Series> {
    Series::ALL.into_iter().filter(|s| studies.iter().any(|r| r.series(*s).is_some())).collect()
}

/// The metrics asked for, each checked against `available`; else `default`.
pub fn metrics(asked: &[String], available: &[String], default: Vec<String>) -> Result<Vec<String>> {
    if asked.is_empty() {
        return Ok(default);
    }
    for name in asked {
        if !available.contains(name) {
            return Err(Error::Invalid(format!(
                "--metric {name}: no such metric in these results; they have {}",
                available.join(", ")
            )));
        }
    }
    let mut chosen: Vec<String> = Vec::new();
    for name in asked {
        if !chosen.contains(name) {
            chosen.push(name.clone());
        }
    }
    Ok(chosen)
}

/// The series asked for, each checked against `available`; else `default`.
pub fn series(asked: &[Series], available: &[Series], default: Vec<Series>) -> Result<Vec<Series>> {
    if asked.is_empty() {
        return Ok(default);
    }
    if let Some(missing) = asked.iter().find(|s| !available.contains(s)) {
        let names: Vec<&str> = available.iter().map(|s| s.name()).collect();
        return Err(Error::Invalid(format!(
            "--series {}: these results have no such series; they have {}",
            missing.name(),
            names.join(", ")
        )));
    }
    Ok(Series::ALL.into_iter().filter(|s| asked.contains(s)).collect())
}

/// The metrics of the given kinds, in order.
pub fn of_kinds(available: &[String], kinds: &[Kind]) -> Vec<String> {
    available.iter().filter(|m| kinds.contains(&Kind::of(m))).cloned().collect()
}

/// What the uncertainty and compare figures draw by default: the deviations
/// from the nominal sample, then the tracking errors; where the results have
/// neither (a study that left them out, or results older than them), the
/// other non-response metrics, with a note saying so.
pub fn spread_metrics(available: &[String], notes: &mut Vec<String>) -> Vec<String> {
    let chosen = rmuq::mechanism::labels::spread(available);
    if !chosen.is_empty() {
        return chosen;
    }
    let fallback = of_kinds(available, &[Kind::Target, Kind::Effort]);
    let fallback = if fallback.is_empty() { available.to_vec() } else { fallback };
    notes.push(format!("these results carry no dev_* or track_* metric: showing {} instead", fallback.join(", ")));
    fallback
}

/// The uncertain series of `available` (every series but the nominal one),
/// or the nominal one alone where there is no other.
pub fn uncertain(available: &[Series]) -> Vec<Series> {
    let uncertain: Vec<Series> = available.iter().copied().filter(|s| *s != Series::Nominal).collect();
    if uncertain.is_empty() { available.to_vec() } else { uncertain }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn an_unknown_metric_is_refused_with_the_ones_there_are() {
        let available = names(&["e_x", "e_phi", "track_x"]);
        let refused = metrics(&names(&["tau"]), &available, vec![]).unwrap_err().to_string();
        assert_eq!(refused, "--metric tau: no such metric in these results; they have e_x, e_phi, track_x");
        assert_eq!(
            metrics(&names(&["track_x", "e_x", "track_x"]), &available, vec![]).unwrap(),
            names(&["track_x", "e_x"])
        );
        assert_eq!(metrics(&[], &available, names(&["e_x"])).unwrap(), names(&["e_x"]));
    }

    #[test]
    fn an_absent_series_is_refused_with_the_ones_there_are() {
        let available = [Series::Nominal, Series::RandomMatrix];
        let refused = series(&[Series::Parametric], &available, vec![]).unwrap_err().to_string();
        assert_eq!(refused, "--series parametric: these results have no such series; they have nominal, random_matrix");
        let chosen = series(&[Series::RandomMatrix, Series::Nominal], &available, vec![]).unwrap();
        assert_eq!(chosen, vec![Series::Nominal, Series::RandomMatrix], "in series order");
    }

    #[test]
    fn the_spread_metrics_are_deviations_then_tracking_errors_else_a_noted_fallback() {
        let mut notes = vec![];
        let engine = names(&["e_x", "e_phi", "x_e", "track_x", "track_phi", "dev_x", "dev_phi", "tau", "tau_max"]);
        assert_eq!(spread_metrics(&engine, &mut notes), names(&["dev_x", "dev_phi", "track_x", "track_phi"]));
        assert!(notes.is_empty());
        let old = names(&["e_x", "e_phi", "x_e", "y_e"]);
        assert_eq!(spread_metrics(&old, &mut notes), names(&["e_x", "e_phi"]));
        assert_eq!(notes, vec!["these results carry no dev_* or track_* metric: showing e_x, e_phi instead"]);
    }
}
