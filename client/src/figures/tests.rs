//! The figures drawn into memory and read back: what each panel shows,
//! where the legend went, what the axes say.

use super::draw::Px;
use super::fixtures::{self, PRRR3};
use super::*;
use crate::results::{About, Dispersions};

/// A figure drawn into memory.
struct Painted {
    image: Vec<u8>,
    width: u32,
    drawing: Drawing,
    sheet: Sheet,
}

impl Painted {
    fn pixel(&self, (x, y): (i32, i32)) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.image[i], self.image[i + 1], self.image[i + 2]]
    }

    /// The tallest run, over the columns of `plot`, of rows holding coloured
    /// (not white, grey or black) pixels, as a share of the plot's height.
    fn coloured_height(&self, plot: &Px) -> f64 {
        let tinted = |p: [u8; 3]| p.iter().max().unwrap() - p.iter().min().unwrap() >= 8;
        let column = |x: i32| {
            let rows: Vec<i32> = (plot.y0..plot.y1).filter(|y| tinted(self.pixel((x, *y)))).collect();
            match (rows.first(), rows.last()) {
                (Some(a), Some(b)) => b - a + 1,
                _ => 0,
            }
        };
        let tallest = (plot.x0 + 2..plot.x1 - 2).map(column).max().unwrap_or(0);
        tallest as f64 / (plot.y1 - plot.y0) as f64
    }

    fn panel(&self, title: &str) -> usize {
        let titled = |p: &sheet::Panel| p.title.as_ref().is_some_and(|t| t.text == title);
        self.sheet.panels.iter().position(titled).unwrap_or_else(|| panic!("no panel {title:?}"))
    }
}

fn paint(figure: Figure, studies: &[Source], options: &Options) -> Painted {
    let sheet = build(figure, studies, options).unwrap();
    let view = view(figure, studies, options).unwrap();
    let (dw, dh) = draw::default_size(&sheet);
    let (width, height) = (options.width.unwrap_or(dw), options.height.unwrap_or(dh));
    register_font();
    let mut image = vec![255u8; (width * height * 3) as usize];
    let drawing = {
        let root = BitMapBackend::with_buffer(&mut image, (width, height)).into_drawing_area();
        draw::draw(&root, &sheet, &view).unwrap()
    };
    Painted { image, width, drawing, sheet }
}

fn one(results: &Results) -> [Source<'_>; 1] {
    [Source { source: "out", results }]
}

#[test]
fn a_spread_of_a_tenth_of_a_millimetre_fills_its_panel() {
    let results = fixtures::prrr3();
    let painted = paint(Figure::Uncertainty, &one(&results), &Options::default());
    let bands = build(Figure::Uncertainty, &one(&results), &Options { stat: Some(Stat::Bands), ..Options::default() });
    assert_eq!(bands.unwrap().title, painted.sheet.title, "--stat bands is the default here");
    let titles: Vec<String> = painted.sheet.panels.iter().map(|p| p.title.clone().unwrap().text).collect();
    assert_eq!(
        titles,
        [
            "parametric: deviation from the nominal sample",
            "random_matrix: deviation from the nominal sample",
            "parametric: deviation from the nominal sample",
            "random_matrix: deviation from the nominal sample",
            "parametric: error against the reference trajectory",
            "random_matrix: error against the reference trajectory",
            "parametric: error against the reference trajectory",
            "random_matrix: error against the reference trajectory",
        ],
        "a row per metric (dev_x, dev_phi, track_x, track_phi), a column per uncertain series"
    );
    assert_eq!(painted.drawing.y_labels[0], "dev_x [10⁻⁴ m]");
    assert_eq!(painted.drawing.y_labels[3], "dev_φ [10⁻⁴ rad]");
    assert_eq!(painted.drawing.y_labels[4], "track_x [m]");
    for (i, plot) in painted.drawing.plots.iter().enumerate().take(4) {
        let filled = painted.coloured_height(plot);
        assert!(filled > 0.85, "panel {i}: the band spans {filled:.2} of its plot's height");
    }
    // Fig. 4 draws the same spread on one axis with the means: it is a line's width there.
    let fig4 = paint(Figure::Errors, &one(&results), &Options { metrics: vec!["dev_x".into()], ..Options::default() });
    assert_eq!(fig4.drawing.y_labels, ["dev_x [10⁻⁴ m]"]);
}

