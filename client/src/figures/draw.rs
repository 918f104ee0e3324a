//! Lays out and draws a [`Sheet`]: the title, the legend strip, the notes,
//! then a grid of panels, each on its own y scale.
//!
//! The legend has a strip of its own between the title and the panels, so
//! it never covers data, whatever the curves do. Each panel's y range comes
//! from what it draws within the time window alone, so a spread of 1e-4 m
//! fills its panel instead of hiding on the scale of a neighbour; a tiny or
//! huge range gets a power of ten in the axis label (`dev_x [10⁻⁴ m]`)
//! rather than ticks of seven decimals.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::clip::Rect;
use super::sheet::{Key, Panel, Sheet, Swatch};

/// How a figure is viewed: the y scale and the times drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct View {
    pub log: bool,
    /// `None`: every time the results hold.
    pub window: Option<(f64, f64)>,
}

/// A rectangle of pixels, `x0..x1` by `y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Px {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Px {
    pub fn overlaps(&self, other: &Px) -> bool {
        self.x0 < other.x1 && other.x0 < self.x1 && self.y0 < other.y1 && other.y0 < self.y1
    }

    pub fn contains(&self, (x, y): (i32, i32)) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }

    fn size(&self) -> (i32, i32) {
        (self.x1 - self.x0, self.y1 - self.y0)
    }
}

/// Where things went, for tests and for the notes `rmuq plot` prints.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    pub legend: Option<Px>,
    /// Each panel's plotting area (inside its axes), in the sheet's order.
    pub plots: Vec<Px>,
    /// Each panel's y axis label as drawn.
    pub y_labels: Vec<String>,
    /// The sheet's notes and those of panels that had nothing to draw.
    pub notes: Vec<String>,
}

const TITLE_HEIGHT: i32 = 44;
const KEY_ROW_HEIGHT: i32 = 24;
const NOTE_HEIGHT: i32 = 18;
/// Notes drawn in the figure; more are counted (and all printed by `rmuq plot`).
const MAX_NOTES: usize = 4;
const SWATCH_WIDTH: i32 = 28;
/// The smallest panel that keeps its axes, labels and some data readable.
pub const MIN_PANEL: (u32, u32) = (260, 170);
/// The default panel height, from which a figure's default height follows.
const PANEL_HEIGHT: u32 = 240;
/// A log axis spans at most this many decades below its largest value: a
/// deviation that starts at exactly 0 would otherwise pull it down to 1e-300.
const MAX_DECADES: f64 = 8.0;

/// The size a sheet is drawn at unless the reader gives one: 1200 x 800,
/// taller when its rows of panels need room, wider beyond three columns.
pub fn default_size(sheet: &Sheet) -> (u32, u32) {
    let columns = sheet.columns.max(1) as u32;
    let width = 1200.max(columns * 400);
    let header = (TITLE_HEIGHT + 2 * KEY_ROW_HEIGHT + 2 * NOTE_HEIGHT) as u32;
    (width, 800.max(header + sheet.rows() as u32 * PANEL_HEIGHT))
}

type Drawn<T = ()> = std::result::Result<T, String>;

fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font())
}

/// Where the title, the legend rows, the notes and each panel go.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub title: Px,
    pub legend: Option<Px>,
    /// Each legend row: its keys' indices and left edges.
    rows: Vec<Vec<(usize, i32)>>,
    pub notes: Option<Px>,
    pub cells: Vec<Px>,
}

