//! URDF studies through the command line: `examples/planar2r.toml` (its
//! robot file read beside the study, relative to it) at small size, run
//! locally with every output file, and through a real server, which gets
//! the robot's text and must give the same bytes as the local run.

use std::path::{Path, PathBuf};

use crate::common::server::TestServer;
use crate::common::*;

/// `examples/planar2r.toml` shrunk to seconds, in `dir`, with its robot in `dir/robots/`.
fn small_planar2r(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(root.join("examples/robots/planar2r.urdf"), dir.join("robots/planar2r.urdf")).unwrap();
    let text = std::fs::read_to_string(root.join("examples/planar2r.toml")).unwrap();
    let text = text.replace("[uncertainty.calibration]\nsamples = 200", "[uncertainty.calibration]\nsamples = 16");
    let text = text.replacen("samples = 200\n", "samples = 12\n", 1).replace("[task]\n", "[task]\nt_end = 0.3\n");
    assert!(text.contains("samples = 12") && text.contains("t_end = 0.3") && text.contains("samples = 16"));
    study(dir, "planar2r.toml", &text)
}

#[test]
fn the_planar2r_example_runs_locally_with_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let study = small_planar2r(dir.path());
    let out = dir.path().join("out");
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2"]));
    let stats = std::fs::read_to_string(out.join("stats.csv")).unwrap();
    // Three series, ten metrics, 61 steps.
    assert_eq!(stats.lines().count(), 1 + 3 * 10 * 61);
    for metric in ["e_q", "e_x", "q_1", "q_2", "track_q", "track_x", "dev_q", "dev_x", "tau", "tau_max"] {
        assert!(stats.contains(&format!("\nrandom_matrix,60,0.3,{metric},")), "{metric} at the last step");
    }
    let schedule = std::fs::read_to_string(out.join("schedule.csv")).unwrap();
    assert_eq!(schedule.lines().next(), Some(rmuq::report::SCHEDULE_HEADER_GRAVITY));
    assert_eq!(schedule.lines().count(), 1 + 61);
    // The arm is horizontal: gravity loads no joint, so its dispersion is 0.
    assert!(schedule.lines().skip(1).all(|l| l.split(',').nth(5) == Some("0")), "{schedule}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let series = summary["series"].as_array().unwrap();
    assert_eq!(series.len(), 3);
    assert!(series.iter().all(|s| s["final_e_q_mean"].is_number() && s["final_e_x_mean"].is_number()));
    assert!(series.iter().all(|s| s["final_e_phi_mean"].is_null()));
    assert_eq!(summary["study"]["mechanism"]["urdf"], "robots/planar2r.urdf");
    for fig in ["fig2-nominal", "fig3-schedule", "fig4-errors"] {
        assert_eq!(png_size(&out.join(format!("{fig}.png"))), (1200, 800), "{fig}");
    }
}

#[test]
fn a_urdf_study_through_a_server_gives_the_local_bytes() {
    let server = TestServer::start();
    let dir = tempfile::tempdir().unwrap();
    let study = small_planar2r(dir.path());
    let (remote, local) = (dir.path().join("remote"), dir.path().join("local"));
    let o = rmuq()
        .args(["--server", &server.address, "run", study.to_str().unwrap(), "--out", remote.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&o);
    ok(&run(&["run", "--local", study.to_str().unwrap(), "--out", local.to_str().unwrap(), "-q", "--no-figures"]));
    for file in ["stats.csv", "schedule.csv"] {
        let (a, b) = (std::fs::read(remote.join(file)).unwrap(), std::fs::read(local.join(file)).unwrap());
        assert!(a == b, "{file} differs between the server run and the local run");
    }
    assert!(remote.join("fig3-schedule.png").exists());
}

#[test]
fn a_missing_urdf_file_is_refused_by_field_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let study = study(dir.path(), "s.toml", "[mechanism]\nkind = \"urdf\"\nurdf = \"nowhere.urdf\"\n");
    let o = run(&["run", "--local", study.to_str().unwrap(), "--out", dir.path().join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("mechanism.urdf: cannot read"), "{}", stderr(&o));
    assert!(!dir.path().join("out").exists());
}