#[test]
fn the_legend_has_a_strip_of_its_own_above_every_plot() {
    let results = fixtures::prrr3();
    let mut calibrated = results.clone();
    let n = 201;
    let flat = vec![0.1; n];
    calibrated.schedule = Some(Dispersions {
        t: (0..n).map(|i| i as f64 * 0.005).collect(),
        sigma_m: flat.clone(),
        sigma_c: flat.clone(),
        sigma_e: flat,
        sigma_g: vec![],
        clamped: vec![0; n],
    });
    let named: Vec<Results> = (0..6)
        .map(|i| {
            let mut r = results.clone();
            r.about.name = format!("a study with a long descriptive name, design {i}");
            r
        })
        .collect();
    let six: Vec<Source> = named.iter().map(|r| Source { source: "dir", results: r }).collect();
    let narrow = Options { width: Some(700), height: Some(1400), ..Options::default() };
    for (figure, studies, options) in [
        (Figure::Nominal, &one(&calibrated)[..], Options::default()),
        (Figure::Schedule, &one(&calibrated)[..], Options::default()),
        (Figure::Errors, &one(&calibrated)[..], Options::default()),
        (Figure::Uncertainty, &one(&calibrated)[..], Options::default()),
        (Figure::Compare, &six[..], Options::default()),
        (Figure::Compare, &six[..], narrow),
    ] {
        let painted = paint(figure, studies, &options);
        let plots = &painted.drawing.plots;
        assert!(!plots.is_empty(), "{figure:?}");
        let Some(legend) = painted.drawing.legend else {
            assert_eq!(figure, Figure::Nominal, "only Fig. 2 (one series, named in its title) has no legend");
            continue;
        };
        for plot in plots {
            assert!(!legend.overlaps(plot), "{figure:?}: the legend {legend:?} covers the plot {plot:?}");
        }
        let inked = (legend.x0..legend.x1)
            .flat_map(|x| (legend.y0..legend.y1).map(move |y| (x, y)))
            .filter(|p| painted.pixel(*p) != [255, 255, 255])
            .count();
        assert!(inked > 200, "{figure:?}: the legend strip is drawn ({inked} pixels)");
    }
}

#[test]
fn every_axis_names_its_unit() {
    let results = fixtures::prrr3();
    let all = Options { metrics: PRRR3.iter().map(|m| m.to_string()).collect(), ..Options::default() };
    let painted = paint(Figure::Uncertainty, &one(&results), &Options { height: Some(3200), ..all });
    let units = ["m", "rad", "m", "m", "rad", "m", "m", "rad", "m", "rad", "N m or N", "N m or N"];
    for (label, unit) in painted.drawing.y_labels.iter().step_by(2).zip(units) {
        assert!(label.ends_with(&format!(" {unit}]")) || label.ends_with(&format!("[{unit}]")), "{label}: {unit}");
    }
    assert!(painted.drawing.y_labels.iter().any(|l| l == "τ_max [N m or N]"), "{:?}", painted.drawing.y_labels);
}

#[test]
fn a_joint_axis_carries_the_joint_name_from_the_robot() {
    let mut results =
        fixtures::results(&[Series::Nominal], &["e_q", "e_x", "q_1", "q_2"], 50, |_, _, t| fixtures::spread(t, 0.0));
    results.about = About {
        name: "arm".into(),
        mechanism: "urdf".into(),
        coordinates: vec!["shoulder_pan_joint (rad)".into(), "slider (m)".into()],
    };
    let painted = paint(Figure::Nominal, &one(&results), &Options::default());
    assert_eq!(painted.drawing.y_labels, ["q_1 (shoulder_pan_joint) [rad]", "q_2 (slider) [m]"]);
}

#[test]
fn fig4_says_what_its_errors_measure() {
    let results = fixtures::prrr3();
    let sheet = build(Figure::Errors, &one(&results), &Options::default()).unwrap();
    assert_eq!(sheet.title, "Fig. 4: distance to the final target, mean and mean ± std");
    assert!(!sheet.title.contains("tracking"));
    let keys: Vec<&str> = sheet.keys.iter().map(|k| k.label.as_str()).collect();
    assert_eq!(keys, ["nominal", "parametric", "random_matrix"]);
    let p95 =
        Options { metrics: vec!["track_x".into()], stat: Some(Stat::One(rmuq::Statistic::P95)), ..Options::default() };
    let sheet = build(Figure::Errors, &one(&results), &p95).unwrap();
    assert_eq!(sheet.title, "Fig. 4: error against the reference trajectory, p95");
    assert!(sheet.panels[0].traces.iter().all(|t| t.bands.is_empty() && t.line.is_some()));
}

