//! The `[uncertainty]` tables: the parametric model, the random-matrix
//! model and the calibration pass.

use super::Limits;
use super::checker::Checker;
use super::mechanism::apply_overrides;
use crate::mechanism::{AnyMechanism, Mechanism};
use crate::plan::{Calibration, Parametric, RandomMatrix, Resample, Schedule, bounds, defaults, groups};
use crate::study::{CalibrationSpec, Numbers, ParametricSpec, RandomMatrixSpec, Sigma};
use crate::wishart::Ensemble;

pub(super) fn check_parametric(ck: &mut Checker, spec: &ParametricSpec, kind: Option<&AnyMechanism>) -> Parametric {
    let resample = ck.choice(
        "uncertainty.parametric.resample",
        Resample::spelled(spec.resample.as_deref()),
        Resample::EveryStep,
        &Resample::ALL,
        Resample::name,
    );
    let max_redraws =
        ck.count("uncertainty.parametric.max_redraws", spec.max_redraws.unwrap_or(defaults::MAX_REDRAWS), 0, 1_000_000);
    // Parameter names belong to one mechanism: none to judge them by without it.
    let Some(kind) = kind else { return Parametric { resample, max_redraws, std: Vec::new() } };
    let mut std = kind.std_values();
    apply_overrides(ck, "uncertainty.parametric.std", kind, &spec.std, &mut std);
    for (def, range) in groups(kind) {
        let field = format!("uncertainty.parametric.std.{}", def.name);
        let values = &std[range];
        // A number given once is judged once, where it was taken (a refused one was not).
        let given = match spec.std.get(&def.name) {
            Some(Numbers::Scalar(x)) if x.is_finite() => Numbers::Scalar(*x),
            _ => Numbers::List(values.to_vec()),
        };
        ck.each(&field, &given, values, |s| (s < 0.0).then(|| format!("must be >= 0 {} (got {s})", def.unit)));
    }
    Parametric { resample, max_redraws, std }
}

pub(super) fn check_random_matrix(
    ck: &mut Checker,
    spec: &RandomMatrixSpec,
    kind: Option<&AnyMechanism>,
) -> RandomMatrix {
    let ensemble = ck.choice(
        "uncertainty.random_matrix.ensemble",
        spec.ensemble.as_deref(),
        Ensemble::Optimal,
        &Ensemble::ALL,
        Ensemble::name,
    );
    let resample = ck.choice(
        "uncertainty.random_matrix.resample",
        Resample::spelled(spec.resample.as_deref()),
        Resample::EveryStep,
        &Resample::ALL,
        Resample::name,
    );
    // The bound depends on the size n of the matrices.
    let limit = kind.map(|k| ensemble.sigma_limit(k.dof()));
    let mut schedule = |name: &str, given: &Option<Sigma>| {
        let field = format!("uncertainty.random_matrix.{name}");
        let in_range = |ck: &mut Checker, field: &str, s: f64| {
            if !ck.finite(field, s) {
                return;
            }
            match limit {
                Some(limit) if !(0.0..limit).contains(&s) => ck.refuse(
                    field,
                    format!("must satisfy 0 <= sigma < {limit:.4} for the {} ensemble (got {s})", ensemble.name()),
                ),
                None if !(s >= 0.0) => ck.refuse(field, format!("must be >= 0 (got {s})")),
                _ => {}
            }
        };
        match given.clone().unwrap_or(Sigma::Calibrated) {
            Sigma::Calibrated => Schedule::Calibrated,
            Sigma::Constant(s) => {
                in_range(ck, &field, s);
                Schedule::Constant(s)
            }
            Sigma::Table(rows) if rows.len() > bounds::MAX_TABLE_ROWS => {
                let message = format!("a table has at most {} rows (got {})", bounds::MAX_TABLE_ROWS, rows.len());
                ck.refuse(&field, message);
                Schedule::Constant(0.0)
            }
            Sigma::Table(rows) => {
                if rows.is_empty() {
                    ck.refuse(&field, "a table needs at least one [t, sigma] row");
                }
                for (i, [t, s]) in rows.iter().enumerate() {
                    let row = format!("{field}[{i}]");
                    if ck.finite(&row, *t) && i > 0 && !(*t > rows[i - 1][0]) {
                        ck.refuse(&row, format!("t must be strictly increasing (got {t} after {})", rows[i - 1][0]));
                    }
                    in_range(ck, &row, *s);
                }
                Schedule::Table(rows)
            }
        }
    };
    let sigma_m = schedule("sigma_m", &spec.sigma_m);
    let sigma_c = schedule("sigma_c", &spec.sigma_c);
    let sigma_e = schedule("sigma_e", &spec.sigma_e);
    let sigma_g = match kind {
        Some(kind) if !kind.has_gravity() => {
            // Without gravity a zero dispersion is the only one that means anything.
            if spec.sigma_g.as_ref().is_some_and(|s| *s != Sigma::Constant(0.0)) {
                let message = format!("the {} has no gravity term; only 0 is allowed", kind.name());
                ck.refuse("uncertainty.random_matrix.sigma_g", message);
            }
            None
        }
        // A refused mechanism may well have gravity: the schedule is judged alone.
        _ => Some(schedule("sigma_g", &spec.sigma_g)),
    };
    if resample == Resample::OncePerSample {
        let held = [("sigma_m", &sigma_m), ("sigma_c", &sigma_c), ("sigma_e", &sigma_e)];
        let held = held.into_iter().chain(sigma_g.as_ref().map(|g| ("sigma_g", g)));
        for (name, schedule) in held.filter(|(_, s)| !matches!(s, Schedule::Constant(_))) {
            ck.refuse(
                format!("uncertainty.random_matrix.{name}"),
                format!(
                    "must be a constant with resample = \"once_per_sample\": a germ held for the whole run has one \
                     dispersion (got {})",
                    match schedule {
                        Schedule::Table(_) => "a table",
                        _ => "\"calibrated\"",
                    }
                ),
            );
        }
    }
    RandomMatrix { ensemble, resample, sigma_m, sigma_c, sigma_e, sigma_g }
}

/// The calibration pass; `n` is the mechanism's coordinate count (`None`
/// for a refused mechanism, whose sigma bound is unknown).
pub(super) fn check_calibration(
    ck: &mut Checker,
    spec: &CalibrationSpec,
    rm: &RandomMatrix,
    n: Option<usize>,
    limits: &Limits,
) -> Calibration {
    let samples = ck.count(
        "uncertainty.calibration.samples",
        spec.samples.unwrap_or(defaults::CALIBRATION_SAMPLES),
        2,
        limits.max_samples,
    );
    let limit = n.map(|n| rm.ensemble.sigma_limit(n));
    let sigma_max = spec.sigma_max.unwrap_or(limit.map_or(defaults::SIGMA_MAX, |l| defaults::SIGMA_MAX.min(l)));
    if ck.finite("uncertainty.calibration.sigma_max", sigma_max) {
        match limit {
            Some(limit) if !(sigma_max > 0.0 && sigma_max < limit) => ck.refuse(
                "uncertainty.calibration.sigma_max",
                format!(
                    "must satisfy 0 < sigma_max < {limit:.4} for the {} ensemble (got {sigma_max})",
                    rm.ensemble.name()
                ),
            ),
            None if !(sigma_max > 0.0) => {
                ck.refuse("uncertainty.calibration.sigma_max", format!("must be > 0 (got {sigma_max})"))
            }
            _ => {}
        }
    }
    Calibration { samples: samples as usize, sigma_max }
}
