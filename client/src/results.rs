//! Per-step results read back from `stats.csv` and `schedule.csv`.
//!
//! Figures are drawn from these files, never from engine internals, so a
//! figure made from an output directory, from a server study or at the end
//! of a run is the same picture of the same numbers.

use std::path::Path;

use rmuq::report::{self, SCHEDULE_HEADER, SCHEDULE_HEADER_GRAVITY, STATS_HEADER};
use rmuq::{Limits, Mechanism, Plan, Series, Study, Window};

use crate::error::{Error, Result};
use crate::output::{SCHEDULE, STATS, SUMMARY};

/// The statistics `stats.csv` gives of a metric at each step, in its column order.
pub use rmuq::Statistic;

/// Every statistic of one metric over time (steps with no sample running are left out).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    pub t: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub p05: Vec<f64>,
    pub p50: Vec<f64>,
    pub p95: Vec<f64>,
}

impl Curve {
    /// The values of one statistic, a value per time in `t`.
    pub fn values(&self, statistic: Statistic) -> &[f64] {
        match statistic {
            Statistic::Mean => &self.mean,
            Statistic::Std => &self.std,
            Statistic::Min => &self.min,
            Statistic::Max => &self.max,
            Statistic::P05 => &self.p05,
            Statistic::P50 => &self.p50,
            Statistic::P95 => &self.p95,
        }
    }

    fn values_mut(&mut self, statistic: Statistic) -> &mut Vec<f64> {
        match statistic {
            Statistic::Mean => &mut self.mean,
            Statistic::Std => &mut self.std,
            Statistic::Min => &mut self.min,
            Statistic::Max => &mut self.max,
            Statistic::P05 => &mut self.p05,
            Statistic::P50 => &mut self.p50,
            Statistic::P95 => &mut self.p95,
        }
    }
}

/// Every metric of one series, in the order the file names them (the
/// mechanism's: `stats.csv` carries the names, so nothing here knows them).
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesCurves {
    pub series: Series,
    /// Metric names, in first-seen order; `metrics[i]` is the curve of `names[i]`.
    pub names: Vec<String>,
    pub metrics: Vec<Curve>,
}

impl SeriesCurves {
    /// The curve of metric `name`, `None` if the study does not report it.
    pub fn metric(&self, name: &str) -> Option<&Curve> {
        self.names.iter().position(|m| m == name).map(|i| &self.metrics[i])
    }
}

/// The dispersions used by the random-matrix series over time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dispersions {
    pub t: Vec<f64>,
    pub sigma_m: Vec<f64>,
    pub sigma_c: Vec<f64>,
    pub sigma_e: Vec<f64>,
    /// The gravity germ's dispersion (URDF robots); empty for the built-ins.
    pub sigma_g: Vec<f64>,
    /// Dispersions clamped to `sigma_max` at each step.
    pub clamped: Vec<u32>,
}

/// What a figure says of the study besides its numbers: its name, for a
/// legend that compares studies, and the mechanism's coordinates, which
/// name a URDF robot's `q_i` after its joints and give their units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct About {
    /// The study's name (empty when it has none).
    pub name: String,
    /// The mechanism (`prrr3`, `arm2r`, `urdf`; empty when unknown).
    pub mechanism: String,
    /// The coordinates with their units, in order: `shoulder (rad)`.
    pub coordinates: Vec<String>,
}

impl About {
    pub fn of(plan: &Plan) -> About {
        About {
            name: plan.name.clone(),
            mechanism: plan.mechanism.name().to_string(),
            coordinates: plan.mechanism.coordinates(),
        }
    }

    /// The study `summary.json` records, read back. A summary that does
    /// not read (a hand-edited file, another version's) leaves the figures
    /// their generic labels rather than refusing to draw the numbers.
    fn from_summary(text: &str) -> About {
        #[derive(serde::Deserialize)]
        struct Recorded {
            study: Study,
        }
        let Ok(Recorded { study }) = serde_json::from_str::<Recorded>(text) else {
            return About::default();
        };
        rmuq::validate(&study, &Limits::UNLIMITED).map(|plan| About::of(&plan)).unwrap_or_default()
    }
}