#[test]
fn a_log_scale_draws_a_deviation_that_starts_at_zero_and_says_when_there_is_nothing_above_it() {
    let results = fixtures::prrr3();
    let log = Options { metrics: vec!["dev_x".into()], log: true, ..Options::default() };
    let painted = paint(Figure::Uncertainty, &one(&results), &log);
    assert_eq!(painted.drawing.y_labels[0], "dev_x [m]", "a log axis needs no power in its label");
    assert!(painted.coloured_height(&painted.drawing.plots[0]) > 0.85);
    assert!(painted.drawing.notes.is_empty(), "{:?}", painted.drawing.notes);
    let nominal = Options { series: vec![Series::Nominal], ..log };
    let painted = paint(Figure::Uncertainty, &one(&results), &nominal);
    assert_eq!(
        painted.drawing.notes,
        ["nominal: deviation from the nominal sample: no value above 0 to draw on a log scale"]
    );
    assert_eq!(painted.coloured_height(&painted.drawing.plots[0]), 0.0);
}

#[test]
fn results_without_the_spread_metrics_show_the_target_distances_and_say_so() {
    let results = fixtures::results(&Series::ALL, &["e_x", "e_phi", "x_e"], 40, |_, _, t| fixtures::spread(t, 1e-3));
    let painted = paint(Figure::Uncertainty, &one(&results), &Options::default());
    assert_eq!(painted.sheet.panels.len(), 4, "e_x and e_phi of two uncertain series");
    assert_eq!(painted.drawing.notes, ["these results carry no dev_* or track_* metric: showing e_x, e_phi instead"]);
}

#[test]
fn a_comparison_names_each_study_and_notes_what_one_lacks() {
    let a = fixtures::prrr3();
    let mut b = fixtures::prrr3();
    let mut c = fixtures::results(&[Series::Nominal, Series::RandomMatrix], &["e_x", "dev_x"], 201, |_, _, t| {
        fixtures::spread(t, 1e-4)
    });
    c.about.name = "gains-b".into();
    b.series.retain(|s| s.series != Series::Parametric);
    let studies = [
        Source { source: "out-a", results: &a },
        Source { source: "out-b", results: &b },
        Source { source: "42", results: &c },
    ];
    assert_eq!(compare::names(&studies), ["paper (out-a)", "paper (out-b)", "gains-b"]);
    let painted = paint(Figure::Compare, &studies, &Options::default());
    let keys: Vec<&str> = painted.sheet.keys.iter().map(|k| k.label.as_str()).collect();
    assert_eq!(keys, ["paper (out-a)", "paper (out-b)", "gains-b"]);
    assert_eq!(painted.sheet.title, "Compare 3 studies: mean and p05–p95");
    assert_eq!(
        painted.drawing.notes,
        [
            "paper (out-b) has no parametric series",
            "gains-b has no parametric series",
            "gains-b has no dev_phi",
            "gains-b has no track_x",
            "gains-b has no track_phi",
        ]
    );
    let rm = painted.panel("random_matrix: deviation from the nominal sample");
    assert_eq!(painted.sheet.panels[rm].traces.len(), 3, "dev_x of each study");
    assert!(painted.coloured_height(&painted.drawing.plots[rm]) > 0.5);
}

#[test]
fn an_unknown_metric_or_series_is_refused_naming_what_there_is() {
    let results = fixtures::results(&[Series::Nominal, Series::Parametric], &["e_x", "e_phi"], 5, |_, _, t| {
        fixtures::spread(t, 0.0)
    });
    let tau = Options { metrics: vec!["tau".into()], ..Options::default() };
    let refused = build(Figure::Uncertainty, &one(&results), &tau).unwrap_err().to_string();
    assert_eq!(refused, "--metric tau: no such metric in these results; they have e_x, e_phi");
    let rm = Options { series: vec![Series::RandomMatrix], ..Options::default() };
    let refused = build(Figure::Errors, &one(&results), &rm).unwrap_err().to_string();
    assert!(refused.contains("--series random_matrix") && refused.contains("nominal, parametric"), "{refused}");
}

