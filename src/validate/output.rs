//! What a study reports: the metrics it selects, and windows of statistics
//! small enough to store and send.

use super::Checker;
use super::checker::quoted;
use crate::mechanism::{AnyMechanism, Mechanism};
use crate::plan::{Model, bounds, window_bytes};

/// The metrics a study selects, in the mechanism's order (all of them by
/// default); each name must be one of the mechanism's, once.
pub(super) fn check_metrics(ck: &mut Checker, given: Option<&[String]>, kind: &AnyMechanism) -> Vec<String> {
    let all = kind.metric_names();
    let Some(given) = given else { return all };
    let allowed = || all.join(", ");
    if given.is_empty() || given.len() > all.len() {
        let message =
            format!("must name between 1 and {} metrics (got {}); allowed: {}", all.len(), given.len(), allowed());
        ck.refuse("metrics", message);
        return all;
    }
    for (i, name) in given.iter().enumerate() {
        if !all.contains(name) {
            ck.refuse(format!("metrics[{i}]"), format!("unknown metric {}; allowed: {}", quoted(name), allowed()));
        } else if given[..i].contains(name) {
            ck.refuse(format!("metrics[{i}]"), format!("names {} a second time", quoted(name)));
        }
    }
    all.into_iter().filter(|m| given.contains(m)).collect()
}

/// Windows of `window_steps` steps of `kind`, reporting `metrics`
/// metrics, small enough to store and send.
pub(super) fn check_window_bytes(
    ck: &mut Checker,
    model: Model,
    kind: &AnyMechanism,
    metrics: usize,
    window_steps: u64,
) {
    let gravity = kind.has_gravity();
    let bytes = window_bytes(model, metrics, gravity, window_steps);
    // One refusal per field: a count already out of its range says enough.
    if bytes > bounds::MAX_WINDOW_BYTES && !ck.errors.iter().any(|e| e.field == "window_steps") {
        let most = bounds::MAX_WINDOW_BYTES / window_bytes(model, metrics, gravity, 1);
        let message = format!(
            "makes windows of up to {bytes} bytes, more than {} (at most {most} steps for the {} model)",
            bounds::MAX_WINDOW_BYTES,
            model.name()
        );
        ck.refuse("window_steps", message);
    }
}
