//! `taskseq sweep merge` refuses parts of different setups (which part, in what) and rows
//! that contradict themselves, and names the shard or samples that are missing.

mod common;

use common::taskseq;
use std::path::{Path, PathBuf};

/// The generic robot of tests/sweep.rs, with its gain in a `let` and its goal's tolerance
/// in an import; `hold: never`, so that the goal past the limit fails (a row to contradict).
const SCRIPT: &str = "import \"lib.task\"
robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
let goal = 0.5
let k = 1
task hold = joint(j: 2, target: 0) gain k tol tolerance
task reach = joint(j: 1, target: goal) gain k tol tolerance
stack [hold, reach]
remove { hold: never }
run { dt: 40 ms, max_steps: 300 }
sweep {
  samples: 12
  q1: -0.9 .. 0.9
  goal: [0.3, 0.95, 1.2]
}
";

struct Setup {
    dir: tempfile::TempDir,
}

impl Setup {
    fn new() -> Setup {
        let dir = tempfile::tempdir().expect("a temporary folder");
        std::fs::write(dir.path().join("s.task"), SCRIPT).unwrap();
        std::fs::write(dir.path().join("lib.task"), "let tolerance = 1e-3\n").unwrap();
        Setup { dir }
    }

    fn path(&self, name: &str) -> String {
        self.dir.path().join(name).to_string_lossy().to_string()
    }

    /// Runs shard `i/n` into the folder `out`, with extra arguments.
    fn shard(&self, i: usize, n: usize, out: &str, extra: &[&str]) {
        let (s, o, shard) = (self.path("s.task"), self.path(out), format!("{i}/{n}"));
        let mut args = vec!["sweep", &s, "--shard", &shard, "--out", &o];
        args.extend(extra);
        let (code, _, err) = taskseq(&args);
        assert_eq!(code, 0, "{err}");
    }

    fn merge(&self, parts: &[&str]) -> (i32, String, String) {
        let paths: Vec<String> = parts.iter().map(|p| self.path(p)).collect();
        let mut args = vec!["sweep", "merge"];
        args.extend(paths.iter().map(String::as_str));
        taskseq(&args)
    }

    fn rows(&self, part: &str) -> PathBuf {
        self.dir.path().join(part).join("samples.jsonl")
    }
}

#[test]
fn parts_run_with_another_set_are_not_merged() {
    let t = Setup::new();
    t.shard(1, 2, "p1", &[]);
    t.shard(2, 2, "p2", &["--set", "k=0.5"]);
    let (code, out, err) = t.merge(&["p1", "p2"]);
    assert_eq!(code, 2, "merged: {out}");
    assert!(err.contains("p2` is not a part of the sweep in"), "{err}");
    assert!(err.contains("the overrides: --set 'k=0.5' in"), "{err}");
    assert!(out.is_empty(), "{out}");
}

#[test]
fn parts_of_an_edited_script_or_import_are_not_merged() {
    let t = Setup::new();
    t.shard(1, 2, "p1", &[]);
    t.shard(2, 2, "p2", &[]);
    // Same name, other text: the gain of both tasks halved.
    std::fs::write(t.dir.path().join("s.task"), SCRIPT.replace("let k = 1", "let k = 0.5")).unwrap();
    t.shard(2, 2, "p2_edited", &[]);
    let (code, _, err) = t.merge(&["p1", "p2_edited"]);
    assert_eq!(code, 2);
    assert!(err.contains("the script's text (`"), "{err}");
    std::fs::write(t.dir.path().join("s.task"), SCRIPT).unwrap();
    std::fs::write(t.dir.path().join("lib.task"), "let tolerance = 1e-2\n").unwrap();
    t.shard(2, 2, "p2_import", &[]);
    let (code, _, err) = t.merge(&["p1", "p2_import"]);
    assert_eq!(code, 2);
    assert!(err.contains("an import's text (`") && err.contains("lib.task"), "{err}");
    // The untouched parts still merge.
    let (code, _, err) = t.merge(&["p2", "p1"]);
    assert_eq!(code, 0, "{err}");
}

/// A change to one line of a part's rows.
type Edit = Box<dyn Fn(&str) -> String>;

