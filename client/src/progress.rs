//! Progress of a running study: bars on a terminal, plain lines in logs,
//! both on stderr.
//!
//! All series advance in lockstep, so every bar moves together; each still
//! gets its own line because the series differ in samples running and in
//! throughput, which is what a user watches for. Progress, check points
//! and notes go to stderr, so that stdout carries only a command's results
//! (what docs/cli.md says each command prints) and a script can read it.
//! When stderr is not a terminal (CI logs, pipes) redrawn bars would be
//! noise, so plain lines are printed instead, at most one every tenth of
//! the steps or every ten seconds ([`Throttle`]).

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rmuq::precision::SeriesPrecision;
use rmuq::{Plan, Series, Window};

use crate::eta::{Outlook, Throttle};

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Bars,
    Lines,
    Quiet,
}

impl Mode {
    /// Bars when stderr is a terminal, lines otherwise, nothing with `--quiet`.
    pub fn detect(quiet: bool) -> Mode {
        if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bars
        } else {
            Mode::Lines
        }
    }
}

/// Per-series counters.
struct Track {
    series: Series,
    /// Sample evaluations seen: the sum over steps of the samples running.
    sample_steps: u64,
    running: u64,
    bar: Option<ProgressBar>,
}

pub struct Progress {
    mode: Mode,
    multi: Option<MultiProgress>,
    started: Instant,
    first_step: Option<u64>,
    tracks: Vec<Track>,
    /// Once the bars are done, notes go below them instead of above.
    finished: std::cell::Cell<bool>,
    /// The bars followed the pilot of a study run until precise.
    pilot_seen: bool,
    /// What the run will do, for its time estimates.
    outlook: Outlook,
    /// When the next plain line is due.
    throttle: Throttle,
}

