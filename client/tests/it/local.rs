//! `rmuq run --local`, `rmuq plot DIR` and the command line's refusals:
//! everything that needs no server.

use crate::common::*;

#[test]
fn a_local_run_writes_statistics_schedule_summary_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let out = dir.path().join("out");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    ok(&o);

    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    let mut lines = stats.lines();
    assert_eq!(lines.next(), Some(rmuq::report::STATS_HEADER));
    // Three series, twelve metrics, every step.
    assert_eq!(lines.count(), 3 * 12 * TINY_STEPS);
    assert!(stats.contains("\nrandom_matrix,60,0.3,e_phi,"), "the last step is there");

    let schedule = std::fs::read_to_string(out.join("schedule.csv")).unwrap();
    assert_eq!(schedule.lines().next(), Some(rmuq::report::SCHEDULE_HEADER));
    assert_eq!(schedule.lines().count(), 1 + TINY_STEPS);

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["study"]["name"], "tiny-compare");
    assert_eq!(summary["seed"], 5);
    assert_eq!(summary["steps"], 60);
    assert_eq!(summary["series"].as_array().unwrap().len(), 3);

    for fig in ["fig2-nominal", "fig3-schedule", "fig4-errors"] {
        assert_eq!(png_size(&out.join(format!("{fig}.png"))), (1200, 800), "{fig}");
        assert_eq!(svg_size(&out.join(format!("{fig}.svg"))), (1200, 800), "{fig}");
    }
    assert!(!out.join("paths.csv").exists());
    // Not a terminal here: plain progress lines on stderr, and the files named at the end on stdout.
    assert!(stderr(&o).contains("step 61/61 (100%)"), "{}", stderr(&o));
    assert!(stdout(&o).contains("stats.csv"), "{}", stdout(&o));
}

#[test]
fn thread_count_does_not_change_a_byte() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let mut files = Vec::new();
    for threads in ["1", "3"] {
        let out = dir.path().join(format!("out{threads}"));
        let o = run(&[
            "run",
            "--local",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
            "--no-figures",
        ]);
        ok(&o);
        assert!(stdout(&o).is_empty(), "--quiet prints nothing: {}", stdout(&o));
        files.push(std::fs::read(out.join("stats.csv")).unwrap());
    }
    assert_eq!(files[0], files[1]);
}

#[test]
fn the_scalar_build_forced_by_the_environment_writes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let mut files = Vec::new();
    for simd in ["auto", "scalar"] {
        let out = dir.path().join(format!("out-{simd}"));
        let args = ["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--no-figures"];
        let o = rmuq().env("RMUQ_SIMD", simd).args(args).output().unwrap();
        ok(&o);
        files.push((std::fs::read(out.join("stats.csv")).unwrap(), std::fs::read(out.join("schedule.csv")).unwrap()));
    }
    assert!(files[0].0.len() > 1000);
    assert!(files[0] == files[1], "RMUQ_SIMD=scalar changed the output");
}

#[test]
fn constant_dispersions_write_no_schedule_and_traces_write_paths() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(
        dir.path(),
        "rm.toml",
        "samples = 4\n[task]\nt_end = 0.1\n[uncertainty]\nmodel = \"random_matrix\"\n\
         [uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.2\nsigma_e = 0.05\n",
    );
    let out = dir.path().join("out");
    // A schedule left by an earlier run in the same directory must not survive.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("schedule.csv"), "stale").unwrap();
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--trace", "2", "-q"]);
    ok(&o);
    assert!(!out.join("schedule.csv").exists());
    assert!(!out.join("fig3-schedule.png").exists());
    let paths = std::fs::read_to_string(out.join("paths.csv")).unwrap();
    assert_eq!(
        paths.lines().next(),
        Some("series,sample,step,e_x,e_phi,x_e,y_e,phi_e,delta,track_x,track_phi,dev_x,dev_phi,tau,tau_max")
    );
    // Two traced samples of the random-matrix series (and the nominal one) at 21 steps.
    let rm_rows = paths.lines().filter(|l| l.starts_with("random_matrix,")).count();
    assert_eq!(rm_rows, 2 * 21);
}

