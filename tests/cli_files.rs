//! What `fmt --write` and `run --trace` write, and what they refuse: every file here is made
//! in a temporary folder.

mod common;

use common::taskseq;
use std::os::unix::fs::PermissionsExt;
use std::path::Path;

const MESSY: &str = "import std.moments\nstack[eG,eZ,eAlpha,eR] // order\n";
const TIDY: &str = "import std.moments\nstack [eG, eZ, eAlpha, eR]  // order\n";

fn s(p: &Path) -> String {
    p.to_string_lossy().to_string()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    v.sort();
    v
}

fn mkfifo(p: &Path) {
    assert!(std::process::Command::new("mkfifo").arg(p).status().expect("mkfifo runs").success());
}

#[test]
fn fmt_write_keeps_the_mode_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.task");
    std::fs::write(&f, MESSY).unwrap();
    std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o640)).unwrap();
    assert_eq!(taskseq(&["fmt", "--write", &s(&f)]).0, 0);
    assert_eq!(std::fs::read_to_string(&f).unwrap(), TIDY);
    assert_eq!(std::fs::metadata(&f).unwrap().permissions().mode() & 0o777, 0o640, "mode reset");
    assert_eq!(names(dir.path()), vec!["a.task"], "a temporary file is left behind");
}

#[test]
fn fmt_write_writes_through_a_symlink_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.task");
    let link = dir.path().join("link.task");
    std::fs::write(&real, MESSY).unwrap();
    std::os::unix::fs::symlink("real.task", &link).unwrap();
    assert_eq!(taskseq(&["fmt", "--write", &s(&link)]).0, 0);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert_eq!(std::fs::read_to_string(&real).unwrap(), TIDY);
}

#[test]
fn fmt_write_refuses_what_is_not_a_regular_file() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.task");
    mkfifo(&fifo);
    let (code, _, err) = taskseq(&["fmt", "--write", &s(&fifo)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
}

#[test]
fn fmt_write_follows_no_planted_symlink_in_the_folder() {
    // The old temporary name was predictable (`.a.task.taskseq-tmp-PID`); plant links at
    // likely names pointing at a victim: none may be written through.
    let dir = tempfile::tempdir().unwrap();
    let victim = tempfile::tempdir().unwrap();
    let target = victim.path().join("victim.txt");
    std::fs::write(&target, "precious").unwrap();
    let f = dir.path().join("a.task");
    std::fs::write(&f, MESSY).unwrap();
    for pid in 0..64 {
        std::os::unix::fs::symlink(&target, dir.path().join(format!(".a.task.taskseq-tmp-{pid}"))).unwrap();
    }
    assert_eq!(taskseq(&["fmt", "--write", &s(&f)]).0, 0);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), TIDY);
}

#[test]
fn a_trace_may_not_overwrite_an_input_of_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("x.task");
    std::fs::copy("scripts/generic_limits.task", &script).unwrap();
    let lib = dir.path().join("lib.task");
    let text = std::fs::read_to_string(&script).unwrap();
    std::fs::write(&lib, "let unused_here = 1\n").unwrap();
    std::fs::write(&script, format!("import \"lib.task\"\n{text}")).unwrap();
    let before = std::fs::read_to_string(&script).unwrap();
    let dotted = s(&dir.path().join("sub/../x.task"));
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for trace in [s(&script), dotted, s(&lib)] {
        let (code, out, err) = taskseq(&["run", &s(&script), "--trace", &trace]);
        assert_eq!(code, 2, "{out}{err}");
        assert!(err.contains("is an input of this session"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&script).unwrap(), before, "the script was touched");
    assert_eq!(std::fs::read_to_string(&lib).unwrap(), "let unused_here = 1\n");
}

#[test]
fn a_trace_path_that_is_a_symlink_or_a_fifo_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    let link = dir.path().join("t.jsonl");
    std::os::unix::fs::symlink(&victim, &link).unwrap();
    let (code, _, err) = taskseq(&["run", "scripts/generic_limits.task", "--trace", &s(&link)]);
    assert_eq!(code, 2);
    assert!(err.contains("symlink"), "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    let fifo = dir.path().join("p.jsonl");
    mkfifo(&fifo);
    let (code, _, err) = taskseq(&["run", "scripts/generic_limits.task", "--trace", &s(&fifo)]);
    assert_eq!(code, 2);
    assert!(err.contains("not a regular file"), "{err}");
}

