//! The paper's figures: Fig. 2 (the nominal response), Fig. 3 (the
//! calibrated dispersions) and Fig. 4 (the distance to the final target),
//! in the paper's layout.
//!
//! Fig. 4's `e_x`, `e_φ` and `e_q` measure how far the robot is from where
//! the task ends, not from where the reference trajectory is at that step,
//! so its title says so; the tracking errors are `track_*` (the
//! uncertainty figure).

use plotters::style::RGBColor;
use rmuq::Series;

use super::labels::{self, Kind};
use super::options::{Options, Stat};
use super::select;
use super::sheet::{COMPARE_OPACITY, Key, Panel, STD_OPACITY, Sheet, Swatch, Title, Trace};
use super::{Figure, series_color};
use crate::error::{Error, Result};
use crate::results::{Results, Statistic};

/// A panel of `metric` with `traces`.
pub fn panel(metric: &str, results: &Results, title: Option<Title>, traces: Vec<Trace>) -> Panel {
    Panel {
        title,
        quantity: labels::quantity(metric, &results.about),
        unit: labels::unit(metric, &results.about),
        traces,
        missing: None,
    }
}

/// Fig. 2: the nominal sample's response metrics (the mechanism's
/// coordinates; a URDF robot's joints), two panels a row.
pub fn nominal(results: &Results, options: &Options) -> Result<Sheet> {
    let nominal = results.series(Series::Nominal).ok_or_else(|| absent(Figure::Nominal, "no nominal series"))?;
    let default = select::of_kinds(&nominal.names, &[Kind::Response]);
    let metrics = select::metrics(&options.metrics, &nominal.names, default)?;
    if metrics.is_empty() {
        return Err(absent(Figure::Nominal, "no response metric; choose one with --metric"));
    }
    let color = series_color(Series::Nominal);
    let panels = metrics
        .iter()
        .map(|m| {
            let curve = nominal.metric(m).expect("a named metric has a curve");
            panel(m, results, None, vec![Trace::line(color, curve, Statistic::Mean)])
        })
        .collect::<Vec<_>>();
    let columns = if panels.len() > 1 { 2 } else { 1 };
    Ok(Sheet { title: "Fig. 2: nominal closed-loop response".into(), panels, columns, ..Sheet::default() })
}

/// Fig. 3: the dispersions the random-matrix series used.
pub fn schedule(results: &Results) -> Result<Sheet> {
    let d = results
        .schedule
        .as_ref()
        .filter(|d| !d.t.is_empty())
        .ok_or_else(|| absent(Figure::Schedule, "no calibrated dispersions (schedule.csv)"))?;
    let clamped: u64 = d.clamped.iter().map(|c| u64::from(*c)).sum();
    let note = if clamped > 0 { format!(" ({clamped} matrix-steps clamped)") } else { String::new() };
    let mut curves = vec![
        ("σ_M (mass)", RGBColor(31, 119, 180), &d.sigma_m),
        ("σ_C (Coriolis)", RGBColor(255, 127, 14), &d.sigma_c),
        ("σ_E (input)", RGBColor(44, 160, 44), &d.sigma_e),
    ];
    // Only a mechanism with gravity (a URDF robot) has a fourth dispersion.
    if !d.sigma_g.is_empty() {
        curves.push(("σ_g (gravity)", RGBColor(148, 103, 189), &d.sigma_g));
    }
    let keys = curves.iter().map(|(label, color, _)| Key::new(*label, *color, Swatch::Line)).collect();
    let traces = curves
        .iter()
        .map(|(_, color, values)| Trace { color: *color, t: d.t.clone(), line: Some(values.to_vec()), bands: vec![] })
        .collect();
    let panel = Panel { quantity: "dispersion σ".into(), unit: Some("-".into()), traces, ..Panel::default() };
    Ok(Sheet {
        title: format!("Fig. 3: calibrated dispersions{note}"),
        keys,
        panels: vec![panel],
        columns: 1,
        ..Sheet::default()
    })
}

/// Fig. 4: each series on one axis per metric, the mean and mean ± std
/// band by default (or `--stat`'s statistic, or the p05–p95 band).
pub fn errors(results: &Results, options: &Options) -> Result<Sheet> {
    let available = select::available(&[results]);
    let metrics = select::metrics(&options.metrics, &available, select::of_kinds(&available, &[Kind::Target]))?;
    if metrics.is_empty() {
        let text = format!("no e_* metric (they have {}); choose some with --metric", available.join(", "));
        return Err(absent(Figure::Errors, &text));
    }
    let present = select::series_of(&[results]);
    let series = select::series(&options.series, &present, present.clone())?;
    let trace = |s: Series, curve| match options.stat {
        None => Trace::mean_std(series_color(s), curve),
        Some(Stat::Bands) => Trace::spread(series_color(s), curve, false, COMPARE_OPACITY),
        Some(stat) => Trace::line(series_color(s), curve, stat.statistic().expect("not the bands")),
    };
    let panels = metrics
        .iter()
        .map(|m| {
            let traces = series.iter().filter_map(|s| Some(trace(*s, results.series(*s)?.metric(m)?))).collect();
            panel(m, results, None, traces)
        })
        .collect();
    let swatch = match options.stat {
        None => Swatch::LineOnBand(STD_OPACITY),
        Some(Stat::Bands) => Swatch::LineOnBand(COMPARE_OPACITY),
        Some(_) => Swatch::Line,
    };
    let keys = series.iter().map(|s| Key::new(s.name(), series_color(*s), swatch)).collect();
    let title = format!("Fig. 4: {}, {}", describe(&metrics), stat_words(options.stat, "mean and mean ± std"));
    Ok(Sheet { title, keys, panels, columns: 1, ..Sheet::default() })
}

/// What `metrics` measure, in words: `distance to the final target`.
pub fn describe(metrics: &[String]) -> String {
    let mut kinds: Vec<Kind> = Vec::new();
    for kind in metrics.iter().map(|m| Kind::of(m)) {
        if !kinds.contains(&kind) {
            kinds.push(kind);
        }
    }
    let words: Vec<&str> = kinds.iter().map(|k| k.describe()).collect();
    words.join(" and ")
}

/// What a figure draws of each metric, in words.
pub fn stat_words(stat: Option<Stat>, default: &str) -> String {
    match stat {
        None => default.into(),
        Some(Stat::Bands) => "mean and p05–p95".into(),
        Some(stat) => stat.statistic().expect("not the bands").name().into(),
    }
}

/// A figure the results lack the data for.
pub fn absent(figure: Figure, what: &str) -> Error {
    Error::Invalid(format!("--figure {}: these results have {what}", figure.name()))
}
