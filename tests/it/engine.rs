//! The engine end to end (`rmuq::validate` then `rmuq::run`) on small
//! studies: the models agree where they must, the output is deterministic,
//! the paper's nominal response, windows and cancellation. The dispersions
//! of a run are tested in `dispersions.rs`, lost samples in `lost_samples.rs`,
//! with the helpers here.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector4;
use rmuq::mechanism::{Dynamics, Mechanism, PLANAR_METRICS as METRICS, Prrr3, TORQUE_METRICS};
use rmuq::report::{STATS_HEADER, write_schedule, write_stats, write_traces};
use rmuq::stats::{SeriesStep, SigmaStep, StepStats, TracePoint};
use rmuq::{Limits, Plan, RunError, RunOptions, RunSummary, Series, Study, Window};

pub(crate) fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}\n{text}"))
}

/// Index of `e_x` among the built-ins' metrics.
pub(crate) const E_X: usize = 0;

pub(crate) struct Outcome {
    pub(crate) summary: RunSummary,
    pub(crate) windows: Vec<Window>,
    /// The plan's metric names.
    pub(crate) metrics: Vec<String>,
}

impl Outcome {
    pub(crate) fn steps(&self) -> impl Iterator<Item = &StepStats> {
        self.windows.iter().flat_map(|w| &w.steps)
    }

    pub(crate) fn series(&self, series: Series) -> Vec<&SeriesStep> {
        self.steps().map(|s| s.series.iter().find(|x| x.series == series).expect("series runs")).collect()
    }

    pub(crate) fn sigmas(&self) -> Vec<SigmaStep> {
        self.steps().map(|s| s.sigma.expect("the random-matrix series runs")).collect()
    }

    /// Traced sample `j` of `series`, step by step.
    pub(crate) fn trace(&self, series: Series, j: u64) -> Vec<Option<Vec<f64>>> {
        let points: Vec<&TracePoint> =
            self.windows.iter().flat_map(|w| &w.traces).filter(|p| p.series == series && p.sample == j).collect();
        for (k, p) in points.iter().enumerate() {
            assert_eq!(p.step, k as u64, "trace points come in step order");
        }
        points.iter().map(|p| p.values.clone()).collect()
    }

    pub(crate) fn stats_csv(&self) -> Vec<u8> {
        let mut out = format!("{STATS_HEADER}\n").into_bytes();
        for w in &self.windows {
            write_stats(&mut out, &self.metrics, w).expect("writes to a Vec");
        }
        out
    }

    pub(crate) fn schedule_csv(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for w in &self.windows {
            write_schedule(&mut out, w).expect("writes to a Vec");
        }
        out
    }
}

pub(crate) fn run_traced(plan: &Plan, threads: usize, trace: usize) -> Outcome {
    let pool = rmuq::thread_pool(threads);
    let mut windows = Vec::new();
    let summary =
        rmuq::run(plan, &pool, &AtomicBool::new(false), &RunOptions { trace, ..Default::default() }, &mut |w| {
            windows.push(w)
        })
        .expect("not cancelled");
    Outcome { summary, windows, metrics: plan.metrics.clone() }
}

pub(crate) fn run(plan: &Plan) -> Outcome {
    run_traced(plan, 2, 0)
}

/// Every parameter of the 3-(P)RRR with a zero standard deviation.
pub(crate) fn zero_stds() -> String {
    let mut text = String::from("[uncertainty.parametric.std]\n");
    for def in Prrr3::new().table() {
        text += &format!("{} = 0\n", def.name);
    }
    text
}

pub(crate) fn bits(values: &[Option<Vec<f64>>]) -> Vec<Option<Vec<u64>>> {
    values.iter().map(|v| v.as_ref().map(|v| v.iter().map(|x| x.to_bits()).collect())).collect()
}