/// What the figures draw.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Results {
    /// In [`Series`] order.
    pub series: Vec<SeriesCurves>,
    /// Present when the dispersions were calibrated.
    pub schedule: Option<Dispersions>,
    pub about: About,
}

impl Results {
    /// Reads an output directory (`schedule.csv` is optional).
    pub fn from_dir(dir: &Path) -> Result<Results> {
        let read = |name: &str| {
            let path = dir.join(name);
            std::fs::read_to_string(&path).map_err(|e| Error::io(&path, "read", e))
        };
        let stats = read(STATS)?;
        let schedule = if dir.join(SCHEDULE).exists() { Some(read(SCHEDULE)?) } else { None };
        let about = if dir.join(SUMMARY).exists() { About::from_summary(&read(SUMMARY)?) } else { About::default() };
        Ok(Results {
            about,
            series: parse_stats(&stats).map_err(|e| Error::Failure(format!("{}: {e}", dir.join(STATS).display())))?,
            schedule: schedule
                .map(|s| parse_schedule(&s))
                .transpose()
                .map_err(|e| Error::Failure(format!("{}: {e}", dir.join(SCHEDULE).display())))?,
        })
    }

    /// The same results from windows (a study watched from the server), through the same CSV form.
    /// `plan` is the study's: its metrics name the windows' summaries.
    pub fn from_windows(windows: &[Window], plan: &Plan) -> Results {
        let (metrics, calibrated) = (&plan.metrics, crate::output::calibrates(plan));
        let mut stats = format!("{STATS_HEADER}\n").into_bytes();
        let gravity = windows.iter().flat_map(|w| &w.steps).any(|s| s.sigma.is_some_and(|g| g.sigma_g.is_some()));
        let mut schedule = format!("{}\n", report::schedule_header(gravity)).into_bytes();
        for w in windows {
            report::write_stats(&mut stats, metrics, w).expect("writing to memory cannot fail");
            report::write_schedule(&mut schedule, w).expect("writing to memory cannot fail");
        }
        let text = |b: Vec<u8>| String::from_utf8(b).expect("the report writes UTF-8");
        Results {
            about: About::of(plan),
            series: parse_stats(&text(stats)).expect("the report's own rows parse"),
            schedule: calibrated.then(|| parse_schedule(&text(schedule)).expect("the report's own rows parse")),
        }
    }

    pub fn series(&self, series: Series) -> Option<&SeriesCurves> {
        self.series.iter().find(|s| s.series == series)
    }
}

/// A finite number: the report writes no other, and an infinite one (a
/// hand-edited file) would give a figure an infinite axis.
fn number(field: &str, what: &str, line: usize) -> Result<f64, String> {
    let x: f64 = field.parse().map_err(|_| format!("line {line}: {what} is not a number: {field:?}"))?;
    if !x.is_finite() {
        return Err(format!("line {line}: {what} must be a finite number (got {field:?})"));
    }
    Ok(x)
}

fn check_header(text: &str, header: &str) -> Result<(), String> {
    match text.lines().next() {
        Some(h) if h == header => Ok(()),
        other => Err(format!("expected the header {header:?}, found {:?}", other.unwrap_or(""))),
    }
}

