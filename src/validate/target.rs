//! The `[precision]` table: a study's precision target, checked against
//! its model, mechanism, task and the server's bounds.

use std::ops::Range;

use super::Limits;
use super::checker::{Checker, names, quoted};
use crate::mechanism::{AnyMechanism, Mechanism};
use crate::plan::{Model, Task, bounds, defaults};
use crate::precision::Precision;
use crate::statistic::Statistic;
use crate::study::{Numbers, PrecisionSpec};

/// The precision target of a study of `samples` pilot samples, or `None`
/// with its refusals (or where the mechanism or the task was refused, whose
/// metrics and steps it is judged by).
pub(super) fn check_precision(
    ck: &mut Checker,
    spec: &PrecisionSpec,
    samples: u64,
    model: Model,
    kind: Option<&AnyMechanism>,
    task: Option<&Task>,
    limits: &Limits,
) -> Option<Precision> {
    let errors_before = ck.refusals();
    let series = model.uncertain_series().count() as u64;
    if series == 0 {
        ck.refuse("precision", "needs an uncertain series to add samples to; uncertainty.model is \"nominal\"");
    }
    let metrics = names(ck, "precision.metric", spec.metric.as_ref(), defaults::PRECISION_METRIC);
    if let Some(kind) = kind {
        let known = kind.metric_names();
        for (i, name) in metrics.iter().enumerate() {
            if !known.contains(name) {
                let field =
                    if metrics.len() > 1 { format!("precision.metric[{i}]") } else { "precision.metric".into() };
                let message =
                    format!("unknown metric {} of the {}; allowed: {}", quoted(name), kind.name(), known.join(", "));
                ck.refuse(field, message);
            }
        }
    }
    let mut statistics = Vec::new();
    for name in names(ck, "precision.statistic", spec.statistic.as_ref(), Statistic::Mean.name()) {
        let s = ck.choice("precision.statistic", Some(&name), Statistic::Mean, &Statistic::PRECISE, Statistic::name);
        if !statistics.contains(&s) {
            statistics.push(s);
        }
    }
    let absolute = match spec.absolute {
        Some(a) if ck.finite("precision.absolute", a) && !(a > 0.0) => {
            ck.refuse(
                "precision.absolute",
                format!("must be > 0, in the metric's unit (got {a}): no interval of a random quantity has zero width"),
            );
            None
        }
        Some(a) => Some(a),
        None if spec.relative.is_some() => {
            ck.refuse(
                "precision.absolute",
                "required with precision.relative, as its floor (> 0, in the metric's unit): where an estimate is \
                 near 0 (the errors at t = 0 are exactly 0 when the robot starts on its reference, and every std is \
                 0 there) a relative target alone asks for no error at all",
            );
            None
        }
        None => {
            ck.refuse(
                "precision.absolute",
                "required: the confidence-interval half-width to reach (> 0, in the metric's unit)",
            );
            None
        }
    };
    if let Some(r) = spec.relative
        && ck.finite("precision.relative", r)
        && !(r > 0.0)
    {
        ck.refuse("precision.relative", format!("must be > 0 (got {r})"));
    }
    let confidence = spec.confidence.unwrap_or(defaults::PRECISION_CONFIDENCE);
    if ck.finite("precision.confidence", confidence) && !(confidence > 0.0 && confidence < 1.0) {
        ck.refuse("precision.confidence", format!("must satisfy 0 < confidence < 1 (got {confidence})"));
    }
    let max_samples = spec.max_samples.unwrap_or(defaults::PRECISION_MAX_SAMPLES.max(samples).min(limits.max_samples));
    let max_samples = ck.count("precision.max_samples", max_samples, samples, limits.max_samples);
    let block = spec.block.unwrap_or(defaults::PRECISION_BLOCK.min(max_samples));
    if !(1..=max_samples).contains(&block) {
        ck.refuse(
            "precision.block",
            format!("must be between 1 and precision.max_samples = {max_samples} (got {block})"),
        );
    }
    let (t, steps) = task.map(|task| check_precision_t(ck, spec.t.as_ref(), task)).unzip();
    if let (Some(kind), Some(task)) = (kind, task) {
        let per_sample = kind.metric_names().len() as u64 * 8 * (task.steps as u64 + 1) * series;
        if per_sample > 0 && max_samples.saturating_mul(per_sample) > bounds::MAX_HELD_BYTES {
            let most = bounds::MAX_HELD_BYTES / per_sample;
            let message = format!(
                "holds every sample's metrics at every step until the sample count is known: {max_samples} \
                 samples need {} MiB, more than {} MiB; at most {most} for this task and model",
                max_samples.saturating_mul(per_sample) >> 20,
                bounds::MAX_HELD_BYTES >> 20
            );
            ck.refuse("precision.max_samples", message);
        }
    }
    if ck.refusals() > errors_before {
        return None;
    }
    let (t, steps) = (t??, steps??);
    Some(Precision {
        metrics,
        statistics,
        absolute: absolute?,
        relative: spec.relative,
        confidence,
        t,
        steps,
        block: block as usize,
        max_samples: max_samples as usize,
    })
}

