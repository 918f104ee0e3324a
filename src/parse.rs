//! Reading a study's TOML text with every bad key named at once.
//!
//! serde stops at the first error, so a file with two misspelt keys would
//! take two rounds to fix. Here the text is parsed once into a tree that
//! keeps each key's place in the text; the tree is read into a [`Study`],
//! and when that fails, the entry the error points at is set aside and the
//! rest read again, until the tree reads or [`MAX_REFUSALS`] errors are
//! listed. The serde structs of [`crate::study`] stay the only list of
//! allowed names: nothing here knows a field.
//!
//! Each error keeps its line and the dotted name of its entry, and an
//! unknown field's error names the allowed name closest to the one written
//! ([`explain`], which every front end applies to serde's words).

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;
use toml::de::{DeTable, DeValue, Deserializer};

use crate::plan::bounds::MAX_REFUSALS;
use crate::study::Study;

/// One error in a study's text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextError {
    /// The bytes of the key or value concerned, when the reader knows them.
    pub span: Option<Range<usize>>,
    /// The line (from 1) where `span` starts.
    pub line: Option<usize>,
    /// The entry's dotted name (`task.kp[1]`), when the error is at one.
    pub field: Option<String>,
    pub message: String,
}

impl TextError {
    fn new(text: &str, e: &toml::de::Error, field: Option<String>) -> TextError {
        let span = e.span();
        let line = span.as_ref().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        let message = explain(e.message().trim()).replace('\n', " ");
        TextError { span, line, field, message }
    }
}

/// A study from TOML text, or every error found in it: all syntax errors,
/// or else every entry that does not read (an unknown field, a wrong type),
/// at most [`MAX_REFUSALS`] of them.
pub fn toml_study(text: &str) -> Result<Study, Vec<TextError>> {
    let (mut tree, syntax) = DeTable::parse_recoverable(text);
    if !syntax.is_empty() {
        return Err(syntax.iter().take(MAX_REFUSALS).map(|e| TextError::new(text, e, None)).collect());
    }
    let mut errors = Vec::new();
    loop {
        let e = match Study::deserialize(Deserializer::from(tree.clone())) {
            Ok(study) if errors.is_empty() => return Ok(study),
            Ok(_) => return Err(errors),
            Err(e) => e,
        };
        if errors.len() == MAX_REFUSALS {
            let message = format!("more errors not listed (at most {MAX_REFUSALS} are)");
            errors.push(TextError { span: None, line: None, field: Some("study".into()), message });
            return Err(errors);
        }
        let place = e.span().and_then(|span| locate(tree.get_ref(), &span));
        errors.push(TextError::new(text, &e, place.as_deref().map(dotted)));
        // An error the tree cannot place would come back on every reading.
        match place {
            Some(path) if set_aside(tree.get_mut(), &path) => {}
            _ => return Err(errors),
        }
    }
}

/// One step from a table down to an entry.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Step {
    Key(String),
    Index(usize),
}

/// The path to the key or value whose bytes are exactly `span`: the reader
/// reports an unknown field at its key and a wrong type at its value.
fn locate(table: &DeTable, span: &Range<usize>) -> Option<Vec<Step>> {
    table.iter().find_map(|(key, value)| {
        let below = if key.span() == *span { Some(Vec::new()) } else { within(value, span) }?;
        Some([vec![Step::Key(key.get_ref().to_string())], below].concat())
    })
}

/// The steps below `value` to the entry at `span`; none for `value` itself.
fn within(value: &Spanned<DeValue>, span: &Range<usize>) -> Option<Vec<Step>> {
    let below = match value.get_ref() {
        DeValue::Table(table) => locate(table, span),
        DeValue::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, item)| within(item, span).map(|below| [vec![Step::Index(i)], below].concat())),
        _ => None,
    };
    below.or_else(|| (value.span() == *span).then(Vec::new))
}

/// Removes the entry of the last key on `path` (a value inside an array
/// goes with its whole array); false when `path` names no entry.
fn set_aside(table: &mut DeTable, path: &[Step]) -> bool {
    let [Step::Key(key), rest @ ..] = path else { return false };
    if !rest.iter().any(|step| matches!(step, Step::Key(_))) {
        return table.remove(key.as_str()).is_some();
    }
    table.get_mut(key.as_str()).is_some_and(|value| set_aside_below(value.get_mut(), rest))
}

/// [`set_aside`] below a value: a table, or an array of tables.
fn set_aside_below(value: &mut DeValue, path: &[Step]) -> bool {
    match (value, path) {
        (DeValue::Table(table), _) => set_aside(table, path),
        (DeValue::Array(items), [Step::Index(i), rest @ ..]) => {
            items.get_mut(*i).is_some_and(|item| set_aside_below(item.get_mut(), rest))
        }
        _ => false,
    }
}

/// A path as the study file writes it: `task.kp[1]`.
fn dotted(path: &[Step]) -> String {
    let mut name = String::new();
    for step in path {
        match step {
            Step::Key(key) if name.is_empty() => name.push_str(key),
            Step::Key(key) => {
                name.push('.');
                name.push_str(key);
            }
            Step::Index(i) => name.push_str(&format!("[{i}]")),
        }
    }
    name
}

