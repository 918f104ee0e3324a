//! Studies that the crates' tests share, written once: a study whose
//! samples are lost (some or all), and the fault that makes the engine
//! panic. Shared by the server's and the client's tests through
//! `#[path = ".../tests/support/fixtures.rs"] mod fixtures;`.

// Each test binary uses only some of them.
#![allow(dead_code)]

/// The 3-(P)RRR at a step just inside the explicit step's stability limit
/// for the nominal robot, with a large constant dispersion of M~: samples
/// drawn with a lighter platform go unstable and are lost within a few
/// tenths of a second, the others track. Some, not all, are lost.
pub const LOSSY: &str = r#"
name = "lossy"
samples = 24
seed = 3
window_steps = 20

[task]
t_end = 0.5
dt = 0.0055

[uncertainty]
model = "random_matrix"

[uncertainty.random_matrix]
sigma_m = 0.7
sigma_c = 0.1
sigma_e = 0.05
"#;

/// [`LOSSY`] with a larger dispersion, for longer: every sample of the
/// random-matrix series is lost, the nominal one tracks.
pub fn all_lost() -> String {
    LOSSY.replace("sigma_m = 0.7", "sigma_m = 0.9").replace("t_end = 0.5", "t_end = 1.0")
}

/// The variable and value that make the engine panic at step 3 (`rmuq::engine::Fault`).
pub const INJECTED_PANIC: (&str, &str) = (rmuq::engine::Fault::VARIABLE, "3");
