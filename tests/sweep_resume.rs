//! An interrupted sweep keeps its finished runs, marked incomplete, and `--resume DIR`
//! completes it to the bytes of an uninterrupted sweep; `sweep merge` takes an incomplete
//! part and says what is missing.

mod common;

use common::taskseq;
use std::path::Path;
use std::process::{Command, Stdio};

/// A sweep of many quick runs (2 × 1000), so that a signal sent once it has started finds
/// it running.
const SCRIPT: &str = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
let goal = 0.5
task hold = joint(j: 2, target: 0) gain 1 tol 1e-3
task reach = joint(j: 1, target: goal) gain 1 tol 1e-3
stack [hold, reach]
run { dt: 40 ms, max_steps: 300 }
variant classical { remove off }
sweep {
  samples: 1000
  variants: [classical]
  q1: -0.9 .. 0.9
  q2: within(0.2)
  goal: [0.3, 0.95, 1.2]
}
";

const FILES: [&str; 5] = ["sweep.json", "samples.jsonl", "samples.csv", "summary.json", "map.svg"];

/// Starts `taskseq ARGS` as a background job of a shell (which starts it with SIGINT
/// ignored, as any shell without job control does), waits until `marker` exists (the
/// output folder is opened once the signal handlers are in place), sends `signal`, and
/// returns the exit code and stderr of the sweep.
fn interrupted(args: &[&str], folder: &Path, signal: &str) -> (i32, String) {
    let bin = env!("CARGO_BIN_EXE_taskseq");
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script = format!("'{bin}' {} >/dev/null & echo $!; wait $!", quoted.join(" "));
    let mut sh = Command::new("sh")
        .args(["-c", &script])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let mut pid = String::new();
    {
        use std::io::BufRead;
        let stdout = sh.stdout.as_mut().expect("stdout");
        std::io::BufReader::new(stdout).read_line(&mut pid).expect("the pid");
    }
    // The folder is opened (its rows' temporary files made) before the first run.
    let opened = || std::fs::read_dir(folder).is_ok_and(|d| d.count() > 0);
    for _ in 0..6000 {
        if opened() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    if !opened() {
        let _ = Command::new("kill").args(["-KILL", pid.trim()]).status();
        panic!("the sweep never opened its folder");
    }
    let sent = Command::new("kill").args([signal, pid.trim()]).status().expect("kill runs");
    assert!(sent.success());
    let out = sh.wait_with_output().expect("sh ends");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).to_string())
}

fn same_files(a: &Path, b: &Path) {
    for f in FILES {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} of {} differs from the uninterrupted sweep's", a.display());
    }
}

fn finished(stderr: &str) -> usize {
    let n =
        stderr.split("interrupted: ").nth(1).and_then(|t| t.split(' ').next()).unwrap_or_else(|| panic!("{stderr}"));
    n.parse().unwrap_or_else(|_| panic!("{stderr}"))
}

