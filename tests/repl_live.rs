//! A declaration or a setting typed at the prompt applies to the live run: the robot, the
//! iteration and the trace so far stay as they were (no replay), and what follows is the
//! run of the new plan; what cannot be carried over is replayed, and says so.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use taskseq::diag::RenderOptions;
use taskseq::repl::Repl;
use taskseq::runtime::{RunOptions, Runner};
use taskseq::session::Session;

fn exec(r: &mut Repl, line: &str) -> String {
    let reply = r.exec(line);
    assert!(reply.ok, "{line}: {}", reply.text);
    reply.text
}

/// A session over `script` (its text) in `dir`.
fn session(dir: &Path, name: &str, script: &str) -> Repl {
    std::fs::write(dir.join(name), script).unwrap();
    let mut r = Repl::new(RenderOptions::default());
    exec(&mut r, &format!(":load {}", dir.join(name).display()));
    r
}

/// Runs `lines` (`TRACE` is the trace's path) and returns the trace's bytes.
fn traced(r: &mut Repl, dir: &Path, name: &str, lines: &[&str]) -> String {
    let path = dir.join(name);
    for line in lines {
        let line = line.replace("TRACE", &path.display().to_string());
        exec(r, &line);
    }
    exec(r, ":trace off");
    std::fs::read_to_string(&path).unwrap()
}

/// The state a `let` must not touch.
fn state(r: &Repl) -> (Vec<f64>, usize, Vec<String>, usize) {
    let runner = r.runner().unwrap();
    let s = runner.state();
    (s.q.iter().copied().collect(), s.it, runner.stack().names(), runner.events().len())
}

/// After 500 steps of experiment A, a `let` keeps q, the iteration, the stack and the
/// events, and does not replay: with the stop flag set (a replay would stop at its first
/// step and fail) it succeeds. A gain set after it, and the steps after that, give the
/// trace a session without the `let` gives, byte for byte (determinism included).
#[test]
fn a_let_after_500_steps_keeps_the_run_and_does_not_replay() {
    let d = tempfile::tempdir().unwrap();
    let script = std::fs::read_to_string("scripts/experiment_a.task").unwrap();
    let mut with = session(d.path(), "a.task", &script);
    exec(&mut with, ":trace TRACE".replace("TRACE", &d.path().join("with.jsonl").display().to_string()).as_str());
    exec(&mut with, ":step 500");
    let before = state(&with);
    with.stop_flag().store(true, Ordering::SeqCst);
    let reply = exec(&mut with, "let unused_here = 3");
    assert!(reply.contains("applied to the live run at it 500"), "{reply}");
    assert!(!reply.contains("replayed"), "{reply}");
    with.stop_flag().store(false, Ordering::SeqCst);
    assert_eq!(state(&with), before, "the `let` changed the run");
    let rest = [":set eR.gain 0.5", ":step 30", ":set occ.threshold 0.45", ":step 30"];
    let a = traced(&mut with, d.path(), "with.jsonl", &rest);

    let mut without = session(d.path(), "a.task", &script);
    let b = traced(
        &mut without,
        d.path(),
        "without.jsonl",
        &[":trace TRACE", ":step 500"].iter().chain(&rest).copied().collect::<Vec<_>>(),
    );
    assert_eq!(a.lines().count(), 562, "header, 560 rows, the end line:\n{}", &a[..a.len().min(400)]);
    assert_eq!(a, b, "the traces differ");
}

const TWO: &str = "robot generic { dof: 3, q_min: [-2, -2, -2], q_max: [2, 2, 2], start: [0.5, 0.5, 0.5] }
task a = joint(j: 1, target: 0) gain 0.5 tol 1e-4
task b = joint(j: 2, target: 0) gain 0.5 tol 1e-4
stack [a, b]
run { dt: 40 ms, max_steps: 400 }
";

