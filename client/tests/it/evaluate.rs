//! `rmuq evaluate`: a CSV of designs over one base study gives, per design,
//! the figures of that design's own `rmuq run --local`, in-process and on a
//! server alike; a bad cell is refused naming the design and the field.

use crate::common::server::TestServer;
use crate::common::*;

const BASE: &str = "samples = 4\nseed = 8\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"compare\"\n";
const DESIGNS: &str = "task.kp,task.kd,mechanism.parameters.l1\n\"[20, 20, 20, 20]\",4,\n,,0.52\n9,3,0.49\n";

#[test]
fn each_design_row_has_the_figures_of_its_own_run_in_process_and_on_a_server() {
    let dir = tempfile::tempdir().unwrap();
    let base = study(dir.path(), "base.toml", BASE);
    let designs = study(dir.path(), "designs.csv", DESIGNS);
    let (base, designs) = (base.to_str().unwrap(), designs.to_str().unwrap());
    let out = dir.path().join("out");
    let local = run(&["evaluate", "--local", "--threads", "2", base, designs, "--out", out.to_str().unwrap(), "-q"]);
    ok(&local);
    let server = TestServer::start();
    let remote = run(&["--server", &server.address, "evaluate", base, designs, "-q"]);
    ok(&remote);
    assert_eq!(stdout(&remote), stdout(&local), "the same figures on a server");
    let rows: Vec<Vec<String>> =
        stdout(&local).lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect();
    assert_eq!(rows.len(), 3 * 3, "three designs, three series");
    let singles = [
        "samples = 4\nseed = 8\n[task]\nt_end = 0.2\nkp = [20, 20, 20, 20]\nkd = 4\n[uncertainty]\nmodel = \"compare\"\n",
        "samples = 4\nseed = 8\n[mechanism.parameters]\nl1 = 0.52\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"compare\"\n",
        "samples = 4\nseed = 8\n[mechanism.parameters]\nl1 = 0.49\n[task]\nt_end = 0.2\nkp = 9\nkd = 3\n\
         [uncertainty]\nmodel = \"compare\"\n",
    ];
    for (k, text) in singles.iter().enumerate() {
        let single = study(dir.path(), &format!("single-{k}.toml"), text);
        let single_out = dir.path().join(format!("single-{k}"));
        ok(&run(&[
            "run",
            "--local",
            single.to_str().unwrap(),
            "--out",
            single_out.to_str().unwrap(),
            "-q",
            "--no-figures",
        ]));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(single_out.join("summary.json")).unwrap()).unwrap();
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(format!("design-{k}/summary.json"))).unwrap())
                .unwrap();
        for (i, series) in summary["series"].as_array().unwrap().iter().enumerate() {
            let row = &rows[3 * k + i];
            assert_eq!(row[0], k.to_string());
            assert_eq!(row[1], series["series"].as_str().unwrap());
            for (col, key) in [(2, "e_x_mean_integral"), (3, "e_x_std_integral"), (4, "final_e_x_mean")] {
                let want = series[key].as_f64().unwrap();
                assert_eq!(row[col].parse::<f64>().unwrap(), want, "design {k} {key}");
                assert_eq!(written["series"][i][key].as_f64().unwrap(), want, "design-{k}/summary.json {key}");
            }
        }
    }
}

#[test]
fn a_bad_cell_is_refused_with_its_design_and_field_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let base = study(dir.path(), "base.toml", BASE);
    let designs = study(dir.path(), "designs.csv", "task.kp,task.dt\n20,\n21,-1\n");
    let server = TestServer::start();
    for local in [true, false] {
        let mut args = vec!["--server", &server.address, "evaluate", base.to_str().unwrap(), designs.to_str().unwrap()];
        if local {
            args.push("--local");
        }
        let o = run(&args);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("designs[1].task.dt"), "{}", stderr(&o));
    }
}

/// The rows of an evaluation table, split into cells (no cell here holds a comma).
fn rows(table: &str) -> Vec<Vec<String>> {
    table.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect()
}