#[test]
fn an_interrupted_sweep_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let d = tempfile::tempdir().unwrap();
    let script = d.path().join("s.task");
    std::fs::write(&script, SCRIPT).unwrap();
    let (s, at) = (script.to_str().unwrap(), |n: &str| d.path().join(n));
    let (part, again, whole) = (at("part"), at("again"), at("whole"));
    let (p, a) = (part.to_str().unwrap(), again.to_str().unwrap());

    // SIGINT to a background job: the runs in flight finish, exit 130.
    let (code, err) = interrupted(&["sweep", s, "--out", p], &part, "-INT");
    assert_eq!(code, 130, "{err}");
    let first = finished(&err);
    assert!(err.contains(" of 2000 runs finished") && err.contains(&format!("--resume {p}")), "{err}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(manifest["incomplete"]["runs"], first);
    assert_eq!(manifest["incomplete"]["of"], 2000);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["incomplete"]["runs"], first);
    assert_eq!(std::fs::read_to_string(part.join("samples.jsonl")).unwrap().lines().count(), first);

    // Resumed into another folder, and that interrupted by SIGTERM: exit 143, the rows of
    // both runs kept.
    let (code, err) = interrupted(&["sweep", s, "--resume", p, "--out", a], &again, "-TERM");
    assert_eq!(code, 143, "{err}");
    assert!(finished(&err) >= first, "{err}");

    // Resumed to the end: the bytes of a sweep never interrupted.
    let (code, table, err) = taskseq(&["sweep", s, "--resume", a]);
    assert_eq!(code, 0, "{err}");
    assert!(!table.contains("INCOMPLETE"), "{table}");
    let (code, whole_table, err) = taskseq(&["sweep", s, "--out", whole.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(table, whole_table);
    same_files(&again, &whole);

    // A resume of another setup is refused, saying what differs.
    let (code, _, err) = taskseq(&["sweep", s, "--resume", p, "--seed", "2"]);
    assert_eq!(code, 2);
    assert!(err.contains("another setup: the seed: 2 in this command, 1 in `"), "{err}");
    let (code, _, err) = taskseq(&["sweep", s, "--resume", p, "--shard", "1/2"]);
    assert_eq!(code, 2);
    assert!(err.contains("the folder holds the whole sweep, this command asks for shard 1/2"), "{err}");
}

/// An incomplete shard (its rows cut and marked as an interrupted sweep marks them) merges
/// into an incomplete sweep that says which samples are missing; `--resume` completes it.
#[test]
fn a_merge_of_an_incomplete_part_is_incomplete_and_resumes() {
    let d = tempfile::tempdir().unwrap();
    let script = d.path().join("s.task");
    std::fs::write(&script, SCRIPT.replace("samples: 1000", "samples: 20")).unwrap();
    let s = script.to_str().unwrap();
    let at = |n: &str| d.path().join(n).to_string_lossy().to_string();
    for i in 1..=2 {
        let (code, _, err) = taskseq(&["sweep", s, "--shard", &format!("{i}/2"), "--out", &at(&format!("p{i}"))]);
        assert_eq!(code, 0, "{err}");
    }
    // Shard 2/2 as if interrupted after 15 of its 20 runs: samples 1, 3 of classical missing.
    let rows = Path::new(&at("p2")).join("samples.jsonl");
    let text = std::fs::read_to_string(&rows).unwrap();
    let kept: Vec<&str> =
        text.lines().enumerate().filter(|(i, _)| ![10, 11, 15, 17, 19].contains(i)).map(|(_, l)| l).collect();
    std::fs::write(&rows, kept.join("\n") + "\n").unwrap();
    let json = Path::new(&at("p2")).join("sweep.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    m["incomplete"] = serde_json::json!({"runs": 15, "of": 20, "reason": "interrupted"});
    std::fs::write(&json, serde_json::to_string_pretty(&m).unwrap()).unwrap();

    let (code, table, err) = taskseq(&["sweep", "merge", &at("p1"), &at("p2"), "--out", &at("merged")]);
    assert_eq!(code, 0, "{err}");
    assert!(table.contains("INCOMPLETE: 35 of 40 runs finished"), "{table}");
    assert!(err.contains("the merged sweep is incomplete: 35 of 40 runs (samples 1 of classical, 3 of classical, 11 of classical, 15 of classical, 19 of classical missing)"), "{err}");
    assert!(err.contains(&format!("{} (15 of 20 runs)", "p2`")), "{err}");
    assert!(err.contains(&format!("--resume {}", at("merged"))), "{err}");
    let (code, _, err) = taskseq(&["sweep", s, "--resume", &at("merged")]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = taskseq(&["sweep", s, "--out", &at("whole")]);
    assert_eq!(code, 0, "{err}");
    same_files(Path::new(&at("merged")), Path::new(&at("whole")));
}

/// Found by a hostile probe: `--resume DIR` read its rows through a symlink planted at
/// `DIR/samples.jsonl` pointing outside the folder.
#[test]
fn resume_reads_no_row_file_through_a_symlink() {
    let dir = tempfile::tempdir().unwrap();
    let r = dir.path().join("r");
    let s = "scripts/experiment_a.task";
    let out = r.to_string_lossy().to_string();
    let args = ["sweep", s, "--samples", "2", "--variant", "base", "--out", &out];
    assert!(Command::new(env!("CARGO_BIN_EXE_taskseq")).args(args).status().unwrap().success());
    let outside = dir.path().join("outside.jsonl");
    std::fs::rename(r.join("samples.jsonl"), &outside).unwrap();
    std::os::unix::fs::symlink(&outside, r.join("samples.jsonl")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(["sweep", s, "--samples", "2", "--variant", "base", "--resume", &out])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("not a regular file"), "{err}");
}