#[test]
fn results_with_nothing_running_are_refused_rather_than_drawn_empty() {
    let empty = Results::default();
    for figure in [Figure::Uncertainty, Figure::Errors, Figure::Nominal] {
        let refused = build(figure, &one(&empty), &Options::default()).unwrap_err().to_string();
        assert!(refused.starts_with(&format!("--figure {}: these results have", figure.name())), "{refused}");
    }
    let studies = [Source { source: "a", results: &empty }, Source { source: "b", results: &empty }];
    let refused = build(Figure::Compare, &studies, &Options::default()).unwrap_err().to_string();
    assert_eq!(refused, "--figure compare: these results have no step with a sample running");
}

#[test]
fn a_time_window_outside_the_results_is_refused() {
    let results = fixtures::prrr3();
    let window = Options { window: Some("3:4".parse().unwrap()), ..Options::default() };
    let refused = view(Figure::Errors, &one(&results), &window).unwrap_err().to_string();
    assert_eq!(refused, "--t 3:4: outside the results, which run from t = 0 to 1 s");
    let inside = Options { window: Some("0.5:".parse().unwrap()), ..Options::default() };
    assert_eq!(view(Figure::Errors, &one(&results), &inside).unwrap().window, Some((0.5, 1.0)));
}

#[test]
fn a_figure_size_outside_its_bounds_is_refused_before_drawing() {
    let results = fixtures::prrr3();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.png");
    for (w, h) in [(0, 0), (200, 0), (10_001, 600), (800, u32::MAX), (u32::MAX, u32::MAX)] {
        let options = Options { width: Some(w), height: Some(h), ..Options::default() };
        let refused = render(Figure::Errors, &one(&results), &options, &path).unwrap_err().to_string();
        assert!(refused.contains("--width must be 200 to 10000"), "{w}x{h}: {refused}");
        assert!(!path.exists(), "nothing drawn at {w}x{h}");
    }
    // In bounds, but eight panels do not fit 800 x 600.
    let small = Options { width: Some(800), height: Some(600), ..Options::default() };
    let refused = render(Figure::Uncertainty, &one(&results), &small, &path).unwrap_err();
    assert_eq!(refused.exit_code(), crate::error::exit::INVALID);
    assert!(refused.to_string().contains("4 x 2 panels too small to read: give --width 520 and --height"), "{refused}");
    assert!(!path.exists(), "nothing drawn for a size that does not fit");
}

#[test]
fn the_default_figures_of_an_output_directory_include_the_uncertainty() {
    let results = fixtures::prrr3();
    let dir = tempfile::tempdir().unwrap();
    let written = write_all(&results, dir.path()).unwrap();
    let names: Vec<String> = written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "fig2-nominal.png",
            "fig2-nominal.svg",
            "fig4-errors.png",
            "fig4-errors.svg",
            "uncertainty.png",
            "uncertainty.svg"
        ]
    );
    let svg = std::fs::read_to_string(dir.path().join("uncertainty.svg")).unwrap();
    for text in ["dev_x [10⁻⁴ m]", "p05–p95", "min–max", "random_matrix: deviation from the nominal sample"] {
        assert!(svg.contains(text), "the uncertainty figure shows {text:?}");
    }
    let nominal_only = fixtures::results(&[Series::Nominal], &PRRR3, 20, |_, _, t| fixtures::spread(t, 0.0));
    assert!(!Figure::Uncertainty.applies(&nominal_only), "no uncertain series, no uncertainty figure");
    assert_eq!(Figure::default_for(&nominal_only), Figure::Nominal);
    assert_eq!(Figure::default_for(&results), Figure::Uncertainty);
}

#[test]
fn a_jagged_dispersion_stays_inside_its_plot() {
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
        let schedule = Dispersions {
            t: t.clone(),
            sigma_m: flat.clone(),
            sigma_c,
            sigma_e: flat.clone(),
            sigma_g: flat,
            clamped: vec![0; n],
        };
        let results = Results { schedule: Some(schedule), ..Results::default() };
        let painted = paint(Figure::Schedule, &one(&results), &Options::default());
        let (plot, legend) = (painted.drawing.plots[0], painted.drawing.legend.unwrap());
        let orange = [255, 127, 14];
        let stray = (0..painted.width as i32)
            .flat_map(|x| (0..plot.y0).map(move |y| (x, y)))
            .filter(|p| !legend.contains(*p) && painted.pixel(*p) == orange)
            .count();
        assert_eq!(stray, 0, "seed {seed}: σ_C drawn over the title");
    }
}
