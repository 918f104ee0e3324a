//! A stored study as the API shows it (`rmuq.v1.StudyRecord`).
//!
//! The store keeps encoded blobs so it never depends on the message types;
//! this is where they are opened again, in one place for Get, List, Create,
//! Cancel and the watch snapshot alike.

use std::time::{SystemTime, UNIX_EPOCH};

use prost::Message;
use rmuq_proto::{STUDY_PREFIX, v1};
use tonic_types::pb::Status as RpcStatus;

use crate::store::{Nanos, StudyId, StudyRow};

/// The wall clock, as stored.
pub fn now() -> Nanos {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as Nanos)
}

/// `nanos` as a UTC time to the second (`2026-12-16T02:20:00Z`), for people.
pub fn utc(nanos: Nanos) -> String {
    utc_seconds(nanos.div_euclid(1_000_000_000))
}

/// [`utc`] of whole seconds since the Unix epoch, for times past the
/// nanosecond range of an `i64` (year 2262).
pub fn utc_seconds(secs: i64) -> String {
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Days to a civil date (H. Hinnant's algorithm, proleptic Gregorian).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rest / 3600, rest % 3600 / 60, rest % 60)
}

pub fn timestamp(nanos: Nanos) -> prost_types::Timestamp {
    prost_types::Timestamp { seconds: nanos.div_euclid(1_000_000_000), nanos: nanos.rem_euclid(1_000_000_000) as i32 }
}

/// `studies/{id}`.
pub fn name(id: StudyId) -> String {
    format!("{STUDY_PREFIX}{id}")
}

/// The id in `studies/{id}`, or `None` if `name` is not a study name.
pub fn parse_name(name: &str) -> Option<StudyId> {
    let id = name.strip_prefix(STUDY_PREFIX)?;
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    id.parse().ok().filter(|id| *id > 0)
}

/// The work of a study of `samples` samples and `total_steps` reported
/// steps, in sample-steps: what the per-owner work limit counts, what a
/// submission is told, and the unit of the server's measured rate.
pub fn work(samples: u64, total_steps: u64) -> u64 {
    samples.max(1).saturating_mul(total_steps)
}

/// The [`work`] of a stored study. A spec that does not decode counts its steps once.
pub fn sample_steps(row: &StudyRow) -> u64 {
    let samples = v1::Study::decode(row.spec.as_slice())
        .ok()
        .and_then(|spec| rmuq::Study::from(spec).samples)
        .unwrap_or(rmuq::plan::defaults::SAMPLES);
    work(samples, row.total_steps)
}

/// The API view of a stored study. Blobs that do not decode (they were
/// written by this server, so that means a damaged file) show as absent.
pub fn record(row: &StudyRow) -> v1::StudyRecord {
    let study = v1::Study::decode(row.spec.as_slice()).ok();
    v1::StudyRecord {
        name: name(row.id),
        owner: row.owner.clone(),
        state: row.state as i32,
        metrics: study.as_ref().map(metric_names).unwrap_or_default(),
        study,
        priority: row.priority,
        request_id: row.request_id.clone(),
        create_time: Some(timestamp(row.create_time)),
        start_time: row.start_time.map(timestamp),
        end_time: row.end_time.map(timestamp),
        steps_done: row.steps_done,
        total_steps: row.total_steps,
        attempts: row.attempts,
        error: row.error.as_deref().and_then(|e| RpcStatus::decode(e).ok()),
        summary: row.summary.as_deref().and_then(|s| v1::Summary::decode(s).ok()).map(without_influence),
        sample_steps: sample_steps(row),
        // Told by the calls that queue a study (crate::service), which know the server's rate.
        estimated_seconds: None,
    }
}

/// The names of the metrics that `study` reports, as validation resolves
/// its mechanism (empty for a study that no longer validates). Limits are
/// left out: they decide whether a study may run, not what it reports.
fn metric_names(study: &v1::Study) -> Vec<String> {
    let unlimited = rmuq::Limits::UNLIMITED;
    rmuq::validate(&rmuq::Study::from(study.clone()), &unlimited).map(|plan| plan.metrics).unwrap_or_default()
}

/// A summary without its samples' influence (16 bytes per sample and
/// series): a record is listed by the page, and only a client that gives
/// two designs' difference its interval reads them, from the summary its
/// watch ends with.
fn without_influence(mut summary: v1::Summary) -> v1::Summary {
    for series in &mut summary.series {
        series.influence = None;
    }
    summary
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_times_read_as_calendar_dates() {
        assert_eq!(utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc(951_782_400_000_000_000), "2000-02-29T00:00:00Z");
        assert_eq!(utc(1_797_379_200_000_000_000 + 3_723_000_000_000), "2026-12-16T01:02:03Z");
        assert_eq!(utc(-1_000_000_000), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn names_round_trip_and_junk_is_refused() {
        assert_eq!(parse_name(&name(42)), Some(42));
        for bad in ["", "studies/", "studies/0", "studies/-1", "studies/+1", "studies/1x", "jobs/1", "42"] {
            assert_eq!(parse_name(bad), None, "{bad}");
        }
    }

    #[test]
    fn timestamps_split_seconds_and_nanos() {
        let t = timestamp(1_700_000_000_123_456_789);
        assert_eq!((t.seconds, t.nanos), (1_700_000_000, 123_456_789));
    }
}
