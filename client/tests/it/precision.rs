//! `rmuq run` of a study with a precision target, in-process on one and two
//! threads and through a server: it reaches the target, says how many
//! samples it took, and its `stats.csv` is byte for byte (checked with
//! `cmp`) that of the same study with `samples` set to that count and no
//! `[precision]` table.

use std::path::Path;

use crate::common::server::TestServer;
use crate::common::*;

/// A short parametric study with a target its pilot of 20 does not reach.
const PRECISE: &str = r#"
name = "precise"
samples = 20
seed = 3
window_steps = 9

[task]
t_end = 0.15

[uncertainty]
model = "parametric"

[precision]
metric = "e_x"
statistic = ["mean", "p50"]
absolute = 8e-8
relative = 7e-7
t = [0.05, 0.15]
block = 10
max_samples = 2000
"#;

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// `cmp a b` succeeds.
fn same_bytes(a: &Path, b: &Path) {
    let o = std::process::Command::new("cmp").arg(a).arg(b).output().unwrap();
    assert!(o.status.success(), "cmp {} {}: {}", a.display(), b.display(), String::from_utf8_lossy(&o.stdout));
}

#[test]
fn a_run_until_precise_is_the_fixed_run_of_the_samples_it_took_on_any_threads_and_through_a_server() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "precise.toml", PRECISE);
    let out = |name: &str| dir.path().join(name);
    let args = |threads: &'static str, to: &Path| {
        let (s, t) = (study.to_str().unwrap().to_string(), to.to_str().unwrap().to_string());
        vec![
            "run".into(),
            "--local".into(),
            s,
            "--out".into(),
            t,
            "--threads".into(),
            threads.into(),
            "--no-figures".into(),
        ]
    };
    let o = rmuq().args(args("1", &out("one"))).output().unwrap();
    ok(&o);
    let (text, checks) = (stdout(&o), stderr(&o));
    assert!(checks.contains("check 1/"), "the checks are shown: {checks}");
    assert!(!text.contains("check 1/"), "on stderr, not among the results: {text}");
    // Each check says what its level is, and how long the run may still take: to the next check, to the budget.
    let first = checks.lines().find(|l| l.starts_with("check 1/")).unwrap();
    assert!(first.contains("each check's intervals at level 0.9"), "{first}");
    assert!(first.contains("the confidence 0.95 spent over"), "{first}");
    assert!(first.contains("to the next check (n 30), up to ") && first.ends_with("to the budget (n 2000)"), "{first}");
    assert!(checks.contains("pilot step 31/31 (100%)") && checks.contains("for the pilot, up to "), "{checks}");
    assert!(text.contains("reached"), "{text}");
    assert!(text.contains("precision: each check's intervals at level"), "{text}");
    ok(&rmuq().args(args("2", &out("two"))).output().unwrap());
    let found = summary(&out("one"));
    let parametric = &found["series"][1];
    assert_eq!(parametric["series"], "parametric");
    let n = parametric["samples"].as_u64().unwrap();
    assert!(n > 20 && n < 2000, "the target takes more than the pilot: {n}");
    assert_eq!(parametric["precision"]["reached"], true, "{parametric}");
    assert_eq!(parametric["precision"]["budget_stopped"], false);
    // summary.json says why the level is not the confidence asked for.
    let (checks, level) = (&parametric["precision"]["checks"], parametric["precision"]["level"].as_f64().unwrap());
    assert_eq!(parametric["precision"]["confidence"], 0.95);
    assert!((level - (1.0 - 0.05 / checks.as_f64().unwrap())).abs() < 1e-12, "{parametric}");
    let spent = format!("the confidence 0.95 spent over {checks} checks");
    assert!(parametric["precision"]["level_spent"].as_str().unwrap().ends_with(&spent), "{parametric}");
    assert!(
        parametric["precision"]["half_width"].as_f64().unwrap() <= parametric["precision"]["target"].as_f64().unwrap()
    );
    assert!(text.contains(&format!("n {n},")), "the samples used are reported: {text}");

    // The same study with samples = n and no [precision] table.
    let fixed_text = PRECISE.split("[precision]").next().unwrap().replace("samples = 20", &format!("samples = {n}"));
    let fixed = crate::common::study(dir.path(), "fixed.toml", &fixed_text);
    ok(&run(&[
        "run",
        "--local",
        fixed.to_str().unwrap(),
        "--out",
        out("fixed").to_str().unwrap(),
        "-q",
        "--no-figures",
    ]));

    let server = TestServer::start();
    let o = rmuq()
        .args([
            "--server",
            &server.address,
            "run",
            study.to_str().unwrap(),
            "--out",
            out("served").to_str().unwrap(),
            "--no-figures",
        ])
        .output()
        .unwrap();
    ok(&o);
    assert!(stderr(&o).contains("check 1/"), "the server's checks are shown: {}", stderr(&o));
    for run in ["one", "two", "served"] {
        same_bytes(&out(run).join("stats.csv"), &out("fixed").join("stats.csv"));
    }
    assert_eq!(summary(&out("served"))["series"][1]["precision"], parametric["precision"]);
    assert_eq!(summary(&out("two"))["series"][1]["precision"], parametric["precision"]);
}

#[test]
fn a_bad_precision_table_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    for (bad, field) in [
        ("absolute = 0.0", "precision.absolute"),
        ("metric = \"e_y\"\nabsolute = 1e-5", "precision.metric"),
        ("relative = 0.01", "precision.absolute"),
        ("absolute = 1e-5\nblock = 500\nmax_samples = 100", "precision.block"),
    ] {
        let text =
            format!("samples = 20\n[task]\nt_end = 0.1\n[uncertainty]\nmodel = \"parametric\"\n[precision]\n{bad}\n");
        let study = crate::common::study(dir.path(), "bad.toml", &text);
        let o = run(&["run", "--local", study.to_str().unwrap(), "--out", dir.path().join("out").to_str().unwrap()]);
        assert!(!o.status.success(), "{bad} is refused");
        assert!(stderr(&o).contains(field), "{bad}: {}", stderr(&o));
    }
}