impl Progress {
    pub fn new(mode: Mode) -> Progress {
        let multi = (mode == Mode::Bars).then(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()));
        Progress {
            mode,
            multi,
            started: Instant::now(),
            first_step: None,
            tracks: Vec::new(),
            finished: std::cell::Cell::new(false),
            pilot_seen: false,
            outlook: Outlook::default(),
            throttle: Throttle::new(),
        }
    }

    /// What the study will run, for the time estimates: a study run until
    /// precise is estimated over its check grid, not over its pilot alone.
    pub fn expect(&mut self, plan: &Plan) {
        self.outlook = Outlook::of(plan);
    }

    /// A message about the run, on stderr, that does not tear the bars.
    pub fn note(&self, line: &str) {
        match (&self.mode, &self.multi) {
            (Mode::Quiet, _) => {}
            (_, Some(multi)) if !self.finished.get() => {
                let _ = multi.println(line);
            }
            _ => eprintln!("{line}"),
        }
    }

    /// A line of the command's results, on stdout (none with `--quiet`).
    pub fn result(&self, line: &str) {
        if self.mode != Mode::Quiet {
            println!("{line}");
        }
    }

    /// Restarts the clock (the study left the queue and started running).
    pub fn restart_clock(&mut self) {
        self.started = Instant::now();
    }

    /// A window of the pilot of a study run until precise: it moves the
    /// bars, and the final windows that follow it do not.
    pub fn pilot(&mut self, window: &Window) {
        self.show(window);
        self.pilot_seen = true;
    }

    /// What a check point of a study run until precise found: the samples
    /// of each series and its worst half-width against the target, what the
    /// check's level is, and the time left from the next check to the budget.
    pub fn check(&self, check: &[(Series, SeriesPrecision)]) {
        let Some(latest) = check.iter().map(|(_, p)| p).max_by_key(|p| p.check) else { return };
        let series: Vec<String> = check.iter().map(|(s, p)| format!("{} {}", s.name(), precision_line(p))).collect();
        let found: Vec<&SeriesPrecision> = check.iter().map(|(_, p)| p).collect();
        let eta = self.outlook.after_check(&found, self.started.elapsed().as_secs_f64());
        let eta = eta.map_or_else(String::new, |eta| format!("; {eta}"));
        self.note(&format!(
            "check {}/{} ({}): {}{eta}",
            latest.check,
            latest.checks,
            latest.level_spent(),
            series.join("; ")
        ));
    }

    pub fn window(&mut self, window: &Window) {
        if !self.pilot_seen {
            self.show(window);
        }
    }

    fn show(&mut self, window: &Window) {
        let Some(last) = window.steps.last() else { return };
        self.first_step.get_or_insert(window.first_step());
        if self.tracks.is_empty() {
            self.tracks = last.series.iter().map(|s| self.track(s.series, window.total_steps)).collect();
        }
        for step in &window.steps {
            for (track, s) in self.tracks.iter_mut().zip(&step.series) {
                track.sample_steps += s.n;
                track.running = s.n;
            }
        }
        let elapsed = self.started.elapsed().as_secs_f64().max(1e-9);
        let done = window.end_step();
        let eta = self.outlook.steps(elapsed, self.fraction(done, window.total_steps));
        for track in &self.tracks {
            if let Some(bar) = &track.bar {
                bar.set_position(done);
                bar.set_message(format!(
                    "{} running  {} sample-steps/s  {eta}",
                    track.running,
                    si(track.sample_steps as f64 / elapsed)
                ));
            }
        }
        if self.mode == Mode::Lines && self.throttle.due(self.fraction(done, window.total_steps)) {
            eprintln!("{}", self.line(done, window.total_steps, elapsed));
        }
    }

    fn track(&self, series: Series, total: u64) -> Track {
        let bar = self.multi.as_ref().map(|multi| {
            let bar = multi.add(ProgressBar::new(total));
            bar.set_style(
                ProgressStyle::with_template("{prefix:>13} {bar:30.cyan/blue} {pos:>6}/{len} steps  {msg}")
                    .expect("the template is valid")
                    .progress_chars("=> "),
            );
            bar.set_prefix(series.name());
            bar
        });
        Track { series, sample_steps: 0, running: 0, bar }
    }

    /// The share of the steps this progress follows that are done.
    fn fraction(&self, done: u64, total: u64) -> f64 {
        let first = self.first_step.unwrap_or(0);
        done.saturating_sub(first) as f64 / total.saturating_sub(first).max(1) as f64
    }

    fn line(&self, done: u64, total: u64, elapsed: f64) -> String {
        let series: Vec<String> = self
            .tracks
            .iter()
            .map(|t| {
                format!(
                    "{} {} running {} sample-steps/s",
                    t.series.name(),
                    t.running,
                    si(t.sample_steps as f64 / elapsed)
                )
            })
            .collect();
        format!(
            "{}step {done}/{total} ({:.0}%)  {}  {}",
            if self.outlook.precise() { "pilot " } else { "" },
            100.0 * done as f64 / total.max(1) as f64,
            series.join("  "),
            self.outlook.steps(elapsed, self.fraction(done, total))
        )
    }

    pub fn finish(&self) {
        self.finished.set(true);
        for track in &self.tracks {
            if let Some(bar) = &track.bar {
                bar.finish();
            }
        }
    }
}

/// One series at a check: `n 750, half-width 1.2e-5 of 1e-5 at t = 0.45 s (e_x mean)`, and
/// whether it reached the target or spent its budget.
pub fn precision_line(p: &SeriesPrecision) -> String {
    let width = p.half_width.map_or("unbounded".to_string(), |h| format!("{h:.3e}"));
    let state = match (p.reached, p.budget_stopped) {
        (true, _) => ", reached",
        (false, true) => ", budget spent",
        _ => "",
    };
    // The step's time as a study gives it, without the float's last digits.
    let t = format!("{:.9}", p.worst_t);
    let t = t.trim_end_matches('0').trim_end_matches('.');
    format!(
        "n {}, half-width {width} of {:.3e} at t = {t} s ({} {}){state}",
        p.samples,
        p.target,
        p.metric,
        p.statistic.name()
    )
}

/// `12.3k`: a rate with an SI prefix.
fn si(x: f64) -> String {
    let (value, prefix) = match x {
        x if x >= 1e9 => (x / 1e9, "G"),
        x if x >= 1e6 => (x / 1e6, "M"),
        x if x >= 1e3 => (x / 1e3, "k"),
        x => (x, ""),
    };
    format!("{value:.1}{prefix}")
}