#[test]
fn an_unknown_field_is_refused_with_its_name_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "bad.toml", "samples = 3\n\n[uncertainty.random_matrix]\nsigma_x = 0.2\n");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("bad.toml:4: uncertainty.random_matrix.sigma_x: unknown field `sigma_x`"), "{err}");
    assert!(!dir.path().join("o").exists(), "nothing is written for a refused study");
}

#[test]
fn a_sigma_out_of_range_is_refused_with_the_field_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(
        dir.path(),
        "bad.toml",
        "[uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 1.5\n",
    );
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("uncertainty.random_matrix.sigma_m: must satisfy 0 <= sigma < 1"), "{err}");
    assert!(err.contains("(got 1.5)"), "{err}");
}

#[test]
fn plot_draws_each_figure_at_the_requested_size() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let out = dir.path().join("out");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q", "--no-figures"]));
    for (figure, file) in [("nominal", "a.png"), ("schedule", "b.svg"), ("errors", "c.png"), ("errors", "d.svg")] {
        let path = dir.path().join(file);
        let o = run(&[
            "plot",
            out.to_str().unwrap(),
            "--out",
            path.to_str().unwrap(),
            "--figure",
            figure,
            "--width",
            "640",
            "--height",
            "480",
        ]);
        ok(&o);
        let size = if file.ends_with(".png") { png_size(&path) } else { svg_size(&path) };
        assert_eq!(size, (640, 480), "{figure} {file}");
    }
    let svg = std::fs::read_to_string(dir.path().join("d.svg")).unwrap();
    for label in ["t [s]", "e_x [m]", "parametric", "random_matrix", "nominal"] {
        assert!(svg.contains(label), "the errors figure shows {label:?}");
    }
}

#[test]
fn plot_refuses_a_missing_figure_and_a_bad_extension() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "n.toml", "[task]\nt_end = 0.05\n");
    let out = dir.path().join("out");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]));
    assert!(out.join("fig2-nominal.png").exists());
    assert!(out.join("fig4-errors.png").exists(), "the nominal errors are drawn too");
    assert!(!out.join("fig3-schedule.png").exists());
    let o = run(&[
        "plot",
        out.to_str().unwrap(),
        "--out",
        dir.path().join("s.png").to_str().unwrap(),
        "--figure",
        "schedule",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("schedule"), "{}", stderr(&o));
    let o = run(&["plot", out.to_str().unwrap(), "--out", dir.path().join("s.pdf").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(".png or .svg"), "{}", stderr(&o));
}

#[test]
fn an_unreachable_server_is_one_line_and_exit_code_3() {
    let address = format!("http://127.0.0.1:{}", closed_port());
    for args in [vec!["status", "42"], vec!["list"]] {
        let o = rmuq().arg("--server").arg(&address).args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(3), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(&format!("no rmuq server answers at {address}")), "{err}");
    }
}

/// summary.json of an output directory.
fn summary_of(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The summary.json entry of `series`.
fn series<'a>(summary: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    summary["series"].as_array().unwrap().iter().find(|s| s["series"] == name).unwrap()
}

