//! Benchmarks: every kind of REPL command on experiment A at iteration 1,000 of the run
//! (the target is under 1 ms each). The script is experiment A with a settling time that
//! keeps it running past iteration 1,000. Declarations and settings apply to the live run
//! (no replay), so they are measured there too; a command that changes the session for
//! good is measured with the `:undo` that takes it back, so every repetition meets the
//! session at iteration 1,000.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use taskseq::diag::RenderOptions;
use taskseq::repl::Repl;

/// The iteration every command is measured at.
const AT: usize = 1000;

/// Experiment A, running on past [`AT`]: it may not converge before iteration 5,000.
fn script(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string("scripts/experiment_a.task").expect("experiment A");
    let text = text.replace("run { max_steps: 1500 }", "run { max_steps: 6000, settle: 5000 }");
    assert!(text.contains("settle: 5000"), "experiment A's run block changed");
    let path = dir.join("experiment_a_long.task");
    std::fs::write(&path, text).expect("the script is written");
    path
}

/// The script loaded and run to iteration `it`.
fn session(path: &Path, it: usize) -> Repl {
    let (mut r, opened) = Repl::open(&path.display().to_string(), RenderOptions::default());
    assert!(opened.ok, "{}", opened.text);
    let reply = r.exec(&format!(":step {it}"));
    assert!(reply.ok, "{}", reply.text);
    assert_eq!(r.runner().map(|x| x.state().it), Some(it), "the run ended before it {it}");
    r
}

/// Runs a line; only the lines written as errors (`:stak`) may fail.
fn exec(r: &mut Repl, line: &str) {
    let reply = r.exec(line);
    assert!(reply.ok != line.starts_with(":stak"), "{line}: {}", reply.text);
    black_box(reply);
}

/// The lines of repetition `i` of a command, repeated on a session at iteration [`AT`];
/// the session is rebuilt (outside the measurement) every 200 repetitions, so the journal
/// and the undo stack stay the size a person makes them.
fn repeated(c: &mut Criterion, path: &Path, name: &str, lines: impl Fn(u64) -> Vec<String>) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let (mut total, mut r) = (Duration::ZERO, session(path, AT));
            for i in 0..iters {
                if i > 0 && i % 200 == 0 {
                    r = session(path, AT);
                }
                let lines = lines(i);
                let t = Instant::now();
                for l in &lines {
                    exec(&mut r, l);
                }
                total += t.elapsed();
            }
            total
        })
    });
}

/// The same lines at every repetition.
fn fixed(lines: &[&str]) -> impl Fn(u64) -> Vec<String> {
    let lines: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    move |_| lines.clone()
}

fn commands(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = script(dir.path());
    let p = path.as_path();
    let save = format!(":save {}", dir.path().join("saved.task").display());
    let trace = format!(":trace {}", dir.path().join("trace.jsonl").display());
    let load = format!(":load {}", path.display());
    repeated(c, p, ":stack", fixed(&[":stack"]));
    repeated(c, p, ":show eZ", fixed(&[":show eZ"]));
    repeated(c, p, ":show occ", fixed(&[":show occ"]));
    repeated(c, p, ":events", fixed(&[":events"]));
    repeated(c, p, ":help", fixed(&[":help"]));
    repeated(c, p, ":help swap", fixed(&[":help swap"]));
    repeated(c, p, ":step (one period)", fixed(&[":step"]));
    repeated(c, p, ":swap eZ eR", fixed(&[":swap eZ eR"]));
    repeated(c, p, ":up eZ + :down eZ (two commands)", fixed(&[":up eZ", ":down eZ"]));
    repeated(c, p, ":remove eR + :push eR (two commands)", fixed(&[":remove eR", ":push eR"]));
    repeated(c, p, ":protect eZ", fixed(&[":protect eZ"]));
    repeated(c, p, ":set eZ.gain 0.5", fixed(&[":set eZ.gain 0.5"]));
    repeated(c, p, ":set occ.threshold 0.45", fixed(&[":set occ.threshold 0.45"]));
    repeated(c, p, ":set eZ.gain + :undo (two commands)", fixed(&[":set eZ.gain 0.5", ":undo"]));
    repeated(c, p, "let xN = N (a new constant each time)", |i| vec![format!("let x{i} = {i}")]);
    repeated(c, p, "let x + let y = x + 1 + :undo (three commands; y is checked whole)", |i| {
        vec![format!("let x{i} = {i}"), format!("let y{i} = x{i} + 1"), ":undo".into()]
    });
    repeated(c, p, "task eP = point(1) + :undo (two commands)", fixed(&["task eP = point(1) gain 0.3", ":undo"]));
    repeated(c, p, ":set transition.mu 5", fixed(&[":set transition.mu 5"]));
    repeated(c, p, ":set transition.mu 5 + :undo (two commands)", fixed(&[":set transition.mu 5", ":undo"]));
    repeated(
        c,
        p,
        ":set remove.horizon 300 ms + :undo (two commands)",
        fixed(&[":set remove.horizon 300 ms", ":undo"]),
    );
    repeated(c, p, ":save PATH", fixed(&[save.as_str()]));
    repeated(c, p, ":trace PATH + :trace off (two commands)", fixed(&[trace.as_str(), ":trace off"]));
    repeated(c, p, ":reset + :undo (two commands)", fixed(&[":reset", ":undo"]));
    repeated(c, p, ":load PATH + :undo (two commands)", fixed(&[load.as_str(), ":undo"]));
    repeated(c, p, "unknown command (an error)", fixed(&[":stak"]));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(2));
    targets = commands
}
criterion_main!(benches);
