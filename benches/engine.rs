//! The engine benchmark: `cargo bench -p rmuq --bench engine [-- quick]`.
//!
//! Prints markdown tables (medians of several runs) for BENCHMARKS.md:
//! sample-steps per second per series on 1 and all threads, the paper's
//! `compare` study wall time at 1 and 2 threads, scaling in samples and in
//! threads, and peak resident memory at 10^5 and 10^6 samples (each in a
//! fresh child process, read from `/proc/self/status`). `quick` shrinks
//! every size so that CI can run it as a smoke test; `profile SERIES SAMPLES`
//! runs one series once on one thread, for `perf` or callgrind.

use std::process::Command;

use rmuq::{Plan, Study};

mod timing;
use timing::{load, median, median_wall, wall};

const PAPER: &str = include_str!("../examples/paper.toml");

/// A study of one series (`model`) with `samples` samples and `t_end` seconds.
fn study(model: &str, samples: u64, t_end: f64, extra: &str) -> Plan {
    let text =
        format!("samples = {samples}\nseed = 1\n[task]\nt_end = {t_end}\n[uncertainty]\nmodel = \"{model}\"\n{extra}");
    let study = Study::from_toml(&text).expect("benchmark study parses");
    rmuq::validate(&study, &Default::default()).expect("benchmark study is valid")
}

const CONSTANT_SIGMAS: &str = "[uncertainty.random_matrix]\nsigma_m = 0.1\nsigma_c = 0.4\nsigma_e = 0.1\n";
const CALIBRATED: &str =
    "[uncertainty.random_matrix]\nsigma_m = \"calibrated\"\nsigma_c = \"calibrated\"\nsigma_e = \"calibrated\"\n";

struct Sizes {
    runs: usize,
    samples: u64,
    scaling: Vec<u64>,
    memory: Vec<u64>,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--memory-child") {
        memory_child(args[i + 1].parse().expect("sample count"));
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "profile") {
        profile(
            args.get(i + 1).map_or("random_matrix", String::as_str),
            args.get(i + 2).map_or(Ok(100), |n| n.parse()),
        );
        return;
    }
    let quick = args.iter().any(|a| a == "quick");
    if args.iter().any(|a| a == "precision") {
        precision(if quick { 1 } else { 5 }, quick);
        return;
    }
    let sizes = if quick {
        Sizes { runs: 1, samples: 20, scaling: vec![10, 40], memory: vec![1_000] }
    } else {
        Sizes { runs: 5, samples: 500, scaling: vec![100, 1_000, 10_000, 100_000], memory: vec![100_000, 1_000_000] }
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("machine: {cores} cores; medians of {} runs after a warm-up; load {}\n", sizes.runs, load());
    series_rates(&sizes, cores);
    paper(&sizes, quick);
    scaling(&sizes, cores);
    memory(&sizes);
    println!("load at the end: {}", load());
}

/// The study of one series as [`series_rates`] runs it: (plan, evaluations per step).
fn series_study(name: &str, samples: u64) -> (Plan, u64) {
    match name {
        "nominal" => (study("nominal", 1, 6.0, ""), 1),
        "parametric" => (study("parametric", samples, 6.0, ""), samples),
        "random_matrix" => (study("random_matrix", samples, 6.0, CONSTANT_SIGMAS), samples),
        // One random-matrix sample: the run is the calibration pass (its draws per step).
        "calibration" => (
            study("random_matrix", 1, 6.0, &format!("{CALIBRATED}[uncertainty.calibration]\nsamples = {samples}\n")),
            samples,
        ),
        other => panic!("no series {other:?}: nominal, parametric, random_matrix or calibration"),
    }
}

/// One run of one series on one thread, for a profiler (`profile SERIES SAMPLES`).
fn profile(name: &str, samples: Result<u64, std::num::ParseIntError>) {
    let (plan, evaluations) = series_study(name, samples.expect("SAMPLES is a whole number"));
    let seconds = wall(&plan, 1);
    let work = evaluations as f64 * (plan.task.steps + 1) as f64;
    println!("{name}: {work} sample-steps in {seconds:.4} s on 1 thread");
}

/// Sample-steps per second of each series alone.
fn series_rates(sizes: &Sizes, cores: usize) {
    println!("| series | samples x steps | 1 thread (sample-steps/s) | {cores} threads (sample-steps/s) |");
    println!("|---|---|---|---|");
    for name in ["nominal", "parametric", "random_matrix", "calibration"] {
        let (plan, evaluations) = series_study(name, sizes.samples);
        let steps = (plan.task.steps + 1) as f64;
        let work = evaluations as f64 * steps;
        let one = work / median_wall(&plan, 1, sizes.runs);
        let all = work / median_wall(&plan, cores, sizes.runs);
        println!("| {name} | {evaluations} x {steps} | {one:.3e} | {all:.3e} |");
    }
    println!();
}

