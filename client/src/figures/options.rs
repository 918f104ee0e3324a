//! What a reader may ask of a figure: metrics, series, a statistic, a log
//! scale, a time window, a size; and the one place that refuses what a
//! figure cannot do, before any study is read.

use std::str::FromStr;

use rmuq::Series;

use super::Figure;
use crate::error::{Error, Result};
use crate::results::Statistic;

/// The most studies one comparison overlays: beyond six, lines of distinct
/// colours and their bands no longer read apart.
pub const MAX_COMPARED: usize = 6;

/// What a figure draws of each metric: one statistic of the core's list, or the bands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stat {
    /// One statistic, drawn as a line (`--stat mean`, `--stat p95`, ...).
    One(Statistic),
    /// The mean over its p05–p95 band (and, in the uncertainty figure, the min–max band).
    Bands,
}

impl Stat {
    /// Every choice `--stat` offers: the core's statistics, then the bands.
    const CHOICES: [Stat; Statistic::ALL.len() + 1] = {
        let mut choices = [Stat::Bands; Statistic::ALL.len() + 1];
        let mut i = 0;
        while i < Statistic::ALL.len() {
            choices[i] = Stat::One(Statistic::ALL[i]);
            i += 1;
        }
        choices
    };

    /// The single statistic drawn as a line, `None` for the bands.
    pub fn statistic(self) -> Option<Statistic> {
        match self {
            Stat::One(statistic) => Some(statistic),
            Stat::Bands => None,
        }
    }
}

impl clap::ValueEnum for Stat {
    fn value_variants<'a>() -> &'a [Self] {
        &Stat::CHOICES
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(match self {
            Stat::One(statistic) => clap::builder::PossibleValue::new(statistic.name()),
            Stat::Bands => clap::builder::PossibleValue::new("bands")
                .help("The mean over its p05–p95 band (and, in the uncertainty figure, the min–max band)"),
        })
    }
}

/// `--t START:END`: the times drawn, s; an empty side is the results' own end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeWindow {
    pub start: Option<f64>,
    pub end: Option<f64>,
}

impl FromStr for TimeWindow {
    type Err = String;

    fn from_str(text: &str) -> Result<TimeWindow, String> {
        let Some((start, end)) = text.split_once(':') else {
            return Err(format!("{text:?}: expected START:END in seconds, e.g. 1.5:4 (either side may be empty)"));
        };
        let side = |s: &str, what: &str| -> Result<Option<f64>, String> {
            let s = s.trim();
            if s.is_empty() {
                return Ok(None);
            }
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() && x >= 0.0 => Ok(Some(x)),
                _ => Err(format!("{what} must be a time in seconds, 0 or more (got {s:?})")),
            }
        };
        let window = TimeWindow { start: side(start, "START")?, end: side(end, "END")? };
        if let (Some(a), Some(b)) = (window.start, window.end)
            && a >= b
        {
            return Err(format!("START must be before END (got {text})"));
        }
        Ok(window)
    }
}

impl TimeWindow {
    /// The window within results that run from `t0` to `t1`, or why it is empty.
    pub fn within(self, (t0, t1): (f64, f64)) -> Result<(f64, f64)> {
        let (a, b) = (self.start.unwrap_or(t0), self.end.unwrap_or(t1));
        if a >= b || b < t0 || a > t1 {
            let show = |x: Option<f64>| x.map(|x| x.to_string()).unwrap_or_default();
            return Err(Error::Invalid(format!(
                "--t {}:{}: outside the results, which run from t = {t0} to {t1} s",
                show(self.start),
                show(self.end)
            )));
        }
        Ok((a, b))
    }
}

/// Everything `rmuq plot` may ask of a figure beyond which one it is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    /// Empty: the figure's own choice.
    pub metrics: Vec<String>,
    /// Empty: the figure's own choice.
    pub series: Vec<Series>,
    /// `None`: the figure's own (mean ± std for Fig. 4, the bands otherwise).
    pub stat: Option<Stat>,
    pub log: bool,
    pub window: Option<TimeWindow>,
    /// Pixels; `None`: the figure's default (see [`super::default_size`]).
    pub width: Option<u32>,
    pub height: Option<u32>,
}