/// Column indices of the table's header.
const LOST: usize = 8;
const FIRST_LOST: usize = 9;
const OBJECTIVE: usize = 10;
const ERROR: usize = 11;

#[test]
fn a_design_that_loses_its_samples_scores_inf_and_the_others_complete() {
    let dir = tempfile::tempdir().unwrap();
    let base = study(dir.path(), "base.toml", BASE);
    // Design 1 runs the explicit step at the edge of its stability with a
    // large dispersion of M~, as `all_lost` does: its random-matrix samples diverge.
    let designs = study(
        dir.path(),
        "designs.csv",
        "task.kp,task.dt,task.t_end,uncertainty.random_matrix.sigma_m\n20,,,\n20,0.0055,1.0,0.9\n9,,,\n",
    );
    let (base, designs) = (base.to_str().unwrap(), designs.to_str().unwrap());
    let local = run(&["evaluate", "--local", base, designs, "--weight", "2", "-q"]);
    ok(&local);
    let server = TestServer::start();
    let remote = run(&["--server", &server.address, "evaluate", base, designs, "--weight", "2", "-q"]);
    ok(&remote);
    assert_eq!(stdout(&remote), stdout(&local), "the same table on a server");
    assert!(stdout(&local).starts_with("design,series,e_x_mean_integral,"), "{}", stdout(&local));
    // The inf says which series lost how many samples from which step, and why.
    for o in [&local, &remote] {
        let said = stderr(o);
        let why: Vec<&str> = said.lines().filter(|l| l.contains("objective inf")).collect();
        assert_eq!(why.len(), 1, "{said}");
        assert!(why[0].starts_with("design 1: random_matrix: objective inf: 4 of 4 lost from step "), "{said}");
        assert!(
            why[0].contains("a sample is lost when it diverges") && why[0].contains("linear_implicit_euler"),
            "{said}"
        );
    }
    let table = rows(&stdout(&local));
    assert_eq!(table.len(), 3 * 3);
    for row in &table {
        if (row[0].as_str(), row[1].as_str()) == ("1", "random_matrix") {
            assert_eq!(row[LOST], "4", "{row:?}");
            assert!(row[FIRST_LOST].parse::<u64>().unwrap() > 0, "{row:?}");
            assert_eq!((row[2].as_str(), row[3].as_str()), ("", ""), "no integral over what remains: {row:?}");
            assert_eq!(row[OBJECTIVE], "inf", "{row:?}");
        } else {
            let (mean, std): (f64, f64) = (row[2].parse().unwrap(), row[3].parse().unwrap());
            assert_eq!((row[LOST].as_str(), row[FIRST_LOST].as_str()), ("0", ""), "{row:?}");
            assert_eq!(row[OBJECTIVE].parse::<f64>().unwrap(), mean + 2.0 * std, "{row:?}");
        }
        assert_eq!(row[ERROR], "", "{row:?}");
    }
}

#[test]
fn the_objective_may_name_any_metric_and_statistic_and_an_unknown_metric_is_refused_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let base = study(dir.path(), "base.toml", BASE);
    let designs = study(dir.path(), "designs.csv", "task.kp\n20\n9\n");
    let out = dir.path().join("out");
    let (base, designs) = (base.to_str().unwrap(), designs.to_str().unwrap());
    let args = ["evaluate", "--local", base, designs, "--metric", "e_phi", "--statistic", "p95", "--weight", "0.5"];
    let o = run(&[&args[..], &["--out", out.to_str().unwrap(), "-q"]].concat());
    ok(&o);
    for row in rows(&stdout(&o)) {
        let k = &row[0];
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(format!("design-{k}/summary.json"))).unwrap())
                .unwrap();
        let series = summary["series"].as_array().unwrap().iter().find(|s| s["series"] == row[1].as_str()).unwrap();
        let e_phi = &series["metrics"]["e_phi"];
        let want = e_phi["p95_integral"].as_f64().unwrap() + 0.5 * e_phi["std_integral"].as_f64().unwrap();
        assert_eq!(row[OBJECTIVE].parse::<f64>().unwrap(), want, "{row:?}");
    }
    let at_final =
        run(&["evaluate", "--local", base, designs, "--metric", "e_x", "--statistic", "max", "--final", "-q"]);
    ok(&at_final);
    let last = rows(&stdout(&at_final));
    assert!(last.iter().all(|row| row[OBJECTIVE].parse::<f64>().unwrap() >= row[4].parse::<f64>().unwrap()));

    let refused = run(&["evaluate", "--local", base, designs, "--metric", "e_q", "-q"]);
    assert!(!refused.status.success());
    let message = stderr(&refused);
    assert!(message.contains("--metric") && message.contains("\"e_q\""), "{message}");
    assert!(message.contains("e_x, e_phi, x_e, y_e, phi_e, delta"), "the metrics allowed: {message}");
    assert_eq!(stdout(&refused), "", "nothing ran");
}