/// Lays `sheet` out on `(width, height)` pixels, measuring a legend
/// label's width with `measure`; fails when a panel would be smaller than
/// [`MIN_PANEL`].
pub fn layout(
    sheet: &Sheet,
    notes: usize,
    (width, height): (u32, u32),
    measure: &dyn Fn(&str) -> i32,
) -> Drawn<Layout> {
    let (w, h) = (width as i32, height as i32);
    let title = Px { x0: 0, y0: 0, x1: w, y1: TITLE_HEIGHT };
    // Keys fill rows left to right; each row is centred.
    let mut rows: Vec<Vec<(usize, i32)>> = Vec::new();
    let mut widths: Vec<i32> = Vec::new();
    let room = w - 40;
    for (i, key) in sheet.keys.iter().enumerate() {
        let key_width = SWATCH_WIDTH + 6 + measure(&key.label);
        match (rows.last_mut(), widths.last_mut()) {
            (Some(row), Some(used)) if *used + 24 + key_width <= room => {
                row.push((i, *used + 24));
                *used += 24 + key_width;
            }
            _ => {
                rows.push(vec![(i, 0)]);
                widths.push(key_width);
            }
        }
    }
    for (row, used) in rows.iter_mut().zip(&widths) {
        let left = (w - used) / 2;
        for (_, x) in row.iter_mut() {
            *x += left;
        }
    }
    let mut top = TITLE_HEIGHT;
    let legend = (!rows.is_empty()).then(|| {
        let px = Px { x0: 20, y0: top, x1: w - 20, y1: top + rows.len() as i32 * KEY_ROW_HEIGHT };
        top = px.y1 + 6;
        px
    });
    let note_lines = notes.min(MAX_NOTES) as i32;
    let notes = (note_lines > 0).then(|| {
        let px = Px { x0: 20, y0: top, x1: w - 20, y1: top + note_lines * NOTE_HEIGHT };
        top = px.y1 + 4;
        px
    });
    let columns = sheet.columns.max(1) as i32;
    let grid_rows = sheet.rows().max(1) as i32;
    let (cell_w, cell_h) = (w / columns, (h - top) / grid_rows);
    if cell_w < MIN_PANEL.0 as i32 || cell_h < MIN_PANEL.1 as i32 {
        // The header as laid out at this width (a wider figure needs no more legend rows).
        let (min_w, min_h) = (columns * MIN_PANEL.0 as i32, top + grid_rows * MIN_PANEL.1 as i32);
        return Err(format!(
            "figure size {width}x{height} leaves {grid_rows} x {columns} panels too small to read: \
             give --width {min_w} and --height {min_h} or more"
        ));
    }
    let cells = (0..sheet.panels.len() as i32)
        .map(|i| {
            let (row, column) = (i / columns, i % columns);
            let (x0, y0) = (column * cell_w, top + row * cell_h);
            Px { x0, y0, x1: x0 + cell_w, y1: y0 + cell_h }
        })
        .collect();
    Ok(Layout { title, legend, rows, notes, cells })
}

/// Each panel's axes, and the notes: the sheet's and one for each panel
/// with nothing to draw.
fn scale_all(sheet: &Sheet, view: &View) -> (Vec<Drawn<Scaled>>, Vec<String>) {
    let scaled: Vec<Drawn<Scaled>> = sheet.panels.iter().map(|p| Scaled::of(p, view)).collect();
    let mut notes = sheet.notes.clone();
    for (panel, s) in sheet.panels.iter().zip(&scaled) {
        if let Err(why) = s {
            notes.push(format!("{}: {why}", panel_name(panel)));
        }
    }
    (scaled, notes)
}

fn key_font() -> TextStyle<'static> {
    font(15)
}

/// The layout of `sheet` at `size`, measuring its text on `root`.
fn layout_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    sheet: &Sheet,
    notes: usize,
    size: (u32, u32),
) -> Drawn<Layout> {
    let style = key_font();
    let measure = |text: &str| root.estimate_text_size(text, &style).map_or(8 * text.len() as i32, |(w, _)| w as i32);
    layout(sheet, notes, size, &measure)
}

/// Whether `sheet` fits `size` (every panel at least [`MIN_PANEL`]),
/// measured off screen, so that a refused size leaves no file behind.
pub fn check(sheet: &Sheet, view: &View, size: (u32, u32)) -> Drawn {
    let (_, notes) = scale_all(sheet, view);
    let mut pixel = [255u8; 3];
    let root = BitMapBackend::with_buffer(&mut pixel, (1, 1)).into_drawing_area();
    layout_on(&root, sheet, notes.len(), size).map(|_| ())
}

