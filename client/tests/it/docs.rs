//! docs/cli.md must describe every command and every flag the binary has.

use clap::CommandFactory;
use rmuq_client::cli::Cli;

#[test]
fn the_cli_reference_names_every_command_and_flag() {
    let doc = include_str!("../../../docs/cli.md");
    let cli = Cli::command();
    let flags = |cmd: &clap::Command| -> Vec<String> {
        cmd.get_arguments().filter_map(|a| a.get_long()).filter(|l| *l != "help").map(|l| format!("--{l}")).collect()
    };
    for flag in flags(&cli) {
        assert!(doc.contains(&format!("`{flag}")), "docs/cli.md does not describe the global flag {flag}");
    }
    for sub in cli.get_subcommands() {
        let name = sub.get_name();
        assert!(doc.contains(&format!("### `rmuq {name}`")), "docs/cli.md has no section for `rmuq {name}`");
        for flag in flags(sub) {
            assert!(doc.contains(&flag), "docs/cli.md does not mention `rmuq {name} {flag}`");
        }
        let choices = sub.get_arguments().filter(|a| a.get_action().takes_values());
        for value in choices.flat_map(|a| a.get_possible_values()) {
            assert!(
                doc.contains(value.get_name()),
                "docs/cli.md does not mention `{}` of `rmuq {name}`",
                value.get_name()
            );
        }
    }
}

/// The study files the docs' quoted errors come from, where the docs do not
/// show them: the README's `bad.toml`.
const UNSHOWN_STUDIES: &[(&str, &str)] =
    &[("bad.toml", "[uncertainty]\nmodel = \"random_matrix\"\n\n[uncertainty.random_matrix]\nsigma_m = 1.2\n")];

/// The study files a doc shows, each a TOML block whose first line is `# NAME.toml`.
fn shown_studies(doc: &str) -> Vec<(String, String)> {
    doc.split("```toml\n")
        .skip(1)
        .filter_map(|block| {
            let text = block.split("```").next()?;
            let name = text.lines().next()?.strip_prefix("# ")?.trim();
            name.ends_with(".toml").then(|| (name.to_string(), text.to_string()))
        })
        .collect()
}

/// The quoted errors of a doc: each fenced block of `error:` lines, with
/// the command it quotes (`$ rmuq ARGS`), or, without one, `rmuq run
/// FILE --out out` of the file its errors name.
fn quoted_errors(doc: &str) -> Vec<(Vec<String>, Vec<String>)> {
    let mut quotes = Vec::new();
    for block in doc.split("```").skip(1).step_by(2) {
        let mut command: Option<Vec<String>> = None;
        let mut errors = Vec::new();
        for line in block.lines() {
            if let Some(args) = line.strip_prefix("$ rmuq ") {
                if let Some(command) = command.take() {
                    quotes.push((command, std::mem::take(&mut errors)));
                }
                command = Some(args.split_whitespace().map(str::to_string).collect());
            } else if line.starts_with("error: ") {
                errors.push(line.to_string());
            }
        }
        if errors.is_empty() {
            continue;
        }
        let command = command.unwrap_or_else(|| {
            let file = errors[0].trim_start_matches("error: ").split(':').next().unwrap().to_string();
            vec!["run".into(), file, "--out".into(), "out".into()]
        });
        quotes.push((command, errors));
    }
    quotes
}

/// Every error message the README and docs/study.md quote is what `rmuq`
/// prints for that study, line for line: run, not copied.
#[test]
fn the_quoted_error_messages_are_what_rmuq_prints() {
    let docs =
        [("README.md", include_str!("../../../README.md")), ("docs/study.md", include_str!("../../../docs/study.md"))];
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in UNSHOWN_STUDIES
        .iter()
        .map(|(n, t)| (n.to_string(), t.to_string()))
        .chain(docs.iter().flat_map(|(_, d)| shown_studies(d)))
    {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let mut quoted = 0;
    for (doc, text) in docs {
        for (command, errors) in quoted_errors(text) {
            let o = crate::common::rmuq().current_dir(dir.path()).args(&command).output().unwrap();
            let printed: Vec<String> = crate::common::stderr(&o).lines().map(str::to_string).collect();
            assert_eq!(printed, errors, "{doc} quotes `rmuq {}` wrongly", command.join(" "));
            assert_eq!(o.status.code(), Some(2), "an invalid study");
            quoted += 1;
        }
    }
    assert!(quoted >= 3, "the README quotes bad.toml and typo.toml, docs/study.md typo.toml: {quoted} found");
}

/// Without `--server`, the client dials the local socket the docs name:
/// `$XDG_RUNTIME_DIR/rmuq/rmuq.sock`, else `/tmp/rmuq-UID/rmuq.sock` (in
/// the system's temporary directory), and the system service's when only it exists.
#[test]
fn the_documented_default_socket_is_the_one_the_client_dials() {
    assert!(!std::path::Path::new("/run/rmuq/rmuq.sock").exists(), "a system server runs here; this test needs none");
    let dir = tempfile::tempdir().unwrap();
    let uid = rmuq_server::os_user::current_uid();
    let dials = |xdg: Option<&std::path::Path>| {
        let mut cmd = crate::common::rmuq();
        cmd.env("TMPDIR", dir.path()).env_remove("XDG_RUNTIME_DIR");
        if let Some(xdg) = xdg {
            cmd.env("XDG_RUNTIME_DIR", xdg);
        }
        let o = cmd.args(["list"]).output().unwrap();
        assert_eq!(o.status.code(), Some(3), "no server answers: {}", crate::common::stderr(&o));
        crate::common::stderr(&o)
    };
    let own = dir.path().join(format!("rmuq-{uid}/rmuq.sock"));
    assert!(dials(None).contains(&format!("unix://{}", own.display())), "{}", dials(None));
    let xdg = dir.path().join("runtime");
    let err = dials(Some(&xdg));
    assert!(err.contains(&format!("unix://{}", xdg.join("rmuq/rmuq.sock").display())), "{err}");
    for (doc, text) in [
        ("docs/cli.md", include_str!("../../../docs/cli.md")),
        ("README.md", include_str!("../../../README.md")),
        ("docs/python.md", include_str!("../../../docs/python.md")),
    ] {
        for socket in ["`$XDG_RUNTIME_DIR/rmuq/rmuq.sock`", "`/tmp/rmuq-UID/rmuq.sock`", "`/run/rmuq/rmuq.sock`"] {
            assert!(text.contains(socket), "{doc} does not name the default socket {socket}");
        }
    }
}

/// examples/panda.toml's comment on the time step speaks of the integrator
/// the study runs with (a URDF robot's default), and of the explicit step's
/// limit only as that of the other one.
#[test]
fn the_panda_example_names_the_integrator_it_runs_with() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/panda.toml");
    let (_, plan) = rmuq_client::study_file::load(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let comment: Vec<&str> =
        text.lines().take_while(|l| l.starts_with('#')).map(|l| l.trim_start_matches('#').trim()).collect();
    let comment = comment.join(" ");
    let runs = plan.task.integrator.name();
    assert!(comment.contains(&format!("task.integrator at a URDF robot's default, {runs}")), "{comment}");
    assert!(comment.contains("integrator = \"semi_implicit_euler\", whose explicit damping"), "{comment}");
}