#[test]
fn zero_dispersion_zero_std_and_nominal_give_the_same_trajectory_bit_for_bit() {
    let task = "samples = 20\nseed = 3\n[task]\nt_end = 2.0\n";
    let nominal = run_traced(&plan(&format!("{task}[uncertainty]\nmodel = \"nominal\"\n")), 2, 1);
    let reference = bits(&nominal.trace(Series::Nominal, 0));
    assert_eq!(reference.len(), 401);
    assert!(reference.iter().all(Option::is_some), "the nominal sample runs to the end");
    for resample in ["every_step", "once_per_sample"] {
        let text = format!(
            "{task}[uncertainty]\nmodel = \"compare\"\n[uncertainty.parametric]\nresample = \"{resample}\"\n\
             [uncertainty.random_matrix]\nsigma_m = 0\nsigma_c = 0\nsigma_e = 0\n{}",
            zero_stds()
        );
        let compare = run_traced(&plan(&text), 2, 20);
        assert_eq!(bits(&compare.trace(Series::Nominal, 0)), reference, "nominal series of the compare study");
        for series in [Series::Parametric, Series::RandomMatrix] {
            for j in 0..20 {
                assert_eq!(bits(&compare.trace(series, j)), reference, "{resample}: {series:?} sample {j}");
            }
            // The statistics agree too: every sample sits on the nominal value.
            for (s, n) in compare.series(series).iter().zip(nominal.series(Series::Nominal)) {
                let (got, want) = (s.stats.as_ref().expect("running"), n.stats.as_ref().expect("running"));
                assert_eq!((s.n, s.lost, s.redraws), (20, 0, 0));
                for m in 0..METRICS.len() {
                    assert_eq!(got.metrics[m].min.to_bits(), want.metrics[m].mean.to_bits());
                    assert_eq!(got.metrics[m].max.to_bits(), want.metrics[m].mean.to_bits());
                    assert_eq!(got.metrics[m].p50.to_bits(), want.metrics[m].mean.to_bits());
                }
            }
        }
    }
}

#[test]
fn stats_are_byte_identical_on_one_two_and_three_threads() {
    // 130 samples make several of the engine's fixed-size blocks, so the
    // pools really split the work; windows of 37 steps do not divide 201.
    let text = "samples = 130\nseed = 5\nwindow_steps = 37\n[task]\nt_end = 1.0\n[uncertainty]\nmodel = \"compare\"\n\
                [uncertainty.calibration]\nsamples = 30\n";
    let plan = plan(text);
    let one = run_traced(&plan, 1, 3);
    assert!(one.summary.series.iter().all(|s| s.lost == 0));
    for threads in [2, 3] {
        let other = run_traced(&plan, threads, 3);
        assert!(one.stats_csv() == other.stats_csv(), "stats.csv differs on {threads} threads");
        assert!(one.schedule_csv() == other.schedule_csv(), "schedule.csv differs on {threads} threads");
        assert_eq!(one.windows, other.windows, "windows differ on {threads} threads");
        let mut traces = (Vec::new(), Vec::new());
        for w in &one.windows {
            write_traces(&mut traces.0, METRICS.len(), &w.traces).expect("writes to a Vec");
        }
        for w in &other.windows {
            write_traces(&mut traces.1, METRICS.len(), &w.traces).expect("writes to a Vec");
        }
        assert!(traces.0 == traces.1, "paths differ on {threads} threads");
        let (a, b) = (&one.summary, &other.summary);
        assert_eq!((&a.series, a.clamped, a.sample_steps), (&b.series, b.clamped, b.sample_steps));
    }
}

#[test]
fn window_size_never_changes_a_number() {
    let text = |w: u64| {
        format!(
            "samples = 70\nseed = 8\nwindow_steps = {w}\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"compare\"\n\
             [uncertainty.calibration]\nsamples = 20\n"
        )
    };
    let (a, b) = (run(&plan(&text(7))), run(&plan(&text(500))));
    assert_eq!(a.windows.len(), 15, "101 steps in windows of 7");
    assert_eq!(b.windows.len(), 1);
    assert!(a.stats_csv() == b.stats_csv());
    assert!(a.schedule_csv() == b.schedule_csv());
}

