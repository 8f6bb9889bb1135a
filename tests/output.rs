//! Output that cannot be written: a closed pipe ends quietly with the command's own exit
//! code (as `rg` does); any other failure is one line on stderr and exit 2, never a panic.

use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_taskseq"))
}

/// stdout is a pipe whose reading end is already closed (`| head -1` once head is done).
fn closed_pipe() -> Stdio {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    Stdio::from(writer)
}

/// The command with a file size limit of 0 and SIGXFSZ ignored (as a full disk, every
/// write to a file fails: EFBIG), and `stream` (1 stdout, 2 stderr) going to a file made in
/// a temporary folder.
fn full_disk(dir: &tempfile::TempDir, args: &[&str], stream: u8) -> Command {
    let mut cmd = Command::new("sh");
    cmd.arg("-c").arg("trap '' XFSZ; ulimit -f 0; exec \"$0\" \"$@\"").arg(env!("CARGO_BIN_EXE_taskseq")).args(args);
    let file = std::fs::File::create(dir.path().join(format!("out{stream}"))).unwrap();
    if stream == 1 {
        cmd.stdout(file);
    } else {
        cmd.stderr(file);
    }
    cmd
}

fn run(cmd: &mut Command) -> (i32, String) {
    let out = cmd.output().expect("taskseq runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).to_string())
}

#[test]
fn a_closed_pipe_ends_quietly_with_the_commands_exit_code() {
    let cases: [(&[&str], i32); 4] = [
        (&["check", "--format", "json", "tests/golden/check/five_mistakes.task"], 1),
        (&["check", "--format", "json", "scripts/servo.task"], 0),
        (&["run", "scripts/generic_limits.task"], 0),
        (&["fmt", "scripts/servo.task"], 0),
    ];
    for (args, want) in cases {
        let (code, err) = run(bin().args(args).stdout(closed_pipe()));
        assert_eq!(code, want, "{args:?}: {err}");
        assert!(!err.contains("panicked") && !err.contains("error"), "{args:?} complained: {err}");
    }
}

#[test]
fn any_other_write_failure_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["check", "--format", "json", "scripts/servo.task"][..],
        &["run", "scripts/generic_limits.task"],
        &["run", "scripts/generic_limits.task", "--format", "json"],
        &["fmt", "scripts/servo.task"],
    ] {
        let (code, err) = run(&mut full_disk(&dir, args, 1));
        assert_eq!(code, 2, "{args:?} lost its output: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: cannot write the output"), "{args:?}: {err}");
    }
    // Diagnostics to a stderr that cannot be written: exit 2, no panic (101).
    assert!(std::fs::read(dir.path().join("out1")).unwrap().is_empty());
    let (code, _) = run(&mut full_disk(&dir, &["check", "tests/golden/check/five_mistakes.task"], 2));
    assert_eq!(code, 2);
}

/// Issue 20: when the disk fills during a run, the trace's last line (saying why it ends)
/// could itself be cut off; whole rows are dropped to make room, so every line is whole
/// and the last one is the marker.
#[test]
fn a_trace_cut_by_a_full_disk_ends_in_a_whole_marker_line() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.jsonl");
    // 4 blocks of 512 bytes: the header and a few rows fit, the run's rows do not.
    let mut cmd = Command::new("sh");
    cmd.arg("-c").arg("trap '' XFSZ; ulimit -f 4; exec \"$0\" \"$@\"").arg(env!("CARGO_BIN_EXE_taskseq")).args([
        "run",
        "scripts/generic_limits.task",
        "--trace",
        &t.to_string_lossy(),
    ]);
    let (code, err) = run(&mut cmd);
    assert_eq!(code, 2, "{err}");
    let text = std::fs::read_to_string(&t).expect("the trace is kept");
    assert!(text.ends_with('\n'));
    let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).expect("a whole line")).collect();
    let last = lines.last().unwrap();
    assert_eq!(last["incomplete"], true, "{text}");
    assert_eq!(last["reason"], "write_error");
    assert!(lines.len() >= 2, "the header is kept");
}
