//! What a new user meets first on the command line: every argument explained, every
//! subcommand's `--help` ending in examples, shell completions and a manual page.

use clap::CommandFactory;
use taskseq::cli::Cli;

fn each(cmd: &clap::Command, path: String, f: &mut impl FnMut(&clap::Command, &str)) {
    f(cmd, &path);
    for sub in cmd.get_subcommands() {
        each(sub, format!("{path} {}", sub.get_name()), f);
    }
}

#[test]
fn every_argument_has_a_help_line_and_every_command_examples() {
    let mut missing = vec![];
    each(&Cli::command(), "taskseq".into(), &mut |cmd, path| {
        for a in cmd.get_arguments() {
            let id = a.get_id().as_str();
            if id != "help" && id != "version" && a.get_help().is_none() {
                missing.push(format!("{path}: `{id}` has no help"));
            }
        }
        let leaf = cmd.get_subcommands().next().is_none() || cmd.get_name() == "sweep";
        if path != "taskseq" && leaf && cmd.get_name() != "help" {
            let after = cmd.get_after_help().map(|h| h.to_string()).unwrap_or_default();
            if !after.starts_with("Example") {
                missing.push(format!("{path}: no examples after --help"));
            }
        }
    });
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn bash_sources_the_completions_and_man_reads_the_page() {
    let bin = env!("CARGO_BIN_EXE_taskseq");
    let script = format!("source <('{bin}' completions bash) && complete -p taskseq");
    let o = std::process::Command::new("bash").args(["-c", &script]).output().expect("bash runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("taskseq"));
    for shell in ["zsh", "fish", "powershell"] {
        let o = std::process::Command::new(bin).args(["completions", shell]).output().unwrap();
        assert!(o.status.success() && !o.stdout.is_empty(), "{shell}");
    }
    let o = std::process::Command::new(bin).arg("man").output().unwrap();
    let page = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && page.contains(".TH taskseq 1") && page.contains(".SH SUBCOMMANDS"), "{page}");
}