#[test]
fn the_first_samples_of_a_larger_study_follow_the_same_paths() {
    for resample in ["every_step", "once_per_sample"] {
        let text = |samples: u64| {
            format!(
                "samples = {samples}\nseed = 13\n[task]\nt_end = 1.5\n[uncertainty]\nmodel = \"compare\"\n\
                 [uncertainty.parametric]\nresample = \"{resample}\"\n[uncertainty.calibration]\nsamples = 25\n"
            )
        };
        let small = run_traced(&plan(&text(20)), 2, 20);
        let large = run_traced(&plan(&text(150)), 3, 20);
        for series in [Series::Parametric, Series::RandomMatrix] {
            for j in 0..20 {
                let path = bits(&small.trace(series, j));
                assert!(path.iter().all(Option::is_some), "{series:?} sample {j} runs to the end");
                assert_eq!(path, bits(&large.trace(series, j)), "{resample}: {series:?} sample {j}");
            }
        }
        // The calibration does not depend on the number of samples either.
        assert!(small.schedule_csv() == large.schedule_csv());
        // Another seed gives other paths.
        let reseeded = run_traced(&plan(&text(20).replace("seed = 13", "seed = 14")), 2, 2);
        assert_ne!(bits(&small.trace(Series::Parametric, 0)), bits(&reseeded.trace(Series::Parametric, 0)));
        assert_ne!(bits(&small.trace(Series::RandomMatrix, 0)), bits(&reseeded.trace(Series::RandomMatrix, 0)));
        // Different samples do differ: the paths are random.
        assert_ne!(bits(&small.trace(Series::Parametric, 0)), bits(&small.trace(Series::Parametric, 1)));
        assert_ne!(bits(&small.trace(Series::RandomMatrix, 0)), bits(&small.trace(Series::RandomMatrix, 1)));
    }
}

#[test]
fn a_series_does_not_depend_on_the_series_beside_it() {
    let head = "samples = 30\nseed = 17\n[task]\nt_end = 0.5\n[uncertainty.calibration]\nsamples = 20\n[uncertainty]\n";
    let compare = run_traced(&plan(&format!("{head}model = \"compare\"\n")), 2, 30);
    let alone = [
        (Series::Parametric, run_traced(&plan(&format!("{head}model = \"parametric\"\n")), 2, 30)),
        (Series::RandomMatrix, run_traced(&plan(&format!("{head}model = \"random_matrix\"\n")), 2, 30)),
    ];
    for (series, out) in &alone {
        assert_eq!(compare.series(*series), out.series(*series), "{series:?} statistics");
        for j in 0..30 {
            assert_eq!(bits(&compare.trace(*series, j)), bits(&out.trace(*series, j)), "{series:?} sample {j}");
        }
    }
    assert!(compare.schedule_csv() == alone[1].1.schedule_csv());
}

#[test]
fn the_papers_nominal_response() {
    let out = run(&plan(include_str!("../../examples/nominal.toml")));
    let nominal = out.series(Series::Nominal);
    let steps: Vec<&StepStats> = out.steps().collect();
    assert_eq!(steps.len(), 1201, "k = 0 ..= 1200");
    for (k, s) in steps.iter().enumerate() {
        assert_eq!(s.step, k as u64);
        assert_eq!(s.t, k as f64 * 0.005);
        assert!(s.sigma.is_none(), "no random-matrix series");
    }
    let e_x: Vec<f64> = nominal.iter().map(|s| s.stats.as_ref().expect("running").metrics[E_X].mean).collect();
    // |(0.3, 0.3) - (0.4, 0.4)| = 0.1 sqrt(2) = 0.1414...
    assert!((e_x[0] - 0.02f64.sqrt()).abs() < 1e-15, "e_x(0) = {}", e_x[0]);
    assert!((e_x[0] - 0.1414).abs() < 1e-4);
    assert!((steps[1200].t - 6.0).abs() < 1e-12);
    assert!(e_x[1200] < 1e-3, "e_x(6 s) = {}", e_x[1200]);
    // The quintic takes 3 s: half way the platform is near half way.
    assert!((e_x[300] - 0.5 * e_x[0]).abs() < 0.02, "e_x(1.5 s) = {}", e_x[300]);
    for s in &nominal {
        let st = s.stats.as_ref().expect("running");
        assert_eq!((s.n, s.lost, s.redraws), (1, 0, 0));
        assert_eq!(st.metrics[E_X].std, 0.0, "one sample");
        assert!(st.cond_mean >= 1.0 && st.cond_mean == st.cond_max);
        assert!(st.metrics.iter().all(|m| m.min == m.max && m.mean == m.min));
    }
    // summary.json's numbers are those of the windows.
    let summary = &out.summary.series[0];
    assert_eq!(summary.series, Series::Nominal);
    assert_eq!(summary.final_e_x_mean, Some(e_x[1200]));
    assert_eq!(summary.final_e_x_std, Some(0.0));
    let integral: f64 = e_x.windows(2).map(|w| 0.5 * 0.005 * (w[0] + w[1])).sum();
    let mean_integral = summary.e_x_mean_integral.expect("no sample lost");
    assert!((mean_integral - integral).abs() < 1e-12, "{mean_integral} vs {integral}");
    assert_eq!(summary.e_x_std_integral, Some(0.0), "one sample: no spread to integrate");
    assert_eq!(out.summary.steps, 1200);
    assert_eq!(out.summary.sample_steps, 1201);
}

