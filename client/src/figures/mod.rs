//! The figures, drawn with plotters into PNG or SVG.
//!
//! Text goes through ab_glyph with DejaVu Sans compiled into the binary, so
//! figures come out the same on a fresh machine with no font libraries or
//! fonts installed. Each figure is a function of [`Results`] (and the
//! reader's [`Options`]) alone: it is built as a [`sheet::Sheet`] of panels
//! by metric name, never by column, since a study may report any subset of
//! its mechanism's metrics, and one drawer lays out every sheet.

mod clip;
mod compare;
pub mod draw;
pub mod labels;
pub mod options;
mod paper;
pub mod select;
pub mod sheet;
mod uncertainty;

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use rmuq::Series;

pub use draw::{Drawing, View};
pub use options::{MAX_COMPARED, Options, Stat, TimeWindow};
pub use sheet::Sheet;

use crate::error::{Error, Result};
use crate::results::Results;

/// The figures rmuq draws: the paper's three, the uncertainty figure, and
/// the comparison of several studies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Figure {
    /// Fig. 2: the nominal response over time (every response metric: x_E,
    /// y_E, phi_E, delta for the built-ins, the joints q_1 .. q_n for a URDF
    /// robot).
    Nominal,
    /// Fig. 3: the calibrated dispersions sigma_m, sigma_c, sigma_e (and
    /// sigma_g for a URDF robot) over time.
    Schedule,
    /// Fig. 4: the distance to the final target (`e_...`: e_x and e_phi for
    /// the built-ins, e_q and e_x for a URDF robot), mean and mean +/- std of
    /// each series on one axis.
    Errors,
    /// Each uncertain series' spread on its own scale: min-max and p05-p95
    /// bands and the mean of dev_* and track_*, a panel per series and metric.
    Uncertainty,
    /// Two to six studies overlaid: the mean and p05-p95 band of each.
    Compare,
}

impl Figure {
    /// The figures an output directory gets, where they apply.
    pub const PER_STUDY: [Figure; 4] = [Figure::Nominal, Figure::Schedule, Figure::Errors, Figure::Uncertainty];

    /// The name `--figure` takes.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Nominal => "nominal",
            Figure::Schedule => "schedule",
            Figure::Errors => "errors",
            Figure::Uncertainty => "uncertainty",
            Figure::Compare => "compare",
        }
    }

    /// File name without extension, as written into an output directory.
    pub fn stem(self) -> &'static str {
        match self {
            Figure::Nominal => "fig2-nominal",
            Figure::Schedule => "fig3-schedule",
            Figure::Errors => "fig4-errors",
            Figure::Uncertainty => "uncertainty",
            Figure::Compare => "compare",
        }
    }

    /// Whether `results` hold what this figure draws by default.
    pub fn applies(self, results: &Results) -> bool {
        match self {
            Figure::Uncertainty => results.series.iter().any(|s| s.series != Series::Nominal),
            Figure::Compare => false,
            _ => build(self, &[Source { source: "", results }], &Options::default()).is_ok(),
        }
    }

    /// The most telling figure of `results`: the uncertainty when there is spread, else the nominal response.
    pub fn default_for(results: &Results) -> Figure {
        if Figure::Uncertainty.applies(results) { Figure::Uncertainty } else { Figure::Nominal }
    }
}

/// One study's results and where they came from (an output directory, a
/// server id), which names it in a comparison when its own name does not.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    pub source: &'a str,
    pub results: &'a Results,
}

/// The smallest figure that still has room for its axes and legend, pixels.
pub const MIN_SIZE: (u32, u32) = (200, 150);
/// The largest: a bitmap is width x height x 3 bytes in memory (about 300 MB here).
pub const MAX_SIZE: (u32, u32) = (10_000, 10_000);

/// Builds `figure` from `studies` (one, or two to six to compare).
pub fn build(figure: Figure, studies: &[Source], options: &Options) -> Result<Sheet> {
    options.check(figure, studies.len())?;
    let one = studies[0].results;
    let sheet = match figure {
        Figure::Nominal => paper::nominal(one, options),
        Figure::Schedule => paper::schedule(one),
        Figure::Errors => paper::errors(one, options),
        Figure::Uncertainty => uncertainty::uncertainty(one, options),
        Figure::Compare => compare::compare(studies, options),
    }?;
    if sheet.panels.is_empty() {
        // Results in which every series lost every sample from the first step.
        return Err(paper::absent(figure, "no step with a sample running"));
    }
    Ok(sheet)
}

