//! The defaults a study leaves out (docs/model.md sections 4 and 5; the
//! assumptions are documented there).

pub const SAMPLES: u64 = 100;
pub const SEED: u64 = 0;
pub const WINDOW_STEPS: u64 = 50;
pub const SHARD_SAMPLES: u64 = 1_000;
pub const T_END: f64 = 6.0;
pub const DT: f64 = 0.005;
pub const DURATION: f64 = 3.0;
pub const KP: f64 = 15.0;
pub const KD: f64 = 5.0;
pub const MAX_REDRAWS: u64 = 1000;
pub const CALIBRATION_SAMPLES: u64 = 500;
pub const SIGMA_MAX: f64 = 0.9;
pub const MAX_RATE: f64 = 100.0;
pub const PRECISION_METRIC: &str = crate::stats::E_X;
pub const PRECISION_CONFIDENCE: f64 = 0.95;
pub const PRECISION_BLOCK: u64 = 100;
pub const PRECISION_MAX_SAMPLES: u64 = 10_000;