#[test]
fn a_trace_replaces_the_old_one_whole_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.jsonl");
    std::fs::write(&t, "old trace\n").unwrap();
    // Not a trace taskseq wrote: replaced only with --force.
    let (code, _, err) = taskseq(&["run", "scripts/generic_limits.task", "--trace", &s(&t)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("taskseq did not write it") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&t).unwrap(), "old trace\n");
    let (code, out, _) = taskseq(&["run", "scripts/generic_limits.task", "--trace", &s(&t), "--force"]);
    assert_eq!(code, 0, "{out}");
    // A trace taskseq wrote is replaced by the next run without asking.
    let (code, out, _) = taskseq(&["run", "scripts/generic_limits.task", "--trace", &s(&t)]);
    assert_eq!(code, 0, "{out}");
    let text = std::fs::read_to_string(&t).unwrap();
    assert!(!text.contains("old trace"));
    assert!(text.lines().all(|l| serde_json::from_str::<serde_json::Value>(l).is_ok()));
    assert!(!text.contains("incomplete"), "a converged run's trace is complete");
    assert_eq!(names(dir.path()), vec!["t.jsonl"]);
}

#[test]
fn a_failed_run_keeps_its_trace_with_a_last_line_saying_why() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.jsonl");
    let (code, out, _) = taskseq(&["run", "scripts/experiment_c.task", "--variant", "classical", "--trace", &s(&t)]);
    assert_eq!(code, 0, "the variant expects the failure: {out}");
    assert!(out.contains("outcome: failed[R0101]"), "the report is printed: {out}");
    let text = std::fs::read_to_string(&t).unwrap();
    let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(last["incomplete"], true);
    assert_eq!(last["reason"], "failed");
    assert!(last["message"].as_str().unwrap().contains("R0101"), "{last}");
    let csv = dir.path().join("t.csv");
    taskseq(&["run", "scripts/experiment_c.task", "--variant", "classical", "--trace", &s(&csv)]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.lines().last().unwrap().starts_with("# incomplete (failed): failed[R0101]"), "{text}");
}

/// A run that never ends by itself: `b` fights `a` for the same joint.
const ENDLESS: &str = "robot generic { dof: 2 q_min: [-2, -2] q_max: [2, 2] start: [0, 0] }
task a = joint(j: 1, target: 0.5) gain 1
task b = joint(j: 1, target: -0.5) gain 1
stack [a, b]
run { dt: 10 ms, max_steps: 1000000 }
";