#[test]
fn the_nominal_series_is_the_closed_loop_of_the_model() {
    // docs/model.md section 4, step by step: PD on the nominal E~ at the observed
    // state, M~ zdd = E~ tau - C~ zd, semi-implicit Euler, matrices of step k
    // held over the step.
    let plan = plan("[task]\nt_end = 6.0");
    let out = run_traced(&plan, 1, 1);
    let path = out.trace(Series::Nominal, 0);
    let p = Prrr3::new().params(&plan.nominal);
    let (z0, z_end) = (Vector4::from_column_slice(&plan.task.z0), Vector4::from_column_slice(&plan.task.z_end));
    let (kp, kd) = (Vector4::from_column_slice(&plan.task.kp), Vector4::from_column_slice(&plan.task.kd));
    let (mut z, mut zd) = (z0, Vector4::zeros());
    for (k, recorded) in path.iter().enumerate() {
        let v = recorded.as_ref().expect("the nominal sample runs to the end");
        let r = Prrr3::new().reduced(&p, &z, &zd).expect("closes");
        let (z_ref, zd_ref) = rmuq::control::reference(&plan.task, &z0, &z_end, k as f64 * plan.task.dt);
        let demand = kd.component_mul(&(zd_ref - zd)) + kp.component_mul(&(z_ref - z));
        let tau = r.e.try_inverse().expect("E~ is regular") * demand;
        // The platform's errors to the final pose, its pose, its errors to
        // the reference and to itself, and the commanded torques.
        let want = [
            (z[0] - 0.4).hypot(z[1] - 0.4),
            z[2].abs(),
            z[0],
            z[1],
            z[2],
            z[3],
            (z[0] - z_ref[0]).hypot(z[1] - z_ref[1]),
            (z[2] - z_ref[2]).abs(),
            0.0,
            0.0,
            tau.norm(),
            tau.amax(),
        ];
        assert_eq!(plan.metrics.len(), want.len());
        for m in 0..want.len() {
            let tolerance = 1e-12 * (1.0 + want[m].abs());
            assert!((v[m] - want[m]).abs() < tolerance, "step {k} {}: {} vs {}", plan.metrics[m], v[m], want[m]);
        }
        let zdd = r.m.cholesky().expect("M~ is SPD").solve(&(r.e * tau - r.c * zd));
        zd += zdd * plan.task.dt;
        z += zd * plan.task.dt;
    }
}

#[test]
fn the_arm_reaches_its_target_under_both_models() {
    let out = run(&plan(
        "samples = 20\nseed = 4\n[mechanism]\nkind = \"arm2r\"\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 20\n",
    ));
    for series in Series::ALL {
        let last = out.series(series).last().copied().expect("steps");
        assert_eq!(last.lost, 0, "{series:?}");
        let e_x = last.stats.as_ref().expect("running").metrics[E_X];
        assert!(e_x.max < 1e-2, "{series:?}: final e_x up to {}", e_x.max);
    }
}

#[test]
fn cancellation_stops_between_windows() {
    let plan = plan("samples = 10\n[uncertainty]\nmodel = \"parametric\"\n");
    let pool = rmuq::thread_pool(2);
    let mut windows = 0;
    let cancelled = AtomicBool::new(true);
    let result = rmuq::run(&plan, &pool, &cancelled, &RunOptions::default(), &mut |_| windows += 1);
    assert_eq!(result, Err(RunError::Cancelled(0)));
    assert_eq!(windows, 0, "nothing is computed once cancelled");
    // Cancelled while the first window is handed out: the run stops right after it.
    let cancel = AtomicBool::new(false);
    let mut seen = Vec::new();
    let result = rmuq::run(&plan, &pool, &cancel, &RunOptions::default(), &mut |w| {
        seen.push(w.end_step());
        cancel.store(true, Ordering::Relaxed);
    });
    assert_eq!(result, Err(RunError::Cancelled(50)));
    assert_eq!(seen, [50]);
}

