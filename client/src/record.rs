//! A study as the server holds it, in the client's terms.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use rmuq::{RunSummary, Study};
use rmuq_proto::{STUDY_PREFIX, v1};

use crate::error::{Error, Result};

/// The lifecycle of a study (AIP-216).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum State {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
    #[value(skip)]
    Unspecified,
}

impl State {
    pub fn from_pb(value: i32) -> State {
        match v1::State::try_from(value) {
            Ok(v1::State::Queued) => State::Queued,
            Ok(v1::State::Running) => State::Running,
            Ok(v1::State::Succeeded) => State::Succeeded,
            Ok(v1::State::Failed) => State::Failed,
            Ok(v1::State::Cancelled) => State::Cancelled,
            _ => State::Unspecified,
        }
    }

    pub fn to_pb(self) -> v1::State {
        match self {
            State::Queued => v1::State::Queued,
            State::Running => v1::State::Running,
            State::Succeeded => v1::State::Succeeded,
            State::Failed => v1::State::Failed,
            State::Cancelled => v1::State::Cancelled,
            State::Unspecified => v1::State::Unspecified,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            State::Queued => "queued",
            State::Running => "running",
            State::Succeeded => "succeeded",
            State::Failed => "failed",
            State::Cancelled => "cancelled",
            State::Unspecified => "unspecified",
        }
    }

    pub fn is_final(self) -> bool {
        matches!(self, State::Succeeded | State::Failed | State::Cancelled)
    }
}

/// One study on the server.
#[derive(Clone, Debug)]
pub struct StudyInfo {
    /// The id (the resource name without `studies/`).
    pub id: String,
    pub owner: String,
    pub state: State,
    /// The study exactly as submitted.
    pub study: Study,
    pub priority: i32,
    pub create_time: Option<SystemTime>,
    pub start_time: Option<SystemTime>,
    pub end_time: Option<SystemTime>,
    pub steps_done: u64,
    pub total_steps: u64,
    pub attempts: u32,
    /// Why it failed or was cancelled.
    pub error: Option<String>,
    pub summary: Option<RunSummary>,
    /// Its work: samples × reported steps, what the server's per-owner limit counts.
    pub sample_steps: u64,
    /// How long its run is expected to take, s, at the server's measured
    /// rate; told only when it is queued, once the server has measured one.
    pub estimated_seconds: Option<f64>,
}

impl StudyInfo {
    pub fn from_pb(r: v1::StudyRecord) -> Result<StudyInfo> {
        let summary = r
            .summary
            .map(RunSummary::try_from)
            .transpose()
            .map_err(|e| Error::Failure(format!("the server sent a malformed summary: {e}")))?;
        Ok(StudyInfo {
            id: r.name.strip_prefix(STUDY_PREFIX).unwrap_or(&r.name).to_string(),
            owner: r.owner,
            state: State::from_pb(r.state),
            study: r.study.map(Study::from).unwrap_or_default(),
            priority: r.priority,
            create_time: r.create_time.map(time).transpose()?,
            start_time: r.start_time.map(time).transpose()?,
            end_time: r.end_time.map(time).transpose()?,
            steps_done: r.steps_done,
            total_steps: r.total_steps,
            attempts: r.attempts,
            error: r.error.map(|e| e.message),
            summary,
            sample_steps: r.sample_steps,
            estimated_seconds: r.estimated_seconds.filter(|s| s.is_finite() && *s >= 0.0),
        })
    }
}

/// The work of a study as a submission tells it: `"123 sample-steps, about
/// 2.5 s at the server's measured rate"`; for a study run until precise a
/// range, from its pilot to its budget (which check stops it is not known
/// before it runs): `"123 sample-steps for the pilot to 12300 at the
/// budget, about 2.5 s to 4 min 10 s at the server's measured rate"`.
pub fn work(info: &StudyInfo) -> String {
    let Some((pilot, budget)) = precise_work(info) else {
        let time = match info.estimated_seconds {
            Some(seconds) => format!("about {} at the server's measured rate", duration(seconds)),
            None => NO_ESTIMATE.into(),
        };
        return format!("{} sample-steps, {time}", info.sample_steps);
    };
    // The server's rate, in sample-steps per second, from its estimate of the work it counted.
    let rate = info.estimated_seconds.filter(|s| *s > 0.0).map(|s| info.sample_steps as f64 / s);
    let time = match rate {
        Some(rate) => format!(
            "about {} to {} at the server's measured rate",
            duration(pilot as f64 / rate),
            duration(budget as f64 / rate)
        ),
        None => NO_ESTIMATE.into(),
    };
    format!("{pilot} sample-steps for the pilot to {budget} at the budget, {time}")
}

const NO_ESTIMATE: &str = "no run time estimate yet (the server has measured no run)";