/// Draws `sheet` on `root`.
pub fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, sheet: &Sheet, view: &View) -> Drawn<Drawing> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (prepared, notes) = scale_all(sheet, view);
    let layout = layout_on(root, sheet, notes.len(), root.dim_in_pixel())?;
    root.fill(&WHITE).map_err(err)?;
    let key_font = key_font();

    let centred = |px: &Px, text: &str, style: TextStyle| {
        let style = style.pos(Pos::new(HPos::Center, VPos::Center));
        root.draw_text(text, &style, ((px.x0 + px.x1) / 2, (px.y0 + px.y1) / 2)).map_err(err)
    };
    centred(&layout.title, &sheet.title, font(24))?;
    if let Some(legend) = &layout.legend {
        for (r, row) in layout.rows.iter().enumerate() {
            let y = legend.y0 + r as i32 * KEY_ROW_HEIGHT + KEY_ROW_HEIGHT / 2;
            for &(i, x) in row {
                key(root, &sheet.keys[i], (x, y), &key_font).map_err(err)?;
            }
        }
    }
    if let Some(px) = &layout.notes {
        let style = font(13).color(&RGBColor(90, 90, 90)).pos(Pos::new(HPos::Left, VPos::Top));
        let mut shown: Vec<String> = notes.iter().take(MAX_NOTES).cloned().collect();
        if notes.len() > MAX_NOTES {
            shown[MAX_NOTES - 1] =
                format!("and {} more notes (rmuq plot prints them all)", notes.len() - MAX_NOTES + 1);
        }
        for (i, note) in shown.iter().enumerate() {
            root.draw_text(note, &style, (px.x0, px.y0 + i as i32 * NOTE_HEIGHT)).map_err(err)?;
        }
    }
    let mut drawing = Drawing { legend: layout.legend, notes, ..Drawing::default() };
    for ((panel, scaled), cell) in sheet.panels.iter().zip(prepared).zip(&layout.cells) {
        let (x0, y0) = (cell.x0, cell.y0);
        let area = root.clone().shrink((x0, y0), cell.size());
        let (plot, label) = match scaled {
            Ok(scaled) => draw_panel(&area, panel, &scaled)?,
            Err(why) => empty_panel(&area, panel, &why)?,
        };
        drawing.plots.push(plot);
        drawing.y_labels.push(label);
    }
    root.present().map_err(err)?;
    Ok(drawing)
}

/// A panel's name in a note: its title, else what its axis measures.
fn panel_name(panel: &Panel) -> String {
    match &panel.title {
        Some(title) => title.text.clone(),
        None => panel.quantity.clone(),
    }
}

/// One legend entry with its left edge at `x`, centred on `y`.
fn key<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    key: &Key,
    (x, y): (i32, i32),
    style: &TextStyle,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let band = |opacity: f64| Rectangle::new([(x, y - 7), (x + SWATCH_WIDTH, y + 7)], key.color.mix(opacity).filled());
    if let Swatch::Band(opacity) | Swatch::LineOnBand(opacity) = key.swatch {
        root.draw(&band(opacity))?;
    }
    if matches!(key.swatch, Swatch::Line | Swatch::LineOnBand(_)) {
        root.draw(&PathElement::new(vec![(x, y), (x + SWATCH_WIDTH, y)], key.color.stroke_width(2)))?;
    }
    let style = style.clone().pos(Pos::new(HPos::Left, VPos::Center));
    root.draw_text(&key.label, &style, (x + SWATCH_WIDTH + 6, y))
}

