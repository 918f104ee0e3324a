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
