//! The checker's notebook: the refusals collected while a study is
//! checked, and the checks every section shares (finite numbers, counts,
//! named choices, vectors with a scalar broadcast).

use super::{FieldError, Limits};
use crate::plan::bounds;
use crate::study::Names;
use crate::study::Numbers;

/// `text` cut to [`bounds::MAX_QUOTED_CHARS`] characters, marked when cut.
pub(super) fn cut(text: &str) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(bounds::MAX_QUOTED_CHARS) {
        Some((end, _)) => format!("{}…", &text[..end]).into(),
        None => text.into(),
    }
}

/// `text` as quoted in a refusal, cut like [`cut`].
pub(super) fn quoted(text: &str) -> String {
    format!("\"{}\"", cut(text))
}

/// Collects refusals while a study is checked.
#[derive(Default)]
pub(super) struct Checker {
    pub(super) errors: Vec<FieldError>,
    /// Refusals past [`bounds::MAX_REFUSALS`], counted only.
    pub(super) more: usize,
}

impl Checker {
    pub(super) fn refuse(&mut self, field: impl Into<String>, message: impl Into<String>) {
        if self.errors.len() >= bounds::MAX_REFUSALS {
            self.more += 1;
            return;
        }
        self.errors.push(FieldError { field: field.into(), message: message.into() });
    }

    /// Refusals so far, listed or not.
    pub(super) fn refusals(&self) -> usize {
        self.errors.len() + self.more
    }

    pub(super) fn into_refusals(mut self) -> Vec<FieldError> {
        if self.more > 0 {
            let message = format!("{} more refusals not listed (at most {} are)", self.more, bounds::MAX_REFUSALS);
            self.errors.push(FieldError { field: "study".into(), message });
        }
        self.errors
    }

    /// A finite number, or a refusal.
    pub(super) fn finite(&mut self, field: &str, x: f64) -> bool {
        if x.is_finite() {
            true
        } else {
            self.refuse(field, format!("must be a finite number (got {x})"));
            false
        }
    }

    /// A count within `[min, max]`.
    pub(super) fn count(&mut self, field: &str, x: u64, min: u64, max: u64) -> u64 {
        if x < min || x > max {
            self.refuse(field, format!("must be between {min} and {max} (got {x})"));
        }
        x.clamp(min, max)
    }

    /// Samples per shard: at least 1, and few enough shards of `samples`
    /// for `limits.max_shards`. Not bounded by `max_samples`: a shard
    /// larger than the study is the whole study, and the default must hold
    /// under a server that allows fewer samples.
    pub(super) fn shard_samples(&mut self, x: u64, samples: u64, limits: &Limits) -> u64 {
        let x = self.count("shard_samples", x, 1, bounds::MAX_SHARD_SAMPLES);
        let shards = samples.div_ceil(x);
        if shards > limits.max_shards {
            let least = samples.div_ceil(limits.max_shards);
            self.refuse(
                "shard_samples",
                format!(
                    "splits the {samples} samples into {shards} shards, above this server's {} (max_shards); \
                     must be between {least} and {}",
                    limits.max_shards,
                    bounds::MAX_SHARD_SAMPLES
                ),
            );
        }
        x
    }

    /// One of the named choices.
    pub(super) fn choice<T: Copy>(
        &mut self,
        field: &str,
        given: Option<&str>,
        default: T,
        all: &[T],
        name: fn(T) -> &'static str,
    ) -> T {
        let Some(given) = given else { return default };
        match all.iter().copied().find(|c| name(*c) == given) {
            Some(c) => c,
            None => {
                let allowed: Vec<&str> = all.iter().map(|c| name(*c)).collect();
                self.refuse(field, format!("unknown value {}; allowed: {}", quoted(given), allowed.join(", ")));
                default
            }
        }
    }

    /// A vector of `len` finite numbers (a number is broadcast).
    pub(super) fn vector(&mut self, field: &str, given: &Numbers, len: usize) -> Option<Vec<f64>> {
        let Some(v) = given.expand(len) else {
            self.refuse(field, format!("must have {len} values (got {})", given.values().len()));
            return None;
        };
        let finite = |x: f64| (!x.is_finite()).then(|| format!("must be a finite number (got {x})"));
        self.each(field, given, &v, finite).then_some(v)
    }

    /// Refuses what `wrong` finds in `values`, the values of `given`: a
    /// number given once and broadcast is refused once, under `field`, as
    /// the study wrote it; a list's values under `field[i]`.
    pub(super) fn each(
        &mut self,
        field: &str,
        given: &Numbers,
        values: &[f64],
        wrong: impl Fn(f64) -> Option<String>,
    ) -> bool {
        if let Numbers::Scalar(x) = given {
            let reason = wrong(*x);
            let ok = reason.is_none();
            if let Some(reason) = reason {
                self.refuse(field, reason);
            }
            return ok;
        }
        let mut ok = true;
        for (i, x) in values.iter().enumerate() {
            if let Some(reason) = wrong(*x) {
                self.refuse(format!("{field}[{i}]"), reason);
                ok = false;
            }
        }
        ok
    }
}

/// One name or several, at least one, each once.
pub(super) fn names(ck: &mut Checker, field: &str, given: Option<&Names>, default: &str) -> Vec<String> {
    let given = given.map_or_else(|| vec![default.to_string()], |n| n.names().to_vec());
    if given.is_empty() {
        ck.refuse(field, "needs at least one name");
    }
    let mut once = Vec::new();
    for name in given {
        if !once.contains(&name) {
            once.push(name);
        }
    }
    once
}
