//! `rmuq._native`: the core engine inside a Python process.
//!
//! An optimisation loop calls a study hundreds of times; a server round
//! trip per call is wasted when one person's loop runs on one machine. This
//! extension runs studies and batches of designs on the core directly and
//! hands the statistics to Python as flat native-endian buffers that the
//! Python side views as numpy arrays without copying element by element.
//!
//! It also carries what the gRPC half of the package needs from the Rust
//! side, so that each rule has one home: the API's descriptor set (the
//! Python message classes are built from it, not generated at import), and
//! the conversions of `rmuq-proto` (a study dict into its `rmuq.v1.Study`
//! bytes, a server's windows and summary back into the same result as an
//! in-process run, a refusal's details into the refused fields).
//!
//! Every call that runs the engine releases the GIL and polls for signals
//! while it waits, so Ctrl-C sets the engine's cancel flag and the call
//! raises `KeyboardInterrupt` within a window's time; the engine's failure
//! (a panic on any of its threads) wakes the waiting call as well and is
//! raised as `rmuq.EngineError` with its cause, so a call never waits on an
//! engine that has stopped.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock, PoisonError};
use std::time::Duration;

use prost::Message;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use rayon::ThreadPool;
use rmuq::design;
use rmuq::stats::Window;
use rmuq::{InvalidStudy, Limits, Plan, RunError, Study};
use rmuq_proto::v1;

/// The statistics of every metric, in the order of the flat buffers.
pub const STATISTICS: [&str; 7] = ["mean", "std", "min", "max", "p05", "p50", "p95"];

/// How often a waiting call looks for a pending signal.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// Pools by worker count, kept for the life of the process: starting
/// threads on every call would dominate a small study's cost.
fn pool(threads: Option<usize>) -> Arc<ThreadPool> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<ThreadPool>>>> = OnceLock::new();
    let threads = threads.unwrap_or(0);
    let mut pools = POOLS.get_or_init(Default::default).lock().expect("no call panics holding the pool map");
    pools.entry(threads).or_insert_with(|| Arc::new(rmuq::thread_pool(threads))).clone()
}

/// Raises `rmuq.InvalidStudy` with `(field, message)` pairs.
fn invalid(py: Python<'_>, invalid: &InvalidStudy) -> PyErr {
    let fields: Vec<(String, String)> = invalid.0.iter().map(|e| (e.field.clone(), e.message.clone())).collect();
    python_error(py, "InvalidStudy", (fields,))
}

/// A study from its JSON text (the study dict as `json.dumps` writes it).
fn study(py: Python<'_>, json: &str) -> PyResult<Study> {
    let tree: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("study: not JSON: {e}")))?;
    design::study_from_tree(&tree).map_err(|e| invalid(py, &e))
}

/// Runs `work` off the GIL, polling for signals; a pending signal (Ctrl-C)
/// sets `cancel`, waits for the engine to stop, and raises the signal's
/// exception. A panic in `work` raises `rmuq.EngineError` with its message.
fn detached<T: Send>(py: Python<'_>, cancel: &AtomicBool, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            // Dropped on the way out, unwinding too: the waiting loop below
            // must hear of a panic, or it would wait for ever.
            let _finished = Finished(&done);
            work()
        });
        loop {
            let ended = py.detach(|| {
                let finished = done.0.lock().unwrap_or_else(PoisonError::into_inner);
                *done.1.wait_timeout_while(finished, SIGNAL_POLL, |f| !*f).unwrap_or_else(PoisonError::into_inner).0
            });
            if ended {
                return worker
                    .join()
                    .map_err(|panic| run_error(py, &RunError::Failed(rmuq::engine::panic_message(&*panic))));
            }
            if let Err(signal) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| worker.join());
                return Err(signal);
            }
        }
    })
}

/// Raises the done flag of [`detached`] and wakes its waiting loop.
struct Finished<'a>(&'a (Mutex<bool>, Condvar));

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        *self.0.0.lock().unwrap_or_else(PoisonError::into_inner) = true;
        self.0.1.notify_one();
    }
}

/// An exception of `rmuq.errors`, built with `args`.
fn python_error<'py>(py: Python<'py>, class: &str, args: impl pyo3::call::PyCallArgs<'py>) -> PyErr {
    match py.import("rmuq.errors").and_then(|m| m.getattr(class)).and_then(|c| c.call1(args)) {
        Ok(err) => PyErr::from_value(err),
        Err(e) => e,
    }
}

