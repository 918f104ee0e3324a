//! Reading a study file, with errors that point at the field.
//!
//! The TOML parser reports a byte span; a user needs the dotted field name
//! (`uncertainty.random_matrix.sigma_x`) and the line, so the span is mapped
//! back to the table header above it. Validation itself stays in
//! [`rmuq::validate`]: this module only reads.
//!
//! A URDF study names its robot file relative to the study file; this is
//! where that file is read, so that the study carries the robot's text
//! (`mechanism.urdf_text`) wherever it goes: a server never opens a path
//! that only means something on the client's machine.

use std::ops::Range;
use std::path::Path;

use rmuq::{Limits, Plan, Study};

use crate::error::{Error, Result};

/// Reads and parses `path`, and the URDF file it names, without validating it.
pub fn read(path: &Path) -> Result<Study> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "read the study file", e))?;
    let mut study = parse(&path.display().to_string(), &text)?;
    read_urdf(path, &mut study)?;
    Ok(study)
}

/// Reads the URDF file that `mechanism.urdf` names (relative to the study
/// file at `path`) into `mechanism.urdf_text`, unless the study already
/// carries the text. A file over the size bound is refused by name before
/// it is read.
pub fn read_urdf(path: &Path, study: &mut Study) -> Result<()> {
    let mechanism = &mut study.mechanism;
    let Some(relative) = mechanism.urdf.as_deref().filter(|_| mechanism.urdf_text.is_none()) else {
        return Ok(());
    };
    let file = path.parent().unwrap_or(Path::new("")).join(relative);
    let origin = path.display();
    let refuse = |reason: String| Error::Invalid(format!("{origin}: mechanism.urdf: {reason}"));
    let size = std::fs::metadata(&file).map_err(|e| refuse(format!("cannot read {}: {e}", file.display())))?.len();
    let most = rmuq::plan::bounds::MAX_URDF_BYTES;
    if size > most as u64 {
        return Err(refuse(format!("{} has {size} bytes; at most {most} are allowed", file.display())));
    }
    let text = std::fs::read_to_string(&file).map_err(|e| refuse(format!("cannot read {}: {e}", file.display())))?;
    mechanism.urdf_text = Some(text);
    Ok(())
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
    fn a_urdf_path_is_read_relative_to_the_study_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("robots")).unwrap();
        std::fs::write(dir.path().join("robots/r.urdf"), "<robot name=\"r\"/>").unwrap();
        let study = dir.path().join("s.toml");
        std::fs::write(&study, "[mechanism]\nkind = \"urdf\"\nurdf = \"robots/r.urdf\"\n").unwrap();
        let read = read(&study).unwrap();
        assert_eq!(read.mechanism.urdf_text.as_deref(), Some("<robot name=\"r\"/>"));
        assert_eq!(read.mechanism.urdf.as_deref(), Some("robots/r.urdf"));
    }

    #[test]
    fn a_missing_or_oversized_urdf_file_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let study = dir.path().join("s.toml");
        std::fs::write(&study, "[mechanism]\nkind = \"urdf\"\nurdf = \"none.urdf\"\n").unwrap();
        let m = read(&study).unwrap_err().to_string();
        assert!(m.contains("mechanism.urdf: cannot read") && m.contains("none.urdf"), "{m}");
        let big = "x".repeat(rmuq::plan::bounds::MAX_URDF_BYTES + 1);
        std::fs::write(dir.path().join("none.urdf"), big).unwrap();
        let m = read(&study).unwrap_err().to_string();
        assert!(m.contains("mechanism.urdf:") && m.contains("at most 131072"), "{m}");
    }

    #[test]
    fn an_unknown_table_is_named() {
        let m = message("[uncertainty.bogus]\nx = 1\n");
        assert!(m.contains("bogus"), "{m}");
    }
}
