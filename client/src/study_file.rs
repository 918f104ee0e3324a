//! Reading a study file, with errors that point at the field.
//!
//! A user needs the dotted field name (`uncertainty.random_matrix.sigma_x`)
//! and the line of every bad entry at once; [`rmuq::parse`] finds them, and
//! a syntax error's span is mapped back to the table header above it here.
//! Validation itself stays in [`rmuq::validate`]: this module only reads.
//!
//! A URDF study names its robot file relative to the study file; this is
//! where that file is read, so that the study carries the robot's text
//! (`mechanism.urdf_text`) wherever it goes: a server never opens a path
//! that only means something on the client's machine.

use std::ops::Range;
use std::path::Path;

use rmuq::parse::TextError;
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

/// Parses study text; `origin` names it in errors. Every error found is
/// reported, one a line.
pub fn parse(origin: &str, text: &str) -> Result<Study> {
    rmuq::parse::toml_study(text).map_err(|errors| {
        let lines: Vec<String> = errors.iter().map(|e| located(origin, text, e)).collect();
        Error::Invalid(lines.join("\n"))
    })
}

/// `origin:LINE: field: message`, as much of it as is known.
fn located(origin: &str, text: &str, e: &TextError) -> String {
    // A syntax error has no entry: its field is read off the text around it.
    let field = e.field.clone().or_else(|| e.span.clone().map(|span| field_at(text, span))).filter(|f| !f.is_empty());
    match (e.line, field) {
        (Some(line), Some(field)) => format!("{origin}:{line}: {field}: {}", e.message),
        (None, Some(field)) => format!("{origin}: {field}: {}", e.message),
        (Some(line), None) => format!("{origin}:{line}: {}", e.message),
        (None, None) => format!("{origin}: {}", e.message),
    }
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
    fn every_misspelt_key_is_named_with_its_line_and_the_nearest_name() {
        let m = message("sampels = 3\n\n[task]\nkp = 15\ndtt = 0.1\n");
        let lines: Vec<&str> = m.lines().collect();
        assert_eq!(lines.len(), 2, "{m}");
        assert!(lines[0].starts_with("s.toml:1: sampels: unknown field `sampels`, expected one of"), "{m}");
        assert!(lines[0].ends_with("; did you mean `samples`?"), "{m}");
        assert!(lines[1].starts_with("s.toml:5: task.dtt: unknown field `dtt`, expected one of"), "{m}");
        assert!(lines[1].ends_with("; did you mean `dt`?"), "{m}");
    }

    #[test]
    fn a_wrong_type_is_named_beside_the_unknown_keys() {
        let m = message("[task]\nkp = [1, \"x\"]\n[uncertainty]\nmodle = \"compare\"\n");
        let lines: Vec<&str> = m.lines().collect();
        assert_eq!(lines.len(), 2, "{m}");
        assert!(lines[0].starts_with("s.toml:2: task.kp[1]: invalid type: string \"x\""), "{m}");
        assert!(lines[1].starts_with("s.toml:4: uncertainty.modle: unknown field"), "{m}");
    }

    #[test]
    fn a_syntax_error_is_named_by_its_line() {
        let m = message("samples = 3\n[task]\ndt = \n");
        assert!(m.starts_with("s.toml:3: task.dt: "), "{m}");
    }

    #[test]
    fn dotted_dispersion_keys_read_as_the_quoted_ones() {
        let table = "[mechanism]\nkind = \"urdf\"\n[uncertainty.parametric.dispersion]\nmass = 0.1\n";
        let dotted = parse("s.toml", &format!("{table}com.upper_arm = 0.01\norigin.elbow = 0.002\n")).unwrap();
        let quoted = parse("s.toml", &format!("{table}\"com.upper_arm\" = 0.01\n\"origin.elbow\" = 0.002\n")).unwrap();
        assert_eq!(dotted, quoted);
        assert_eq!(dotted.uncertainty.parametric.dispersion["com.upper_arm"], 0.01);
        assert_eq!(dotted.to_toml(), quoted.to_toml());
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
