//! A study split into parts (`rmuq::engine::parts`), run part by part and
//! merged, gives the windows of a whole run bit for bit: for every series
//! and model, for part sizes that do and do not divide the samples or the
//! engine's blocks, on one thread and on two, with traces; and a merge
//! refuses parts that are not one window of the study's parts.

use rmuq::engine::{MergeError, Part, PartError, PartWindow, merge, parts, run_part};
use rmuq::stats::SigmaStep;
use rmuq::{Limits, Plan, RunOptions, Series, Simd, Study, Window};

const PLANAR2R: &str = include_str!("../../examples/robots/planar2r.urdf");

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}\n{text}"))
}

/// The paper's study, shortened, with `uncertainty` as its uncertainty tables.
fn prrr3(samples: usize, uncertainty: &str) -> Plan {
    plan(&format!(
        "samples = {samples}\nseed = 7\nwindow_steps = 40\n[mechanism]\nkind = \"prrr3\"\n\
         [task]\nz0 = [0.3, 0.3, 0.0, 0.05]\nz_end = [0.4, 0.4, 0.0, 0.05]\nt_end = 0.5\ndt = 0.005\n\
         trajectory = \"quintic\"\nduration = 0.4\nkp = [15, 15, 15, 15]\nkd = [5, 5, 5, 5]\n{uncertainty}"
    ))
}

const CALIBRATED: &str = "[uncertainty]\nmodel = \"compare\"\n[uncertainty.random_matrix]\n\
    sigma_m = \"calibrated\"\nsigma_c = \"calibrated\"\nsigma_e = \"calibrated\"\n\
    [uncertainty.calibration]\nsamples = 23\nsigma_max = 0.9\n";

fn options(trace: usize) -> RunOptions {
    RunOptions { trace, simd: Simd::from_env(), fault: None }
}

fn whole(plan: &Plan, threads: usize, trace: usize) -> Vec<Window> {
    let mut windows = Vec::new();
    let pool = rmuq::thread_pool(threads);
    rmuq::run(plan, &pool, &Default::default(), &options(trace), &mut |w| windows.push(w)).expect("runs");
    windows
}

/// Every part of `plan` (parts of `shard` samples) run on its own, the
/// nominal part first so that the random-matrix parts have its dispersions.
fn run_parts(plan: &Plan, shard: usize, threads: usize, trace: usize) -> Vec<Vec<PartWindow>> {
    let pool = rmuq::thread_pool(threads);
    let mut sigmas: Vec<SigmaStep> = Vec::new();
    parts(plan, shard)
        .iter()
        .map(|part| {
            let mut windows = Vec::new();
            run_part(plan, part, &sigmas, &pool, &Default::default(), &options(trace), &mut |w| windows.push(w))
                .expect("runs");
            if *part == Part::Nominal && plan.model.runs_random_matrix() {
                sigmas = windows
                    .iter()
                    .flat_map(|w| &w.steps)
                    .map(|s| s.sigma.expect("the nominal part reports σ"))
                    .collect();
            }
            windows
        })
        .collect()
}

/// Window `i` of every part, in part order.
fn window_of(parts: &[Vec<PartWindow>], i: usize) -> Vec<PartWindow> {
    parts.iter().map(|p| p[i].clone()).collect()
}

fn merged(plan: &Plan, shard: usize, threads: usize, trace: usize) -> Vec<Window> {
    let parts = run_parts(plan, shard, threads, trace);
    let windows = parts[0].len();
    assert!(parts.iter().all(|p| p.len() == windows), "every part has the study's windows");
    (0..windows).map(|i| merge(plan, &window_of(&parts, i)).expect("the parts merge")).collect()
}

/// The bits of every number in `windows`, so that equality means identity
/// (a NaN equals itself, 0.0 differs from -0.0).
fn bits(windows: &[Window]) -> String {
    format!("{windows:?}")
}

fn assert_identical(plan: &Plan, shards: &[usize], trace: usize) {
    let expected = whole(plan, 1, trace);
    for &shard in shards {
        for threads in [1, 2] {
            let got = merged(plan, shard, threads, trace);
            assert_eq!(got.len(), expected.len(), "windows with parts of {shard} on {threads} threads");
            for (g, e) in got.iter().zip(&expected) {
                assert_eq!(
                    bits(std::slice::from_ref(g)),
                    bits(std::slice::from_ref(e)),
                    "parts of {shard} samples, {threads} threads"
                );
                let same = g.steps.iter().flat_map(|s| &s.series).zip(e.steps.iter().flat_map(|s| &s.series));
                for (a, b) in same {
                    let stats = |s: &rmuq::stats::SeriesStep| {
                        s.stats.as_ref().map(|x| {
                            x.metrics
                                .iter()
                                .map(|m| [m.mean, m.std, m.p05, m.p50, m.p95].map(f64::to_bits))
                                .collect::<Vec<_>>()
                        })
                    };
                    assert_eq!(stats(a), stats(b), "bits of every statistic");
                }
            }
        }
    }
}