#[test]
fn a_diverging_study_loses_samples_completes_and_says_how_many_from_which_step() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "lossy.toml", LOSSY);
    let out = dir.path().join("out");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-figures"]);
    ok(&o);
    let summary = summary_of(&out);
    let rm = series(&summary, "random_matrix");
    let (lost, first) = (rm["lost"].as_u64().unwrap(), rm["first_lost_step"].as_u64().unwrap());
    assert!(lost > 0 && lost < 24, "some, not all, samples are lost: {rm}");
    assert!(rm["e_x_mean_integral"].is_null() && rm["e_x_std_integral"].is_null(), "{rm}");
    let nominal = series(&summary, "nominal");
    assert!(nominal["e_x_mean_integral"].is_f64() && nominal.get("first_lost_step").is_none(), "{nominal}");
    // The last lines say it: the series' line, and a warning on stderr.
    let loss = format!("{lost} of 24 lost from step {first}");
    let text = stdout(&o);
    let line = text.lines().find(|l| l.trim_start().starts_with("random_matrix:")).unwrap();
    assert!(line.contains(&loss) && line.contains("integral of mean e_x n/a"), "{line}");
    assert!(stderr(&o).contains(&format!("warning: random_matrix: {loss}")), "{}", stderr(&o));
    // A lost sample is never written as a number: the statistics are over those still running.
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    assert!(!stats.to_lowercase().contains("inf") && !stats.to_lowercase().contains("nan"));
    let last = stats.lines().rfind(|l| l.starts_with("random_matrix,") && l.contains(",e_x,")).unwrap();
    assert!(last.ends_with(&format!(",{}", 24 - lost)), "n counts the samples still running: {last}");
}

#[test]
fn a_series_that_lost_every_sample_fails_the_run_after_writing_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "gone.toml", &all_lost());
    let out = dir.path().join("out");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    let last = err.lines().last().unwrap();
    assert!(last.starts_with("error: every sample of ") && last.contains("random_matrix (24 of 24 lost"), "{err}");
    assert!(out.join("stats.csv").exists() && out.join("fig4-errors.png").exists(), "the files are written first");
    assert_eq!(series(&summary_of(&out), "random_matrix")["lost"], 24);
}

#[test]
fn an_engine_panic_is_one_error_line_and_no_backtrace_unless_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "tiny.toml", TINY_COMPARE);
    let out = dir.path().join("out");
    let args = ["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-figures"];
    let started = std::time::Instant::now();
    let o = rmuq().env(INJECTED_PANIC.0, INJECTED_PANIC.1).env_remove("RUST_BACKTRACE").args(args).output().unwrap();
    assert!(started.elapsed() < std::time::Duration::from_secs(30), "{:?}", started.elapsed());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(stderr(&o), "error: the engine failed: injected panic at step 3\n");
    // Asked for, the panic's own report comes first, then the same line.
    let o = rmuq().env(INJECTED_PANIC.0, INJECTED_PANIC.1).env("RUST_BACKTRACE", "1").args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("panicked at") && err.contains("stack backtrace"), "{err}");
    assert_eq!(err.lines().last(), Some("error: the engine failed: injected panic at step 3"), "{err}");
}

#[test]
fn every_misspelt_key_of_a_file_is_named_with_its_line_and_the_nearest_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = "sampels = 3\n\n[task]\nt_end = 0.1\ndtt = 0.01\n\n[uncertainty]\nmodel = \"compare\"\n";
    let study = study(dir.path(), "typos.toml", text);
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "{err}");
    let origin = study.display();
    let first = format!("error: {origin}:1: sampels: unknown field `sampels`, expected one of");
    assert!(lines[0].starts_with(&first), "{err}");
    assert!(lines[0].ends_with("; did you mean `samples`?"), "{err}");
    let second = format!("error: {origin}:5: task.dtt: unknown field `dtt`, expected one of");
    assert!(lines[1].starts_with(&second), "{err}");
    assert!(lines[1].ends_with("; did you mean `dt`?"), "{err}");
    assert!(!dir.path().join("o").exists());
}

