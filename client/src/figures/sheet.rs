//! A figure as data: panels of traces, a legend and notes, before any pixel.
//!
//! Each figure is built as a [`Sheet`] from results and options, and one
//! drawer ([`super::draw`]) lays out and draws any sheet. Keeping the two
//! apart lets tests check what a figure shows (its panels, axis names and
//! notes) without reading pixels, and gives every figure the same layout
//! rules: the legend in its own strip above the panels, never over the data.

use plotters::style::RGBColor;
use rmuq::Series;

use super::labels::Kind;
use crate::results::{Curve, Statistic};

/// How opaque a band is: the min–max range lightest, the central 90 % darker
/// on top of it, so that both read where they overlap.
pub const MIN_MAX_OPACITY: f64 = 0.13;
pub const P05_P95_OPACITY: f64 = 0.32;
/// The paper's mean ± std band.
pub const STD_OPACITY: f64 = 0.2;
/// One study's p05–p95 band among others' (several overlap in a comparison).
pub const COMPARE_OPACITY: f64 = 0.16;

/// One figure.
#[derive(Clone, Debug, Default)]
pub struct Sheet {
    pub title: String,
    /// The legend, drawn in a strip of its own below the title.
    pub keys: Vec<Key>,
    /// What the figure could not show and why (a metric a study lacks, a
    /// panel left out): drawn under the legend and printed by `rmuq plot`.
    pub notes: Vec<String>,
    pub panels: Vec<Panel>,
    /// Panels a row; rows follow from the number of panels.
    pub columns: usize,
}

impl Sheet {
    pub fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.columns.max(1))
    }
}

/// One plot of the figure, on its own y scale.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Above the plot, in the colour of what it shows (a series).
    pub title: Option<Title>,
    /// The y axis: what it measures (`dev_x`, `q_1 (shoulder)`) and its unit.
    pub quantity: String,
    pub unit: Option<String>,
    pub traces: Vec<Trace>,
    /// Why the panel has nothing to draw (a study without this metric);
    /// it keeps its place in the grid and says so.
    pub missing: Option<String>,
}

/// A panel's title, with a shorter form for a panel too narrow for it.
#[derive(Clone, Debug)]
pub struct Title {
    /// `parametric: deviation from the nominal sample`
    pub text: String,
    /// `parametric` (the y axis names the metric)
    pub short: String,
    pub color: RGBColor,
}

impl Title {
    /// The title of `series`' panel of `metric`.
    pub fn of(series: Series, metric: &str, color: RGBColor) -> Title {
        let text = format!("{}: {}", series.name(), Kind::of(metric).describe());
        Title { text, short: series.name().to_string(), color }
    }
}

/// What one series (or study) puts into a panel: bands, then a line over them.
#[derive(Clone, Debug)]
pub struct Trace {
    pub color: RGBColor,
    pub t: Vec<f64>,
    pub line: Option<Vec<f64>>,
    /// Drawn in order, under the line.
    pub bands: Vec<Band>,
}

/// A shaded range between two curves over the trace's times.
#[derive(Clone, Debug)]
pub struct Band {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub opacity: f64,
}

impl Trace {
    /// One statistic as a line.
    pub fn line(color: RGBColor, curve: &Curve, statistic: Statistic) -> Trace {
        Trace { color, t: curve.t.clone(), line: Some(curve.values(statistic).to_vec()), bands: vec![] }
    }

    /// The paper's mean, with a mean ± std band where the std is not zero everywhere.
    pub fn mean_std(color: RGBColor, curve: &Curve) -> Trace {
        let mut trace = Trace::line(color, curve, Statistic::Mean);
        if curve.std.iter().any(|s| *s > 0.0) {
            let lo = curve.mean.iter().zip(&curve.std).map(|(m, s)| m - s).collect();
            let hi = curve.mean.iter().zip(&curve.std).map(|(m, s)| m + s).collect();
            trace.bands.push(Band { lo, hi, opacity: STD_OPACITY });
        }
        trace
    }

    /// The mean over its p05–p95 band and, with `min_max`, the min–max band under both.
    pub fn spread(color: RGBColor, curve: &Curve, min_max: bool, opacity: f64) -> Trace {
        let mut trace = Trace::line(color, curve, Statistic::Mean);
        let band = |lo: Statistic, hi: Statistic, opacity: f64| Band {
            lo: curve.values(lo).to_vec(),
            hi: curve.values(hi).to_vec(),
            opacity,
        };
        if min_max {
            trace.bands.push(band(Statistic::Min, Statistic::Max, MIN_MAX_OPACITY));
        }
        trace.bands.push(band(Statistic::P05, Statistic::P95, opacity));
        trace
    }
}

/// One entry of the legend.
#[derive(Clone, Debug)]
pub struct Key {
    pub label: String,
    pub color: RGBColor,
    pub swatch: Swatch,
}

/// How a legend entry shows what it names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Swatch {
    Line,
    /// A filled box of this opacity.
    Band(f64),
    /// A line across a band of this opacity.
    LineOnBand(f64),
}

impl Key {
    pub fn new(label: impl Into<String>, color: RGBColor, swatch: Swatch) -> Key {
        Key { label: label.into(), color, swatch }
    }
}