#[test]
fn the_paper_study_in_parts_merges_to_the_whole_run_bit_for_bit() {
    let plan = prrr3(37, CALIBRATED);
    assert_identical(&plan, &[1, 5, 16, 36, 37, 1000], 3);
}

#[test]
fn parametric_robots_drawn_once_per_sample_keep_their_study_index() {
    let plan =
        prrr3(29, "[uncertainty]\nmodel = \"parametric\"\n[uncertainty.parametric]\nresample = \"once_per_sample\"\n");
    assert_identical(&plan, &[4, 7, 29], 2);
}

#[test]
fn constant_dispersions_and_a_lone_random_matrix_series_merge_too() {
    let plan = prrr3(
        21,
        "[uncertainty]\nmodel = \"random_matrix\"\n[uncertainty.random_matrix]\nsigma_m = 0.2\nsigma_c = 0.3\nsigma_e = 0.05\n",
    );
    assert_identical(&plan, &[3, 8, 21], 0);
}

#[test]
fn a_urdf_robot_with_gravity_merges_with_its_gravity_dispersion() {
    let plan = plan(&format!(
        "samples = 19\nseed = 3\nwindow_steps = 25\n[mechanism]\nkind = \"urdf\"\nurdf_text = '''{PLANAR2R}'''\n\
         [task]\nq0 = [0.0, 1.2]\nq_end = [0.6, 0.8]\nkp = [15, 15]\nkd = [5, 5]\nt_end = 0.3\nduration = 0.25\n\
         [uncertainty]\nmodel = \"compare\"\n[uncertainty.random_matrix]\nsigma_g = \"calibrated\"\n\
         [uncertainty.calibration]\nsamples = 11\n"
    ));
    assert!(whole(&plan, 1, 0)[0].steps[0].sigma.and_then(|s| s.sigma_g).is_some(), "σ_g runs");
    assert_identical(&plan, &[6, 19], 2);
}

#[test]
fn the_split_depends_on_the_study_alone() {
    let plan = prrr3(10, CALIBRATED);
    let split = parts(&plan, 4);
    let samples = |series| {
        split
            .iter()
            .filter_map(move |p| match p {
                Part::Samples { series: s, samples } if *s == series => Some(samples.clone()),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(split[0], Part::Nominal);
    assert_eq!(samples(Series::Parametric), vec![0..4, 4..8, 8..10]);
    assert_eq!(samples(Series::RandomMatrix), vec![0..4, 4..8, 8..10]);
    assert_eq!(split.len(), 7);
}

#[test]
fn a_merge_refuses_parts_that_are_not_the_studys() {
    let plan = prrr3(10, CALIBRATED);
    let all = run_parts(&plan, 4, 1, 0);
    let window = window_of(&all, 0);
    assert!(merge(&plan, &window).is_ok());

    let missing: Vec<PartWindow> = window
        .iter()
        .filter(|w| !matches!(&w.part, Part::Samples { samples, .. } if samples.start == 4))
        .cloned()
        .collect();
    assert!(
        matches!(merge(&plan, &missing), Err(MergeError::Samples { series: "parametric", .. })),
        "a gap in the samples"
    );

    let mut swapped = window.clone();
    swapped.swap(1, 2);
    assert!(matches!(merge(&plan, &swapped), Err(MergeError::Samples { .. })), "parts out of sample order");

    let mut doubled = window.clone();
    doubled.push(window[0].clone());
    assert!(matches!(merge(&plan, &doubled), Err(MergeError::Stray { part: Part::Nominal })), "a second nominal part");

    assert!(matches!(merge(&plan, &window[1..]), Err(MergeError::NoNominal { .. })), "no nominal part first");

    let mut later = window.clone();
    later[3] = all[3][1].clone();
    assert!(matches!(merge(&plan, &later), Err(MergeError::Steps { .. })), "a part's other window");
}

#[test]
fn a_random_matrix_part_without_every_dispersion_is_refused_before_it_runs() {
    let plan = prrr3(10, CALIBRATED);
    let part = Part::Samples { series: Series::RandomMatrix, samples: 0..4 };
    let pool = rmuq::thread_pool(1);
    let mut ran = false;
    let result = run_part(&plan, &part, &[], &pool, &Default::default(), &options(0), &mut |_| ran = true);
    let steps = plan.task.steps as u64 + 1;
    assert_eq!(result, Err(PartError::Dispersions { given: 0, steps }));
    assert!(!ran, "nothing ran");
}