/// The work of a study run until precise, in the server's unit (samples ×
/// reported steps), at its pilot and at its budget; `None` for a plain study.
fn precise_work(info: &StudyInfo) -> Option<(u64, u64)> {
    let plan = rmuq::validate(&info.study, &rmuq::Limits::UNLIMITED).ok()?;
    let precision = plan.precision.as_ref()?;
    let work = |samples: usize| rmuq_server::record::work(samples as u64, plan.total_steps());
    Some((work(plan.samples), work(precision.max_samples)))
}

/// `seconds` for people: `0.42 s`, `12 s`, `3 min 20 s`, `2 h 05 min`.
pub fn duration(seconds: f64) -> String {
    match seconds {
        s if s < 10.0 => format!("{s:.2} s"),
        s if s < 60.0 => format!("{s:.0} s"),
        s if s < 3_600.0 => format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64),
        s => format!("{} h {:02} min", (s / 3_600.0) as u64, (s % 3_600.0 / 60.0) as u64),
    }
}

/// A server's timestamp; one this system cannot represent is a malformed
/// record, never a panic.
fn time(t: prost_types::Timestamp) -> Result<SystemTime> {
    // google.protobuf.Timestamp's own range: 0001-01-01 to 9999-12-31.
    const VALID: std::ops::RangeInclusive<i64> = -62_135_596_800..=253_402_300_799;
    if !VALID.contains(&t.seconds) {
        return Err(Error::Failure(format!("the server sent an impossible time ({} s from 1970)", t.seconds)));
    }
    let offset = Duration::new(t.seconds.unsigned_abs(), t.nanos.clamp(0, 999_999_999) as u32);
    let time = if t.seconds >= 0 { UNIX_EPOCH.checked_add(offset) } else { UNIX_EPOCH.checked_sub(offset) };
    time.ok_or_else(|| Error::Failure(format!("the server sent an impossible time ({} s from 1970)", t.seconds)))
}

/// `2026-12-13T03:40:30Z`: a time in UTC, to the second.
pub fn format_time(t: SystemTime) -> String {
    rmuq_server::record::utc_seconds(t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_timestamp_is_a_malformed_record_not_a_panic() {
        let record = |seconds| v1::StudyRecord {
            name: "studies/1".into(),
            create_time: Some(prost_types::Timestamp { seconds, nanos: 0 }),
            ..Default::default()
        };
        for seconds in [i64::MAX, i64::MIN] {
            let refused = StudyInfo::from_pb(record(seconds)).unwrap_err();
            assert!(refused.to_string().contains("impossible time"), "{refused}");
        }
        let info = StudyInfo::from_pb(record(1_797_133_230)).unwrap();
        assert_eq!(format_time(info.create_time.unwrap()), "2026-12-13T03:40:30Z");
    }

    #[test]
    fn durations_read_in_the_unit_that_suits_them() {
        let cases = [(0.423, "0.42 s"), (12.4, "12 s"), (200.0, "3 min 20 s"), (7_500.0, "2 h 05 min")];
        for (seconds, text) in cases {
            assert_eq!(duration(seconds), text);
        }
        let record = v1::StudyRecord { name: "studies/3".into(), sample_steps: 123, ..Default::default() };
        let mut info = StudyInfo::from_pb(record).unwrap();
        assert!(work(&info).starts_with("123 sample-steps, no run time estimate yet"), "{}", work(&info));
        info.estimated_seconds = Some(2.5);
        assert_eq!(work(&info), "123 sample-steps, about 2.50 s at the server's measured rate");
    }

    #[test]
    fn the_work_of_a_run_until_precise_is_a_range_from_its_pilot_to_its_budget() {
        let text = "samples = 20\n[task]\nt_end = 0.05\ndt = 0.005\n[uncertainty]\nmodel = \"parametric\"\n\
                    [precision]\nabsolute = 1e-5\nmax_samples = 200\n";
        let study = Study::from_toml(text).unwrap();
        let record = v1::StudyRecord { name: "studies/4".into(), sample_steps: 20 * 11, ..Default::default() };
        let mut info = StudyInfo { study, ..StudyInfo::from_pb(record).unwrap() };
        assert!(
            work(&info).starts_with("220 sample-steps for the pilot to 2200 at the budget, no run time"),
            "{}",
            work(&info)
        );
        // A server that runs 100 sample-steps a second.
        info.estimated_seconds = Some(2.2);
        assert_eq!(
            work(&info),
            "220 sample-steps for the pilot to 2200 at the budget, about 2.20 s to 22 s at the server's measured rate"
        );
    }

    #[test]
    fn times_format_as_utc() {
        assert_eq!(format_time(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        assert_eq!(format_time(UNIX_EPOCH + Duration::from_secs(1_797_133_230)), "2026-12-13T03:40:30Z");
        assert_eq!(format_time(UNIX_EPOCH + Duration::from_secs(951_782_400)), "2000-02-29T00:00:00Z");
    }
}