/// How a panel maps data to its axes.
#[derive(Clone, Debug, PartialEq)]
struct Scaled {
    x: (f64, f64),
    /// In axis units: the data over 10^exponent, or its log10.
    y: (f64, f64),
    scale: Scale,
    ticks: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scale {
    /// Values shown over 10^exponent (0: as they are).
    Linear {
        exponent: i32,
    },
    Log,
}

impl Scaled {
    /// The axes of `panel` in `view`, or why there is nothing to draw.
    fn of(panel: &Panel, view: &View) -> Drawn<Scaled> {
        if let Some(why) = &panel.missing {
            return Err(why.clone());
        }
        let times = panel.traces.iter().flat_map(|t| t.t.iter().copied());
        let span = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
        let x = view.window.unwrap_or(span);
        // An empty window, or no time at all (infinite bounds of an empty fold).
        if x.0 > x.1 || !x.0.is_finite() || !x.1.is_finite() {
            return Err("no sample running".into());
        }
        let x = if x.1 > x.0 { x } else { (x.0, x.0 + 1e-9) };
        let mut visible: Vec<f64> = Vec::new();
        for trace in &panel.traces {
            for curve in trace.line.iter().chain(trace.bands.iter().flat_map(|b| [&b.lo, &b.hi])) {
                let inside = trace.t.iter().zip(curve).filter(|(t, _)| (x.0..=x.1).contains(*t));
                visible.extend(inside.map(|(_, y)| *y).filter(|y| y.is_finite()));
            }
        }
        if visible.is_empty() {
            return Err(format!("no step between t = {} and {} s", x.0, x.1));
        }
        if view.log {
            let positive = visible.iter().filter(|y| **y > 0.0).map(|y| y.log10());
            let (lo, hi) = positive.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
            if !lo.is_finite() {
                return Err("no value above 0 to draw on a log scale".into());
            }
            let lo = lo.max(hi - MAX_DECADES);
            let pad = if hi > lo { 0.04 * (hi - lo) } else { 0.1 };
            let y = (lo - pad, hi + pad);
            return Ok(Scaled { x, y, scale: Scale::Log, ticks: log_ticks(y) });
        }
        let (lo, hi) = visible.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(*y), b.max(*y)));
        let largest = lo.abs().max(hi.abs());
        let exponent = if largest > 0.0 { largest.log10().floor() as i32 } else { 0 };
        let exponent = if (-2..=3).contains(&exponent) { 0 } else { exponent };
        let unit = 10f64.powi(exponent);
        let (lo, hi) = (lo / unit, hi / unit);
        let pad = if hi > lo { 0.05 * (hi - lo) } else { (0.05 * hi.abs()).max(1e-3) };
        let y = (lo - pad, hi + pad);
        Ok(Scaled { x, y, scale: Scale::Linear { exponent }, ticks: nice_ticks(y, 6) })
    }

    /// A data value in axis units; on a log scale, a value at or below 0
    /// sits on the floor of the axis (a band that reaches 0 reaches down).
    fn map(&self, y: f64) -> f64 {
        match self.scale {
            Scale::Linear { exponent } => y / 10f64.powi(exponent),
            Scale::Log if y > 0.0 => y.log10(),
            Scale::Log if y.is_nan() => y,
            Scale::Log => self.y.0,
        }
    }

    fn tick_label(&self, v: f64) -> String {
        match self.scale {
            Scale::Linear { .. } => {
                let step = self.ticks.windows(2).map(|w| w[1] - w[0]).next().unwrap_or(self.y.1 - self.y.0);
                tick_label(v, step)
            }
            Scale::Log => {
                // Ticks closer than a digit apart (a narrow range) need the decimals their spacing does.
                let values: Vec<f64> = self.ticks.iter().map(|t| 10f64.powf(*t)).collect();
                let step = values.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
                power_label(v).unwrap_or_else(|| tick_label(10f64.powf(v), step))
            }
        }
    }

    /// The y axis label: the quantity and its unit, with the power of ten the ticks leave out.
    fn axis_label(&self, panel: &Panel) -> String {
        let power = match self.scale {
            Scale::Linear { exponent } if exponent != 0 => Some(format!("10{}", superscript(exponent))),
            _ => None,
        };
        match (&panel.unit, power) {
            (Some(unit), Some(p)) => format!("{} [{p} {unit}]", panel.quantity),
            (Some(unit), None) => format!("{} [{unit}]", panel.quantity),
            (None, Some(p)) => format!("{} [× {p}]", panel.quantity),
            (None, None) => panel.quantity.clone(),
        }
    }
}