/// The paper's compare study at 1 and 2 threads.
fn paper(sizes: &Sizes, quick: bool) {
    let mut study = Study::from_toml(PAPER).expect("examples/paper.toml parses");
    if quick {
        study.samples = Some(10);
        study.uncertainty.calibration.samples = Some(10);
    }
    let plan = rmuq::validate(&study, &Default::default()).expect("examples/paper.toml is valid");
    println!("| paper compare study | 1 thread (s) | 2 threads (s) |");
    println!("|---|---|---|");
    let one = median_wall(&plan, 1, sizes.runs);
    let two = median_wall(&plan, 2, sizes.runs);
    println!("| samples {}, calibration {} | {one:.3} | {two:.3} |\n", plan.samples, plan.calibration.samples);
}

/// Random-matrix wall time against samples, and parallel efficiency.
fn scaling(sizes: &Sizes, cores: usize) {
    println!(
        "| random_matrix samples | steps | 1 thread (s) | per sample-step (ns) | {cores} threads (s) | parallel efficiency |"
    );
    println!("|---|---|---|---|---|---|");
    for &n in &sizes.scaling {
        // Keep each point near a second: fewer steps for the largest sizes.
        let t_end = (6.0 * 1_000.0 / n as f64).clamp(0.05, 6.0);
        let plan = study("random_matrix", n, t_end, CONSTANT_SIGMAS);
        let steps = plan.task.steps + 1;
        let runs = if n >= 100_000 { sizes.runs.min(3) } else { sizes.runs };
        let one = median_wall(&plan, 1, runs);
        let all = median_wall(&plan, cores, runs);
        let ns = one * 1e9 / (n as f64 * steps as f64);
        let efficiency = one / (all * cores as f64);
        println!("| {n} | {steps} | {one:.4} | {ns:.0} | {all:.4} | {:.0} % |", efficiency * 100.0);
    }
    println!();
}

/// Peak resident memory of a compare study, each size in a fresh process.
fn memory(sizes: &Sizes) {
    println!("| compare samples (10 steps) | peak resident (MiB) |");
    println!("|---|---|");
    let exe = std::env::current_exe().expect("own path");
    for &n in &sizes.memory {
        let out = Command::new(&exe).args(["--memory-child", &n.to_string()]).output().expect("child runs");
        let kib = String::from_utf8_lossy(&out.stdout).trim().parse::<f64>().unwrap_or(f64::NAN);
        println!("| {n} | {:.0} |", kib / 1024.0);
    }
    println!();
}

/// Runs a 10-step compare study of `samples` samples, prints VmHWM in KiB.
fn memory_child(samples: u64) {
    let plan = study("compare", samples, 0.05, "[uncertainty.calibration]\nsamples = 500\n");
    wall(&plan, 0);
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let hwm =
        status.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)).unwrap_or("nan");
    println!("{hwm}");
}

/// The paper's study of one uncertain series with a precision target on
/// e_x, against the fixed run of the samples it took: what the check points
/// (and the pilot's preview windows, which the CLI and the server ask for) cost.
fn precision(runs: usize, quick: bool) {
    use rmuq::engine::{Wants, run_precise};
    use std::sync::atomic::AtomicBool;
    use std::time::Instant;
    println!(
        "| paper study, e_x mean precise | samples used | checks | fixed run of those samples (s) | until precise, no previews (s) | as a server runs it: previews and influence (s) | overhead |"
    );
    println!("|---|---|---|---|---|---|---|");
    for model in ["parametric", "random_matrix"] {
        let mut text = PAPER.replace("model = \"compare\"", &format!("model = \"{model}\""));
        let target = 7e-6;
        text +=
            &format!("\n[precision]\nmetric = \"e_x\"\nabsolute = {target}\nrelative = 0.01\nmax_samples = 10000\n");
        if quick {
            text = text.replace("samples = 500", "samples = 20").replace("t_end = 6.0", "t_end = 0.5");
        }
        let plan = rmuq::validate(&Study::from_toml(&text).expect("parses"), &Default::default()).expect("valid");
        let timed = |wants: Wants| {
            let pool = rmuq::thread_pool(2);
            let started = Instant::now();
            let summary = run_precise(&plan, &pool, &AtomicBool::new(false), &Default::default(), wants, &mut |_| {})
                .expect("runs");
            (started.elapsed().as_secs_f64(), summary)
        };
        let (_, summary) = timed(Wants::default());
        let precision = summary.series[1].precision.clone().expect("reported");
        let mut fixed = plan.clone();
        fixed.samples = precision.samples as usize;
        fixed.precision = None;
        // The three arms alternate, so that a drift of the machine falls on all.
        let server = Wants { pilot: true, influence: true };
        let (mut fixed_runs, mut bare_runs, mut server_runs) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..runs {
            fixed_runs.push(wall(&fixed, 2));
            bare_runs.push(timed(Wants::default()).0);
            server_runs.push(timed(server).0);
        }
        let (fixed_s, bare, previews) = (median(fixed_runs), median(bare_runs), median(server_runs));
        println!(
            "| {model} ({}) | {} | {} | {fixed_s:.3} | {bare:.3} | {previews:.3} | {:+.1} % / {:+.1} % |",
            if precision.reached { "reached" } else { "budget" },
            precision.samples,
            precision.check,
            100.0 * (bare / fixed_s - 1.0),
            100.0 * (previews / fixed_s - 1.0)
        );
    }
    println!();
}