/// A task declared at it 10 (not in the stack, so nothing before 10 depends on it), pushed
/// 5 steps later: the rows from there are those of a run whose script declared it from
/// the start, byte for byte; the same for a transition set at it 10 before any stack
/// change (it has nothing to act on before).
#[test]
fn a_declaration_nothing_before_depends_on_gives_the_run_of_the_edited_plan() {
    let d = tempfile::tempdir().unwrap();
    let task = "task c = joint(j: 3, target: 0.1) gain 0.8 tol 1e-4";
    let after = [":trace TRACE", ":step 5", ":push c", ":step 20", ":swap a c", ":step 20"];
    for (decl, typed) in [(task, false), (":set transition.mu 7", true)] {
        let base = if typed { format!("{TWO}{task}\n") } else { TWO.to_string() };
        let mut live = session(d.path(), "two.task", &base);
        exec(&mut live, ":step 10");
        let reply = exec(&mut live, decl);
        assert!(reply.contains("applied to the live run at it 10"), "{decl}: {reply}");
        assert_eq!(live.runner().unwrap().state().it, 10);
        let a = traced(&mut live, d.path(), "live.jsonl", &after);

        let mut fresh = session(d.path(), "two.task", &base);
        exec(&mut fresh, decl);
        exec(&mut fresh, ":step 10");
        let b = traced(&mut fresh, d.path(), "fresh.jsonl", &after);
        assert!(a.lines().count() > 40, "{a}");
        assert_eq!(a, b, "{decl}: the rebased run differs from the run of the edited plan");
    }
}

/// What cannot be carried over is replayed, and the reply says why; a setting that changes
/// the run mid-run is noted by `:save` (the saved script has it from the start).
#[test]
fn a_change_of_the_start_replays_and_a_live_setting_is_noted_by_save() {
    let d = tempfile::tempdir().unwrap();
    let mut r = session(d.path(), "two.task", TWO);
    exec(&mut r, ":step 10");
    let reply = exec(&mut r, "robot generic { start: [0.4, 0.5, 0.5] }");
    assert!(reply.contains("replayed the run so far on the new plan (the start changed"), "{reply}");
    assert_eq!(r.runner().unwrap().state().it, 10);
    assert_eq!(r.runner().unwrap().plan().start, vec![0.4, 0.5, 0.5]);
    let reply = exec(&mut r, ":set transition.mu 7");
    assert!(reply.contains("applied to the live run at it 10: the run so far stands as it ran"), "{reply}");
    let reply = exec(&mut r, &format!(":save {}", d.path().join("saved.task").display()));
    assert!(
        reply.contains("note: the transition settings applied to the live run at it 10 hold from the start"),
        "{reply}"
    );
    // A scenario action still ahead applies live; one before now is replayed.
    let mut ahead = session(d.path(), "two.task", TWO);
    exec(&mut ahead, ":step 10");
    let reply = exec(&mut ahead, "scenario {\n  at 2 s: swap a b\n}");
    assert!(reply.contains("applied to the live run at it 10 (nothing the run did so far depends on it)"), "{reply}");
    let mut past = session(d.path(), "two.task", TWO);
    exec(&mut past, ":step 10");
    let reply = exec(&mut past, "scenario {\n  at 0.2 s: swap a b\n}");
    assert!(
        reply.contains("(the scenario has an action at 0.2 s, before now: the live run cannot follow it)"),
        "{reply}"
    );
    assert_eq!(past.runner().unwrap().stack().names(), vec!["b", "a"], "the replay did not swap at 0.2 s");
    // `:undo` takes the setting back, and the note with it.
    exec(&mut r, ":undo");
    let reply = exec(&mut r, &format!(":save {}", d.path().join("saved.task").display()));
    assert!(!reply.contains("applied to the live run"), "{reply}");
}

fn plan(text: &str) -> Arc<taskseq::compile::Plan> {
    let mut s = Session::new();
    s.load_text("x.task", text);
    s.plan(None, &[]).unwrap_or_else(|d| panic!("{d:?}")).value
}

