//! A split study: whether a study runs split over the servers, and the
//! list of its parts, which the merge and the part workers index alike.
//!
//! On a database that several servers share, a study with more samples
//! than its `shard_samples` is split ([`rmuq::engine::parts`]): the nominal
//! part (the nominal sample and the calibration), then each uncertain
//! series in parts of `shard_samples` samples. The split depends on the
//! study alone, never on how many servers there are.
//!
//! A study run until precise learns its sample count as it runs, so it is
//! split stage by stage ([`rmuq::engine::precise_parts`]): the pilot's
//! parts first, then, after each check, the next stage's parts of the
//! series still short of their target. A part's index in that list
//! depends on the study alone, so any server that claims it knows what it
//! runs, and a holder taken over finds the stages already split and
//! reaches the same decisions.

use std::time::Duration;

use rmuq::Plan;
use rmuq::engine::{self, Part};
use rmuq::stats::Series;

use super::Shared;

/// How often the merge asks whether every part has stored its next window,
/// and a part's task looks for a shutdown.
pub(crate) const POLL: Duration = Duration::from_millis(100);

/// Whether a study claimed from the store runs split over the servers.
pub fn splits(shared: &Shared, plan: &Plan) -> bool {
    // A study run until precise is split stage by stage when its budget is.
    let samples = plan.precision.as_ref().map_or(plan.samples, |p| p.max_samples);
    shared.cluster.is_some() && shared.store.parts().is_some() && samples > plan.shard_samples
}

/// The parts of `plan`, each with its stage (0 for a study of a fixed
/// sample count): the list a part's index points into.
pub(crate) fn split_of(plan: &Plan) -> Vec<(usize, Part)> {
    match plan.precision {
        Some(_) => engine::precise_parts(plan, plan.shard_samples),
        None => engine::parts(plan, plan.shard_samples).into_iter().map(|p| (0, p)).collect(),
    }
}

/// Parts `indices` of `parts` as the store records them: each with whether
/// it waits for the nominal part's dispersions.
pub(crate) fn rows(parts: &[(usize, Part)], indices: &[u32]) -> Vec<(u32, bool)> {
    let needs = |p: &Part| matches!(p, Part::Samples { series: Series::RandomMatrix, .. });
    indices.iter().map(|&i| (i, needs(&parts[i as usize].1))).collect()
}