/// Starts an endless run with a trace, waits for rows in its temporary file, sends
/// `signal`: the exit code, the report and the trace's lines.
fn interrupt(signal: &str) -> (i32, String, Vec<serde_json::Value>) {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("endless.task");
    std::fs::write(&script, ENDLESS).unwrap();
    let t = dir.path().join("t.jsonl");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(["run", &s(&script), "--steps", "10000000", "--trace", &s(&t)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait (without a time limit of our own) until the streamed rows reach the disk.
    loop {
        let grown = names(dir.path())
            .iter()
            .any(|n| n.ends_with(".partial") && std::fs::metadata(dir.path().join(n)).is_ok_and(|m| m.len() > 100_000));
        if grown {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let sent = std::process::Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let text = std::fs::read_to_string(&t).expect("the trace is kept");
    let rows = text.lines().map(|l| serde_json::from_str(l).expect("every line is whole")).collect();
    assert_eq!(names(dir.path()), vec!["endless.task", "t.jsonl"], "no temporary file is left");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).to_string(), rows)
}

#[test]
fn sigint_ends_the_run_with_its_trace_and_report() {
    let (code, out, rows) = interrupt("-INT");
    assert_eq!(code, 130, "{out}");
    assert!(out.contains("outcome: interrupted after"), "{out}");
    let last = rows.last().unwrap();
    assert_eq!(last["incomplete"], true);
    assert_eq!(last["reason"], "interrupted");
    assert!(last["message"].as_str().unwrap().starts_with("SIGINT"));
    assert!(rows.len() > 100, "the rows so far are kept");
}

#[test]
fn sigterm_ends_the_run_with_exit_143() {
    let (code, out, rows) = interrupt("-TERM");
    assert_eq!(code, 143, "{out}");
    assert!(out.contains("outcome: interrupted"), "{out}");
    assert!(rows.last().unwrap()["message"].as_str().unwrap().starts_with("SIGTERM"));
}

/// A sink that fails after two rows, as a full disk would.
struct FailingSink(usize);

impl taskseq::runtime::TraceSink for FailingSink {
    fn row(&mut self, _: &taskseq::runtime::TraceRow) -> std::io::Result<()> {
        self.0 += 1;
        if self.0 > 2 { Err(std::io::Error::other("No space left on device")) } else { Ok(()) }
    }
}

#[test]
fn a_trace_write_failure_keeps_the_run_going_and_is_reported() {
    let mut s = taskseq::session::Session::new();
    s.load_path("scripts/generic_limits.task").unwrap();
    let planned = s.plan(None, &[]).unwrap();
    let run = taskseq::session::Session::run_plan(planned, &Default::default(), Some(Box::new(FailingSink(0))));
    assert_eq!(run.result.trace_error.as_deref(), Some("No space left on device"));
    assert!(run.passed(), "the run itself goes on to its end");
}

/// Issue 20: `fmt --write` split hard links (a rename gives the path a new file) and could
/// change the owner; the file keeps its links and its owner.
#[test]
fn fmt_write_keeps_hard_links_and_the_owner() {
    use std::os::unix::fs::MetadataExt;
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.task");
    std::fs::write(&f, MESSY).unwrap();
    let other = dir.path().join("other-name.task");
    std::fs::hard_link(&f, &other).unwrap();
    let before = std::fs::metadata(&f).unwrap();
    let (code, _, err) = taskseq(&["fmt", "--write", &s(&f)]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&other).unwrap(), TIDY, "the other link sees the new text");
    let after = std::fs::metadata(&f).unwrap();
    assert_eq!((after.ino(), after.nlink()), (before.ino(), 2));
    assert_eq!((after.uid(), after.gid()), (before.uid(), before.gid()));
    assert_eq!(names(dir.path()), ["other-name.task", "x.task"], "no backup is left");
}

/// Issue 20: `plot --out` wrote into any folder and followed planted symlinks; a folder of
/// the user's files needs --force, and a symlink planted in an output folder is replaced.
#[test]
fn plot_out_writes_only_into_its_own_folders_and_follows_no_planted_symlink() {
    let dir = tempfile::tempdir().unwrap();
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("joints.svg"), "my own figure").unwrap();
    let args = |out: &Path, force: bool| {
        let mut a = vec!["plot".to_string(), "scripts/generic_limits.task".into(), "--out".into(), s(out)];
        if force {
            a.push("--force".into());
        }
        a
    };
    let run = |a: Vec<String>| taskseq(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let (code, _, err) = run(args(&mine, false));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("taskseq did not write") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(mine.join("joints.svg")).unwrap(), "my own figure");
    // Its own folder, with a symlink planted where a figure goes.
    let plots = dir.path().join("plots");
    assert_eq!(run(args(&plots, false)).0, 0);
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    std::fs::remove_file(plots.join("joints.svg")).unwrap();
    std::os::unix::fs::symlink(&victim, plots.join("joints.svg")).unwrap();
    assert_eq!(run(args(&plots, false)).0, 2, "not a file taskseq wrote");
    assert_eq!(run(args(&plots, true)).0, 0);
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(std::fs::read_to_string(plots.join("joints.svg")).unwrap().starts_with("<svg"));
    // An empty --out names no folder.
    let (code, _, err) = run(vec!["plot".into(), "scripts/generic_limits.task".into(), "--out".into(), String::new()]);
    assert_eq!(code, 2);
    assert!(err.contains("empty"), "{err}");
}

