//! `rmuq evaluate`: a CSV of designs over one base study gives, per design,
//! the figures of that design's own `rmuq run --local`, in-process and on a
//! server alike; a bad cell is refused naming the design and the field.

mod common;

use common::server::TestServer;
use common::*;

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