/// A linear axis with ticks exactly where [`Scaled`] put them (decades on
/// a log axis, multiples of 1, 2 or 5 on a linear one), and no light grid.
struct Ticked {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() { Vec::new() } else { self.ticks.clone() }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

fn chart_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    panel: &'b Panel,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder.margin(10).margin_right(18).x_label_area_size(42).y_label_area_size(84);
    if let Some(title) = &panel.title {
        let style = font(16).color(&title.color);
        let room = area.dim_in_pixel().0 as i32 - 20;
        let fits = area.estimate_text_size(&title.text, &style).is_ok_and(|(w, _)| w as i32 <= room);
        builder.caption(if fits { &title.text } else { &title.short }, style);
    }
    builder
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel, s: &Scaled) -> Drawn<(Px, String)> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let y_label = s.axis_label(panel);
    let y_axis = Ticked { inner: (s.y.0..s.y.1).into(), ticks: s.ticks.clone() };
    // A time tick every 90 pixels or so, all with the decimals their spacing needs.
    let x_ticks = nice_ticks(s.x, (area.dim_in_pixel().0 as i64 / 90).clamp(3, 12));
    let x_step = x_ticks.windows(2).map(|w| w[1] - w[0]).next().unwrap_or(s.x.1 - s.x.0);
    let x_axis = Ticked { inner: (s.x.0..s.x.1).into(), ticks: x_ticks };
    let mut chart = chart_builder(area, panel).build_cartesian_2d(x_axis, y_axis).map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_label.as_str())
        .label_style(font(13))
        .axis_desc_style(font(15))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|x| tick_label(*x, x_step))
        .y_label_formatter(&|y| s.tick_label(*y))
        .draw()
        .map_err(err)?;
    let bounds = Rect { x: s.x, y: s.y };
    let points = |t: &[f64], y: &[f64]| -> Vec<(f64, f64)> { t.iter().zip(y).map(|(t, y)| (*t, s.map(*y))).collect() };
    for trace in &panel.traces {
        for band in &trace.bands {
            let mut outline = points(&trace.t, &band.hi);
            outline.extend(points(&trace.t, &band.lo).into_iter().rev());
            let outline = bounds.clip_polygon(&outline);
            if outline.len() >= 3 {
                let fill = trace.color.mix(band.opacity).filled();
                chart.draw_series(std::iter::once(Polygon::new(outline, fill))).map_err(err)?;
            }
        }
    }
    for trace in &panel.traces {
        let Some(line) = &trace.line else { continue };
        // One pixel wide: plotters draws a wider stroke as a thin polygon,
        // and its polygon filler paints stray columns up to the image's edge
        // for some steep segments (a jagged calibrated σ hits it often).
        let style = trace.color.stroke_width(1);
        for piece in bounds.clip_path(&points(&trace.t, line)) {
            chart.draw_series(LineSeries::new(piece, style)).map_err(err)?;
        }
    }
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    Ok((Px { x0: xs.start, y0: ys.start, x1: xs.end, y1: ys.end }, y_label))
}

/// A panel with nothing to draw keeps its place, its title and the reason.
fn empty_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel, why: &str) -> Drawn<(Px, String)> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let label = match &panel.unit {
        Some(unit) => format!("{} [{unit}]", panel.quantity),
        None => panel.quantity.clone(),
    };
    let mut chart = chart_builder(area, panel).build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .y_desc(label.as_str())
        .axis_desc_style(font(15))
        .draw()
        .map_err(err)?;
    let style = font(14).color(&RGBColor(120, 120, 120)).pos(Pos::new(HPos::Center, VPos::Center));
    chart.draw_series(std::iter::once(Text::new(why.to_string(), (0.5, 0.5), style))).map_err(err)?;
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    Ok((Px { x0: xs.start, y0: ys.start, x1: xs.end, y1: ys.end }, label))
}

