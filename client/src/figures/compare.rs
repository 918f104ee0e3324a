//! The compare figure: two to six studies overlaid, a colour each.
//!
//! The grid is the uncertainty figure's (a row per metric, a column per
//! series), with one trace per study in each panel: the mean over its
//! p05–p95 band (the min–max bands of several studies would cover each
//! other). The legend names each study by its name, or by where it came
//! from when it has none or shares it with another.

use plotters::style::RGBColor;

use super::Source;
use super::labels;
use super::options::{Options, Stat};
use super::paper::stat_words;
use super::select;
use super::sheet::{COMPARE_OPACITY, Key, Panel, Sheet, Swatch, Title, Trace};
use crate::error::Result;
use crate::results::Results;

/// A colour per study, in the order given (colour-blind-safer than the
/// series' three, and distinct at a line's width).
const COLORS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
];

/// How the legend names each study: its name where that tells it apart,
/// else the name with its source (`paper (out-a)`), or the source alone.
pub fn names(studies: &[Source]) -> Vec<String> {
    let name = |s: &Source| s.results.about.name.clone();
    studies
        .iter()
        .map(|s| {
            let own = name(s);
            let shared = studies.iter().filter(|o| name(o) == own).count() > 1;
            match (own.is_empty(), shared) {
                (true, _) => s.source.to_string(),
                (false, true) => format!("{own} ({})", s.source),
                (false, false) => own,
            }
        })
        .collect()
}

pub fn compare(studies: &[Source], options: &Options) -> Result<Sheet> {
    let all: Vec<&Results> = studies.iter().map(|s| s.results).collect();
    let names = names(studies);
    let available = select::available(&all);
    let mut notes = Vec::new();
    let metrics = if options.metrics.is_empty() {
        select::spread_metrics(&available, &mut notes)
    } else {
        select::metrics(&options.metrics, &available, vec![])?
    };
    let present = select::series_of(&all);
    let series = select::series(&options.series, &present, select::uncertain(&present))?;
    // Units and joint names from the first study that has the metric.
    let about = |metric: &str| {
        let has = |r: &&&Results| r.series.iter().any(|s| s.metric(metric).is_some());
        all.iter().find(has).map(|r| r.about.clone()).unwrap_or_default()
    };
    let mut panels = Vec::new();
    for metric in &metrics {
        let about = about(metric);
        for s in &series {
            let mut traces = Vec::new();
            for ((study, name), color) in all.iter().zip(&names).zip(COLORS) {
                let Some(curves) = study.series(*s) else {
                    note(&mut notes, format!("{name} has no {} series", s.name()));
                    continue;
                };
                let Some(curve) = curves.metric(metric) else {
                    note(&mut notes, format!("{name} has no {metric}"));
                    continue;
                };
                traces.push(match options.stat {
                    None | Some(Stat::Bands) => Trace::spread(color, curve, false, COMPARE_OPACITY),
                    Some(stat) => Trace::line(color, curve, stat.statistic().expect("not the bands")),
                });
            }
            let missing = traces.is_empty().then(|| format!("no study has {metric} of this series"));
            panels.push(Panel {
                title: Some(Title::of(*s, metric, RGBColor(40, 40, 40))),
                quantity: labels::quantity(metric, &about),
                unit: labels::unit(metric, &about),
                traces,
                missing,
            });
        }
    }
    let swatch = match options.stat {
        None | Some(Stat::Bands) => Swatch::LineOnBand(COMPARE_OPACITY),
        Some(_) => Swatch::Line,
    };
    let keys = names.iter().zip(COLORS).map(|(name, color)| Key::new(name.clone(), color, swatch)).collect();
    let words = stat_words(options.stat, "mean and p05–p95");
    Ok(Sheet {
        title: format!("Compare {} studies: {words}", studies.len()),
        keys,
        notes,
        panels,
        columns: series.len().max(1),
    })
}

/// Adds a note once: a study without a series lacks it in every row.
fn note(notes: &mut Vec<String>, text: String) {
    if !notes.contains(&text) {
        notes.push(text);
    }
}
