//! The paper's figures, drawn with plotters into PNG or SVG.
//!
//! Text goes through ab_glyph with DejaVu Sans compiled into the binary, so
//! figures come out the same on a fresh machine with no font libraries or
//! fonts installed. Each figure is a function of [`Results`] alone.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use rmuq::Series;

use crate::error::{Error, Result};
use crate::results::{Curve, Results};

/// The figures rmuq draws, named after the paper's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Figure {
    /// Fig. 2: the nominal response over time (every metric that is not an
    /// error: x_E, y_E, phi_E, delta for the built-ins, the joints q_1 .. q_n
    /// for a URDF robot).
    Nominal,
    /// Fig. 3: the calibrated dispersions sigma_m, sigma_c, sigma_e (and
    /// sigma_g for a URDF robot) over time.
    Schedule,
    /// Fig. 4: mean and mean +/- std of each error metric (`e_...`: e_x and
    /// e_phi for the built-ins, e_q and e_x for a URDF robot) for each series.
    Errors,
}

impl Figure {
    pub const ALL: [Figure; 3] = [Figure::Nominal, Figure::Schedule, Figure::Errors];

    /// File name without extension, as written into an output directory.
    pub fn stem(self) -> &'static str {
        match self {
            Figure::Nominal => "fig2-nominal",
            Figure::Schedule => "fig3-schedule",
            Figure::Errors => "fig4-errors",
        }
    }

    /// Whether `results` hold what this figure draws.
    pub fn applies(self, results: &Results) -> bool {
        match self {
            Figure::Nominal => results.series(Series::Nominal).is_some(),
            Figure::Schedule => results.schedule.as_ref().is_some_and(|s| !s.t.is_empty()),
            Figure::Errors => !results.series.is_empty(),
        }
    }

    /// The most telling figure of `results`: the errors when there is spread, else the nominal response.
    pub fn default_for(results: &Results) -> Figure {
        if results.series.iter().any(|s| s.series != Series::Nominal) { Figure::Errors } else { Figure::Nominal }
    }
}

pub const DEFAULT_SIZE: (u32, u32) = (1200, 800);

/// Writes every figure that applies into `dir`, as PNG and SVG; returns the paths.
pub fn write_all(results: &Results, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for figure in Figure::ALL.into_iter().filter(|f| f.applies(results)) {
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{}.{ext}", figure.stem()));
            render(results, figure, &path, DEFAULT_SIZE)?;
            written.push(path);
        }
    }
    Ok(written)
}

/// The smallest figure that still has room for its axes and legend, pixels.
pub const MIN_SIZE: (u32, u32) = (200, 150);
/// The largest: a bitmap is width x height x 3 bytes in memory (about 300 MB here).
pub const MAX_SIZE: (u32, u32) = (10_000, 10_000);

/// Draws `figure` into `path`; the extension (`.png` or `.svg`) picks the format.
pub fn render(results: &Results, figure: Figure, path: &Path, (width, height): (u32, u32)) -> Result<()> {
    if !figure.applies(results) {
        return Err(Error::Invalid(format!("figure {figure:?} needs data these results do not have").to_lowercase()));
    }
    if !(MIN_SIZE.0..=MAX_SIZE.0).contains(&width) || !(MIN_SIZE.1..=MAX_SIZE.1).contains(&height) {
        let ((w0, h0), (w1, h1)) = (MIN_SIZE, MAX_SIZE);
        return Err(Error::Invalid(format!(
            "figure size {width}x{height}: --width must be {w0} to {w1} and --height {h0} to {h1} pixels"
        )));
    }
    register_font();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let drawn = match ext.as_deref() {
        Some("png") => draw(BitMapBackend::new(path, (width, height)).into_drawing_area(), results, figure),
        Some("svg") => draw(SVGBackend::new(path, (width, height)).into_drawing_area(), results, figure),
        _ => return Err(Error::Invalid(format!("{}: the figure file must end in .png or .svg", path.display()))),
    };
    drawn.map_err(|e| Error::io(path, "draw", e))
}

fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| ())
            .expect("the bundled DejaVu Sans font parses");
    });
}

fn color(series: Series) -> RGBColor {
    match series {
        Series::Nominal => RGBColor(0, 0, 0),
        Series::Parametric => RGBColor(31, 119, 180),
        Series::RandomMatrix => RGBColor(214, 39, 40),
    }
}

/// One curve of a panel, with an optional band around it.
struct Line<'a> {
    label: String,
    color: RGBColor,
    t: &'a [f64],
    y: Vec<f64>,
    band: Option<(Vec<f64>, Vec<f64>)>,
}

impl<'a> Line<'a> {
    fn plain(label: impl Into<String>, color: RGBColor, t: &'a [f64], y: &[f64]) -> Line<'a> {
        Line { label: label.into(), color, t, y: y.to_vec(), band: None }
    }

    /// The mean, with a mean +/- std band when the std is not zero everywhere.
    fn spread(label: impl Into<String>, color: RGBColor, c: &'a Curve) -> Line<'a> {
        let band = c.std.iter().any(|s| *s > 0.0).then(|| {
            let lo = c.mean.iter().zip(&c.std).map(|(m, s)| m - s).collect();
            let hi = c.mean.iter().zip(&c.std).map(|(m, s)| m + s).collect();
            (lo, hi)
        });
        Line { label: label.into(), color, t: &c.t, y: c.mean.clone(), band }
    }
}

type Drawn = std::result::Result<(), String>;

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, results: &Results, figure: Figure) -> Drawn {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    match figure {
        Figure::Nominal => nominal(&root, results)?,
        Figure::Schedule => schedule(&root, results)?,
        Figure::Errors => errors(&root, results)?,
    }
    root.present().map_err(|e| e.to_string())
}

/// How a figure labels a metric: the built-ins' names in the paper's
/// notation, with units; any other metric by its own name.
fn metric_label(metric: &str) -> String {
    let known = match metric {
        "e_x" => "e_x [m]",
        "e_phi" => "e_φ [rad]",
        "e_q" => "e_q [rad]",
        "x_e" => "x_E [m]",
        "y_e" => "y_E [m]",
        "phi_e" => "φ_E [rad]",
        "delta" => "δ [m]",
        other => return other.to_string(),
    };
    known.to_string()
}

/// Whether a metric is a tracking error (`e_...`, Fig. 4) rather than a
/// response (Fig. 2).
fn is_error(metric: &str) -> bool {
    metric.starts_with("e_")
}

/// Two panels a row, as many rows as `count` needs.
fn grid(count: usize) -> (usize, usize) {
    if count <= 1 { (1, 1) } else { (count.div_ceil(2), 2) }
}

fn nominal<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, results: &Results) -> Drawn {
    let nominal = results.series(Series::Nominal).expect("checked by applies");
    let (title, body) = root.split_vertically(40);
    caption(&title, "Fig. 2: nominal closed-loop response")?;
    // The mechanism's responses, in the order the results name them.
    let metrics: Vec<&String> = nominal.names.iter().filter(|m| !is_error(m)).collect();
    let panels = body.split_evenly(grid(metrics.len()));
    for (area, metric) in panels.iter().zip(metrics) {
        let c = nominal.metric(metric).expect("a named metric has a curve");
        panel(area, &metric_label(metric), &[Line::plain("nominal", color(Series::Nominal), &c.t, &c.mean)])?;
    }
    Ok(())
}

fn errors<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, results: &Results) -> Drawn {
    let (title, body) = root.split_vertically(40);
    caption(&title, "Fig. 4: tracking errors, mean and mean ± std")?;
    let mut metrics: Vec<&String> = Vec::new();
    for name in results.series.iter().flat_map(|s| &s.names).filter(|m| is_error(m)) {
        if !metrics.contains(&name) {
            metrics.push(name);
        }
    }
    let panels = body.split_evenly((metrics.len().max(1), 1));
    for (area, metric) in panels.iter().zip(metrics) {
        let lines: Vec<Line> = results
            .series
            .iter()
            .filter_map(|s| Some(Line::spread(s.series.name(), color(s.series), s.metric(metric)?)))
            .collect();
        panel(area, &metric_label(metric), &lines)?;
    }
    Ok(())
}

