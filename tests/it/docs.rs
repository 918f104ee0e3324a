//! The study file reference must describe every parameter that exists.

use rmuq::mechanism::{AnyMechanism, Mechanism};

#[test]
fn study_reference_lists_every_parameter_of_every_mechanism() {
    let doc = include_str!("../../docs/study.md");
    for kind in AnyMechanism::builtins() {
        assert!(doc.contains(&format!("### `{}` parameters", kind.name())), "no section for {}", kind.name());
        for def in kind.table() {
            let row = format!("| `{}` | {} |", def.name, def.len());
            assert!(doc.contains(&row), "docs/study.md lacks the row for {}.{}", kind.name(), def.name);
        }
    }
}

/// A URDF robot's table is data, named after its links and joints: the
/// reference documents each kind of name, every dispersion and every field
/// a URDF study adds.
#[test]
fn study_reference_lists_every_kind_of_urdf_parameter_and_field() {
    use rmuq::mechanism::urdf::DISPERSIONS;
    use rmuq::serial::{Chain, Dispersions};
    let doc = include_str!("../../docs/study.md");
    assert!(doc.contains("### `urdf` parameters"));
    for urdf in [include_str!("../../examples/robots/planar2r.urdf"), include_str!("../../examples/robots/panda.urdf")]
    {
        let chain = Chain::from_urdf(urdf, None, None).unwrap();
        for p in chain.parameters(&Dispersions::default()).unwrap() {
            // `mass.link1` is documented as `mass.<link>`, `com.link1.x` as `com.<link>.x`.
            let mut parts: Vec<&str> = p.name.split('.').collect();
            parts[1] = if parts[0] == "origin" { "<joint>" } else { "<link>" };
            let pattern = parts.join(".");
            let row = format!("| `{}", pattern.split('.').take(2).collect::<Vec<_>>().join("."));
            assert!(doc.contains(&row), "docs/study.md lacks the row for {pattern}");
            if let Some(axis) = parts.get(2) {
                assert!(doc.contains(&format!("`.{axis}`")) || doc.contains(&format!("{pattern}`")), "{pattern}");
            }
        }
    }
    for name in DISPERSIONS {
        assert!(doc.contains(&format!("`{name} = ")), "docs/study.md lacks the default of dispersion {name}");
    }
    for field in
        ["urdf", "urdf_text", "base_link", "tip_link", "gravity", "gear", "controller", "sigma_g", "dispersion.NAME"]
    {
        assert!(doc.contains(&format!("| `{field}`")), "docs/study.md lacks the row for {field}");
    }
}

/// Every metric a mechanism can report is described where the study file's
/// `metrics` list is.
#[test]
fn study_reference_describes_every_metric() {
    let doc = include_str!("../../docs/study.md");
    let panda = format!(
        "[mechanism]\nkind = \"urdf\"\nurdf_text = '''{}'''\n[task]\nq0 = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]\n\
         q_end = [0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4]\n",
        include_str!("../../examples/robots/panda.urdf")
    );
    let panda = rmuq::validate(&rmuq::Study::from_toml(&panda).unwrap(), &rmuq::Limits::default()).unwrap();
    let mut names: Vec<String> = AnyMechanism::builtins().flat_map(|k| k.metric_names()).collect();
    names.extend(panda.metrics.into_iter().filter(|m| !m.starts_with("q_")));
    for name in names {
        assert!(doc.contains(&format!("`{name}`")), "docs/study.md does not describe the metric {name}");
    }
}
