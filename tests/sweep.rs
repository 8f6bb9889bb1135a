//! `taskseq sweep`: the same results whatever the threads or shards, shards that merge into
//! the unsharded sweep byte for byte, outcomes that a user can check by hand.

mod common;

use common::taskseq;
use taskseq::session::Session;
use taskseq::sweep::{self, SweepOptions};

/// A redundant generic robot: `reach` heads into joint 1's band, so layer 2 removes it,
/// and the start decides whether the protected `hold` keeps enough room.
const SCRIPT: &str = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
let goal = 0.5
task hold = joint(j: 2, target: 0) gain 1 tol 1e-3
task reach = joint(j: 1, target: goal) gain 1 tol 1e-3
stack [hold, reach]
run { dt: 40 ms, max_steps: 300 }
variant classical { remove off }
sweep {
  samples: 24
  variants: [classical]
  q1: -0.9 .. 0.9
  q2: within(0.2)
  goal: [0.3, 0.95, 1.2]
}
";

fn dir() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary folder")
}

fn sweep_in(d: &std::path::Path, opts: &SweepOptions) -> sweep::SweepRun {
    let path = d.join("s.task");
    std::fs::write(&path, SCRIPT).unwrap();
    let mut s = Session::new();
    s.load_path(path.to_str().unwrap()).unwrap();
    sweep::run(&mut s, "s.task", opts).unwrap_or_else(|e| panic!("{e:?}"))
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let d = dir();
    let opts = SweepOptions::default();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| sweep_in(d.path(), &opts));
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| sweep_in(d.path(), &opts));
    assert_eq!(one, two);
    assert_eq!(one.rows.len(), 48, "24 samples × (base + classical)");
    // With no constraint declared, a goal past the limit (1.2) drives joint 1 towards it:
    // the full scheme holds still one period before (safe first: the budget runs out with
    // nothing crossed), the classical law crosses it; every other goal is reached.
    for r in &one.rows {
        let goal = r.values[2];
        match (goal, r.variant.as_str()) {
            (g, "base") if g > 1.0 => assert_eq!(r.outcome, "budget_exhausted", "{r:?}"),
            (g, _) if g > 1.0 => {
                assert_eq!((r.outcome.as_str(), r.reason.as_deref()), ("failed", Some("joint_limit")), "{r:?}")
            }
            _ => assert!(r.ok, "{r:?}"),
        }
    }
}

