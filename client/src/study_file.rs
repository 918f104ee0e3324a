//! Reading a study file, with errors that point at the field.
//!
//! The TOML parser reports a byte span; a user needs the dotted field name
//! (`uncertainty.random_matrix.sigma_x`) and the line, so the span is mapped
//! back to the table header above it. Validation itself stays in
//! [`rmuq::validate`]: this module only reads.

use std::ops::Range;
use std::path::Path;

use rmuq::{Limits, Plan, Study};

use crate::error::{Error, Result};

/// Reads and parses `path`, without validating it.
pub fn read(path: &Path) -> Result<Study> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read the study file", e))?;
    parse(&path.display().to_string(), &text)
}

/// Reads, parses and validates `path` with the local limits.
pub fn load(path: &Path) -> Result<(Study, Plan)> {
    let study = read(path)?;
    let plan = rmuq::validate(&study, &Limits::default())
        .map_err(|e| Error::invalid_study(&path.display().to_string(), &e))?;
    Ok((study, plan))
}

/// Parses study text; `origin` names it in errors.
pub fn parse(origin: &str, text: &str) -> Result<Study> {
    Study::from_toml(text).map_err(|e| {
        let reason = e.message().trim().replace('\n', " ");
        Error::Invalid(match e.span() {
            Some(span) => {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                format!("{origin}:{line}: {}: {reason}", field_at(text, span))
            }
            None => format!("{origin}: {reason}"),
        })
    })
}

/// The dotted name of the key (or of the key owning the value) at `span`.
fn field_at(text: &str, span: Range<usize>) -> String {
    let start = span.start.min(text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line = &text[line_start..line_end];
    let key = match line.find('=') {
        Some(eq) if line_start + eq < start => line[..eq].trim(),
        _ => text[start..span.end.clamp(start, text.len())].trim(),
    };
    let key = key.trim_matches(|c| c == '"' || c == '\'' || c == '[' || c == ']');
    let header = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim());
    if line.trim_start().starts_with('[') {
        return key.to_string();
    }
    match header {
        Some(h) if !key.is_empty() => format!("{h}.{key}"),
        Some(h) => h.to_string(),
        None => key.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(text: &str) -> String {
        parse("s.toml", text).unwrap_err().to_string()
    }

    #[test]
    fn an_unknown_key_is_named_with_its_table() {
        let m = message("samples = 3\n\n[uncertainty.random_matrix]\nsigma_x = 0.2\n");
        assert!(m.starts_with("s.toml:4: uncertainty.random_matrix.sigma_x: unknown field"), "{m}");
    }

    #[test]
    fn a_top_level_key_is_named_alone() {
        let m = message("sampels = 3\n");
        assert!(m.starts_with("s.toml:1: sampels: unknown field"), "{m}");
    }

    #[test]
    fn a_wrong_type_names_the_key_owning_the_value() {
        let m = message("[task]\ndt = \"fast\"\n");
        assert!(m.starts_with("s.toml:2: task.dt: "), "{m}");
        assert!(!m.contains('\n'));
    }

    #[test]
    fn an_unknown_table_is_named() {
        let m = message("[uncertainty.bogus]\nx = 1\n");
        assert!(m.contains("bogus"), "{m}");
    }
}
