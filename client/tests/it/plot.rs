//! `rmuq plot`: the metrics, series, statistic, scale and time window asked
//! for, the overlay of several studies (directories and server ids), and
//! the refusals, read back from the files it writes.

use std::path::{Path, PathBuf};

use crate::common::server::TestServer;
use crate::common::*;

/// Runs `text` as a study into `dir/name` (no figures) and returns the directory.
fn output(dir: &Path, name: &str, text: &str) -> PathBuf {
    let study = study(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--no-figures"]));
    out
}

/// [`TINY_COMPARE`] under another name and seed.
fn tiny(name: &str, seed: u64) -> String {
    TINY_COMPARE
        .replace("name = \"tiny-compare\"", &format!("name = \"{name}\""))
        .replace("seed = 5", &format!("seed = {seed}"))
}

/// The RGB pixels of a PNG file, row by row.
fn pixels(path: &Path) -> Vec<[u8; 3]> {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buffer = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buffer).unwrap();
    assert_eq!(frame.color_type, png::ColorType::Rgb, "{}", path.display());
    buffer[..frame.buffer_size()].chunks(3).map(|p| [p[0], p[1], p[2]]).collect()
}

/// Pixels of `path` within 40 of `color` on every channel (a line, or a band of it).
fn near(path: &Path, color: [u8; 3]) -> usize {
    let close = |p: &[u8; 3]| p.iter().zip(color).all(|(a, b)| a.abs_diff(b) <= 40);
    pixels(path).iter().filter(|p| close(p)).count()
}

/// The texts of an SVG file, in order, trimmed.
fn texts(path: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap();
    let bodies = svg.split("<text").skip(1).filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0));
    bodies.map(|t| t.trim().to_string()).collect()
}

fn plot(args: &[&str]) -> std::process::Output {
    run(&[&["plot"][..], args].concat())
}

#[test]
fn plot_draws_the_metrics_series_statistic_window_and_scale_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let out = output(dir.path(), "out", TINY_COMPARE);
    let svg = dir.path().join("p95.svg");
    let png = dir.path().join("p95.png");
    for file in [&svg, &png] {
        let o = plot(&[
            out.to_str().unwrap(),
            "--out",
            file.to_str().unwrap(),
            "--figure",
            "uncertainty",
            "--metric",
            "e_phi,e_x",
            "--series",
            "random_matrix",
            "--stat",
            "p95",
            "--log",
            "--t",
            "0.1:0.25",
        ]);
        ok(&o);
        assert!(stdout(&o).contains(&format!("wrote {}", file.display())), "{}", stdout(&o));
    }
    let shown = texts(&svg);
    for text in ["random_matrix: distance to the final target", "e_φ [rad]", "e_x [m]"] {
        assert!(shown.iter().any(|t| t == text), "the figure shows {text:?}: {shown:?}");
    }
    assert!(shown[0].starts_with("Uncertainty: p95 of each series"), "{}", shown[0]);
    assert!(!shown.iter().any(|t| t.starts_with("parametric")), "only the series asked for");
    // The window's ticks: 0.10 to 0.24 s, and nothing beyond.
    assert!(shown.iter().any(|t| t == "0.10") && shown.iter().any(|t| t == "0.24"), "{shown:?}");
    assert!(!shown.iter().any(|t| t == "0.08" || t == "0.26"), "{shown:?}");
    assert_eq!(png_size(&png), (1200, 800), "two rows of one panel");
    assert!(near(&png, [214, 39, 40]) > 300, "the random-matrix p95 is drawn in its colour");
    assert_eq!(near(&png, [31, 119, 180]), 0, "the parametric series is not");
}

#[test]
fn the_uncertainty_figure_is_written_and_is_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let out = dir.path().join("out");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]));
    for ext in ["png", "svg"] {
        assert!(out.join(format!("uncertainty.{ext}")).exists(), "uncertainty.{ext}");
    }
    let default = dir.path().join("default.svg");
    ok(&plot(&[out.to_str().unwrap(), "--out", default.to_str().unwrap()]));
    let drawn = std::fs::read_to_string(&default).unwrap();
    assert!(drawn.starts_with("<svg ") && drawn.contains("Uncertainty: mean, p05–p95 and min–max of each series"));
    assert!(drawn == std::fs::read_to_string(out.join("uncertainty.svg")).unwrap(), "the same figure as run wrote");
}