#[test]
fn merged_shards_equal_the_unsharded_sweep_byte_for_byte() {
    let d = dir();
    let script = d.path().join("s.task");
    std::fs::write(&script, SCRIPT).unwrap();
    let s = script.to_str().unwrap();
    let out = |name: &str| d.path().join(name).to_string_lossy().to_string();
    let (code, table, err) = taskseq(&["sweep", s, "--out", &out("whole")]);
    assert_eq!(code, 0, "{err}");
    assert!(table.contains("classical"), "{table}");
    for i in 1..=3 {
        let (code, _, err) = taskseq(&["sweep", s, "--shard", &format!("{i}/3"), "--out", &out(&format!("part{i}"))]);
        assert_eq!(code, 0, "{err}");
    }
    let (code, merged_table, err) =
        taskseq(&["sweep", "merge", &out("part1"), &out("part2"), &out("part3"), "--out", &out("merged")]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(merged_table, table);
    for f in ["sweep.json", "samples.jsonl", "samples.csv", "summary.json", "map.svg"] {
        let a = std::fs::read(d.path().join("whole").join(f)).unwrap();
        let b = std::fs::read(d.path().join("merged").join(f)).unwrap();
        assert!(a == b, "{f} differs after merging");
    }
    // A missing shard is an error, not a smaller sweep.
    let (code, _, err) = taskseq(&["sweep", "merge", &out("part1"), &out("part2")]);
    assert_eq!(code, 2);
    assert!(err.contains("a shard is missing"), "{err}");
}

#[test]
fn the_command_line_varies_and_reports_json() {
    let d = dir();
    let script = d.path().join("s.task");
    std::fs::write(&script, SCRIPT).unwrap();
    let s = script.to_str().unwrap();
    let (code, json, err) = taskseq(&["sweep", s, "--vary", "goal: [0.3]", "--samples", "5", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("valid JSON");
    let base = &v["variants"][0];
    assert_eq!(
        (base["variant"].as_str(), base["runs"].as_u64(), base["ok"].as_u64()),
        (Some("base"), Some(5), Some(5))
    );
    let ci = base["ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() > 0.5 && ci[1].as_f64().unwrap() == 1.0, "Wilson interval of 5/5: {ci:?}");
    // `--variant base` is the script alone: no variant beside it.
    let (code, json, err) = taskseq(&["sweep", s, "--samples", "3", "--variant", "base", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("valid JSON");
    let names: Vec<&str> = v["variants"].as_array().unwrap().iter().filter_map(|x| x["variant"].as_str()).collect();
    assert_eq!(names, ["base"]);
    // Bad input: a usage error with the reason.
    let (code, _, err) = taskseq(&["sweep", s, "--shard", "4/3"]);
    assert_eq!(code, 2);
    assert!(err.contains("--shard takes I/N"), "{err}");
    let (code, _, err) = taskseq(&["sweep", s, "--vary", "q7: 0 .. 1"]);
    assert_eq!(code, 1);
    assert!(err.contains("the robot has no joint 7"), "{err}");
}

/// `--replay K` runs one sample alone: its start as a script writes it, then the report
/// `taskseq run` would print, with the outcome the sweep recorded for that sample.
#[test]
fn a_replayed_sample_prints_its_start_and_ends_as_the_sweep_said() {
    let d = dir();
    let rows = sweep_in(d.path(), &SweepOptions::default()).rows;
    let s = d.path().join("s.task");
    let s = s.to_str().unwrap();
    for variant in ["base", "classical"] {
        let (failed, ok) = (
            rows.iter().find(|r| r.variant == variant && r.outcome == "budget_exhausted"),
            rows.iter().find(|r| r.variant == variant && r.ok),
        );
        for row in [failed, ok].into_iter().flatten() {
            let k = row.sample.to_string();
            let mut args = vec!["sweep", s, "--replay", &k];
            if variant != "base" {
                args.extend(["--variant", variant]);
            }
            let (code, out, err) = taskseq(&args);
            assert_eq!(code, u8::from(!row.ok) as i32, "{err}");
            assert!(out.starts_with(&format!("sample {k} of {variant}: q1 = ")), "{out}");
            assert!(out.contains(&format!("\nstart: [{:.6}, ", row.values[0])), "the generic start, as given: {out}");
            let want = if row.ok { "outcome: converged" } else { "outcome: budget exhausted" };
            assert!(out.contains(want), "sample {k} of {variant}: {out}");
        }
    }
    let (code, _, err) = taskseq(&["sweep", s, "--replay", "24"]);
    assert_eq!(code, 2);
    assert!(err.contains("the sweep has samples 0 to 23"), "{err}");
}

/// A sample whose desired view is itself hidden (here the ball on the line of sight of the
/// goal, away from the start's) is not run: no controller converges there with nothing
/// violated. The reason names the goal.
#[test]
fn a_sample_whose_goal_is_hidden_is_not_run() {
    let d = dir();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/experiment_b.task");
    let out = d.path().join("out");
    let on_axis = ["--vary", "pillar.x: [-0.0667 m]", "--vary", "pillar.y: [0.2242 m]"];
    let mut args = vec!["sweep", script, "--samples", "1", "--variant", "base", "--vary", "pillar.z: [0.15 m]"];
    args.extend(on_axis);
    args.extend(["--out", out.to_str().unwrap()]);
    let (code, text, err) = taskseq(&args);
    assert_eq!(code, 0, "{err}");
    // The table says why, not a guess at it.
    assert!(text.contains("1 samples not run; the first, sample 0: at the desired view: dot 1 is hidden"), "{text}");
    let row: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(out.join("samples.jsonl")).unwrap().lines().next().unwrap())
            .unwrap();
    assert_eq!(row["outcome"], "invalid");
    assert!(row["reason"].as_str().unwrap().starts_with("at the desired view: dot 1 is hidden by `pillar`"), "{row}");
}

/// A sweep over a `let` of a unit that is no base unit (a rate, `1/s`) hands each sample's
/// value back to the checker in that unit: every sample runs (it used to be refused as "a
/// plain number, found a rate", every sample marked not run and the start blamed).
#[test]
fn a_swept_let_with_a_rate_unit_runs_every_sample() {
    let d = dir();
    let path = d.path().join("rate.task");
    let script = "robot generic { dof: 1, start: [0] }\nlet lam = 0.5 / 1 s\n\
                  task a = joint(j: 1, target: 0.2) gain lam tol 1e-3\nstack [a]\nrun { max_steps: 400 }\n\
                  sweep { samples: 3, lam: 0.3 / 1 s .. 0.8 / 1 s }\n";
    std::fs::write(&path, script).unwrap();
    let (code, text, err) = taskseq(&["sweep", path.to_str().unwrap(), "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let base = &v["variants"][0];
    assert_eq!(
        (base["runs"].as_u64(), base["invalid"].as_u64(), base["ok"].as_u64()),
        (Some(3), Some(0), Some(3)),
        "{v}"
    );
}

/// A scene family (`scripts/families/`) imports its experiment and sweeps it its own way:
/// its `sweep` replaces the imported one (two in one file are still an error).
#[test]
fn a_family_sweep_replaces_the_sweep_of_the_experiment_it_imports() {
    let args = ["sweep", "scripts/families/a_gains_double.task", "--allow-import", "scripts", "--samples", "3"];
    let (code, out, err) = common::taskseq(&[&args[..], &["--variant", "base", "--format", "json"]].concat());
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["axes"], serde_json::json!(["stop_x", "height", "moments_gain"]));
    assert_eq!(v["samples"], 3);
    let (code, _, err) = common::taskseq(&["check", "scripts/families/a_gains_double.task"]);
    assert_eq!(code, 1, "without --allow-import the experiment is outside the family's folder: {err}");
    assert!(err.contains("E0404"), "{err}");
}

/// The ladder's climbs are counted per run and per variant: C without its look-ahead stalls
/// in its local minimum and climbs; the script converges without climbing.
#[test]
fn climbs_of_the_ladder_are_counted_per_run_and_per_variant() {
    let d = dir();
    let out = d.path().join("c");
    let c = "scripts/experiment_c.task";
    let args = ["sweep", c, "--samples", "6", "--variant", "no_lookahead", "--out", out.to_str().unwrap()];
    let (code, _, err) = taskseq(&args);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rows: Vec<serde_json::Value> = std::fs::read_to_string(out.join("samples.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for v in summary["variants"].as_array().unwrap() {
        let name = v["variant"].as_str().unwrap();
        let climbed =
            rows.iter().filter(|r| r["variant"] == name && r["climbs"].as_u64().unwrap_or(0) > 0).count() as u64;
        assert_eq!(v["climbed"].as_u64(), Some(climbed), "{name}: the summary counts the rows that climbed");
        match name {
            "base" => assert_eq!(climbed, 0, "the script converges without the ladder"),
            _ => assert!(climbed > 0, "{name}: a run stalled in the local minimum climbs"),
        }
    }
    // The CSV's last column is the same count.
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",ok,climbs"), "{csv}");
}