/// About `target` ticks at multiples of 1, 2 or 5 times a power of ten.
fn nice_ticks((lo, hi): (f64, f64), target: i64) -> Vec<f64> {
    let raw = (hi - lo) / target as f64;
    if raw <= 0.0 || !raw.is_finite() {
        return vec![lo];
    }
    let power = 10f64.powf(raw.log10().floor());
    let count = |step: f64| ((hi / step).floor() - (lo / step).ceil() + 1.0) as i64;
    let steps = [1.0, 2.0, 5.0, 10.0].map(|m| m * power);
    let step = steps.into_iter().min_by_key(|s| (count(*s) - target).abs()).expect("four steps");
    let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    (first..=last).map(|i| i as f64 * step).collect()
}

/// Ticks of a log10 axis: its decades, with 2 and 5 (then every digit)
/// between them where that gives fewer than three ticks.
fn log_ticks((lo, hi): (f64, f64)) -> Vec<f64> {
    let every: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
    for digits in [&[1.0f64][..], &[1.0, 2.0, 5.0], &every] {
        let ticks: Vec<f64> = ((lo.floor() as i64)..=(hi.ceil() as i64))
            .flat_map(|n| digits.iter().map(move |d: &f64| n as f64 + d.log10()))
            .filter(|v| (lo..=hi).contains(v))
            .collect();
        if ticks.len() >= 3 {
            return ticks;
        }
    }
    // Under a digit's step apart: evenly spaced values, at their logarithms.
    let values = nice_ticks((10f64.powf(lo), 10f64.powf(hi)), 5);
    values.into_iter().filter(|v| *v > 0.0).map(f64::log10).filter(|v| (lo..=hi).contains(v)).collect()
}

/// Tick labels with as many decimals as the tick spacing needs (and no `-0`).
fn tick_label(y: f64, step: f64) -> String {
    let decimals = if step > 0.0 { (-(step * 1.000_001).log10().floor()).max(0.0) as usize } else { 3 };
    let text = format!("{y:.decimals$}");
    if text.trim_start_matches(['-', '0', '.']).is_empty() { format!("{:.decimals$}", 0.0) } else { text }
}

/// A log10 axis value that is a digit times a power of ten as that
/// number: `10⁻⁴`, `2·10⁻⁴`, `1`, `50`; `None` for any other value.
fn power_label(v: f64) -> Option<String> {
    let n = v.floor();
    let digit = 10f64.powf(v - n);
    let (digit, n) = if (digit - 10.0).abs() < 1e-6 { (1.0, n + 1.0) } else { (digit, n) };
    let n = n as i32;
    if (digit - digit.round()).abs() > 1e-6 {
        return None;
    }
    let d = digit.round() as i64;
    Some(match n {
        0..=2 => (d * 10i64.pow(n as u32)).to_string(),
        _ if d == 1 => format!("10{}", superscript(n)),
        _ => format!("{d}·10{}", superscript(n)),
    })
}