/// `rmuq evaluate` of `args` with the engine's panic injected, in the
/// command's own process and so in an embedded server's too.
fn with_injected_panic(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    let runtime = dir.join("runtime");
    std::fs::create_dir_all(&runtime).unwrap();
    rmuq()
        .env(INJECTED_PANIC.0, INJECTED_PANIC.1)
        .env_remove("RUST_BACKTRACE")
        .env("XDG_RUNTIME_DIR", &runtime)
        .env("RMUQ_DATA_DIR", dir.join("data"))
        .arg("evaluate")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_design_whose_engine_fails_is_reported_and_the_others_complete() {
    let dir = tempfile::tempdir().unwrap();
    let base = study(dir.path(), "base.toml", BASE);
    // The panic is injected in uncertain series: design 0 runs the nominal one alone.
    let designs = study(dir.path(), "designs.csv", "task.kp,uncertainty.model\n20,\"\"\"nominal\"\"\"\n20,\n");
    let out = dir.path().join("out");
    let (base, designs) = (base.to_str().unwrap(), designs.to_str().unwrap());
    let local = with_injected_panic(dir.path(), &["--local", base, designs, "-q", "--out", out.to_str().unwrap()]);
    // Without --local and with no server at the socket, an embedded one runs the studies.
    let embedded = with_injected_panic(dir.path(), &[base, designs, "-q"]);
    for (o, cause) in [
        (&local, "the engine failed: injected panic at step 3".to_string()),
        (&embedded, "the engine failed: injected panic at step 3 (on the server: ENGINE_FAILED)".to_string()),
    ] {
        assert_eq!(o.status.code(), Some(1), "{}", stderr(o));
        let why = format!("error: 1 of 2 designs failed (1; their rows say why); design 1: {cause}\n");
        assert_eq!(stderr(o), why);
        let table = rows(&stdout(o));
        assert_eq!(table.len(), 1 + 3, "the nominal design's row, and one per series of the failed one");
        assert_eq!((table[0][0].as_str(), table[0][1].as_str(), table[0][ERROR].as_str()), ("0", "nominal", ""));
        assert!(table[0][OBJECTIVE].parse::<f64>().unwrap().is_finite());
        for (row, series) in table[1..].iter().zip(["nominal", "parametric", "random_matrix"]) {
            assert_eq!((row[0].as_str(), row[1].as_str()), ("1", series));
            assert!(row[2..OBJECTIVE].iter().all(String::is_empty), "no figures: {row:?}");
            assert_eq!(row[OBJECTIVE], "inf");
            assert_eq!(row[ERROR], cause);
        }
    }
    assert_eq!(rows(&stdout(&local))[0], rows(&stdout(&embedded))[0], "the design that ran, the same on a server");
    assert_eq!(std::fs::read_to_string(out.join("evaluation.csv")).unwrap(), stdout(&local));
    assert!(out.join("design-0/summary.json").exists() && !out.join("design-1/summary.json").exists());
}
