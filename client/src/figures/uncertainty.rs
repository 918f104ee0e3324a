//! The uncertainty figure: how far each series spreads, on its own scale.
//!
//! Drawn on one axis with the others (Fig. 4), a spread of 1e-4 m around a
//! mean of 0.1 m is a line's width, and the series hide each other. Here
//! every (metric, series) pair has its own panel, a row per metric and a
//! column per series: the min–max band, the p05–p95 band over it and the
//! mean on top, each panel's y range fitted to what it draws. By default
//! the metrics are the deviations from the nominal sample (`dev_*`: the
//! spread the uncertainty causes, alone) and the errors against the
//! reference trajectory (`track_*`).

use super::options::{Options, Stat};
use super::paper::{panel, stat_words};
use super::select;
use super::series_color;
use super::sheet::{Key, MIN_MAX_OPACITY, P05_P95_OPACITY, Panel, Sheet, Swatch, Title, Trace};
use crate::error::Result;
use crate::results::Results;
use plotters::style::RGBColor;

/// The legend's neutral colour: the keys say what a band means, each
/// panel's title (in its series' colour) says whose it is.
const NEUTRAL: RGBColor = RGBColor(70, 70, 70);

pub fn uncertainty(results: &Results, options: &Options) -> Result<Sheet> {
    let available = select::available(&[results]);
    let mut notes = Vec::new();
    let metrics = if options.metrics.is_empty() {
        select::spread_metrics(&available, &mut notes)
    } else {
        select::metrics(&options.metrics, &available, vec![])?
    };
    let present = select::series_of(&[results]);
    let series = select::series(&options.series, &present, select::uncertain(&present))?;
    let mut panels = Vec::new();
    for metric in &metrics {
        for s in &series {
            let color = series_color(*s);
            let title = Some(Title::of(*s, metric, color));
            let curve = results.series(*s).and_then(|c| c.metric(metric));
            let traces = match (curve, options.stat) {
                (None, _) => vec![],
                (Some(c), None | Some(Stat::Bands)) => vec![Trace::spread(color, c, true, P05_P95_OPACITY)],
                (Some(c), Some(stat)) => vec![Trace::line(color, c, stat.statistic().expect("not the bands"))],
            };
            let missing = curve.is_none().then(|| format!("no {metric} in these results"));
            panels.push(Panel { missing, ..panel(metric, results, title, traces) });
        }
    }
    let keys = match options.stat {
        None | Some(Stat::Bands) => vec![
            Key::new("mean", NEUTRAL, Swatch::Line),
            Key::new("p05–p95", NEUTRAL, Swatch::Band(P05_P95_OPACITY + MIN_MAX_OPACITY)),
            Key::new("min–max", NEUTRAL, Swatch::Band(MIN_MAX_OPACITY)),
        ],
        Some(stat) => vec![Key::new(stat.statistic().expect("not the bands").name(), NEUTRAL, Swatch::Line)],
    };
    // The bands here are the min–max one too, asked for or not.
    let stat = options.stat.filter(|s| *s != Stat::Bands);
    let words = stat_words(stat, "mean, p05–p95 and min–max");
    Ok(Sheet {
        title: format!("Uncertainty: {words} of each series, each panel on its own scale"),
        keys,
        notes,
        panels,
        columns: series.len().max(1),
    })
}