/// Replaces line `n` (from 0) of a part's rows.
fn edit_row(path: &Path, n: usize, edit: impl Fn(&str) -> String) {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<String> =
        text.lines().enumerate().map(|(i, l)| if i == n { edit(l) } else { l.to_string() }).collect();
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

#[test]
fn rows_that_contradict_themselves_are_refused() {
    let t = Setup::new();
    t.shard(1, 2, "p1", &[]);
    t.shard(2, 2, "p2", &[]);
    let text = std::fs::read_to_string(t.rows("p2")).unwrap();
    let failed = text.lines().position(|l| l.contains("\"outcome\":\"failed\"")).expect("a goal of 1.2 fails");
    let clean = text.clone();
    let set = |key: &'static str, value: serde_json::Value| {
        move |l: &str| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v[key] = value.clone();
            v.to_string()
        }
    };
    let cases: [(&str, Edit); 4] = [
        ("`ok: true` contradicts its outcome `failed`", Box::new(set("ok", true.into()))),
        ("the sweep has samples 0 to 11", Box::new(set("sample", 99.into()))),
        ("is out of order or given twice", Box::new(|l: &str| format!("{l}\n{l}"))),
        ("is not a sample of shard 2/2", Box::new(set("sample", 2.into()))),
    ];
    for (want, edit) in cases {
        std::fs::write(t.rows("p2"), &clean).unwrap();
        let line = if want.contains("shard") { 0 } else { failed };
        edit_row(&t.rows("p2"), line, edit);
        let (code, out, err) = t.merge(&["p1", "p2"]);
        assert_eq!(code, 2, "{want}: merged {out}");
        assert!(err.contains(want) && err.contains("samples.jsonl` line"), "{want}: {err}");
    }
}

#[test]
fn a_missing_shard_or_cut_part_is_named() {
    let t = Setup::new();
    for i in 1..=3 {
        t.shard(i, 3, &format!("p{i}"), &[]);
    }
    let (code, _, err) = t.merge(&["p1", "p3"]);
    assert_eq!(code, 2);
    assert!(err.contains("a shard is missing: 2/3 (shard 2/3 holds samples 1, 4, 7, 10 of 12)"), "{err}");
    let (code, _, err) = t.merge(&["p1", "p2", "p2", "p3"]);
    assert_eq!(code, 2);
    assert!(err.contains("shard 2/3 is given twice"), "{err}");
    // A part whose rows were cut (and not marked incomplete) is refused, by name.
    let text = std::fs::read_to_string(t.rows("p3")).unwrap();
    let cut: Vec<&str> = text.lines().take(3).collect();
    std::fs::write(t.rows("p3"), cut.join("\n") + "\n").unwrap();
    let (code, _, err) = t.merge(&["p1", "p2", "p3"]);
    assert_eq!(code, 2);
    assert!(err.contains("p3` holds 3 of its 4 runs but is not marked incomplete"), "{err}");
}

/// Sets `key` of line `n` of a part's rows (a JSON edit).
fn set_field(path: &Path, n: usize, key: &str, value: serde_json::Value) {
    edit_row(path, n, |l| {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
        v[key] = value.clone();
        v.to_string()
    });
}