/// The exception of a run that stopped: `rmuq.EngineError` for the
/// engine's failure (its message is `the engine failed: ...`), or a cancel.
fn run_error(py: Python<'_>, e: &RunError) -> PyErr {
    match e {
        RunError::Failed(_) => python_error(py, "EngineError", (e.to_string(),)),
        RunError::Cancelled(_) => python_error(py, "StudyError", ("CANCELLED", e.to_string())),
    }
}

fn f64_bytes<'py>(py: Python<'py>, values: impl Iterator<Item = f64>) -> Bound<'py, PyBytes> {
    let bytes: Vec<u8> = values.flat_map(f64::to_ne_bytes).collect();
    PyBytes::new(py, &bytes)
}

fn u64_bytes<'py>(py: Python<'py>, values: impl Iterator<Item = u64>) -> Bound<'py, PyBytes> {
    let bytes: Vec<u8> = values.flat_map(u64::to_ne_bytes).collect();
    PyBytes::new(py, &bytes)
}

/// The per-step statistics of `windows` as flat buffers: `step`, `t`; per
/// series `n`, `lost`, `redraws`, `stats` (steps x metrics x statistics,
/// NaN where no sample ran), `cond_mean`, `cond_max`; `sigma` when the
/// random-matrix series ran (its `sigma_g` None for a mechanism without
/// gravity); `metrics`, the mechanism's metric names in the order of
/// `stats`. The one layout both kinds of run share.
fn columns<'py>(py: Python<'py>, windows: &[Window], metrics: &[String]) -> PyResult<Bound<'py, PyDict>> {
    let steps: Vec<&rmuq::stats::StepStats> = windows.iter().flat_map(|w| &w.steps).collect();
    let out = PyDict::new(py);
    out.set_item("metrics", metrics.to_vec())?;
    out.set_item("step", u64_bytes(py, steps.iter().map(|s| s.step)))?;
    out.set_item("t", f64_bytes(py, steps.iter().map(|s| s.t)))?;
    let series = PyDict::new(py);
    let names = steps.first().map(|s| s.series.iter().map(|x| x.series).collect::<Vec<_>>()).unwrap_or_default();
    for (i, name) in names.iter().enumerate() {
        let at = |k: usize| &steps[k].series[i];
        let one = PyDict::new(py);
        one.set_item("n", u64_bytes(py, (0..steps.len()).map(|k| at(k).n)))?;
        one.set_item("lost", u64_bytes(py, (0..steps.len()).map(|k| at(k).lost)))?;
        one.set_item("redraws", u64_bytes(py, (0..steps.len()).map(|k| at(k).redraws)))?;
        let stats = (0..steps.len()).flat_map(|k| {
            let summaries = at(k).stats.as_ref().map(|s| s.metrics.as_slice());
            (0..metrics.len()).flat_map(move |m| {
                let s = summaries.and_then(|all| all.get(m));
                let row = s.map_or([f64::NAN; 7], |s| [s.mean, s.std, s.min, s.max, s.p05, s.p50, s.p95]);
                row.into_iter()
            })
        });
        one.set_item("stats", f64_bytes(py, stats))?;
        one.set_item(
            "cond_mean",
            f64_bytes(py, (0..steps.len()).map(|k| at(k).stats.as_ref().map_or(f64::NAN, |s| s.cond_mean))),
        )?;
        one.set_item(
            "cond_max",
            f64_bytes(py, (0..steps.len()).map(|k| at(k).stats.as_ref().map_or(f64::NAN, |s| s.cond_max))),
        )?;
        series.set_item(name.name(), one)?;
    }
    out.set_item("series", series)?;
    if steps.first().is_some_and(|s| s.sigma.is_some()) {
        let sigma = PyDict::new(py);
        let column = |f: fn(&rmuq::stats::SigmaStep) -> f64| -> Vec<f64> {
            steps.iter().map(|s| s.sigma.as_ref().map_or(f64::NAN, f)).collect()
        };
        sigma.set_item("sigma_m", f64_bytes(py, column(|s| s.sigma_m).into_iter()))?;
        sigma.set_item("sigma_c", f64_bytes(py, column(|s| s.sigma_c).into_iter()))?;
        sigma.set_item("sigma_e", f64_bytes(py, column(|s| s.sigma_e).into_iter()))?;
        sigma.set_item("clamped", u64_bytes(py, steps.iter().map(|s| s.sigma.map_or(0, |x| u64::from(x.clamped)))))?;
        // A mechanism with gravity (a URDF robot) has a gravity germ; the built-ins none.
        if steps.iter().any(|s| s.sigma.is_some_and(|x| x.sigma_g.is_some())) {
            let sigma_g = steps.iter().map(|s| s.sigma.and_then(|x| x.sigma_g).unwrap_or(f64::NAN));
            sigma.set_item("sigma_g", f64_bytes(py, sigma_g))?;
        } else {
            sigma.set_item("sigma_g", py.None())?;
        }
        out.set_item("sigma", sigma)?;
    } else {
        out.set_item("sigma", py.None())?;
    }
    Ok(out)
}