fn schedule<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, results: &Results) -> Drawn {
    let d = results.schedule.as_ref().expect("checked by applies");
    let clamped: u64 = d.clamped.iter().map(|c| u64::from(*c)).sum();
    let (title, body) = root.split_vertically(40);
    let note = if clamped > 0 { format!(" ({clamped} matrix-steps clamped)") } else { String::new() };
    caption(&title, &format!("Fig. 3: calibrated dispersions{note}"))?;
    let mut lines = vec![
        Line::plain("σ_M (mass)", RGBColor(31, 119, 180), &d.t, &d.sigma_m),
        Line::plain("σ_C (Coriolis)", RGBColor(255, 127, 14), &d.t, &d.sigma_c),
        Line::plain("σ_E (input)", RGBColor(44, 160, 44), &d.t, &d.sigma_e),
    ];
    // Only a mechanism with gravity (a URDF robot) has a fourth dispersion.
    if !d.sigma_g.is_empty() {
        lines.push(Line::plain("σ_g (gravity)", RGBColor(148, 103, 189), &d.t, &d.sigma_g));
    }
    panel(&body, "dispersion σ [-]", &lines)
}

fn caption<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str) -> Drawn {
    let style = TextStyle::from(("sans-serif", 24).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
    let (w, h) = area.dim_in_pixel();
    area.draw_text(text, &style, (w as i32 / 2, h as i32 / 2)).map_err(|e| e.to_string())
}

/// The y range of `lines` (bands included), padded so that flat curves stay visible.
fn y_range(lines: &[Line]) -> (f64, f64) {
    let values = lines.iter().flat_map(|l| {
        let band = l.band.iter().flat_map(|(lo, hi)| lo.iter().chain(hi));
        l.y.iter().chain(band)
    });
    let finite = values.filter(|y| y.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| (lo.min(*y), hi.max(*y)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { (0.05 * hi.abs()).max(1e-3) };
    (lo - pad, hi + pad)
}

/// Tick labels with as many decimals as the tick spacing needs (and no `-0`).
fn tick_label(y: f64, span: f64) -> String {
    let step = span / 10.0;
    let decimals = if step > 0.0 { (-step.log10().floor()).max(0.0) as usize } else { 3 };
    let text = format!("{y:.decimals$}");
    if text.trim_start_matches(['-', '0', '.']).is_empty() { format!("{:.decimals$}", 0.0) } else { text }
}

/// The corner of the plot where the fewest points lie, for the legend.
fn legend_corner(lines: &[Line], x_span: (f64, f64), y_span: (f64, f64)) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let unit = |v: f64, (a, b): (f64, f64)| if b > a { (v - a) / (b - a) } else { 0.5 };
    let points = lines.iter().flat_map(|l| {
        let band = l.band.iter().flat_map(|(lo, hi)| l.t.iter().zip(lo).chain(l.t.iter().zip(hi)));
        l.t.iter().zip(&l.y).chain(band).map(|(t, y)| (unit(*t, x_span), unit(*y, y_span)))
    });
    let mut counts = [0usize; 4];
    for (x, y) in points {
        for (count, (_, right, upper)) in counts.iter_mut().zip(&corners) {
            let in_x = if *right { x > 0.65 } else { x < 0.35 };
            let in_y = if *upper { y > 0.7 } else { y < 0.3 };
            *count += usize::from(in_x && in_y);
        }
    }
    let best = (0..4).min_by_key(|&i| (counts[i], i)).expect("four corners");
    corners.into_iter().nth(best).expect("four corners").0
}

fn panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, y_label: &str, lines: &[Line]) -> Drawn {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let t_end = lines.iter().flat_map(|l| l.t.last()).fold(0.0f64, |a, b| a.max(*b));
    let (y0, y1) = y_range(lines);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end.max(1e-9), y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .y_label_formatter(&|y| tick_label(*y, y1 - y0))
        .draw()
        .map_err(err)?;
    // Nothing is drawn outside the plot: plotters maps a point beyond the
    // axes (or a non-finite one) to a pixel outside the plotting area, over
    // the axis labels and the title.
    let bounds = Rect { x: (0.0, t_end.max(1e-9)), y: (y0, y1) };
    for line in lines {
        if let Some((lo, hi)) = &line.band {
            let outline: Vec<(f64, f64)> = line
                .t
                .iter()
                .zip(hi)
                .map(|(t, y)| (*t, *y))
                .chain(line.t.iter().zip(lo).rev().map(|(t, y)| (*t, *y)))
                .collect();
            let outline = bounds.clip_polygon(&outline);
            if outline.len() >= 3 {
                chart.draw_series(std::iter::once(Polygon::new(outline, line.color.mix(0.2).filled()))).map_err(err)?;
            }
        }
    }
    for line in lines {
        // One pixel wide: plotters draws a wider stroke as a thin polygon,
        // and its polygon filler paints stray columns up to the image's edge
        // for some steep segments (a jagged calibrated σ hits it often).
        let style = line.color.stroke_width(1);
        let points: Vec<(f64, f64)> = line.t.iter().copied().zip(line.y.iter().copied()).collect();
        let mut pieces = bounds.clip_path(&points).into_iter();
        let first = pieces.next().unwrap_or_default();
        chart
            .draw_series(LineSeries::new(first, style))
            .map_err(err)?
            .label(line.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        for piece in pieces {
            chart.draw_series(LineSeries::new(piece, style)).map_err(err)?;
        }
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .position(legend_corner(lines, (0.0, t_end), (y0, y1)))
        .draw()
        .map_err(err)
}

/// The data ranges of a plot, to which every drawn line is clipped.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x: (f64, f64),
    y: (f64, f64),
}

impl Rect {
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x.0 && x <= self.x.1 && y >= self.y.0 && y <= self.y.1
    }

    /// The parts of the polyline `points` inside the rectangle, each a
    /// polyline of its own: a segment that crosses the border ends (or
    /// starts) at the crossing, and a non-finite point breaks the line.
    fn clip_path(&self, points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut current: Vec<(f64, f64)> = Vec::new();
        let finite = |(x, y): (f64, f64)| x.is_finite() && y.is_finite();
        let mut flush = |current: &mut Vec<(f64, f64)>| {
            if !current.is_empty() {
                pieces.push(std::mem::take(current));
            }
        };
        for (i, &p) in points.iter().enumerate() {
            let prev = i.checked_sub(1).map(|j| points[j]).filter(|&q| finite(q));
            if !finite(p) {
                flush(&mut current);
                continue;
            }
            match prev {
                None => {
                    if self.contains(p) {
                        current.push(p);
                    }
                }
                Some(q) => match self.clip_segment(q, p) {
                    Some((a, b)) => {
                        if current.last() != Some(&a) {
                            flush(&mut current);
                            current.push(a);
                        }
                        current.push(b);
                        if b != p {
                            flush(&mut current);
                        }
                    }
                    None => flush(&mut current),
                },
            }
        }
        flush(&mut current);
        pieces
    }

    /// The part of segment `a`-`b` inside the rectangle (Liang–Barsky).
    fn clip_segment(&self, a: (f64, f64), b: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [(-dx, a.0 - self.x.0), (dx, self.x.1 - a.0), (-dy, a.1 - self.y.0), (dy, self.y.1 - a.1)] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        if t0 > t1 {
            return None;
        }
        let at = |t: f64| {
            if t == 0.0 {
                a
            } else if t == 1.0 {
                b
            } else {
                (a.0 + t * dx, a.1 + t * dy)
            }
        };
        // Rounding may leave a crossing a hair outside: pin it to the border.
        let pin = |(x, y): (f64, f64)| (x.clamp(self.x.0, self.x.1), y.clamp(self.y.0, self.y.1));
        Some((pin(at(t0)), pin(at(t1))))
    }

    /// The polygon `points` cut to the rectangle (Sutherland–Hodgman, one
    /// border at a time); non-finite vertices are left out.
    fn clip_polygon(&self, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
        let mut poly: Vec<(f64, f64)> =
            points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        type Border = (fn(&Rect, (f64, f64)) -> bool, fn(&Rect, (f64, f64), (f64, f64)) -> (f64, f64));
        let borders: [Border; 4] = [
            (|r, p| p.0 >= r.x.0, |r, a, b| cross_x(a, b, r.x.0)),
            (|r, p| p.0 <= r.x.1, |r, a, b| cross_x(a, b, r.x.1)),
            (|r, p| p.1 >= r.y.0, |r, a, b| cross_y(a, b, r.y.0)),
            (|r, p| p.1 <= r.y.1, |r, a, b| cross_y(a, b, r.y.1)),
        ];
        for (inside, cross) in borders {
            let input = std::mem::take(&mut poly);
            for (i, &p) in input.iter().enumerate() {
                let q = input[(i + input.len() - 1) % input.len()];
                match (inside(self, q), inside(self, p)) {
                    (true, true) => poly.push(p),
                    (true, false) => poly.push(cross(self, q, p)),
                    (false, true) => {
                        poly.push(cross(self, q, p));
                        poly.push(p);
                    }
                    (false, false) => {}
                }
            }
        }
        poly
    }
}

/// Where segment `a`-`b` meets the vertical line at `x`.
fn cross_x(a: (f64, f64), b: (f64, f64), x: f64) -> (f64, f64) {
    (x, a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0))
}

