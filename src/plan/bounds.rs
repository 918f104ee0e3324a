//! Bounds on how much a study may spell out, so that no study, and no
//! refusal of one, is too large to store, list or send (a server sends a
//! study back in every record, twice once it has finished).

use super::Model;

/// Longest `name`, in characters.
pub const MAX_NAME_CHARS: usize = 200;
/// Most rows of one dispersion table (a row per step of the default task is 1201).
pub const MAX_TABLE_ROWS: usize = 2_000;
/// Largest window of statistics, in encoded bytes (see [`window_bytes`]):
/// the server stores a window as one row and replays 16 at once.
pub const MAX_WINDOW_BYTES: u64 = 4 << 20;
/// Largest `shard_samples` (any value above the study's samples means
/// one shard).
pub const MAX_SHARD_SAMPLES: u64 = 1_000_000_000;
/// Refusals listed for one study; the rest are counted.
pub const MAX_REFUSALS: usize = 50;
/// Largest URDF document (`mechanism.urdf_text`), in bytes: a study
/// travels in every record of it, and a 7-joint arm with inertias and
/// limits is under 10 kB without meshes (which rmuq does not read), and
/// half the server's default bound on a whole study leaves room for the rest.
pub const MAX_URDF_BYTES: usize = 128 << 10;
/// Characters of a refused value or key quoted back in a refusal.
pub const MAX_QUOTED_CHARS: usize = 64;
/// Largest memory a study with a precision target may hold: it keeps
/// every sample's metrics at every step until it knows its sample count
/// (docs/study.md, `[precision]`).
pub const MAX_HELD_BYTES: u64 = 4 << 30;

/// An upper bound on the encoded size (rmuq.v1.Window) of `steps` steps of
/// `model` for a mechanism reporting `metrics` metrics, with or without
/// gravity. Per step: step and t (20 bytes and framing); per series 59 and
/// 65 per metric (7 doubles at 9 bytes with framing; 2 condition numbers,
/// 3 counters of at most 10 bytes, framing); 35 for the dispersions when the
/// random-matrix series runs, 9 more for `sigma_g`. Checked against real
/// windows in tests/it/validation.rs.
pub fn window_bytes(model: Model, metrics: usize, gravity: bool, steps: u64) -> u64 {
    let sigma = if model.runs_random_matrix() { 35 + if gravity { 9 } else { 0 } } else { 0 };
    steps * (24 + (59 + 65 * metrics as u64) * model.series() + sigma)
}
