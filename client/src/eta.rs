//! How long a run has left, as its progress tells it: the steps still to
//! go of a plain run, and for a run until precise a range, from the next
//! check point to the budget, re-estimated at each check.
//!
//! A study run until precise runs its pilot and then adds samples stage by
//! stage on its check grid ([`rmuq::precision::Precision::grid`]) until
//! every series reaches its target or spends its budget. Which check stops
//! it is not known in advance, so an estimate that followed only the
//! pilot's steps would promise the pilot's time for a run that may take
//! the budget's: the honest answer is the range between the two. The time
//! a stage takes is taken as proportional to the samples it adds, at the
//! rate the run has shown so far.

use std::time::Duration;

use rmuq::Plan;
use rmuq::precision::SeriesPrecision;

/// `0.42 s`, `12 s`, `3 min 20 s`: a time left, for people.
pub fn human(seconds: f64) -> String {
    crate::record::duration(seconds.max(0.0))
}

/// What a run will do, for its estimates: the check grid of a study run
/// until precise (empty for a plain study).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outlook {
    /// The samples of each series at each check point, the pilot's first.
    grid: Vec<usize>,
}

impl Outlook {
    pub fn of(plan: &Plan) -> Outlook {
        Outlook { grid: plan.precision.as_ref().map(|p| p.grid(plan.samples)).unwrap_or_default() }
    }

    /// A study run until precise.
    pub fn precise(&self) -> bool {
        !self.grid.is_empty()
    }

    /// How much the budget's samples are of the pilot's (1 for a plain study).
    pub fn budget_over_pilot(&self) -> f64 {
        match (self.grid.first(), self.grid.last()) {
            (Some(&pilot), Some(&budget)) if pilot > 0 => budget as f64 / pilot as f64,
            _ => 1.0,
        }
    }

    /// The time left while the steps run (the pilot's, for a study run until
    /// precise), from `elapsed` s for `fraction` of them: `ETA 3.0 s`, or
    /// `ETA 3.0 s for the pilot, up to 40 s to the budget`.
    pub fn steps(&self, elapsed: f64, fraction: f64) -> String {
        if fraction <= 0.0 {
            return "ETA unknown yet".into();
        }
        let whole = elapsed / fraction;
        let left = whole - elapsed;
        if !self.precise() {
            return format!("ETA {}", human(left));
        }
        let budget = left + whole * (self.budget_over_pilot() - 1.0);
        format!("ETA {} for the pilot, up to {} to the budget", human(left), human(budget))
    }

    /// The time left after a check that found `found` for each series,
    /// `elapsed` s into the run: from the next check point to the budget.
    /// `None` once no series goes on (each reached its target or its budget).
    pub fn after_check(&self, found: &[&SeriesPrecision], elapsed: f64) -> Option<String> {
        let going: Vec<&&SeriesPrecision> =
            found.iter().filter(|p| !p.reached && !p.budget_stopped && p.check < p.checks).collect();
        let samples = going.iter().map(|p| p.samples as usize).max()?;
        let check = going.iter().map(|p| p.check as usize).max()?;
        let next = *self.grid.get(check)?;
        let budget = *self.grid.last()?;
        let per_sample = elapsed / samples.max(1) as f64;
        let to = |n: usize| human(n.saturating_sub(samples) as f64 * per_sample);
        Some(match next == budget {
            true => format!("ETA {} to the budget (n {budget}, the last check)", to(budget)),
            false => format!(
                "ETA {} to the next check (n {next}), up to {} to the budget (n {budget})",
                to(next),
                to(budget)
            ),
        })
    }
}

/// When a plain progress line is due: at most one every tenth of the steps
/// or every ten seconds, whichever comes first.
#[derive(Debug)]
pub struct Throttle {
    /// The tenth of the steps the last line was printed in.
    tenth: u64,
    /// When it was printed.
    at: std::time::Instant,
}

/// Seconds between two plain progress lines at most.
pub const LINE_EVERY: Duration = Duration::from_secs(10);

impl Throttle {
    pub fn new() -> Throttle {
        Throttle { tenth: 0, at: std::time::Instant::now() }
    }

    /// Whether a line for `fraction` of the steps done is due now (and, if
    /// so, counts it as printed).
    pub fn due(&mut self, fraction: f64) -> bool {
        let tenth = (fraction.clamp(0.0, 1.0) * 10.0 + 1e-9).floor() as u64;
        if tenth > self.tenth || self.at.elapsed() >= LINE_EVERY {
            self.tenth = tenth;
            self.at = std::time::Instant::now();
            return true;
        }
        false
    }
}

impl Default for Throttle {
    fn default() -> Throttle {
        Throttle::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn found(samples: u64, check: u64, checks: u64) -> SeriesPrecision {
        SeriesPrecision {
            samples,
            reached: false,
            budget_stopped: false,
            check,
            checks,
            level: 1.0 - 0.05 / checks as f64,
            worst_step: 3,
            worst_t: 0.3,
            metric: "e_x".into(),
            statistic: rmuq::statistic::Statistic::Mean,
            estimate: Some(1.0),
            half_width: Some(1.0),
            target: 0.5,
        }
    }

    #[test]
    fn a_plain_run_has_one_estimate_and_a_precise_run_a_range_to_its_budget() {
        let plain = Outlook::default();
        assert_eq!(plain.steps(1.0, 0.5), "ETA 1.00 s");
        let precise = Outlook { grid: vec![100, 150, 225, 400] };
        assert_eq!(precise.steps(1.0, 0.5), "ETA 1.00 s for the pilot, up to 7.00 s to the budget");
        assert_eq!(precise.steps(1.0, 0.0), "ETA unknown yet");
    }

    #[test]
    fn after_each_check_the_range_runs_from_the_next_check_to_the_budget() {
        let precise = Outlook { grid: vec![100, 150, 225, 400] };
        let first = found(100, 1, 4);
        assert_eq!(
            precise.after_check(&[&first], 2.0).unwrap(),
            "ETA 1.00 s to the next check (n 150), up to 6.00 s to the budget (n 400)"
        );
        let third = found(225, 3, 4);
        assert_eq!(precise.after_check(&[&third], 4.5).unwrap(), "ETA 3.50 s to the budget (n 400, the last check)");
        let done = SeriesPrecision { reached: true, ..found(150, 2, 4) };
        assert_eq!(precise.after_check(&[&done], 3.0), None, "nothing goes on");
        assert_eq!(precise.after_check(&[&found(400, 4, 4)], 3.0), None, "the budget is spent");
    }

    #[test]
    fn plain_lines_come_at_most_every_tenth_of_the_steps() {
        let mut throttle = Throttle::new();
        let due: Vec<bool> = (1..=40).map(|i| throttle.due(i as f64 / 40.0)).collect();
        assert_eq!(due.iter().filter(|d| **d).count(), 10, "{due:?}");
        assert!(due[39], "the last step gets its line");
    }
}
