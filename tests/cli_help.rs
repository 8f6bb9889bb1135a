//! What a new user meets first on the command line: every argument explained, every
//! subcommand's `--help` ending in examples, shell completions and a manual page; the
//! README's sample outputs, which are what the commands print, and its cluster recipes.

mod common;

use clap::{CommandFactory, Parser};
use common::readme;
use std::path::Path;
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

/// The README's REPL transcript is made by `tests/repl.rs` (a session in a temporary folder).
const REPL_SAMPLE: &str = "$ taskseq repl scripts/experiment_a.task";

/// Runs a sample block's commands as a user's shell does — `taskseq` (or `cargo run
/// --release --`) is this build's binary, in the crate's root, no colour — and gives the
/// block as they print it: each `$ COMMAND` line, then what it writes to the terminal
/// (stdout and stderr; cargo's own lines aside).
fn run_sample(body: &str, bin_dir: &Path) -> String {
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    let mut got = String::new();
    for line in body.lines().filter_map(|l| l.strip_prefix("$ ")) {
        let cmd =
            line.strip_prefix("cargo run --release -- ").map_or(line.to_string(), |rest| format!("taskseq {rest}"));
        let o = std::process::Command::new("sh")
            .args(["-c", &format!("{{ {cmd}\n}} 2>&1")])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env("PATH", path.as_str())
            .env("NO_COLOR", "1")
            .env_remove("CLICOLOR_FORCE")
            .output()
            .expect("sh runs");
        got += &format!("$ {line}\n{}", String::from_utf8_lossy(&o.stdout));
    }
    got
}

/// Every sample output in the README (each ```text block that starts with `$ COMMAND`: the
/// run at the top, the failure, the QP check's lines, the diagnostic) is what the command
/// prints now, so a change of behaviour — a layer's default, a message — is a README diff.
/// `UPDATE_GOLDEN=1 cargo test --test cli_help readme` rewrites the blocks.
#[test]
fn every_readme_sample_is_what_its_command_prints() {
    let bin_dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_taskseq"), bin_dir.path().join("taskseq")).unwrap();
    let text = std::fs::read_to_string(readme::PATH).unwrap();
    let (mut checked, mut stale) = (vec![], vec![]);
    for b in readme::samples(&text) {
        let first = b.body.lines().next().unwrap_or_default().to_string();
        if first == REPL_SAMPLE {
            continue;
        }
        let got = run_sample(&b.body, bin_dir.path());
        if readme::visible(&got) != readme::visible(&b.body) {
            if readme::bless() {
                readme::rewrite(&first, &got);
            } else {
                stale.push(format!("README:\n{}\nnow:\n{got}", b.body));
            }
        }
        checked.push(first);
    }
    let want = ["run scripts/experiment_c.task", "--variant classical", "--qp-check monitor", "taskseq check "];
    for w in want {
        assert!(checked.iter().any(|c| c.contains(w)), "no README sample runs `{w}`: {checked:?}");
    }
    assert!(stale.is_empty(), "README samples out of date (UPDATE_GOLDEN=1 rewrites them):\n{}", stale.join("\n"));
}

/// The README's Slurm recipe is one a Slurm user can submit: the array, then the merge as a
/// job that waits for every task of the array (`--dependency=afterok:$JOBID`), merging the
/// folders the array writes; each `taskseq` line parses as the CLI's arguments, and each
/// block is valid shell.
#[test]
fn the_readmes_slurm_recipe_merges_after_the_array() {
    let text = std::fs::read_to_string(readme::PATH).unwrap();
    let start = text.find("### One sweep on many machines").expect("the section");
    let section = &text[start..start + text[start..].find("\n## ").unwrap_or(text.len() - start)];
    let blocks: Vec<&str> = section.split("```sh\n").skip(1).filter_map(|b| b.split("```").next()).collect();
    assert!(blocks.len() >= 2, "{section}");
    let all = blocks.concat();
    assert!(all.contains("#SBATCH --array=1-16"), "{all}");
    assert!(all.contains("JOBID=$(sbatch --parsable "), "the array's job id is not kept:\n{all}");
    let merge = all
        .lines()
        .find(|l| l.contains("sbatch --dependency=afterok:$JOBID"))
        .unwrap_or_else(|| panic!("no merge job after the array:\n{all}"));
    assert!(merge.contains("taskseq sweep merge parts/* --out "), "{merge}");
    assert!(all.contains("--out parts/$SLURM_ARRAY_TASK_ID"), "the merge reads another folder than the array writes");
    // Every taskseq line, its variables set as a job sees them, parses (a stand-in prints
    // the arguments the shell gives it).
    let mut parsed = 0;
    for block in &blocks {
        let o = std::process::Command::new("bash").args(["-n", "-c", block]).output().unwrap();
        assert!(o.status.success(), "not valid shell:\n{block}\n{}", String::from_utf8_lossy(&o.stderr));
        let joined = block.replace("\\\n", " ");
        for line in joined.lines() {
            let Some(i) = line.find("taskseq ") else { continue };
            let cmd = line[i..].trim_end().trim_end_matches('\'');
            let script =
                format!("taskseq() {{ printf '%s\\n' \"$@\"; }}; SLURM_ARRAY_TASK_ID=3; JOB_COMPLETION_INDEX=2; {cmd}");
            let o = std::process::Command::new("bash").args(["-c", &script]).output().unwrap();
            let args: Vec<String> = String::from_utf8_lossy(&o.stdout).lines().map(String::from).collect();
            let parse = Cli::try_parse_from(std::iter::once("taskseq".to_string()).chain(args.clone()));
            assert!(parse.is_ok(), "`{cmd}` does not parse: {args:?}");
            parsed += 1;
        }
    }
    assert!(parsed >= 3, "only {parsed} taskseq lines in {blocks:?}");
}
