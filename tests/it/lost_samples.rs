//! Samples lost in a run (loops that cannot close, robots driven out of
//! reach) and redraws: counted, never NaN, never a panic.

use rmuq::Series;
use rmuq::mechanism::PLANAR_METRICS as METRICS;
use rmuq::stats::Summary;

use super::engine::{Outcome, plan, run, run_traced};

/// n + lost is the sample count, lost never falls, and stats.csv carries no NaN.
fn assert_lost_accounting(out: &Outcome, series: Series, samples: u64) {
    let steps = out.series(series);
    let mut lost = 0;
    for s in &steps {
        assert_eq!(s.n + s.lost, samples);
        assert!(s.lost >= lost, "lost samples do not come back");
        lost = s.lost;
        assert_eq!(s.stats.is_none(), s.n == 0);
    }
    let csv = String::from_utf8(out.stats_csv()).expect("UTF-8");
    assert!(!csv.to_lowercase().contains("nan") && !csv.contains("inf"), "stats.csv has non-finite numbers");
    let summary = out.summary.series.iter().find(|s| s.series == series).expect("series");
    assert_eq!(summary.lost, lost);
    assert_eq!(summary.final_e_x_mean.is_none(), steps.last().expect("steps").n == 0);
}

#[test]
fn samples_that_cannot_close_are_lost_without_nan_or_panic() {
    // The slider origin drawn with a 0.5 m STD and no redraws: limb 1 often
    // cannot close, and such a sample is stopped at that step. About one
    // draw in six fails at the start and one in six at each later step, so
    // some of the 40 samples fail at once, some run, and the chance that any
    // is still running at step 100 is below 10^-6.
    let samples = 40;
    let text = format!(
        "samples = {samples}\nseed = 1\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"parametric\"\n\
         [uncertainty.parametric]\nmax_redraws = 0\n[uncertainty.parametric.std]\ngp = 0.5\n"
    );
    let out = run_traced(&plan(&text), 2, samples as usize);
    assert_lost_accounting(&out, Series::Parametric, samples);
    let steps = out.series(Series::Parametric);
    assert!(steps[0].lost > 0 && steps[0].n > 0, "some samples fail at once, some run: {:?}", steps[0].lost);
    assert_eq!(steps.last().expect("steps").n, 0, "sooner or later every sample fails");
    assert_eq!(out.summary.series[1].redraws, 0, "no redraws allowed");
    // A lost sample's trace ends, and the CSV rows keep n with empty fields.
    for j in 0..samples {
        let path = out.trace(Series::Parametric, j);
        let first_lost = path.iter().position(Option::is_none).expect("every sample is lost");
        assert!(path[first_lost..].iter().all(Option::is_none), "sample {j} comes back");
    }
    let csv = String::from_utf8(out.stats_csv()).expect("UTF-8");
    assert!(csv.lines().any(|l| l.starts_with("parametric,100,0.5,e_x,,,,,,,,0")), "{}", &csv[csv.len() - 300..]);
    // The statistics are those of the samples still running, in sample order.
    let paths: Vec<Vec<Option<Vec<f64>>>> = (0..samples).map(|j| out.trace(Series::Parametric, j)).collect();
    for (k, step) in steps.iter().enumerate() {
        for m in 0..METRICS.len() {
            let mut running: Vec<f64> = paths.iter().filter_map(|p| p[k].as_ref().map(|v| v[m])).collect();
            assert_eq!(running.len() as u64, step.n);
            assert_eq!(Summary::of(&mut running), step.stats.as_ref().map(|s| s.metrics[m]), "step {k} {}", METRICS[m]);
        }
    }
}

#[test]
fn truncated_redraws_are_counted() {
    let samples = 30;
    let text = format!(
        "samples = {samples}\nseed = 2\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"parametric\"\n\
         [uncertainty.parametric]\nmax_redraws = 1000\n[uncertainty.parametric.std]\ngp = 0.2\n"
    );
    let out = run(&plan(&text));
    assert_lost_accounting(&out, Series::Parametric, samples);
    let per_step: u64 = out.series(Series::Parametric).iter().map(|s| s.redraws).sum();
    assert!(per_step > 0, "redraws happen");
    assert_eq!(out.summary.series[1].redraws, per_step);
    assert_eq!(out.summary.series[1].lost, 0, "redraws keep every sample");
}

#[test]
fn random_matrix_samples_driven_out_of_reach_are_lost_without_nan_or_panic() {
    // sigma_M = 0.9 (p = 6.2 < n + 3: A⁻¹ has no variance) now and then
    // draws a nearly singular mass matrix; the kick sends the sample where
    // the nominal model cannot close a limb, and it is stopped there.
    let samples = 60;
    let text = format!(
        "samples = {samples}\nseed = 9\n[task]\nt_end = 0.5\n[uncertainty]\nmodel = \"random_matrix\"\n\
         [uncertainty.random_matrix]\nsigma_m = 0.9\nsigma_c = 0\nsigma_e = 0\n"
    );
    let out = run(&plan(&text));
    assert_lost_accounting(&out, Series::RandomMatrix, samples);
    let steps = out.series(Series::RandomMatrix);
    assert_eq!(steps[0].lost, 0, "every sample starts feasible");
    let last = steps.last().copied().expect("steps");
    assert!(last.lost > 0 && last.lost < samples, "some samples are lost, some survive: {}", last.lost);
    let mut levels: Vec<u64> = steps.iter().map(|s| s.lost).collect();
    levels.dedup();
    assert!(levels.len() > 3, "samples are lost one after another: {levels:?}");
}

#[test]
fn once_per_sample_redraws_are_counted() {
    // The first attempt of sample j's robot uses the same numbers whatever
    // max_redraws is: the samples lost at step 0 with no redraw allowed are
    // exactly those whose robot needs at least one redraw.
    let text = |max_redraws: u64| {
        format!(
            "samples = 30\nseed = 2\n[task]\nt_end = 0.2\n[uncertainty]\nmodel = \"parametric\"\n\
             [uncertainty.parametric]\nresample = \"once_per_sample\"\nmax_redraws = {max_redraws}\n\
             [uncertainty.parametric.std]\ngp = 0.2\n"
        )
    };
    let strict = run(&plan(&text(0)));
    let needing_redraws = strict.series(Series::Parametric)[0].lost;
    assert!(needing_redraws > 0, "the test needs samples whose first draw fails");
    let out = run(&plan(&text(1000)));
    let steps = out.series(Series::Parametric);
    assert_eq!(steps.last().copied().expect("steps").lost, 0, "redraws keep every sample");
    assert!(steps[0].redraws >= needing_redraws, "step 0 reports {} redraws", steps[0].redraws);
    assert!(steps[1..].iter().all(|s| s.redraws == 0), "a robot drawn once is not redrawn");
    assert_eq!(out.summary.series[1].redraws, steps[0].redraws);
}