#[test]
fn plot_refuses_an_unknown_metric_naming_the_ones_there_are() {
    let dir = tempfile::tempdir().unwrap();
    let out = output(dir.path(), "out", TINY_COMPARE);
    let file = dir.path().join("f.png");
    let o = plot(&[out.to_str().unwrap(), "--out", file.to_str().unwrap(), "--metric", "e_x,torque"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: --metric torque: no such metric in these results; they have e_x, e_phi, "),
        "{err}"
    );
    assert!(!file.exists());
}

#[test]
fn plot_refuses_a_bad_time_window_series_or_statistic() {
    let dir = tempfile::tempdir().unwrap();
    let out = output(dir.path(), "out", TINY_COMPARE);
    let file = dir.path().join("f.png");
    let base = [out.to_str().unwrap(), "--out", file.to_str().unwrap()];
    for (extra, expected) in [
        (&["--t", "0.2:0.1"][..], "START must be before END (got 0.2:0.1)"),
        (&["--t", "0.1"], "expected START:END in seconds"),
        (&["--t", "-1:0.1"], "START must be a time in seconds, 0 or more"),
        (&["--t", "1:2"], "--t 1:2: outside the results, which run from t = 0 to 0.3 s"),
        (&["--series", "random"], "unknown series \"random\"; the series are nominal, parametric, random_matrix"),
        (&["--figure", "nominal", "--stat", "p95"], "--stat does not apply to the nominal figure"),
        (&["--figure", "schedule", "--metric", "e_x"], "--metric does not apply to the schedule figure"),
        (&["--width", "600", "--height", "300"], "too small to read: give --width"),
    ] {
        let o = plot(&[&base[..], extra].concat());
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{extra:?}: {}", stderr(&o));
        assert!(!file.exists(), "{extra:?}: nothing is drawn");
    }
}

#[test]
fn plot_overlays_two_to_six_studies_with_a_legend_naming_each() {
    let dir = tempfile::tempdir().unwrap();
    let a = output(dir.path(), "a", &tiny("gains-a", 5));
    // Another target, so that the two studies' curves lie apart.
    let b = output(
        dir.path(),
        "b",
        &tiny("gains-b", 6).replace("dt = 0.005", "dt = 0.005\nz_end = [0.35, 0.35, 0.0, 0.05]"),
    );
    let unnamed = output(dir.path(), "c", &tiny("", 7).replace("name = \"\"\n", ""));
    let (a, b, c) = (a.to_str().unwrap(), b.to_str().unwrap(), unnamed.to_str().unwrap());
    let svg = dir.path().join("cmp.svg");
    let png = dir.path().join("cmp.png");
    ok(&plot(&[a, b, c, "--out", svg.to_str().unwrap()]));
    let shown = texts(&svg);
    for text in ["Compare 3 studies: mean and p05–p95", "gains-a", "gains-b", c] {
        assert!(shown.iter().any(|t| t == text), "the comparison shows {text:?}: {shown:?}");
    }
    ok(&plot(&[a, b, "--out", png.to_str().unwrap(), "--metric", "e_x", "--series", "parametric"]));
    assert!(near(&png, [0, 114, 178]) > 200 && near(&png, [230, 159, 0]) > 200, "each study in its colour");

    let seven: Vec<&str> = std::iter::repeat_n(a, 7).collect();
    let o = plot(&[&seven[..], &["--out", svg.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("compares 2 to 6 studies on one figure; got 7"), "{}", stderr(&o));
    let o = plot(&[a, "--figure", "compare", "--out", svg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--figure compare overlays 2 to 6 studies"), "{}", stderr(&o));
    let o = plot(&[a, b, "--figure", "errors", "--out", svg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("2 studies are overlaid by --figure compare"), "{}", stderr(&o));
}

#[test]
fn plot_overlays_a_server_study_and_an_output_directory() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let local = output(dir.path(), "local", &tiny("on-disk", 9));
    let study = study(dir.path(), "remote.toml", &tiny("on-server", 5));
    let o = rmuq().args(["--server", &server.address, "submit", study.to_str().unwrap()]).output().unwrap();
    ok(&o);
    let id = stdout(&o).trim().to_string();
    let svg = dir.path().join("cmp.svg");
    let args = ["--server", &server.address, "plot", &id, local.to_str().unwrap(), "--out", svg.to_str().unwrap()];
    ok(&rmuq().args(args).output().unwrap());
    let shown = texts(&svg);
    for name in ["on-server", "on-disk"] {
        assert!(shown.iter().any(|t| t == name), "the legend names {name}: {shown:?}");
    }
}