#[test]
fn rows_that_contradict_the_sweep_are_refused_by_part_sample_and_what() {
    let t = Setup::new();
    t.shard(1, 2, "p1", &[]);
    t.shard(2, 2, "p2", &[]);
    let clean = std::fs::read_to_string(t.rows("p2")).unwrap();
    let first: serde_json::Value = serde_json::from_str(clean.lines().next().unwrap()).unwrap();
    assert_eq!(first["sample"], 1);
    let value = first["values"][0].as_f64().unwrap();
    // A value moved, even by the last bit.
    for moved in [-0.5, f64::from_bits(value.to_bits() + 1)] {
        std::fs::write(t.rows("p2"), &clean).unwrap();
        let mut values = first["values"].clone();
        values[0] = moved.into();
        set_field(&t.rows("p2"), 0, "values", values);
        let (code, out, err) = t.merge(&["p1", "p2"]);
        assert_eq!(code, 2, "merged: {out}");
        assert!(err.contains("p2/samples.jsonl` line 1: sample 1 of `base`: value 1 (`q1`)"), "{err}");
        assert!(err.contains(&format!("is {moved:?}, but the sweep's sample 1 has {value:?}")), "{err}");
    }
    // Iterations past the budget (`max_steps: 300`).
    std::fs::write(t.rows("p2"), &clean).unwrap();
    set_field(&t.rows("p2"), 0, "iterations", 99_999_999.into());
    let (code, out, err) = t.merge(&["p1", "p2"]);
    assert_eq!(code, 2, "merged: {out}");
    assert!(err.contains("sample 1 of `base`: 99999999 iterations, over the budget of 300"), "{err}");
    // The untouched rows still merge.
    std::fs::write(t.rows("p2"), &clean).unwrap();
    let (code, _, err) = t.merge(&["p1", "p2"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_part_whose_recorded_draw_or_budget_was_edited_is_not_merged() {
    let t = Setup::new();
    t.shard(1, 2, "p1", &[]);
    t.shard(2, 2, "p2", &[]);
    let path = t.dir.path().join("p2").join("sweep.json");
    let clean = std::fs::read_to_string(&path).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit); 2] = [
        ("the axes' values", |m| m["draw"][0]["values"]["range"][0] = (-0.5).into()),
        ("the iteration budgets: 99999999", |m| m["budgets"][0] = 99_999_999.into()),
    ];
    for (want, edit) in edits {
        let mut m: serde_json::Value = serde_json::from_str(&clean).unwrap();
        edit(&mut m);
        std::fs::write(&path, m.to_string()).unwrap();
        let (code, out, err) = t.merge(&["p1", "p2"]);
        assert_eq!(code, 2, "merged: {out}");
        assert!(err.contains(want), "{want}: {err}");
        // The edited part alone: its fingerprint no longer matches.
        let (code, _, err) = t.merge(&["p2"]);
        assert_eq!(code, 2);
        assert!(err.contains("was edited"), "{err}");
    }
}

#[test]
fn text_from_a_part_is_escaped_in_merge_errors() {
    let t = Setup::new();
    t.shard(1, 2, "p1", &[]);
    t.shard(2, 2, "p2", &[]);
    let path = t.dir.path().join("p2").join("sweep.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    m["script"] = "a\u{1b}[31m.task".into();
    std::fs::write(&path, m.to_string()).unwrap();
    let (code, _, err) = t.merge(&["p1", "p2"]);
    assert_eq!(code, 2);
    assert!(err.contains("a\\x1b[31m.task") && !err.contains('\u{1b}'), "{err:?}");
    t.shard(2, 2, "p2", &["--force"]);
    let clean = std::fs::read_to_string(t.rows("p2")).unwrap();
    let edits: [(&str, Edit); 3] = [
        (
            "unknown outcome `x\\x1b[2J`",
            Box::new(|l: &str| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                v["outcome"] = "x\u{1b}[2J".into();
                v.to_string()
            }),
        ),
        ("unknown field `y\\x1b[2J`", Box::new(|l: &str| l.replacen('{', "{\"y\\u001b[2J\":1,", 1))),
        ("no variant `z\\x1b]0;`", Box::new(|l: &str| l.replace("\"base\"", "\"z\\u001b]0;\""))),
    ];
    for (want, edit) in edits {
        std::fs::write(t.rows("p2"), &clean).unwrap();
        edit_row(&t.rows("p2"), 0, edit);
        let (code, _, err) = t.merge(&["p1", "p2"]);
        assert_eq!(code, 2, "{want}");
        assert!(err.contains(want) && !err.contains('\u{1b}'), "{want}: {err:?}");
    }
    // A sweep.json with an unknown field: the serde error names it, escaped.
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    m["w\u{1b}[31m"] = 1.into();
    std::fs::write(&path, m.to_string()).unwrap();
    let (code, _, err) = t.merge(&["p1", "p2"]);
    assert_eq!(code, 2);
    assert!(err.contains("w\\x1b[31m") && !err.contains('\u{1b}'), "{err:?}");
}

/// Found by a hostile probe: the setup compared by merge and --resume included how the
/// script's path was typed (`servo.task` against `./servo.task`), though the texts are one.
#[test]
fn a_script_spelled_another_way_is_the_same_setup() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy("scripts/experiment_a.task", dir.path().join("a.task")).unwrap();
    let run = |script: &str, shard: &str, out: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq"))
            .args(["sweep", script, "--samples", "2", "--variant", "base", "--shard", shard, "--out", out])
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run("a.task", "1/2", "p1");
    let abs = dir.path().join("a.task").to_string_lossy().to_string();
    run(&abs, "2/2", "p2");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(["sweep", "merge", "p1", "p2", "--out", "m"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