impl Options {
    /// Refuses what `figure` cannot draw from `studies` studies, naming the flag.
    pub fn check(&self, figure: Figure, studies: usize) -> Result<()> {
        let invalid = |text: String| Err(Error::Invalid(text));
        let name = figure.name();
        if studies > MAX_COMPARED {
            return invalid(format!("rmuq plot compares 2 to {MAX_COMPARED} studies on one figure; got {studies}"));
        }
        match figure {
            Figure::Compare if studies < 2 => {
                return invalid(format!(
                    "--figure compare overlays 2 to {MAX_COMPARED} studies (output directories or server ids); got {studies}"
                ));
            }
            Figure::Compare => {}
            _ if studies != 1 => {
                return invalid(format!(
                    "--figure {name} draws one study; {studies} studies are overlaid by --figure compare"
                ));
            }
            _ => {}
        }
        let takes = |flag: &str, given: bool, allowed: bool, why: &str| {
            if given && !allowed {
                invalid(format!("--{flag} does not apply to the {name} figure ({why})"))
            } else {
                Ok(())
            }
        };
        let per_series = !matches!(figure, Figure::Nominal | Figure::Schedule);
        takes("metric", !self.metrics.is_empty(), figure != Figure::Schedule, "it draws the dispersions")?;
        takes("series", !self.series.is_empty(), per_series, "it draws no series but the nominal one")?;
        takes("stat", self.stat.is_some(), per_series, "it draws single curves, not statistics over samples")
    }
}

/// `--series`: a series by its name in `stats.csv`.
pub fn parse_series(name: &str) -> Result<Series, String> {
    Series::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Series::ALL.iter().map(|s| s.name()).collect();
        format!("unknown series {name:?}; the series are {}", names.join(", "))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_time_window_reads_either_side_and_refuses_a_backward_one() {
        assert_eq!("1.5:4".parse(), Ok(TimeWindow { start: Some(1.5), end: Some(4.0) }));
        assert_eq!("2:".parse(), Ok(TimeWindow { start: Some(2.0), end: None }));
        assert_eq!(":3".parse(), Ok(TimeWindow { start: None, end: Some(3.0) }));
        for bad in ["4:2", "3:3", "2", "a:3", "-1:2", "1:inf", "NaN:2"] {
            assert!(bad.parse::<TimeWindow>().is_err(), "{bad}");
        }
        assert!("4:2".parse::<TimeWindow>().unwrap_err().contains("START must be before END"));
        let window: TimeWindow = "7:8".parse().unwrap();
        let outside = window.within((0.0, 6.0)).unwrap_err().to_string();
        assert!(outside.contains("run from t = 0 to 6 s"), "{outside}");
        assert_eq!("1:".parse::<TimeWindow>().unwrap().within((0.0, 6.0)).unwrap(), (1.0, 6.0));
    }

    #[test]
    fn a_flag_a_figure_cannot_use_is_refused_with_its_name() {
        let stat = Options { stat: Some(Stat::One(Statistic::P95)), ..Options::default() };
        let refused = stat.check(Figure::Nominal, 1).unwrap_err().to_string();
        assert!(refused.contains("--stat does not apply to the nominal figure"), "{refused}");
        stat.check(Figure::Errors, 1).unwrap();
        let metric = Options { metrics: vec!["e_x".into()], ..Options::default() };
        assert!(metric.check(Figure::Schedule, 1).unwrap_err().to_string().contains("--metric"));
        let none = Options::default();
        assert!(none.check(Figure::Compare, 1).unwrap_err().to_string().contains("2 to 6 studies"));
        assert!(none.check(Figure::Compare, 1).unwrap_err().to_string().contains("got 1"));
        assert!(none.check(Figure::Compare, 7).unwrap_err().to_string().contains("compares 2 to 6 studies"));
        assert!(none.check(Figure::Errors, 7).unwrap_err().to_string().contains("2 to 6 studies"));
        assert!(none.check(Figure::Errors, 2).unwrap_err().to_string().contains("--figure compare"));
        none.check(Figure::Compare, 6).unwrap();
    }
}