/// Where segment `a`-`b` meets the horizontal line at `y`.
fn cross_y(a: (f64, f64), b: (f64, f64), y: f64) -> (f64, f64) {
    (a.0 + (b.0 - a.0) * (y - a.1) / (b.1 - a.1), y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_carry_the_decimals_the_spacing_needs() {
        assert_eq!(tick_label(0.00002, 0.0001), "0.00002");
        assert_eq!(tick_label(-0.0000001, 0.0001), "0.00000");
        assert_eq!(tick_label(0.35, 0.1), "0.35");
        assert_eq!(tick_label(12.0, 50.0), "12");
    }

    #[test]
    fn a_figure_size_outside_its_bounds_is_refused_before_drawing() {
        let text = format!("{}\nnominal,0,0,e_x,0.2,0,0,0,0,0,0,1\n", rmuq::report::STATS_HEADER);
        let results = Results { series: crate::results::parse_stats(&text).unwrap(), schedule: None };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        for size in [(0, 0), (200, 0), (10_001, 600), (800, u32::MAX), (u32::MAX, u32::MAX)] {
            let refused = render(&results, Figure::Errors, &path, size).unwrap_err().to_string();
            assert!(refused.contains("--width must be 200 to 10000"), "{size:?}: {refused}");
            assert!(!path.exists(), "nothing drawn at {size:?}");
        }
    }

    #[test]
    fn the_legend_goes_where_the_curves_are_not() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 / 10.0).collect();
        let rising: Vec<f64> = t.iter().map(|x| x / 10.0).collect();
        let line = Line::plain("rising", RGBColor(0, 0, 0), &t, &rising);
        let corner = legend_corner(&[line], (0.0, 10.0), (0.0, 1.0));
        assert!(matches!(corner, SeriesLabelPosition::UpperLeft), "a rising curve leaves the upper left free");
    }

    #[test]
    fn a_spike_above_the_plot_is_cut_at_its_top() {
        let r = Rect { x: (0.0, 4.0), y: (0.0, 1.0) };
        // A spike to 3 between t = 1 and t = 3, then a gap (NaN), then a point inside.
        let points = [(0.0, 0.5), (1.0, 0.5), (2.0, 3.0), (3.0, 0.5), (3.5, f64::NAN), (4.0, 0.2)];
        let pieces = r.clip_path(&points);
        for piece in &pieces {
            for p in piece {
                assert!(r.contains(*p), "{p:?} is outside the plot");
            }
        }
        // Up to the crossing at y = 1 (t = 1.2), from the crossing down (t = 2.8), and the lone last point.
        assert_eq!(pieces.len(), 3, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 0.5), (1.0, 0.5), (1.2, 1.0)]);
        let (t, y) = pieces[1][0];
        assert!((t - 2.8).abs() < 1e-12 && y == 1.0, "{pieces:?}");
        assert_eq!(pieces[1].last(), Some(&(3.0, 0.5)));
        assert_eq!(pieces[2], vec![(4.0, 0.2)]);
        // A line wholly inside is drawn as it is.
        assert_eq!(r.clip_path(&points[..2]), vec![points[..2].to_vec()]);
    }

    #[test]
    fn a_band_is_cut_to_the_plot() {
        let r = Rect { x: (0.0, 2.0), y: (0.0, 1.0) };
        let band = [(0.0, 0.8), (1.0, 2.0), (2.0, 0.8), (2.0, 0.2), (1.0, -1.0), (0.0, 0.2)];
        let cut = r.clip_polygon(&band);
        assert!(cut.len() >= 6, "{cut:?}");
        assert!(cut.iter().all(|p| r.contains(*p)), "{cut:?}");
        assert!(cut.iter().any(|p| p.1 == 1.0) && cut.iter().any(|p| p.1 == 0.0), "touches both borders: {cut:?}");
    }

    /// Pixels of `color` in the top `rows` rows of a drawn figure.
    fn pixels_above(results: &Results, figure: Figure, rows: u32, color: RGBColor) -> usize {
        let (w, h) = (1200u32, 800u32);
        let mut image = vec![255u8; (w * h * 3) as usize];
        register_font();
        draw(BitMapBackend::with_buffer(&mut image, (w, h)).into_drawing_area(), results, figure).unwrap();
        image[..(rows * w * 3) as usize].chunks(3).filter(|p| *p == [color.0, color.1, color.2]).count()
    }

    #[test]
    fn a_jagged_dispersion_stays_below_the_title() {
        let n = 1201;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.005).collect();
        for seed in 0..12u64 {
            // A calibrated σ_C as the paper's study gives it: noisy, with
            // spikes to the clamp and dips (a small LCG keeps it reproducible).
            let mut state = seed;
            let mut uniform = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let sigma_c: Vec<f64> = (0..n)
                .map(|_| match uniform() {
                    u if u < 0.012 => 0.9,
                    u if u < 0.02 => 0.28,
                    _ => 0.45 + 0.1 * uniform(),
                })
                .collect();
            let flat = vec![0.1; n];
            let schedule = crate::results::Dispersions {
                t: t.clone(),
                sigma_m: flat.clone(),
                sigma_c,
                sigma_e: flat.clone(),
                sigma_g: flat,
                clamped: vec![0; n],
            };
            let results = Results { series: vec![], schedule: Some(schedule) };
            // The title takes the top 40 rows and the plot's margin 12 more.
            let stray = pixels_above(&results, Figure::Schedule, 50, RGBColor(255, 127, 14));
            assert_eq!(stray, 0, "seed {seed}: σ_C drawn over the title");
        }
    }

    #[test]
    fn the_y_range_ignores_values_that_cannot_be_drawn() {
        let t = [0.0, 1.0, 2.0];
        let y = [0.1, f64::INFINITY, f64::NAN];
        let (lo, hi) = y_range(&[Line::plain("x", RGBColor(0, 0, 0), &t, &y)]);
        assert!(lo.is_finite() && hi.is_finite() && lo < 0.1 && hi > 0.1, "{lo} {hi}");
    }
}
