//! What `rmuq run` prints where, read as a script reads it: through pipes
//! from the real binary. Its results, and nothing else, on stdout (the
//! lines docs/cli.md lists); its progress, check points and notes on
//! stderr, which, not being a terminal here, gets at most a line every
//! tenth of the steps (or ten seconds).

use std::time::Instant;

use crate::common::server::TestServer;
use crate::common::*;

/// [`TINY_COMPARE`] reported step by step: 61 windows, each of which the
/// progress hears about.
fn step_by_step() -> String {
    TINY_COMPARE.replace("window_steps = 10", "window_steps = 1")
}

/// The lines `rmuq run` prints on stdout, as docs/cli.md lists them: one
/// per series (its precision first, for a study run until precise), the
/// work and time, the files written.
fn is_a_result(line: &str, series: &[&str]) -> bool {
    let trimmed = line.trim_start();
    let named = series.iter().chain(&["precision"]).any(|s| trimmed.starts_with(&format!("{s}: ")));
    let work = trimmed.split_once(" sample-steps in ").is_some_and(|(n, t)| {
        n.parse::<u64>().is_ok() && t.strip_suffix(" s").is_some_and(|t| t.parse::<f64>().is_ok())
    });
    named || work || trimmed.starts_with("wrote ")
}

/// Checks one run's two streams: `series` are the study's.
fn check_streams(o: &std::process::Output, series: &[&str], seconds: f64) {
    ok(o);
    let (out, err) = (stdout(o), stderr(o));
    for line in out.lines() {
        assert!(is_a_result(line, series), "stdout carries only results, not {line:?}:\n{out}");
    }
    for s in series {
        let line = out.lines().find(|l| l.trim_start().starts_with(&format!("{s}: final e_x ")));
        assert!(line.is_some(), "the result of {s} on stdout:\n{out}");
    }
    assert!(out.lines().any(|l| l.starts_with("wrote ")), "{out}");
    let progress = err.lines().filter(|l| l.starts_with("step ")).count();
    // A line every tenth of the steps, and one more for each ten seconds the run took.
    let most = 10 + (seconds / 10.0).ceil() as usize;
    assert!((1..=most).contains(&progress), "{progress} progress lines (at most {most}):\n{err}");
    assert!(err.contains("step 61/61 (100%)"), "the last step has its line:\n{err}");
}

#[test]
fn a_local_run_prints_its_results_on_stdout_and_a_few_progress_lines_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "steps.toml", &step_by_step());
    let out = dir.path().join("out");
    let started = Instant::now();
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-figures"]);
    check_streams(&o, &["nominal", "parametric", "random_matrix"], started.elapsed().as_secs_f64());
}

#[test]
fn a_server_run_prints_its_results_on_stdout_and_its_notes_on_stderr() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "steps.toml", &step_by_step());
    let out = dir.path().join("out");
    let started = Instant::now();
    let o = rmuq()
        .args(["--server", &server.address, "run", study.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    check_streams(&o, &["nominal", "parametric", "random_matrix"], started.elapsed().as_secs_f64());
    assert!(stderr(&o).contains(&format!("created on {}", server.address)), "{}", stderr(&o));
}

#[test]
fn quiet_prints_nothing_on_either_stream_but_a_loss() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "steps.toml", &step_by_step());
    let out = dir.path().join("out");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-figures", "-q"]);
    ok(&o);
    assert_eq!((stdout(&o), stderr(&o)), (String::new(), String::new()));
}

/// docs/cli.md says what `rmuq run` prints on stdout, with an example whose
/// every line is one of the results the tests above accept.
#[test]
fn the_cli_reference_shows_what_run_prints_on_stdout() {
    let doc = include_str!("../../../docs/cli.md");
    let section = doc.split("### `rmuq run`").nth(1).unwrap().split("### ").next().unwrap();
    let example = section.split("**What it prints.**").nth(1).expect("a paragraph of what `rmuq run` prints");
    let block = example.split("```").nth(1).expect("an example of its stdout");
    let lines: Vec<&str> = block.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(lines.len() >= 4, "{block}");
    for line in lines {
        assert!(is_a_result(line, &["nominal", "parametric", "random_matrix"]), "{line:?} is not a result");
    }
}
