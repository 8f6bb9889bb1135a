//! A sweep's sizes are bounded before anything is drawn, its memory does not grow with the
//! samples, and its outputs hold only finite numbers and properly quoted CSV.

mod common;

use common::taskseq;
use std::process::Command;

const SCRIPT: &str = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
let goal = 0.5
task hold = joint(j: 2, target: 0) gain 1 tol 1e-3
task reach = joint(j: 1, target: goal) gain 1 tol 1e-3
stack [hold, reach]
run { dt: 40 ms, max_steps: 300 }
sweep {
  samples: 24
  q1: -0.9 .. 0.9
  q2: within(0.2)
  goal: [0.3, 0.95, 1.2]
}
";

fn script(text: &str) -> (tempfile::TempDir, String) {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("s.task");
    std::fs::write(&p, text).unwrap();
    let p = p.to_string_lossy().to_string();
    (d, p)
}

#[test]
fn a_sample_count_over_the_limit_is_refused_before_anything_is_drawn() {
    let (_d, s) = script(SCRIPT);
    // Was a 103 GB allocation and an abort.
    let (code, _, err) = taskseq(&["sweep", &s, "--samples", "4294967297"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--samples 4294967297 is over the limit of 10000000 samples"), "{err}");
    // A grid has every combination of its axes' points: 3 goals × 1826² points here.
    let (_g, grid) = script(&SCRIPT.replace("samples: 24", "samples: 24\n  sampling: grid"));
    let (code, _, err) = taskseq(&["sweep", &grid, "--samples", "10000000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the grid of this sweep has 10002828 samples, over the limit of 10000000"), "{err}");
}

#[test]
fn values_past_the_finite_numbers_are_refused_by_name() {
    let (d, s) = script(SCRIPT);
    let out = d.path().join("out");
    // Was `null` and `inf` in samples.jsonl and samples.csv.
    let (code, _, err) =
        taskseq(&["sweep", &s, "--vary", "q1: -1e308 .. 1e308", "--samples", "3", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the values of `q1` would not all be finite numbers"), "{err}");
    assert!(err.contains("q1: -1e308 .. 1e308"), "the field is shown: {err}");
    assert!(!out.exists(), "nothing is written");
    // A range of finite width is fine, and every number written is finite.
    let (code, _, err) =
        taskseq(&["sweep", &s, "--vary", "q1: -1e300 .. 1e300", "--samples", "3", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for f in ["samples.jsonl", "summary.json", "sweep.json", "samples.csv"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(!text.contains("null") && !text.contains("inf") && !text.contains("NaN"), "{f}: {text}");
    }
}

#[test]
fn an_empty_out_is_refused_and_nothing_is_written() {
    let (d, s) = script(SCRIPT);
    let work = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(["sweep", &s, "--samples", "2", "--out", ""])
        .current_dir(work.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("the folder's path is empty"), "{err}");
    assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0, "was written into the working folder");
    drop(d);
}

/// A reason with commas (a dot's pixel position) is one quoted CSV field.
#[test]
fn a_reason_with_a_comma_stays_one_field_of_samples_csv() {
    let d = tempfile::tempdir().unwrap();
    let c = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/experiment_c.task");
    let out = d.path().join("out");
    let args = ["sweep", c, "--samples", "1", "--variant", "base", "--vary", "camera.y: [0.2 m]"];
    let (code, _, err) = taskseq(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    let mut read = csv::Reader::from_reader(text.as_bytes());
    let width = read.headers().unwrap().len();
    let row = read.records().next().expect("one row").unwrap();
    assert_eq!(row.len(), width, "{text}");
    let reason = &row[width - 5];
    assert!(reason.starts_with("at the start: dot 1 left the image at (") && reason.contains(", "), "{text}");
}

/// Experiment C with 10⁷ samples: the sweep starts at once (the samples are drawn one at
/// a time, not all up front) with little memory, and SIGTERM ends it with its finished
/// runs written and marked incomplete.
#[cfg(target_os = "linux")]
#[test]
fn ten_million_samples_start_in_little_memory_and_stop_on_sigterm() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let c = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/experiment_c.task");
    let mut child = Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(["sweep", c, "--samples", "10000000", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    // The folder is made when the sweep opens it, its rows' files as they start.
    let started = || std::fs::read_dir(&out).is_ok_and(|d| d.count() > 0);
    for _ in 0..6000 {
        if started() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // Before, every sample was drawn before the folder was opened (480 MB of values).
    if !started() {
        let _ = child.kill();
        panic!("the sweep never opened its folder");
    }
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM");
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert!(kb < 100 * 1024, "peak memory {kb} kB at the start of the sweep");
    assert_eq!(done.status.code(), Some(143), "{err}");
    assert!(err.contains(" of 30000000 runs finished"), "{err}");
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(m["incomplete"]["of"], 30_000_000);
    assert_eq!(m["samples"], 10_000_000);
    assert!(out.join(".taskseq-output").is_file(), "the folder is marked as taskseq's once written");
}
