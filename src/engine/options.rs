//! What a caller asks of a run beside its plan ([`RunOptions`], an injected
//! [`Fault`]), and how a run stops early ([`RunError`]).

use crate::lanes::Simd;

/// Knobs that change what is reported or how fast, never a number.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Report the per-step metrics of the first `trace` samples of each series.
    pub trace: usize,
    /// Which build of the batched code runs; the default is the
    /// environment's choice ([`Simd::from_env`], `RMUQ_SIMD=scalar`).
    pub simd: Simd,
    /// A fault to inject, for the tests of every front end's failure path
    /// (see [`Fault`]); the default is the environment's choice.
    pub fault: Option<Fault>,
}

impl Default for RunOptions {
    fn default() -> RunOptions {
        RunOptions { trace: 0, simd: Simd::from_env(), fault: Fault::from_env() }
    }
}

/// A panic injected inside the engine: the one way to prove, end to end,
/// that a failure deep in a worker thread reaches the CLI, the server and
/// Python as an error with its cause, since no input that validation
/// accepts is meant to make the engine panic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fault {
    /// The step at which every uncertain series' first block panics.
    pub panic_at_step: u64,
}

impl Fault {
    /// The variable that asks for a fault: `RMUQ_INJECT_PANIC_AT_STEP=K`.
    pub const VARIABLE: &'static str = "RMUQ_INJECT_PANIC_AT_STEP";
    /// The panic's message, so that tests can look for it.
    pub const MESSAGE: &'static str = "injected panic";

    /// The fault named by [`Fault::VARIABLE`], if it holds a step number.
    pub fn from_env() -> Option<Fault> {
        let step = std::env::var(Fault::VARIABLE).ok()?.trim().parse().ok()?;
        Some(Fault { panic_at_step: step })
    }
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RunError {
    #[error("cancelled before step {0}")]
    Cancelled(u64),
    /// The engine itself failed (a panic in it or in one of its workers),
    /// with the panic's message: a bug, reported instead of unwinding
    /// through the caller.
    #[error("the engine failed: {0}")]
    Failed(String),
}

/// Runs `work`, turning a panic inside it (on this thread or, through
/// rayon, on any worker it waited for) into [`RunError::Failed`].
pub(crate) fn guarded<T>(work: impl FnOnce() -> Result<T, RunError>) -> Result<T, RunError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))
        .unwrap_or_else(|panic| Err(RunError::Failed(panic_message(&*panic))))
}

/// The message a panic was raised with.
pub fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}
