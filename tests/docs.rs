//! The study file reference must describe every parameter that exists.

use rmuq::mechanism::{AnyMechanism, Mechanism};

#[test]
fn study_reference_lists_every_parameter_of_every_mechanism() {
    let doc = include_str!("../docs/study.md");
    for kind in AnyMechanism::builtins() {
        assert!(doc.contains(&format!("### `{}` parameters", kind.name())), "no section for {}", kind.name());
        for def in kind.table() {
            let row = format!("| `{}` | {} |", def.name, def.len());
            assert!(doc.contains(&row), "docs/study.md lacks the row for {}.{}", kind.name(), def.name);
        }
    }
}