#[test]
fn windows_cover_every_step_once_in_order() {
    let out = run(&plan("samples = 4\nwindow_steps = 64\n[task]\nt_end = 1.0\n[uncertainty]\nmodel = \"compare\"\n"));
    let mut next = 0;
    for w in &out.windows {
        assert_eq!(w.total_steps, 201);
        assert_eq!(w.first_step(), next);
        assert!(w.steps.len() <= 64);
        next = w.end_step();
        for s in &w.steps {
            let order: Vec<Series> = s.series.iter().map(|x| x.series).collect();
            assert_eq!(order, Series::ALL, "series in a fixed order");
        }
    }
    assert_eq!(next, 201);
    assert_eq!(out.windows.len(), 4);
    // One row per step, series and metric.
    let csv = String::from_utf8(out.stats_csv()).expect("UTF-8");
    assert_eq!(csv.lines().count(), 1 + 201 * 3 * (METRICS.len() + TORQUE_METRICS.len()));
    assert_eq!(out.schedule_csv().iter().filter(|b| **b == b'\n').count(), 201);
    // Sample evaluations: 1 nominal + 2 x 4 samples + 500 calibration draws, at every step.
    assert_eq!(out.summary.sample_steps, (1 + 2 * 4 + 500) * 201);
}

#[test]
fn long_windows_split_into_chunks_change_no_path() {
    // A window holds at most 64 MiB of sample values; beyond that the engine
    // advances it in shorter chunks. With the engine's present layout (7
    // values and a redraw count, 60 bytes per sample and step) 4000 samples
    // fit 279 steps: one window of 301 steps is advanced as 279 + 22. The
    // first samples must not notice.
    let text = |samples: u64| {
        format!(
            "samples = {samples}\nseed = 6\nwindow_steps = 1000\n[task]\nt_end = 1.5\n[uncertainty]\n\
             model = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.3\nsigma_e = 0.1\n"
        )
    };
    let large = run_traced(&plan(&text(4000)), 2, 3);
    assert_eq!(large.windows.len(), 1);
    assert_eq!(large.windows[0].steps.len(), 301);
    let small = run_traced(&plan(&text(3)), 2, 3);
    for j in 0..3 {
        assert_eq!(
            bits(&small.trace(Series::RandomMatrix, j)),
            bits(&large.trace(Series::RandomMatrix, j)),
            "sample {j}"
        );
    }
}

#[test]
fn the_summary_is_rebuilt_from_the_windows_alone() {
    let plan = plan(
        "samples = 12\nseed = 3\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"compare\"\n\
         [uncertainty.calibration]\nsamples = 10\nsigma_max = 0.05\n",
    );
    let out = run(&plan);
    let mut tally = rmuq::summary::Tally::new(&plan);
    for w in &out.windows {
        tally.add(w);
    }
    assert_eq!(tally.finish(out.summary.wall_seconds), out.summary);
    assert!(out.summary.clamped > 0);
    // summary.json holds what the issue lists.
    let json: serde_json::Value = serde_json::from_str(&rmuq::report::summary_json(&out.summary)).expect("JSON");
    for key in ["study", "seed", "series", "clamped", "wall_seconds", "sample_steps_per_second"] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(json["seed"], 3);
    assert_eq!(json["study"]["uncertainty"]["calibration"]["sigma_max"], 0.05);
    assert_eq!(json["study"]["task"]["dt"], 0.005, "defaults are filled in");
    let series = json["series"].as_array().expect("an array");
    assert_eq!(series.len(), 3);
    for s in series {
        for key in [
            "final_e_x_mean",
            "final_e_x_std",
            "final_e_phi_mean",
            "final_e_phi_std",
            "e_x_mean_integral",
            "e_x_std_integral",
            "lost",
            "redraws",
        ] {
            assert!(s.get(key).is_some(), "summary.json series lacks {key}");
        }
    }
    assert_eq!(series[2]["series"], "random_matrix");
}