/// A study run until precise is split stage by stage (each stage of the
/// check grid in shards of its own): the shards of a series that runs to
/// its budget must stay within the server's `max_shards`.
pub(super) fn check_precise_shards(
    ck: &mut Checker,
    precision: &Precision,
    samples: u64,
    shard_samples: u64,
    limits: &Limits,
) {
    let stages = precision.stages(samples as usize);
    let shards = |x: u64| stages.iter().map(|stage| (stage.len() as u64).div_ceil(x)).sum::<u64>();
    let found = shards(shard_samples);
    if found <= limits.max_shards {
        return;
    }
    let most = precision.max_samples as u64;
    let allowed = if shards(most) > limits.max_shards {
        format!(
            "even one shard per stage is {} shards: raise precision.block or lower precision.max_samples",
            stages.len()
        )
    } else {
        // The fewest samples per shard that fit: shards fall as shards grow.
        let (mut low, mut high) = (shard_samples + 1, most);
        while low < high {
            let mid = low + (high - low) / 2;
            if shards(mid) <= limits.max_shards { high = mid } else { low = mid + 1 }
        }
        format!("must be at least {low}")
    };
    ck.refuse(
        "shard_samples",
        format!(
            "splits the check stages of precision.max_samples = {most} samples into {found} shards, above this \
             server's {} (max_shards); {allowed}",
            limits.max_shards
        ),
    );
}

/// The time range of a precision target and its steps (`None`: refused).
fn check_precision_t(ck: &mut Checker, given: Option<&Numbers>, task: &Task) -> (Option<[f64; 2]>, Option<Range<u64>>) {
    const FIELD: &str = "precision.t";
    let end = task.steps as f64 * task.dt;
    let [from, to] = match given.map(Numbers::values) {
        None => [0.0, end],
        Some(&[t]) => [t, t],
        Some(&[from, to]) => [from, to],
        Some(other) => {
            ck.refuse(FIELD, format!("must be one time or a range [from, to], s (got {} values)", other.len()));
            return (None, None);
        }
    };
    if !(ck.finite(FIELD, from) && ck.finite(FIELD, to)) {
        return (None, None);
    }
    if !(0.0 <= from && from <= to && to <= end + 1e-9 * task.dt) {
        ck.refuse(FIELD, format!("must satisfy 0 <= from <= to <= {end} s, the task's last step (got [{from}, {to}])"));
        return (None, None);
    }
    // The steps whose times fall in the range, read as the steps' times are written.
    let first = (from / task.dt - 1e-9).ceil().max(0.0) as u64;
    let last = ((to / task.dt + 1e-9).floor() as u64).min(task.steps as u64);
    if first > last {
        let message = format!("[{from}, {to}] s holds no step of dt = {} s; widen it or give one step's time", task.dt);
        ck.refuse(FIELD, message);
        return (None, None);
    }
    (Some([from, to]), Some(first..last + 1))
}