/// `Runner::rebase` maps the stack by name: a plan that declares the tasks in another
/// order, without `b`, keeps `a` and `c` where they were; `b` leaves with a line saying so;
/// q and the iteration stay; a gain a user set stands unless the new plan changes it.
#[test]
fn rebase_maps_the_stack_by_name_and_a_task_that_went_leaves() {
    let three = "robot generic { dof: 3, q_min: [-2, -2, -2], q_max: [2, 2, 2], start: [0.5, 0.5, 0.5] }
task a = joint(j: 1, target: 0) gain 0.5 tol 1e-4
task b = joint(j: 2, target: 0) gain 0.5 tol 1e-4
task c = joint(j: 3, target: 0) gain 0.5 tol 1e-4
stack [a, b, c]
run { dt: 40 ms, max_steps: 400 }
";
    let other = "robot generic { dof: 3, q_min: [-2, -2, -2], q_max: [2, 2, 2], start: [0.5, 0.5, 0.5] }
task c = joint(j: 3, target: 0) gain 0.5 tol 1e-4
task a = joint(j: 1, target: 0) gain 0.9 tol 1e-4
stack [a, c]
run { dt: 40 ms, max_steps: 400 }
";
    let mut r = Runner::new(plan(three), &RunOptions::default()).unwrap();
    for _ in 0..7 {
        r.step();
    }
    let set = taskseq::compile::ActionPlan::SetTask { task: 2, field: taskseq::compile::TaskField::Gain, value: 0.3 };
    r.act(&set).unwrap();
    let q = r.state().q.clone();
    let rebased = r.rebase(plan(other)).unwrap();
    assert_eq!(rebased.notes, vec!["b is no longer declared: it left the stack".to_string()]);
    assert_eq!((r.state().q.clone(), r.state().it), (q, 7));
    assert_eq!(r.stack().names(), vec!["a", "c"]);
    r.stack().invariants().unwrap();
    // c (now task 0) keeps the gain the user set; a (task 1) takes the new plan's.
    assert_eq!(r.state().gains, vec![0.3, 0.9]);
    assert!(r.step().running());
    assert_eq!(r.state().it, 8);
}

/// Typed constants that stand alone are added without checking the whole script again, and
/// what the whole check says of a constant that does not stand alone is still said: a
/// duplicate, a name of the script, a division by zero are refused; a constant naming one
/// typed before is added; the script with every one of them checks (a declaration typed
/// after them, checked whole, brings no new diagnostic, and the saved script plans).
#[test]
fn typed_constants_are_refused_or_added_as_the_whole_check_says() {
    let d = tempfile::tempdir().unwrap();
    let script = std::fs::read_to_string("scripts/experiment_a.task").unwrap();
    let mut r = session(d.path(), "a.task", &script);
    exec(&mut r, ":step 3");
    for i in 0..300 {
        let reply = exec(&mut r, &format!("let x{i} = {i} * 2 mm"));
        assert!(reply.starts_with(&format!("declared constant x{i}\n")), "{reply}");
        assert!(
            reply.contains("applied to the live run at it 3 (nothing the run did so far depends on it)"),
            "{reply}"
        );
    }
    for bad in ["let x7 = 1", "let eZ = 1", "let z = 1 / 0", "let a = 1\nlet a = 2"] {
        let reply = r.exec(bad);
        assert!(!reply.ok && reply.text.contains("not added"), "{bad}: {}", reply.text);
    }
    assert!(exec(&mut r, "let w = x3 + x4").starts_with("declared constant w"));
    let reply = exec(&mut r, "expect converged");
    assert!(!reply.contains("warning") && !reply.contains("error"), "{reply}");
    let saved = d.path().join("saved.task");
    exec(&mut r, &format!(":save {}", saved.display()));
    let mut s = Session::new();
    s.load_path(&saved.display().to_string()).unwrap();
    let planned = s.plan(None, &[]).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(planned.value.tasks.len(), r.runner().unwrap().plan().tasks.len());
    assert_eq!(state(&r).1, 3);
}

/// A trace goes on across a change that keeps its header (a setting) and ends, incomplete
/// and saying why, at one that changes it (a new task is a new column).
#[test]
fn a_trace_follows_the_live_run_while_its_header_stays() {
    let d = tempfile::tempdir().unwrap();
    let mut r = session(d.path(), "two.task", TWO);
    let path = d.path().join("t.jsonl");
    exec(&mut r, &format!(":trace {}", path.display()));
    exec(&mut r, ":step 3");
    let reply = exec(&mut r, ":set remove.horizon 300 ms");
    assert!(!reply.contains("closed"), "{reply}");
    exec(&mut r, ":step 2");
    let reply = exec(&mut r, "task c = joint(j: 3, target: 0.1) gain 0.8 tol 1e-4");
    assert!(reply.contains("closed, incomplete") && reply.contains("its header changed"), "{reply}");
    assert!(reply.contains("applied to the live run at it 5"), "{reply}");
    let text = std::fs::read_to_string(&path).unwrap();
    let rows = text.lines().filter(|l| l.starts_with("{\"it\"")).count();
    assert_eq!(rows, 5, "{text}");
}