/// The times `figure` draws from `studies`, s: the window asked for, within the results.
fn view(figure: Figure, studies: &[Source], options: &Options) -> Result<View> {
    let Some(window) = options.window else {
        return Ok(View { log: options.log, window: None });
    };
    let times = studies.iter().flat_map(|s| {
        let curves = s.results.series.iter().flat_map(|c| &c.metrics).flat_map(|c| c.t.iter());
        let schedule = s.results.schedule.iter().filter(|_| figure == Figure::Schedule).flat_map(|d| d.t.iter());
        curves.chain(schedule).copied()
    });
    let span = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
    Ok(View { log: options.log, window: Some(window.within(span)?) })
}

/// Draws `figure` of `studies` into `path`; the extension (`.png` or `.svg`)
/// picks the format. Returns the figure's notes (what it could not show).
pub fn render(figure: Figure, studies: &[Source], options: &Options, path: &Path) -> Result<Vec<String>> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png" | "svg")) {
        return Err(Error::Invalid(format!("{}: the figure file must end in .png or .svg", path.display())));
    }
    let sheet = build(figure, studies, options)?;
    let view = view(figure, studies, options)?;
    let (default_w, default_h) = draw::default_size(&sheet);
    let size = (options.width.unwrap_or(default_w), options.height.unwrap_or(default_h));
    draw_file(&sheet, &view, size, path)
}

/// Writes every figure that applies into `dir`, as PNG and SVG; returns the paths.
pub fn write_all(results: &Results, dir: &Path) -> Result<Vec<PathBuf>> {
    let source = dir.display().to_string();
    let studies = [Source { source: &source, results }];
    let mut written = Vec::new();
    for figure in Figure::PER_STUDY.into_iter().filter(|f| f.applies(results)) {
        let sheet = build(figure, &studies, &Options::default())?;
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{}.{ext}", figure.stem()));
            draw_file(&sheet, &View::default(), draw::default_size(&sheet), &path)?;
            written.push(path);
        }
    }
    Ok(written)
}

/// Draws `sheet` into `path` at `size`, after checking the size.
fn draw_file(sheet: &Sheet, view: &View, (width, height): (u32, u32), path: &Path) -> Result<Vec<String>> {
    if !(MIN_SIZE.0..=MAX_SIZE.0).contains(&width) || !(MIN_SIZE.1..=MAX_SIZE.1).contains(&height) {
        let ((w0, h0), (w1, h1)) = (MIN_SIZE, MAX_SIZE);
        return Err(Error::Invalid(format!(
            "figure size {width}x{height}: --width must be {w0} to {w1} and --height {h0} to {h1} pixels"
        )));
    }
    register_font();
    draw::check(sheet, view, (width, height)).map_err(Error::Invalid)?;
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let drawn = match ext.as_deref() {
        Some("png") => draw::draw(&BitMapBackend::new(path, (width, height)).into_drawing_area(), sheet, view),
        Some("svg") => draw::draw(&SVGBackend::new(path, (width, height)).into_drawing_area(), sheet, view),
        _ => return Err(Error::Invalid(format!("{}: the figure file must end in .png or .svg", path.display()))),
    };
    drawn.map(|d| d.notes).map_err(|e| Error::io(path, "draw", e))
}

/// Makes the bundled font the one plotters finds as `sans-serif`.
pub fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| ())
            .expect("the bundled DejaVu Sans font parses");
    });
}

/// A series' colour, the same in every figure.
pub fn series_color(series: Series) -> RGBColor {
    match series {
        Series::Nominal => RGBColor(0, 0, 0),
        Series::Parametric => RGBColor(31, 119, 180),
        Series::RandomMatrix => RGBColor(214, 39, 40),
    }
}

#[cfg(test)]
pub(crate) mod fixtures;
#[cfg(test)]
mod tests;
