//! Run until precise: a series that stopped at `n` samples reports, bit for
//! bit, what a study of `n` samples reports; the decision is the same on
//! any number of threads; the pilot's windows are those of a study of the
//! pilot's samples; the budget stops a target out of reach and says so;
//! the run fed stage by stage with its parts' windows (as servers that
//! split it run them) is the run in one process; and the final intervals
//! hold the truth at least as often as promised.

use rmuq::engine::{Part, PartWindow, Stages, Update, Wants, precise_parts, run_part, run_precise};
use rmuq::precision::Influence;
use rmuq::precision::SeriesPrecision;
use rmuq::stats::{SeriesStep, StepStats};
use rmuq::{Limits, Plan, RunOptions, RunSummary, Series, Simd, Study, Window};

fn plan(text: &str) -> Plan {
    let study = Study::from_toml(text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    rmuq::validate(&study, &Limits::default()).unwrap_or_else(|e| panic!("valid: {e}\n{text}"))
}

/// The paper's study, shortened to `t_end`, with `rest` appended (the
/// uncertainty and precision tables).
fn prrr3(samples: usize, t_end: f64, rest: &str) -> String {
    format!(
        "samples = {samples}\nseed = 11\nwindow_steps = 7\n[mechanism]\nkind = \"prrr3\"\n\
         [task]\nz0 = [0.3, 0.3, 0.0, 0.05]\nz_end = [0.4, 0.4, 0.0, 0.05]\nt_end = {t_end}\ndt = 0.005\n\
         trajectory = \"quintic\"\nduration = 0.4\nkp = [15, 15, 15, 15]\nkd = [5, 5, 5, 5]\n{rest}"
    )
}

const COMPARE: &str = "[uncertainty]\nmodel = \"compare\"\n[uncertainty.random_matrix]\n\
    sigma_m = \"calibrated\"\nsigma_c = \"calibrated\"\nsigma_e = \"calibrated\"\n\
    [uncertainty.calibration]\nsamples = 23\n";

fn options(trace: usize) -> RunOptions {
    RunOptions { trace, simd: Simd::from_env(), fault: None }
}

struct Precise {
    pilot: Vec<Window>,
    checks: Vec<Vec<(Series, SeriesPrecision)>>,
    finals: Vec<Window>,
    summary: RunSummary,
}

fn precise(plan: &Plan, threads: usize, trace: usize) -> Precise {
    let pool = rmuq::thread_pool(threads);
    let (mut pilot, mut checks, mut finals) = (Vec::new(), Vec::new(), Vec::new());
    let summary = run_precise(
        plan,
        &pool,
        &Default::default(),
        &options(trace),
        Wants { pilot: true, influence: false },
        &mut |u| match u {
            Update::Pilot(w) => pilot.push(w),
            Update::Check(c) => checks.push(c),
            Update::Final(w) => finals.push(w),
            Update::Intervals(_) | Update::Influence(_) => {}
        },
    )
    .expect("runs");
    Precise { pilot, checks, finals, summary }
}

fn fixed(plan: &Plan, samples: usize, threads: usize, trace: usize) -> Vec<Window> {
    let mut plan = plan.clone();
    plan.samples = samples;
    plan.precision = None;
    let mut windows = Vec::new();
    let pool = rmuq::thread_pool(threads);
    rmuq::run(&plan, &pool, &Default::default(), &options(trace), &mut |w| windows.push(w)).expect("runs");
    windows
}

/// The steps of `windows` with only `series` (and the nominal series) kept.
fn of_series(windows: &[Window], series: Series) -> Vec<StepStats> {
    windows
        .iter()
        .flat_map(|w| &w.steps)
        .map(|s| StepStats {
            series: s.series.iter().filter(|x| x.series == series || x.series == Series::Nominal).cloned().collect(),
            ..s.clone()
        })
        .collect()
}

fn samples_of(summary: &RunSummary, series: Series) -> usize {
    summary.series.iter().find(|s| s.series == series).expect("the series runs").samples as usize
}

const TARGET: &str = "[precision]\nmetric = \"e_x\"\nstatistic = [\"mean\", \"p95\"]\nabsolute = 4e-5\n\
    relative = 0.05\nt = [0.05, 0.1]\nblock = 10\nmax_samples = 400\n";

#[test]
fn a_series_that_stopped_at_n_reports_what_a_study_of_n_samples_reports() {
    let plan = plan(&(prrr3(30, 0.1, COMPARE) + TARGET));
    let run = precise(&plan, 2, 3);
    let used: Vec<usize> = [Series::Parametric, Series::RandomMatrix].map(|s| samples_of(&run.summary, s)).to_vec();
    eprintln!("samples used {used:?}; checks {:#?}", run.checks.last());
    assert!(used.iter().all(|&n| n > 30), "both series took more than the pilot: {used:?}");
    for (series, n) in [Series::Parametric, Series::RandomMatrix].into_iter().zip(used) {
        let reference = fixed(&plan, n, 1, 3);
        assert_eq!(of_series(&run.finals, series), of_series(&reference, series), "{series:?} at {n}");
        let traces = |w: &[Window]| -> Vec<_> { w.iter().flat_map(|w| w.traces.iter().cloned()).collect() };
        let keep = |t: &Vec<rmuq::stats::TracePoint>| -> Vec<_> {
            t.iter().filter(|p| p.series == series || p.series == Series::Nominal).cloned().collect()
        };
        assert_eq!(keep(&traces(&run.finals)), keep(&traces(&reference)), "{series:?} traces");
    }
    let precision = run.summary.series[1].precision.as_ref().expect("reported");
    assert!(precision.reached && !precision.budget_stopped, "{precision:?}");
}

/// What a run until precise reports, influence included.
struct Reported {
    run: Precise,
    influence: Vec<(Series, Influence)>,
}

fn collect(updates: Vec<Update>, summary: RunSummary) -> Reported {
    let mut run = Precise { pilot: Vec::new(), checks: Vec::new(), finals: Vec::new(), summary };
    let mut influence = Vec::new();
    for u in updates {
        match u {
            Update::Pilot(w) => run.pilot.push(w),
            Update::Check(c) => run.checks.push(c),
            Update::Final(w) => run.finals.push(w),
            Update::Influence(i) => influence = i,
            Update::Intervals(_) => {}
        }
    }
    (run.summary.wall_seconds, run.summary.sample_steps_per_second) = (0.0, 0.0);
    Reported { run, influence }
}

/// The run of `plan` in one process, influence included.
fn in_process(plan: &Plan) -> Reported {
    let mut updates = Vec::new();
    let wants = Wants { pilot: true, influence: true };
    let summary =
        run_precise(plan, &rmuq::thread_pool(2), &Default::default(), &options(0), wants, &mut |u| updates.push(u))
            .expect("runs");
    collect(updates, summary)
}

/// The run of `plan` fed stage by stage with the windows of its parts
/// (shards of `shard` samples), each part run on its own as a server of a
/// shared database runs it: the nominal part first, whose dispersions the
/// random-matrix parts are given.
fn from_parts(plan: &Plan, shard: usize) -> Reported {
    let pool = rmuq::thread_pool(2);
    let parts = precise_parts(plan, shard);
    let mut stages = Stages::new(plan);
    let (mut updates, mut sigmas) = (Vec::new(), Vec::new());
    while let Some(stage) = stages.open() {
        let mut runs: Vec<Vec<PartWindow>> = Vec::new();
        for i in stage.part_indices(&parts) {
            let part = &parts[i as usize].1;
            let mut windows = Vec::new();
            run_part(plan, part, &sigmas, &pool, &Default::default(), &options(0), &mut |w| windows.push(w))
                .expect("the part runs");
            if *part == Part::Nominal {
                sigmas = windows.iter().flat_map(|w| &w.steps).filter_map(|s| s.sigma).collect();
            }
            runs.push(windows);
        }
        for w in 0..runs[0].len() {
            let windows: Vec<PartWindow> = runs.iter().map(|r| r[w].clone()).collect();
            if stage.index == 0 {
                updates.push(Update::Pilot(stages.pilot_parts(&windows).expect("the pilot's parts merge")));
            } else {
                stages.stage_parts(&windows).expect("the stage's parts merge");
            }
        }
        updates.push(Update::Check(stages.check(&pool)));
    }
    let tally = stages.finish(&pool, true, &mut |u| updates.push(u));
    collect(updates, tally.finish(0.0))
}

#[test]
fn a_run_fed_stage_by_stage_with_its_parts_is_the_run_in_one_process() {
    let plan = plan(&(prrr3(30, 0.1, COMPARE) + TARGET));
    let whole = in_process(&plan);
    let used: Vec<u64> = whole.run.summary.series[1..].iter().map(|s| s.samples).collect();
    assert!(used.iter().all(|&n| n > 30), "both series took more than the pilot: {used:?}");
    // Shards that divide neither the pilot nor the stages, and one shard per stage.
    for shard in [7, 400] {
        let split = from_parts(&plan, shard);
        assert_eq!(split.run.pilot, whole.run.pilot, "shard {shard}: the pilot's windows");
        assert_eq!(split.run.checks, whole.run.checks, "shard {shard}: every check");
        assert_eq!(split.run.finals, whole.run.finals, "shard {shard}: the final windows");
        assert_eq!(split.run.summary, whole.run.summary, "shard {shard}: the summary");
        assert_eq!(split.influence, whole.influence, "shard {shard}: the samples' influence");
    }
    assert_eq!(whole.influence.len(), 2, "both series lost no sample");
}

#[test]
fn a_stage_s_parts_out_of_order_or_of_a_stopped_series_are_refused() {
    let plan = plan(&(prrr3(30, 0.1, COMPARE) + TARGET));
    let pool = rmuq::thread_pool(1);
    let parts = precise_parts(&plan, 10);
    let mut stages = Stages::new(&plan);
    let stage = stages.open().expect("the pilot");
    let windows: Vec<PartWindow> = stage
        .part_indices(&parts)
        .into_iter()
        .map(|i| {
            let mut first = None;
            let mut sigmas = Vec::new();
            if let Part::Samples { series: Series::RandomMatrix, .. } = parts[i as usize].1 {
                run_part(&plan, &Part::Nominal, &[], &pool, &Default::default(), &options(0), &mut |w| {
                    sigmas.extend(w.steps.iter().filter_map(|s| s.sigma))
                })
                .unwrap();
            }
            run_part(&plan, &parts[i as usize].1, &sigmas, &pool, &Default::default(), &options(0), &mut |w| {
                first.get_or_insert(w);
            })
            .unwrap();
            first.unwrap()
        })
        .collect();
    let mut swapped = windows.clone();
    swapped.swap(1, 2);
    let refused = stages.pilot_parts(&swapped).expect_err("shards out of sample order");
    assert!(refused.to_string().contains("not 0..30 in order"), "{refused}");
    stages.pilot_parts(&windows).expect("in order, they merge");
    // A later stage's window must continue where the pilot's left off.
    let again = stages.stage_parts(&windows[1..]).expect_err("the pilot's shards again, as a later stage's");
    assert!(
        matches!(again, rmuq::engine::MergeError::Samples { .. } | rmuq::engine::MergeError::Steps { .. }),
        "{again}"
    );
}

#[test]
fn the_pilot_windows_are_those_of_a_study_of_the_pilot() {
    let plan = plan(&(prrr3(30, 0.1, COMPARE) + TARGET));
    let run = precise(&plan, 1, 0);
    let pilot: Vec<Vec<SeriesStep>> = run.pilot.iter().flat_map(|w| &w.steps).map(|s| s.series.clone()).collect();
    let reference: Vec<Vec<SeriesStep>> =
        fixed(&plan, 30, 2, 0).iter().flat_map(|w| &w.steps).map(|s| s.series.clone()).collect();
    assert_eq!(pilot, reference);
}

#[test]
fn the_decision_and_its_bytes_are_the_same_on_one_and_two_threads() {
    let plan = plan(&(prrr3(30, 0.1, COMPARE) + TARGET));
    let (one, two) = (precise(&plan, 1, 0), precise(&plan, 2, 0));
    assert_eq!(one.finals, two.finals);
    assert_eq!(one.checks, two.checks);
    let mut a = one.summary.clone();
    let mut b = two.summary.clone();
    (a.wall_seconds, b.wall_seconds, a.sample_steps_per_second, b.sample_steps_per_second) = (0.0, 0.0, 0.0, 0.0);
    assert_eq!(a, b);
}

#[test]
fn a_target_out_of_reach_runs_to_the_budget_and_says_so() {
    let target = "[precision]\nabsolute = 1e-12\nblock = 16\nmax_samples = 70\n";
    let plan = plan(&(prrr3(20, 0.05, "[uncertainty]\nmodel = \"parametric\"\n") + target));
    let run = precise(&plan, 2, 0);
    let p = run.summary.series[1].precision.as_ref().unwrap();
    assert!(p.budget_stopped && !p.reached, "{p:?}");
    assert_eq!(p.samples, 70);
    assert_eq!(run.summary.series[1].samples, 70);
    // 20, 36, 52, 70: four checks.
    assert_eq!((p.check, p.checks), (4, 4));
    assert_eq!(run.checks.len(), 4);
    assert_eq!(of_series(&run.finals, Series::Parametric), of_series(&fixed(&plan, 70, 1, 0), Series::Parametric));
}

/// The smallest count of covering runs out of `runs` that a promised
/// coverage `p` passes: with coverage exactly `p`, fewer happen with
/// probability at most 1 in 1000 (a binomial tail, computed from `runs`).
fn binomial_margin(runs: usize, p: f64) -> usize {
    rmuq::precision::order_ranks(runs, p, 0.002).expect("enough runs").0
}

/// The statistic's true value for the law of "step" `law` of [`draw`].
fn truth(law: u64, statistic: Statistic) -> f64 {
    let z95 = 1.6448536269514722;
    match (law, statistic) {
        // Exponential(1): skewed, kurtosis 9.
        (0, Statistic::Mean) | (0, Statistic::Std) => 1.0,
        (0, Statistic::P05) => -(0.95f64.ln()),
        (0, Statistic::P50) => 2f64.ln(),
        (0, Statistic::P95) => 20f64.ln(),
        // Uniform(0, 1): light tails.
        (1, Statistic::Mean) | (1, Statistic::P50) => 0.5,
        (1, Statistic::Std) => (1.0f64 / 12.0).sqrt(),
        (1, Statistic::P05) => 0.05,
        (1, Statistic::P95) => 0.95,
        // Normal(0, 1).
        (2, Statistic::Mean) | (2, Statistic::P50) => 0.0,
        (2, Statistic::Std) => 1.0,
        (2, Statistic::P05) => -z95,
        (2, Statistic::P95) => z95,
        _ => unreachable!("three laws"),
    }
}

/// Sample `j` of law `law` in run `seed`.
fn draw(seed: u64, law: u64, j: u64) -> f64 {
    let key = rmuq::rng::key(seed, rmuq::rng::Purpose::Parametric);
    let mut stream = rmuq::rng::stream(&key, j, law);
    match law {
        0 => -rmuq::normal::open_unit(&mut stream).ln(),
        1 => rmuq::normal::open_unit(&mut stream),
        _ => rmuq::normal::normal(&mut stream),
    }
}

use rmuq::Statistic;
use rmuq::precision::Precision;

#[test]
fn the_final_intervals_hold_known_truths_at_least_as_often_as_promised() {
    // Each statistic alone, so that each decides its own stopping time.
    const RUNS: usize = 200;
    let margin = binomial_margin(RUNS, 0.95);
    for (statistic, absolute) in [
        // Targets that the pilot of 50 misses and the budget of 4,000 far exceeds.
        (Statistic::Mean, 0.13),
        (Statistic::Std, 0.15),
        (Statistic::P05, 0.25),
        (Statistic::P50, 0.15),
        (Statistic::P95, 0.55),
    ] {
        let precision = Precision {
            metrics: vec!["x".into()],
            statistics: vec![statistic],
            absolute,
            relative: None,
            confidence: 0.95,
            t: [0.0, 2.0],
            steps: 0..3,
            block: 25,
            max_samples: 4000,
        };
        let grid = precision.grid(50);
        let level = precision.level(grid.len());
        let mut covered = [0usize; 3];
        let mut used = Vec::new();
        for seed in 0..RUNS as u64 {
            let values: Vec<Vec<f64>> = (0..3).map(|law| (0..4000).map(|j| draw(seed, law, j)).collect()).collect();
            let mut last = None;
            for &n in &grid {
                let checked =
                    rmuq::precision::check(&precision, level, (0..3).map(|law| (law as u64, vec![&values[law][..n]])));
                let reached = checked.reached;
                last = Some((n, checked));
                if reached {
                    break;
                }
            }
            let (n, checked) = last.expect("at least the pilot is checked");
            used.push(n);
            for a in &checked.assessed {
                let [lo, hi] = a.interval.expect("bounded at the stop");
                let truth = truth(a.step, statistic);
                covered[a.step as usize] += usize::from(lo <= truth && truth <= hi);
            }
        }
        used.sort();
        eprintln!(
            "{statistic:?}: covered {covered:?} of {RUNS} (at least {margin}); samples {:?}",
            [used[0], used[RUNS / 2], used[RUNS - 1]]
        );
        assert!(
            used[0] > 50 && used[RUNS - 1] < 4000,
            "{statistic:?}: the checks, not the pilot or the budget, stop the runs"
        );
        for (law, &c) in covered.iter().enumerate() {
            assert!(
                c >= margin,
                "{statistic:?} of law {law}: {c} of {RUNS} intervals hold the truth, fewer than {margin}"
            );
        }
    }
}

/// Every interval of `series` that a run until precise of `plan` ended with.
fn final_intervals(plan: &Plan, series: Series) -> (usize, Vec<rmuq::precision::Assessed>) {
    let pool = rmuq::thread_pool(1);
    let mut intervals = Vec::new();
    let summary = run_precise(plan, &pool, &Default::default(), &options(0), Wants::default(), &mut |u| {
        if let Update::Intervals(all) = u {
            intervals = all.into_iter().find(|(s, _)| *s == series).expect("the series runs").1;
        }
    })
    .expect("runs");
    (samples_of(&summary, series), intervals)
}

#[test]
fn a_study_run_until_precise_covers_a_long_reference_run_at_least_as_often_as_promised() {
    const RUNS: usize = 200;
    // The paper's task, shortened: the spread of e_x at 0.1 s is well developed.
    let toy = |seed: u64, samples: usize, precision: &str| {
        let rest = format!(
            "[uncertainty]\nmodel = \"parametric\"\n[precision]\nstatistic = [\"mean\", \"std\", \"p50\"]\n\
             t = 0.1\n{precision}"
        );
        plan(&prrr3(samples, 0.1, &rest).replace("seed = 11", &format!("seed = {seed}")))
    };
    // The truth: a run of 50,000 samples on a seed of its own, with its own 99.9 % intervals.
    let reference = toy(1 << 40, 50_000, "absolute = 1e-300\nconfidence = 0.999\nmax_samples = 50000\n");
    let (_, truth) = final_intervals(&reference, Series::Parametric);
    let std = truth[1].estimate.unwrap();
    // A target a few hundred samples reach.
    let target = format!("absolute = {}\nblock = 20\nmax_samples = 3000\n", 0.2 * std);
    let margin = binomial_margin(RUNS, 0.95);
    let mut covered = [0usize; 3];
    let mut smallest = [f64::INFINITY; 3];
    let mut used = Vec::new();
    for seed in 0..RUNS as u64 {
        let (n, intervals) = final_intervals(&toy(seed, 40, &target), Series::Parametric);
        used.push(n);
        for (i, (a, t)) in intervals.iter().zip(&truth).enumerate() {
            let [lo, hi] = a.interval.expect("bounded at the stop");
            let truth = t.estimate.unwrap();
            covered[i] += usize::from(lo <= truth && truth <= hi);
            smallest[i] = smallest[i].min(a.half_width().unwrap());
        }
    }
    used.sort();
    eprintln!(
        "covered {covered:?} of {RUNS} (at least {margin}); samples {:?}",
        [used[0], used[RUNS / 2], used[RUNS - 1]]
    );
    // The reference is exact enough to stand for the truth: its own error is
    // a small part of the narrowest interval it is held against.
    for (t, smallest) in truth.iter().zip(smallest) {
        assert!(t.half_width().unwrap() < 0.25 * smallest, "the reference's own interval {t:?} against {smallest}");
    }
    assert!(used[0] > 40 && used[RUNS - 1] < 3000, "the target takes more than the pilot, less than the budget");
    for (i, &c) in covered.iter().enumerate() {
        assert!(
            c >= margin,
            "{:?}: {c} of {RUNS} intervals hold the reference, fewer than {margin}",
            truth[i].statistic
        );
    }
}

/// The refused fields of a parametric study with `table` as its `[precision]`.
fn refused(table: &str) -> Vec<String> {
    let text = prrr3(20, 0.1, &format!("[uncertainty]\nmodel = \"parametric\"\n[precision]\n{table}\n"));
    let study = Study::from_toml(&text).unwrap_or_else(|e| panic!("parses: {e}\n{text}"));
    match rmuq::validate(&study, &Limits::default()) {
        Ok(_) => Vec::new(),
        Err(e) => e.0.iter().map(|f| format!("{}: {}", f.field, f.message)).collect(),
    }
}

#[test]
fn bad_precision_tables_are_refused_naming_the_field() {
    for (table, field, words) in [
        ("absolute = 0.0", "precision.absolute", "must be > 0"),
        ("absolute = -1e-5", "precision.absolute", "must be > 0"),
        ("relative = 0.01", "precision.absolute", "required with precision.relative"),
        ("statistic = \"std\"", "precision.absolute", "required"),
        (
            "metric = \"e_y\"\nabsolute = 1e-5",
            "precision.metric",
            "unknown metric \"e_y\" of the prrr3; allowed: e_x, e_phi",
        ),
        ("metric = [\"e_x\", \"nope\"]\nabsolute = 1e-5", "precision.metric[1]", "unknown metric"),
        ("statistic = \"p99\"\nabsolute = 1e-5", "precision.statistic", "allowed: mean, std, p05, p50, p95"),
        ("absolute = 1e-5\nrelative = 0.0", "precision.relative", "must be > 0"),
        ("absolute = 1e-5\nconfidence = 1.0", "precision.confidence", "0 < confidence < 1"),
        (
            "absolute = 1e-5\nblock = 500\nmax_samples = 100",
            "precision.block",
            "between 1 and precision.max_samples = 100",
        ),
        ("absolute = 1e-5\nblock = 0", "precision.block", "between 1"),
        ("absolute = 1e-5\nmax_samples = 10", "precision.max_samples", "between 20"),
        ("absolute = 1e-5\nt = [0.05, 0.5]", "precision.t", "<= 0.1 s"),
        ("absolute = 1e-5\nt = [0.051, 0.054]", "precision.t", "holds no step"),
        ("absolute = 1e-5\nt = [0.1, 0.2, 0.3]", "precision.t", "one time or a range"),
    ] {
        let found = refused(table);
        assert!(
            found.iter().any(|f| f.starts_with(&format!("{field}: ")) && f.contains(words)),
            "{table:?}: expected {field} ({words}), got {found:?}"
        );
    }
    let nominal = prrr3(20, 0.1, "[precision]\nabsolute = 1e-5\n");
    let e = rmuq::validate(&Study::from_toml(&nominal).unwrap(), &Limits::default()).unwrap_err();
    assert_eq!(e.0[0].field, "precision", "{e}");
    // Every sample's metrics at every step are kept until the count is known: bounded.
    let long =
        prrr3(20, 6.0, "[uncertainty]\nmodel = \"compare\"\n[precision]\nabsolute = 1e-5\nmax_samples = 100000\n");
    let e = rmuq::validate(&Study::from_toml(&long).unwrap(), &Limits::default()).unwrap_err();
    let bound = e.0.iter().find(|f| f.field == "precision.max_samples").unwrap_or_else(|| panic!("{e}"));
    // Twelve metrics of eight bytes, 1,201 steps, two series.
    let most = (4u64 << 30) / (12 * 8 * 1201 * 2);
    assert!(bound.message.contains(&format!("more than 4096 MiB; at most {most} for this task")), "{}", bound.message);
    // A target out of reach is not refused.
    assert_eq!(refused("absolute = 1e-300\nmax_samples = 30"), Vec::<String>::new());
}

#[test]
fn a_precision_table_round_trips_through_the_plans_own_study() {
    let text = prrr3(20, 0.1, &format!("{COMPARE}{TARGET}"));
    let plan = plan(&text);
    let again = rmuq::validate(&plan.study(), &Limits::default()).unwrap();
    assert_eq!(again, plan);
    let p = plan.precision.as_ref().unwrap();
    assert_eq!((p.steps.start, p.steps.end), (10, 21), "t = [0.05, 0.1] holds steps 10 to 20");
    assert_eq!(p.grid(30), [30, 50, 80, 120, 180, 270, 400], "{:?}", p.grid(30));
}

#[test]
fn designs_run_until_precise_stop_on_their_own_and_their_difference_has_an_interval() {
    use rmuq::design::{Design, prepare};
    let base = Study::from_toml(&prrr3(
        30,
        0.1,
        "[uncertainty]\nmodel = \"parametric\"\n[precision]\nstatistic = [\"mean\", \"std\"]\nabsolute = 1e-7\n\
         block = 10\nmax_samples = 2000\n",
    ))
    .unwrap();
    let designs =
        [Design::new([("task.kp", serde_json::json!(15))]), Design::new([("task.kp", serde_json::json!(15.5))])];
    let plans = prepare(&base, &designs, &Limits::default()).unwrap();
    let pool = rmuq::thread_pool(2);
    let outcomes = rmuq::evaluate(&plans, &pool, &Default::default(), false).unwrap();
    let [a, b] = [&outcomes[0], &outcomes[1]].map(|o| o.as_ref().unwrap());
    let n = |e: &rmuq::Evaluation| samples_of(&e.summary, Series::Parametric) as u64;
    assert!(n(a) > 30 && n(b) > 30, "{} {}", n(a), n(b));
    let d = a.difference(b, Series::Parametric, 1.0, 0.95).expect("both ran until precise");
    let objective = |e: &rmuq::Evaluation| rmuq::design::objective(Some(&e.summary), Series::Parametric, 1.0);
    assert_eq!(d.estimate, objective(a) - objective(b));
    assert_eq!(d.common_samples, n(a).min(n(b)));
    assert!(d.half_width > 0.0 && d.half_width.is_finite());
    let same = a.difference(a, Series::Parametric, 1.0, 0.95).unwrap();
    assert_eq!((same.estimate, same.half_width), (0.0, 0.0));
    // The shared samples make it narrow: the same shares out of step lose that.
    let mut loose = b.clone();
    for (_, i) in &mut loose.influence {
        i.mean.reverse();
        i.std.reverse();
    }
    let apart = a.difference(&loose, Series::Parametric, 1.0, 0.95).unwrap();
    eprintln!("difference {d:?}; out of step {apart:?}");
    assert!(d.half_width < apart.half_width / 3.0, "{d:?} against {apart:?}");
}

#[test]
fn a_shard_size_that_splits_the_stages_past_max_shards_is_refused_naming_the_least_that_fits() {
    // Stages of 30, 20, 30, 40, 60, 90 and 130 samples (checks at 30, 50,
    // 80, 120, 180, 270, 400): in shards of 23, 2+1+2+2+3+4+6 = 20 per
    // series; in shards of 22, 21.
    let text = |shard: usize| format!("shard_samples = {shard}\n{}", prrr3(30, 0.1, COMPARE) + TARGET);
    let limits = Limits { max_shards: 20, ..Limits::default() };
    let study = |shard| Study::from_toml(&text(shard)).unwrap();
    let refused = rmuq::validate(&study(22), &limits).expect_err("21 shards per series").to_string();
    assert!(refused.contains("shard_samples"), "{refused}");
    assert!(refused.contains("into 21 shards") && refused.contains("must be at least 23"), "{refused}");
    rmuq::validate(&study(23), &limits).expect("20 shards per series fit");
    let few = Limits { max_shards: 6, ..Limits::default() };
    let refused = rmuq::validate(&study(400), &few).expect_err("7 stages").to_string();
    assert!(refused.contains("even one shard per stage is 7 shards"), "{refused}");
}