/// serde's message, with the closest allowed name added when it is an
/// unknown field's (`unknown field `sampels`, expected one of `name`,
/// `samples`, ...`) and one allowed name is near the written one.
pub fn explain(message: &str) -> String {
    match closest_allowed(message) {
        Some(name) => format!("{message}; did you mean `{name}`?"),
        None => message.to_string(),
    }
}

fn closest_allowed(message: &str) -> Option<&str> {
    let (written, rest) = message.strip_prefix("unknown field `")?.split_once('`')?;
    let (_, allowed) = rest.split_once("expected")?;
    // serde quotes every allowed name in backticks, in declaration order.
    allowed
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|name| (strsim::damerau_levenshtein(written, name), name))
        .filter(|&(distance, name)| near(distance, written, name))
        .min_by_key(|&(distance, _)| distance)
        .map(|(_, name)| name)
}

/// Near enough to be a slip: at most one edit in three letters (one for a
/// short name), or the written name whole inside the allowed one
/// (`redraws` for `max_redraws`).
fn near(distance: usize, written: &str, name: &str) -> bool {
    distance <= (written.chars().count() / 3).max(1) || (written.chars().count() >= 3 && name.contains(written))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn errors(text: &str) -> Vec<TextError> {
        toml_study(text).expect_err(text)
    }

    #[test]
    fn every_unknown_field_is_named_with_its_line() {
        let found = errors("sampels = 3\nseed = 1\n[task]\ndtt = 0.1\n[uncertainty.random_matrix]\nsigma_x = 0.2\n");
        let named: Vec<(Option<usize>, Option<&str>)> = found.iter().map(|e| (e.line, e.field.as_deref())).collect();
        assert_eq!(
            named,
            [
                (Some(1), Some("sampels")),
                (Some(4), Some("task.dtt")),
                (Some(6), Some("uncertainty.random_matrix.sigma_x"))
            ]
        );
        assert!(found[0].message.starts_with("unknown field `sampels`, expected one of"), "{}", found[0].message);
        assert!(found[0].message.ends_with("; did you mean `samples`?"), "{}", found[0].message);
        assert!(found[1].message.ends_with("; did you mean `dt`?"), "{}", found[1].message);
        assert!(found[2].message.ends_with("; did you mean `sigma_m`?"), "{}", found[2].message);
    }

    #[test]
    fn wrong_types_are_collected_with_the_unknown_fields() {
        let found = errors("samples = \"many\"\n[task]\nkp = [1, \"x\"]\nspeed = 2\n");
        let fields: Vec<&str> = found.iter().filter_map(|e| e.field.as_deref()).collect();
        assert_eq!(fields, ["samples", "task.kp[1]", "task.speed"]);
        assert!(found[0].message.contains("invalid type: string \"many\""), "{}", found[0].message);
        assert_eq!(found[1].line, Some(3));
    }

    #[test]
    fn an_inline_or_dotted_table_is_searched_too() {
        let found = errors("task = { dt = 0.1, kpp = 2 }\nuncertainty.modle = \"compare\"\n");
        let fields: Vec<&str> = found.iter().filter_map(|e| e.field.as_deref()).collect();
        assert_eq!(fields, ["task.kpp", "uncertainty.modle"]);
        assert!(found[1].message.ends_with("did you mean `model`?"), "{}", found[1].message);
    }

    #[test]
    fn a_syntax_error_is_reported_before_any_field() {
        let found = errors("samples = \nsampels = 3\n");
        assert!(!found.is_empty());
        assert_eq!(found[0].line, Some(1));
        assert!(found.iter().all(|e| e.field.is_none() && !e.message.contains("unknown field")));
    }

    #[test]
    fn errors_are_bounded() {
        let text: String = (0..MAX_REFUSALS + 5).map(|i| format!("bad{i} = 1\n")).collect();
        let found = errors(&text);
        assert_eq!(found.len(), MAX_REFUSALS + 1);
        assert!(found[MAX_REFUSALS].message.contains("more errors not listed"));
    }

    #[test]
    fn a_good_study_reads_as_from_toml() {
        let text = "samples = 4\n[task]\nkp = 16\n[uncertainty.random_matrix]\nsigma_m = 0.1\n";
        assert_eq!(toml_study(text).unwrap(), Study::from_toml(text).unwrap());
    }

    #[test]
    fn only_a_near_name_is_suggested() {
        let far = "unknown field `controller`, expected one of `name`, `samples`, `seed`";
        assert_eq!(explain(far), far);
        let inside = "unknown field `redraws`, expected one of `resample`, `max_redraws`";
        assert!(explain(inside).ends_with("did you mean `max_redraws`?"));
        let two = "unknown field `sed`, expected `seed` or `name`";
        assert!(explain(two).ends_with("did you mean `seed`?"));
        assert_eq!(explain("invalid type: string"), "invalid type: string");
    }
}