/// Issue 20: `sweep --out` followed a symlink planted in its folder (a file outside it was
/// overwritten); the rows' files, streamed as the sweep runs, replace it instead.
#[test]
fn sweep_out_follows_no_symlink_planted_in_its_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let args = ["sweep", "scripts/experiment_a.task", "--samples", "2", "--variant", "base", "--out", &s(&out)];
    assert_eq!(taskseq(&args).0, 0);
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    for name in ["samples.jsonl", "samples.csv", "summary.json"] {
        std::fs::remove_file(out.join(name)).unwrap();
        std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
    }
    // taskseq did not put them there: refused before any run, then replaced with --force.
    let (code, _, err) = taskseq(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("did not write") && err.contains("samples.csv"), "{err}");
    let forced: Vec<&str> = args.iter().copied().chain(["--force"]).collect();
    let (code, _, err) = taskseq(&forced);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    for name in ["samples.jsonl", "samples.csv", "summary.json"] {
        assert!(!std::fs::symlink_metadata(out.join(name)).unwrap().file_type().is_symlink(), "{name}");
    }
    // A folder of the user's own files is not written into without --force.
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "x").unwrap();
    let (code, _, err) = taskseq(&["sweep", "scripts/experiment_a.task", "--samples", "2", "--out", &s(&mine)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(names(&mine), ["notes.txt"]);
}

/// Found by a hostile probe: `plot --out` wrote a figure over an import of the script
/// (named `joints.svg`), with or without --force.
#[test]
fn plot_never_writes_a_figure_over_an_import_of_its_script() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("P");
    std::fs::create_dir(&p).unwrap();
    std::fs::write(p.join("joints.svg"), "let k = 1\n").unwrap();
    let text = std::fs::read_to_string("scripts/generic_limits.task").unwrap();
    std::fs::write(p.join("g.task"), format!("import \"joints.svg\"\n{text}")).unwrap();
    for force in [false, true] {
        let mut args = vec!["plot".to_string(), s(&p.join("g.task")), "--out".into(), s(&p)];
        if force {
            args.push("--force".into());
        }
        let (code, _, err) = taskseq(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("an input of this session"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(p.join("joints.svg")).unwrap(), "let k = 1\n");
    assert_eq!(names(&p), ["g.task", "joints.svg"], "nothing written, no marker left");
}

/// Found by a hostile probe: `sweep merge --out` could name one of the shards it merges
/// (that shard was replaced), and a sweep whose script sits in its --out folder under the
/// name of one of the sweep's files ran every sample, then failed, leaving a partial folder
/// and a marker that later let the script be overwritten without --force.
#[test]
fn sweep_and_merge_refuse_their_inputs_as_outputs_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let part = |i: u8| dir.path().join(format!("p{i}"));
    for i in [1u8, 2] {
        let shard = format!("{i}/2");
        let args = ["sweep", "scripts/experiment_a.task", "--samples", "2", "--shard", &shard, "--out", &s(&part(i))];
        assert_eq!(taskseq(&args).0, 0);
    }
    let before = std::fs::read(part(2).join("samples.jsonl")).unwrap();
    for out in [s(&part(2)), format!("{}/", s(&part(1)))] {
        let (code, _, err) = taskseq(&["sweep", "merge", &s(&part(1)), &s(&part(2)), "--out", &out]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("an input of this command"), "{err}");
    }
    assert_eq!(std::fs::read(part(2).join("samples.jsonl")).unwrap(), before);
    // The script as `samples.csv` of its own --out folder: refused before any run.
    let x = dir.path().join("X");
    std::fs::create_dir(&x).unwrap();
    std::fs::copy("scripts/experiment_a.task", x.join("samples.csv")).unwrap();
    let script = s(&x.join("samples.csv"));
    let (code, out, err) = taskseq(&["--force", "sweep", &script, "--samples", "2", "--out", &s(&x)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("an input of this session") && out.is_empty(), "{out}{err}");
    assert_eq!(names(&x), ["samples.csv"], "no file and no marker left");
}

/// Found by a hostile probe: once a folder was marked as taskseq's, a later command replaced
/// any user file in it (an `index.html` of notes, an edited figure) without --force.
#[test]
fn a_marked_folder_still_keeps_the_files_the_user_put_or_changed_there() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("res");
    let sweep = ["sweep", "scripts/experiment_a.task", "--samples", "2", "--variant", "base", "--out", &s(&res)];
    assert_eq!(taskseq(&sweep).0, 0);
    let plot = ["plot", "scripts/generic_limits.task", "--out", &s(&res)];
    assert_eq!(taskseq(&plot).0, 0, "the sweep's own files are taskseq's");
    std::fs::write(res.join("index.html"), "<h1>my notes</h1>").unwrap();
    let (code, _, err) = taskseq(&plot);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`index.html`") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(res.join("index.html")).unwrap(), "<h1>my notes</h1>");
    assert_eq!(taskseq(&sweep).0, 2, "a rerun of the sweep is refused too");
}

/// A script that is a FIFO (or a device) is refused before anything is read: `check` and
/// `run` once waited for a writer for ever.
#[test]
fn a_script_that_is_not_a_regular_file_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.task");
    mkfifo(&fifo);
    for cmd in ["check", "run"] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq"))
            .args([cmd, &s(&fifo)])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("taskseq starts");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        while child.try_wait().unwrap().is_none() {
            if std::time::Instant::now() > deadline {
                child.kill().unwrap();
                panic!("`taskseq {cmd}` waited on a FIFO");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
        assert!(err.contains("it is a FIFO, not a regular file"), "{cmd}: {err}");
    }
}
