//! Benchmarks: every REPL command but `:run`, `:until` and `:step` on experiment A, at
//! iteration 100 of the run (the target is under 1 ms each). Declarations and settings
//! re-plan and replay the run so far, so they are measured at iteration 0 and 100.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::{Duration, Instant};
use taskseq::diag::RenderOptions;
use taskseq::repl::Repl;

const SCRIPT: &str = "scripts/experiment_a.task";

/// Experiment A loaded and run to iteration `it`.
fn session(it: usize) -> Repl {
    let (mut r, opened) = Repl::open(SCRIPT, RenderOptions::default());
    assert!(opened.ok, "{}", opened.text);
    if it > 0 {
        let reply = r.exec(&format!(":step {it}"));
        assert!(reply.ok, "{}", reply.text);
    }
    r
}

/// Runs a line; only the lines written as errors (`:stak`) may fail.
fn exec(r: &mut Repl, line: &str) {
    let reply = r.exec(line);
    assert!(reply.ok != line.starts_with(":stak"), "{line}: {}", reply.text);
    black_box(reply);
}

/// A command repeated on a session at iteration 100; the session is rebuilt (outside the
/// measurement) every 200 repetitions, so the journal and the undo stack stay the size a
/// person makes them.
fn repeated(c: &mut Criterion, name: &str, lines: &[&str]) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let (mut total, mut r) = (Duration::ZERO, session(100));
            for i in 0..iters {
                if i > 0 && i % 200 == 0 {
                    r = session(100);
                }
                let t = Instant::now();
                for l in lines {
                    exec(&mut r, l);
                }
                total += t.elapsed();
            }
            total
        })
    });
}

/// A command run once on a fresh session (built outside the measurement).
fn once(c: &mut Criterion, name: &str, it: usize, line: &str) {
    c.bench_function(name, |b| b.iter_batched(|| session(it), |mut r| exec(&mut r, line), BatchSize::LargeInput));
}

fn commands(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let save = format!(":save {}", dir.path().join("saved.task").display());
    let trace = format!(":trace {}", dir.path().join("trace.jsonl").display());
    repeated(c, ":stack", &[":stack"]);
    repeated(c, ":show eZ", &[":show eZ"]);
    repeated(c, ":show occ", &[":show occ"]);
    repeated(c, ":events", &[":events"]);
    repeated(c, ":help", &[":help"]);
    repeated(c, ":help swap", &[":help swap"]);
    repeated(c, ":swap eZ eR", &[":swap eZ eR"]);
    repeated(c, ":up eZ + :down eZ (two commands)", &[":up eZ", ":down eZ"]);
    repeated(c, ":remove eR + :push eR (two commands)", &[":remove eR", ":push eR"]);
    repeated(c, ":protect eZ", &[":protect eZ"]);
    repeated(c, ":set eZ.gain 0.5", &[":set eZ.gain 0.5"]);
    repeated(c, ":set occ.threshold 0.45", &[":set occ.threshold 0.45"]);
    repeated(c, ":set eZ.gain + :undo (two commands)", &[":set eZ.gain 0.5", ":undo"]);
    repeated(c, ":save PATH", &[save.as_str()]);
    repeated(c, ":trace PATH + :trace off (two commands)", &[trace.as_str(), ":trace off"]);
    repeated(c, ":reset", &[":reset"]);
    repeated(c, ":load PATH", &[":load scripts/experiment_a.task"]);
    repeated(c, "unknown command (an error)", &[":stak"]);
    once(c, "task eP = point(1) at it 0", 0, "task eP = point(1) gain 0.3");
    once(c, "task eP = point(1) at it 100 (replays 100 iterations)", 100, "task eP = point(1) gain 0.3");
    once(c, ":set transition.mu 5 at it 0", 0, ":set transition.mu 5");
    once(c, ":set transition.mu 5 at it 100 (replays 100 iterations)", 100, ":set transition.mu 5");
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(2));
    targets = commands
}
criterion_main!(benches);
