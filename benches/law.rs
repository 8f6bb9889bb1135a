//! Benchmarks: one layer-1 law evaluation (k = 6, tasks of 2+1+1+2 rows, avoidance), the
//! scaling in k and in the number of tasks, and one whole gantry iteration.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use taskseq::compile::{Saturation, SolverPlan};
use taskseq::math::{CostEval, Tolerance};
use taskseq::runtime::law::{Level, resolve};
use taskseq::runtime::{RunOptions, Runner};
use taskseq::session::Session;

const TOL: SolverPlan = SolverPlan { rel_tol: 1e-6, abs_tol: 1e-10, damping: 0.0, saturation: Saturation::Scale };

#[path = "../tests/common/rng.rs"]
#[allow(dead_code)]
mod rng;

use rng::Rng;

/// Uniform in [-0.5, 0.5), from the tests' one seeded generator.
fn lcg(r: &mut Rng) -> f64 {
    r.unit() - 0.5
}

fn stack(k: usize, rows: &[usize]) -> Vec<(DMatrix<f64>, DVector<f64>)> {
    let mut s = Rng::new(7);
    rows.iter()
        .map(|&m| (DMatrix::from_fn(m, k, |_, _| lcg(&mut s)), DVector::from_fn(m, |_, _| lcg(&mut s))))
        .collect()
}

/// qd = law(stack) + κ P_n f, f from a joint-space cost.
fn evaluate(tasks: &[(DMatrix<f64>, DVector<f64>)], avoid: &CostEval) -> DVector<f64> {
    let levels: Vec<Level> = tasks.iter().map(|(j, e)| Level { j, ed: e * -0.5 }).collect();
    let res = resolve(&levels, avoid.dphi.ncols(), TOL);
    res.qd + res.p * avoid.force(Tolerance::default()) * 0.5
}

fn law(c: &mut Criterion) {
    let k = 6;
    let tasks = stack(k, &[2, 1, 1, 2]);
    let mut s = Rng::new(3);
    let avoid = CostEval {
        v: 0.1,
        phi: DVector::from_fn(k, |_, _| lcg(&mut s)),
        dphi: DMatrix::identity(k, k),
        grad: DVector::from_fn(k, |_, _| lcg(&mut s)),
    };
    c.bench_function("law k=6, 2+1+1+2 rows + avoidance", |b| {
        b.iter(|| evaluate(black_box(&tasks), black_box(&avoid)))
    });

    let mut g = c.benchmark_group("law scaling");
    for k in [6usize, 30, 100] {
        for n in [2usize, 5, 10] {
            let rows: Vec<usize> = (0..n).map(|i| 1 + i % 3).collect();
            let tasks = stack(k, &rows);
            let avoid = CostEval {
                v: 0.1,
                phi: DVector::zeros(k),
                dphi: DMatrix::identity(k, k),
                grad: DVector::from_fn(k, |_, _| lcg(&mut s)),
            };
            g.bench_with_input(
                BenchmarkId::new(format!("k={k}"), format!("tasks={n}")),
                &(tasks, avoid),
                |b, (t, a)| b.iter(|| evaluate(black_box(t), black_box(a))),
            );
        }
    }
    g.finish();
}

/// A runner of `script` that never converges and never runs out: every step is a full
/// iteration.
fn endless(script: &str) -> Runner {
    let mut s = Session::new();
    s.load_path(script).expect("the script reads");
    let program = s.program(None, &[]).map(|c| c.value).ok();
    let mut plan = taskseq::compile::compile(&program.expect("the script checks")).expect("compiles");
    for t in &mut plan.tasks {
        t.tol = 0.0;
    }
    Runner::new(plan, &RunOptions { max_steps: Some(usize::MAX), ..Default::default() }).expect("world")
}

fn gantry_iteration(c: &mut Criterion) {
    let mut runner = endless("scripts/servo.task");
    c.bench_function("gantry iteration (servo.task)", |b| b.iter(|| black_box(runner.step())));
}

/// The same four moment subtasks on the 7-DOF Panda read from its URDF, beside the gantry.
fn arm_iteration(c: &mut Criterion) {
    let mut runner = endless("scripts/panda_servo.task");
    c.bench_function("arm iteration (panda_servo.task, 7 DOF from URDF)", |b| b.iter(|| black_box(runner.step())));
}

criterion_group!(benches, law, gantry_iteration, arm_iteration);
criterion_main!(benches);