/// `-4` as `⁻⁴`.
fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d.to_digit(10).unwrap_or(0) as usize],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::sheet::Trace;

    fn panel(t: &[f64], y: &[f64]) -> Panel {
        let trace = Trace { color: RGBColor(0, 0, 0), t: t.to_vec(), line: Some(y.to_vec()), bands: vec![] };
        Panel { quantity: "dev_x".into(), unit: Some("m".into()), traces: vec![trace], ..Panel::default() }
    }

    #[test]
    fn tick_labels_carry_the_decimals_the_spacing_needs() {
        assert_eq!(tick_label(0.00002, 0.00001), "0.00002");
        assert_eq!(tick_label(-0.0000001, 0.0001), "0.0000");
        assert_eq!(tick_label(0.35, 0.05), "0.35");
        assert_eq!(tick_label(0.2, 0.1), "0.2");
        assert_eq!(tick_label(12.0, 50.0), "12");
        assert_eq!(nice_ticks((0.0, 1.0), 6), [0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        assert_eq!(nice_ticks((-0.07, 0.93), 6).len(), 5);
    }

    #[test]
    fn a_log_axis_is_labelled_in_powers_of_ten() {
        assert_eq!(log_ticks((-5.3, -2.7)), [-5.0, -4.0, -3.0]);
        let label = |ticks: Vec<f64>| -> Vec<String> { ticks.iter().map(|v| power_label(*v).unwrap()).collect() };
        assert_eq!(label(log_ticks((-4.4, -3.2))), ["5·10⁻⁵", "10⁻⁴", "2·10⁻⁴", "5·10⁻⁴"]);
        assert_eq!(label(log_ticks((-4.2, -3.4))).len(), 6, "every digit from 7·10⁻⁵ to 3·10⁻⁴");
        assert_eq!(power_label(0.0).as_deref(), Some("1"));
        assert_eq!(power_label(2f64.log10() + 1.0).as_deref(), Some("20"));
        assert_eq!(power_label(0.1234), None);
    }

    #[test]
    fn a_panel_fits_what_it_draws_inside_the_window_alone() {
        let t = [0.0, 0.5, 1.0, 1.5, 2.0];
        // A spike of 1 at t = 0.5 and values near 2e-4 later.
        let y = [0.0, 1.0, 2e-4, 3e-4, f64::INFINITY];
        let all = Scaled::of(&panel(&t, &y), &View::default()).unwrap();
        assert_eq!(all.scale, Scale::Linear { exponent: 0 });
        assert!(all.y.1 > 1.0 && all.y.1.is_finite(), "the spike is in range, the infinity ignored: {:?}", all.y);
        let late = Scaled::of(&panel(&t, &y), &View { window: Some((1.0, 2.0)), log: false }).unwrap();
        assert_eq!(late.scale, Scale::Linear { exponent: -4 }, "2e-4 to 3e-4 m: shown in 10⁻⁴ m");
        assert!(late.y.0 > 1.0 && late.y.1 < 3.2, "{:?}", late.y);
        assert_eq!(late.axis_label(&panel(&t, &y)), "dev_x [10⁻⁴ m]");
        let log = Scaled::of(&panel(&t, &y), &View { window: None, log: true }).unwrap();
        assert!(log.y.0 < -3.7 && log.y.1 > 0.0, "from 2e-4 to 1: {:?}", log.y);
        assert_eq!(log.map(0.0), log.y.0, "a zero sits on the floor");
        let zeros = Scaled::of(&panel(&t, &[0.0; 5]), &View { window: None, log: true });
        assert_eq!(zeros, Err("no value above 0 to draw on a log scale".to_string()));
    }

    #[test]
    fn the_legend_wraps_into_rows_above_the_panels() {
        let keys = (0..6).map(|i| Key::new(format!("study {i}"), RGBColor(0, 0, 0), Swatch::Line)).collect();
        let sheet = Sheet { keys, panels: vec![Panel::default(); 4], columns: 2, ..Sheet::default() };
        // Each key 200 pixels wide: three a row at 760 pixels.
        let layout = layout(&sheet, 2, (760, 900), &|_| 200 - SWATCH_WIDTH - 6).unwrap();
        let legend = layout.legend.unwrap();
        assert_eq!(layout.rows.len(), 2, "{:?}", layout.rows);
        assert_eq!(legend.y1 - legend.y0, 2 * KEY_ROW_HEIGHT);
        let notes = layout.notes.unwrap();
        assert!(notes.y0 >= legend.y1);
        for cell in &layout.cells {
            assert!(cell.y0 >= notes.y1 && !cell.overlaps(&legend), "{cell:?}");
        }
        let refused = super::layout(&sheet, 0, (400, 900), &|_| 10).unwrap_err();
        assert!(refused.contains("2 x 2 panels too small to read: give --width 520"), "{refused}");
    }
}