fn to_json<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("results always serialize")
}

fn plan(py: Python<'_>, study_json: &str) -> PyResult<Plan> {
    let study = study(py, study_json)?;
    rmuq::validate(&study, &Limits::default()).map_err(|e| invalid(py, &e))
}

/// Runs a study (its JSON text) on `threads` workers (None: one per core);
/// returns `(columns, summary JSON)`.
#[pyfunction]
#[pyo3(signature = (study_json, threads=None))]
fn run<'py>(py: Python<'py>, study_json: &str, threads: Option<usize>) -> PyResult<(Bound<'py, PyDict>, String)> {
    let plan = plan(py, study_json)?;
    let pool = pool(threads);
    let cancel = AtomicBool::new(false);
    let outcome = detached(py, &cancel, || {
        let mut windows = Vec::new();
        rmuq::run(&plan, &pool, &cancel, &rmuq::RunOptions::default(), &mut |w| windows.push(w))
            .map(|summary| (windows, summary))
    })?;
    let (windows, summary) = outcome.map_err(|e| run_error(py, &e))?;
    Ok((columns(py, &windows, &plan.metrics)?, to_json(&summary)))
}

/// Checks a study (its JSON text) without running it: raises
/// `rmuq.InvalidStudy`, or returns the study with every default filled in,
/// as TOML.
#[pyfunction]
fn validate(py: Python<'_>, study_json: &str) -> PyResult<String> {
    Ok(plan(py, study_json)?.study().to_toml())
}

/// Runs a batch: `designs` is a list of lists of `(field, value JSON)`.
/// Returns, per design, `(summary JSON, columns or None, None, influence)`,
/// or `(None, None, error, {})` for a design whose run failed: the others
/// run to their end. `influence` maps a series name to the `(mean, std)`
/// buffers of its samples' shares in the objective (designs run until
/// precise; empty otherwise), which `difference` reads.
#[pyfunction]
#[pyo3(signature = (study_json, designs, threads=None, full=false))]
fn evaluate<'py>(
    py: Python<'py>,
    study_json: &str,
    designs: Vec<Vec<(String, String)>>,
    threads: Option<usize>,
    full: bool,
) -> PyResult<Bound<'py, PyList>> {
    let base = study(py, study_json)?;
    let parsed = design::parse(designs).map_err(|e| invalid(py, &e))?;
    let plans = design::prepare(&base, &parsed, &Limits::default()).map_err(|e| invalid(py, &e))?;
    let pool = pool(threads);
    let cancel = AtomicBool::new(false);
    let outcomes =
        detached(py, &cancel, || rmuq::evaluate(&plans, &pool, &cancel, full))?.map_err(|e| run_error(py, &e))?;
    let out = PyList::empty(py);
    for (outcome, plan) in outcomes.iter().zip(&plans) {
        match outcome {
            Ok(e) => {
                let columns = e.windows.as_deref().map(|w| columns(py, w, &plan.metrics)).transpose()?;
                let influence = PyDict::new(py);
                for (series, i) in &e.influence {
                    let buffers = (f64_bytes(py, i.mean.iter().copied()), f64_bytes(py, i.std.iter().copied()));
                    influence.set_item(series.name(), buffers)?;
                }
                out.append((Some(to_json(&e.summary)), columns, None::<String>, influence))?;
            }
            Err(failed) => {
                out.append((None::<String>, None::<Bound<'py, PyDict>>, Some(failed.to_string()), PyDict::new(py)))?
            }
        }
    }
    Ok(out)
}

/// The interval of `objective_a - objective_b` (see
/// `rmuq::precision::difference`) from each design's `(mean, std)`
/// influence buffers and objective; `(estimate, half_width,
/// common_samples)`, or None below 2 shared samples.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn difference(
    a: (Vec<u8>, Vec<u8>),
    objective_a: f64,
    b: (Vec<u8>, Vec<u8>),
    objective_b: f64,
    weight: f64,
    confidence: f64,
) -> PyResult<Option<(f64, f64, u64)>> {
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(PyValueError::new_err(format!("confidence: must satisfy 0 < confidence < 1 (got {confidence})")));
    }
    let floats = |b: &[u8]| -> Vec<f64> {
        b.chunks_exact(8).map(|c| f64::from_ne_bytes(c.try_into().expect("8 bytes"))).collect()
    };
    let influence = |(m, s): &(Vec<u8>, Vec<u8>)| rmuq::precision::Influence { mean: floats(m), std: floats(s) };
    let (ia, ib) = (influence(&a), influence(&b));
    let d = rmuq::precision::difference((&ia, objective_a), (&ib, objective_b), weight, confidence);
    Ok(d.map(|d| (d.estimate, d.half_width, d.common_samples)))
}