/// Parses `stats.csv`.
pub fn parse_stats(text: &str) -> Result<Vec<SeriesCurves>, String> {
    check_header(text, STATS_HEADER)?;
    let mut out: Vec<SeriesCurves> = Vec::new();
    for (i, row) in text.lines().enumerate().skip(1) {
        let line = i + 1;
        let f: Vec<&str> = row.split(',').collect();
        let [series, _step, t, metric, ref values @ .., _n] = f[..] else {
            return Err(format!("line {line}: expected 12 fields, found {}", f.len()));
        };
        if f.len() != 12 {
            return Err(format!("line {line}: expected 12 fields, found {}", f.len()));
        }
        let series = Series::from_name(series).ok_or_else(|| format!("line {line}: unknown series {series:?}"))?;
        if metric.is_empty() {
            return Err(format!("line {line}: the metric name is empty"));
        }
        if values[0].is_empty() {
            continue;
        }
        let index = match out.iter().position(|s| s.series == series) {
            Some(k) => k,
            None => {
                out.push(SeriesCurves { series, names: Vec::new(), metrics: Vec::new() });
                out.len() - 1
            }
        };
        let curves = &mut out[index];
        let at = match curves.names.iter().position(|m| m == metric) {
            Some(i) => i,
            None => {
                curves.names.push(metric.to_string());
                curves.metrics.push(Curve::default());
                curves.names.len() - 1
            }
        };
        let curve = &mut curves.metrics[at];
        curve.t.push(number(t, "t", line)?);
        for (statistic, value) in Statistic::ALL.into_iter().zip(values) {
            curve.values_mut(statistic).push(number(value, statistic.name(), line)?);
        }
    }
    out.sort_by_key(|s| s.series);
    Ok(out)
}

/// Parses `schedule.csv`.
pub fn parse_schedule(text: &str) -> Result<Dispersions, String> {
    let gravity = text.lines().next() == Some(SCHEDULE_HEADER_GRAVITY);
    check_header(text, if gravity { SCHEDULE_HEADER_GRAVITY } else { SCHEDULE_HEADER })?;
    let fields = if gravity { 7 } else { 6 };
    let mut d = Dispersions::default();
    for (i, row) in text.lines().enumerate().skip(1) {
        let line = i + 1;
        let f: Vec<&str> = row.split(',').collect();
        if f.len() != fields {
            return Err(format!("line {line}: expected {fields} fields, found {}", f.len()));
        }
        let (t, m, c, e, clamped) = (f[1], f[2], f[3], f[4], f[fields - 1]);
        d.t.push(number(t, "t", line)?);
        d.sigma_m.push(number(m, "sigma_m", line)?);
        d.sigma_c.push(number(c, "sigma_c", line)?);
        d.sigma_e.push(number(e, "sigma_e", line)?);
        if gravity {
            d.sigma_g.push(number(f[5], "sigma_g", line)?);
        }
        d.clamped.push(clamped.parse().map_err(|_| format!("line {line}: clamped is not a count: {clamped:?}"))?);
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_become_curves_and_empty_steps_are_skipped() {
        let text = format!(
            "{STATS_HEADER}\n\
             parametric,0,0,e_x,0.1,0.01,0,0,0,0,0,5\n\
             nominal,0,0,e_x,0.2,0,0,0,0,0,0,1\n\
             parametric,1,0.5,e_x,,,,,,,,0\n\
             parametric,2,1,e_x,0.3,0.02,0,0,0,0,0,5\n"
        );
        let curves = parse_stats(&text).unwrap();
        assert_eq!(curves[0].series, Series::Nominal);
        let p = curves[1].metric("e_x").unwrap();
        assert_eq!(p.t, vec![0.0, 1.0]);
        assert_eq!(p.mean, vec![0.1, 0.3]);
        assert_eq!(p.std, vec![0.01, 0.02]);
        assert!(curves[1].metric("e_phi").is_none(), "a metric without rows has no curve");
    }

    #[test]
    fn a_wrong_header_or_number_is_refused_with_the_line() {
        assert!(parse_stats("a,b\n").unwrap_err().contains("header"));
        let bad = format!("{STATS_HEADER}\nnominal,0,0,e_x,zero,0,0,0,0,0,0,1\n");
        assert!(parse_stats(&bad).unwrap_err().starts_with("line 2: mean"));
        let bad = format!("{SCHEDULE_HEADER}\n0,0,0.1,0.2\n");
        assert!(parse_schedule(&bad).unwrap_err().starts_with("line 2"));
        for edited in ["inf", "-inf", "NaN", "1e400"] {
            let text = format!("{STATS_HEADER}\nnominal,0,0,e_x,{edited},0,0,0,0,0,0,1\n");
            let refused = parse_stats(&text).expect_err(edited);
            assert_eq!(refused, format!("line 2: mean must be a finite number (got {edited:?})"));
        }
    }
}
