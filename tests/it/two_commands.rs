//! The README's two commands are the ones that work: the main one runs the
//! paper's study, the test command is what CI runs, and the test command
//! refuses to go on, naming the package, where it cannot install one.

use std::path::Path;
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The one-line `sh` blocks of the README's "Two commands" section.
fn two_commands() -> Vec<String> {
    let readme = read("README.md");
    let section = readme.split("\n## Two commands\n").nth(1).expect("README has a `## Two commands` section");
    let section = section.split("\n## ").next().unwrap();
    let blocks: Vec<&str> = section.split("```sh\n").skip(1).map(|b| b.split("```").next().unwrap()).collect();
    blocks.iter().map(|b| b.trim().to_string()).collect()
}

#[test]
fn the_readme_gives_two_commands_the_main_study_and_the_test_command_ci_runs() {
    let commands = two_commands();
    assert_eq!(commands.len(), 2, "README's Two commands section has {} sh blocks: {commands:?}", commands.len());
    assert!(commands.iter().all(|c| !c.contains('\n')), "each of the two is one command: {commands:?}");

    let main = &commands[0];
    assert_eq!(main, "cargo run --release --bin rmuq -- run examples/paper.toml --out paper-out");
    assert!(root().join("examples/paper.toml").is_file());

    let test = &commands[1];
    assert_eq!(test, "./tests/run");
    let ci = read(".ci/run");
    assert!(ci.lines().any(|l| l.trim() == test), ".ci/run does not call the README's test command `{test}`");
    assert!(
        !ci.lines().any(|l| l.trim_start().starts_with("cargo test")),
        ".ci/run runs cargo test beside the README's command: the two could drift"
    );
    let script = read("tests/run");
    assert!(script.contains("set -- --workspace") && script.ends_with("exec cargo test \"$@\"\n"));
}

/// Where nothing can be installed (here: not root, no sudo), the test
/// command names what is missing and how to install it, and fails before
/// any test runs.
#[test]
fn the_test_command_fails_naming_the_package_it_cannot_install() {
    let script = root().join("tests/run");
    let uid = Command::new("id").arg("-u").output().expect("id -u");
    let mut command = if String::from_utf8_lossy(&uid.stdout).trim() == "0" {
        let mut c = Command::new("runuser");
        c.args(["-u", "nobody", "--"]).arg(&script);
        c
    } else {
        Command::new(&script)
    };
    let out = command.arg("--setup-only").env("CHROMIUM", "/nonexistent/chromium").output().expect("tests/run starts");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(stderr.contains("Debian's chromium is missing (the dashboard's browser tests"), "{stderr}");
    assert!(stderr.contains("apt-get install -y chromium"), "{stderr}");
}