/// The `ErrorInfo.reason` of a `google.rpc.Status` (its bytes, as a
/// study's record or the last event of its watch carries it), if any.
#[pyfunction]
fn error_reason(status: &[u8]) -> Option<String> {
    // A gRPC status's details are the `google.rpc.Status` it stands for.
    let status = tonic::Status::with_details(tonic::Code::Unknown, "", status.to_vec().into());
    rmuq_proto::error::reason_of(&status)
}

/// The seconds a refusal asks its client to wait before sending again
/// (`google.rpc.RetryInfo` in its `grpc-status-details-bin` bytes), if any.
#[pyfunction]
fn retry_delay(details: &[u8]) -> Option<f64> {
    let status = tonic::Status::with_details(tonic::Code::Unknown, "", details.to_vec().into());
    rmuq_proto::error::retry_delay(&status).map(|d| d.as_secs_f64())
}

/// The `rmuq.v1.Study` bytes of a study (its JSON text), refusals named.
#[pyfunction]
fn study_to_proto<'py>(py: Python<'py>, study_json: &str) -> PyResult<Bound<'py, PyBytes>> {
    let study = study(py, study_json)?;
    Ok(PyBytes::new(py, &v1::Study::from(&study).encode_to_vec()))
}

/// The columns of a server's `rmuq.v1.Window` messages (their bytes), whose
/// statistics are of `metrics` (the study record's metric names), in order.
#[pyfunction]
fn windows_from_proto<'py>(
    py: Python<'py>,
    windows: Vec<Vec<u8>>,
    metrics: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut decoded = Vec::with_capacity(windows.len());
    for bytes in windows {
        let message = v1::Window::decode(bytes.as_slice()).map_err(|e| PyValueError::new_err(e.to_string()))?;
        decoded.push(Window::try_from(message).map_err(|e| PyValueError::new_err(e.to_string()))?);
    }
    let steps = decoded.iter().flat_map(|w| &w.steps);
    let reported = steps.flat_map(|s| &s.series).filter_map(|s| s.stats.as_ref()).map(|s| s.metrics.len());
    if let Some(got) = reported.into_iter().find(|&n| n != metrics.len()) {
        return Err(PyValueError::new_err(format!("expected {} metrics, got {got}", metrics.len())));
    }
    columns(py, &decoded, &metrics)
}

/// The summary JSON (as `summary.json` holds it) of a server's `rmuq.v1.Summary` bytes.
#[pyfunction]
fn summary_from_proto(bytes: &[u8]) -> PyResult<String> {
    let message = v1::Summary::decode(bytes).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let summary = rmuq::RunSummary::try_from(message).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(to_json(&summary))
}

/// The refused fields of a gRPC status (its code, message and
/// `grpc-status-details-bin` bytes), as `(field, message)` pairs.
#[pyfunction]
fn field_errors(code: i32, message: &str, details: &[u8]) -> Vec<(String, String)> {
    let status = tonic::Status::with_details(tonic::Code::from(code), message, details.to_vec().into());
    rmuq_proto::error::field_errors(&status).into_iter().map(|e| (e.field, e.message)).collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("STATISTICS", STATISTICS.to_vec())?;
    m.add("DESCRIPTOR_SET", PyBytes::new(m.py(), rmuq_proto::FILE_DESCRIPTOR_SET))?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(difference, m)?)?;
    m.add_function(wrap_pyfunction!(study_to_proto, m)?)?;
    m.add_function(wrap_pyfunction!(windows_from_proto, m)?)?;
    m.add_function(wrap_pyfunction!(summary_from_proto, m)?)?;
    m.add_function(wrap_pyfunction!(field_errors, m)?)?;
    m.add_function(wrap_pyfunction!(error_reason, m)?)?;
    m.add_function(wrap_pyfunction!(retry_delay, m)?)?;
    Ok(())
}