/// A six-joint arm laid out as a vendor's description is: `base_link`, six
/// revolute joints with limits, each moving a link with its inertial, and a
/// tool flange on a fixed joint.
fn six_joint_arm() -> String {
    let joints = [
        ("shoulder_pan_joint", "shoulder_link", "0 0 0.15", "0 0 1", 3.7),
        ("shoulder_lift_joint", "upper_arm_link", "0 0.13 0", "0 1 0", 8.4),
        ("elbow_joint", "forearm_link", "0 -0.12 0.42", "0 1 0", 2.3),
        ("wrist_1_joint", "wrist_1_link", "0 0 0.39", "0 1 0", 1.2),
        ("wrist_2_joint", "wrist_2_link", "0 0.09 0", "0 0 1", 1.2),
        ("wrist_3_joint", "wrist_3_link", "0 0 0.09", "0 1 0", 0.2),
    ];
    let mut parts = vec!["<link name=\"base_link\"/>".to_string()];
    let mut parent = "base_link";
    for (joint, link, xyz, axis, mass) in joints {
        parts.push(format!(
            "<joint name=\"{joint}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"{link}\"/>\
             <origin xyz=\"{xyz}\" rpy=\"0 0 0\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-6.28\" upper=\"6.28\" effort=\"150\" velocity=\"3.14\"/></joint>"
        ));
        parts.push(format!(
            "<link name=\"{link}\"><inertial><origin xyz=\"0 0 0.05\" rpy=\"0 0 0\"/><mass value=\"{mass}\"/>\
             <inertia ixx=\"0.02\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.01\"/></inertial></link>"
        ));
        parent = link;
    }
    parts.push(
        "<joint name=\"flange_joint\" type=\"fixed\"><parent link=\"wrist_3_link\"/><child link=\"tool0\"/>\
         <origin xyz=\"0 0.08 0\" rpy=\"0 0 0\"/></joint><link name=\"tool0\"/>"
            .into(),
    );
    format!("<?xml version=\"1.0\"?>\n<robot name=\"arm6\">\n{}\n</robot>\n", parts.join("\n"))
}

/// A nominal study of the six-joint arm (written beside it) with `dispersion` as its dispersion table.
fn six_joint_study(dir: &std::path::Path, dispersion: &str) -> std::path::PathBuf {
    std::fs::write(dir.join("arm6.urdf"), six_joint_arm()).unwrap();
    let text = format!(
        "samples = 2\n[mechanism]\nkind = \"urdf\"\nurdf = \"arm6.urdf\"\n\
         [task]\nq0 = [0, -1.2, 1.0, -0.5, 0.3, 0]\nq_end = [0.2, -1.0, 0.8, -0.4, 0.2, 0.1]\n\
         kp = [40, 40, 20, 5, 5, 1]\nkd = [4, 4, 2, 0.5, 0.5, 0.1]\nt_end = 0.02\ndt = 0.005\n\
         [uncertainty.parametric.std]\n\"mass.upper_arm_link\" = 0.2\n\
         [uncertainty.parametric.dispersion]\n{dispersion}\n"
    );
    study(dir, "arm6.toml", &text)
}

#[test]
fn a_refused_six_joint_arm_is_named_alone_without_the_built_in_s_sizes() {
    let dir = tempfile::tempdir().unwrap();
    // The link is `forearm_link`: the robot is refused.
    let study = six_joint_study(dir.path(), "mass.forearm = 0.1");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("invalid study: uncertainty.parametric.dispersion.mass.forearm: "), "{err}");
    assert!(err.contains("forearm_link"), "the known names are listed: {err}");
    // Refusals are joined by "; " and each starts with its field: this one is alone.
    for section in ["task.", "mechanism.", "uncertainty.", "window_steps"] {
        assert!(!err.contains(&format!("; {section}")), "{err}");
    }
    assert!(!err.contains("task.") && !err.contains("prrr3"), "{err}");
}

#[test]
fn a_dotted_dispersion_key_runs_as_its_quoted_form() {
    let dir = tempfile::tempdir().unwrap();
    let mut recorded = Vec::new();
    for (name, dispersion) in [("dotted", "mass.forearm_link = 0.1"), ("quoted", "\"mass.forearm_link\" = 0.1")] {
        let study = six_joint_study(dir.path(), dispersion);
        let out = dir.path().join(name);
        ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        recorded.push(summary["study"]["uncertainty"]["parametric"].clone());
    }
    assert_eq!(recorded[0]["dispersion"]["mass.forearm_link"], 0.1, "{}", recorded[0]);
    assert_eq!(recorded[0], recorded[1]);
}
