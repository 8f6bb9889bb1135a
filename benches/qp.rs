//! Benchmarks of the QP check on a gantry-sized period (k = 6: joint position and velocity
//! rows, 8 image rows, one clearance row) — when a solve is needed, side by side with a bare
//! Clarabel solve of the same problem built from scratch, and the fast path — and one HQP
//! iteration of the 4-level moment stack (eG, eAlpha, eR, eZ), by the active-set method
//! beside Clarabel at every level.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::sync::Arc;
use taskseq::compile::Plan;
use taskseq::qp::clarabel::{PFill, Qp, solve_from_scratch};
use taskseq::qp::{Checker, HqpSolver, Level, OneSided, Problem, Settings, Verdict, Window};
use taskseq::runtime::law;
use taskseq::runtime::model::Model;
use taskseq::session::Session;

fn servo_plan() -> Plan {
    let mut s = Session::new();
    s.load_path("scripts/servo.task").expect("servo.task");
    let program = s.program(None, &[]).map(|c| c.value).ok();
    taskseq::compile::compile(&program.expect("servo.task checks")).expect("compiles")
}

/// The rows of the first period of servo.task, a wall 5 cm from the camera (margin 2 cm).
fn gantry_problem(plan: &Plan, model: &Model) -> (Problem, DMatrix<f64>) {
    let q = DVector::from_column_slice(&plan.start);
    let sensed = model.sense(&q).expect("image").expect("camera");
    let lj = &sensed.l_points * &sensed.jc; //                                 (8, 6)
    let world = plan.world.as_ref().expect("gantry world");
    let [px, py, u0, v0] = world.intrinsics;
    let window = Window { x: [-u0 / px, (world.image[0] - u0) / px], y: [-v0 / py, (world.image[1] - v0) / py] };
    let dt = plan.run.dt;
    let mut p = Problem::new(q.len());
    p.joint_positions(q.as_slice(), &plan.robot.q_min, &plan.robot.q_max, dt);
    p.joint_velocities(&plan.robot.v_max);
    for (i, d) in sensed.points.iter().enumerate() {
        p.dot(i, [d.x, d.y], &lj.rows(2 * i, 2).into_owned(), window, dt);
    }
    let grad: Vec<f64> = (0..q.len()).map(|c| sensed.jc[(0, c)]).collect();
    p.clearance(Arc::from("wall"), 0.05, &grad, 0.02, dt);
    (p, lj)
}

fn qp_check(c: &mut Criterion) {
    let plan = servo_plan();
    let model = Model::new(&plan).expect("world");
    let (problem, lj) = gantry_problem(&plan, &model);
    let settings = Settings::default();
    // A command that sends dot 1 out of the image within the period and breaks two speed limits.
    let push = lj.rows(0, 1).transpose() * 8.0; //                               (6)
    let qd_bad = DVector::from_fn(6, |j, _| push[j].clamp(-0.5, 0.5));
    let qd_good = DVector::from_element(6, 1e-3);
    let mut checker = Checker::new(settings);
    let c0 = checker.check(&problem, &qd_bad).expect("finite");
    assert_eq!(c0.verdict, Verdict::Corrected, "the benchmark's command needs a solve");
    eprintln!(
        "gantry period: {} rows; the command breaks {:?}; qd_qp sits on {:?} after {} iterations",
        problem.rows().len(),
        c0.broken.iter().map(|b| b.to_string()).collect::<Vec<_>>(),
        c0.active.iter().map(|b| b.to_string()).collect::<Vec<_>>(),
        c0.iterations
    );
    assert_eq!(checker.check(&problem, &qd_good).expect("finite").verdict, Verdict::Satisfied);
    eprintln!("the active-set guess settled it: {}", checker.guessed > 0);

    let mut g = c.benchmark_group("qp check (gantry, k = 6)");
    g.bench_function("ours, solve needed (solver updated in place)", |b| {
        b.iter(|| checker.check(black_box(&problem), black_box(&qd_bad)).expect("finite"))
    });
    let mut without_guess = Checker::new(settings);
    without_guess.active_set = false;
    g.bench_function("ours, solve needed, Clarabel only (no active-set guess)", |b| {
        b.iter(|| without_guess.check(black_box(&problem), black_box(&qd_bad)).expect("finite"))
    });
    let rows = OneSided::new(&problem, None, None, &[]);
    let p = DMatrix::identity(6, 6);
    let q = -&qd_bad;
    let keep = |r: usize, c: usize| rows.keeps(r, c);
    let qp = Qp { p: &p, p_fill: PFill::Diagonal, q: &q, a: &rows.a, keep: &keep, b: &rows.b };
    g.bench_function("bare Clarabel, same problem built from scratch", |b| {
        b.iter(|| solve_from_scratch(black_box(&qp), &settings))
    });
    g.bench_function("fast path (the command meets every row)", |b| {
        b.iter(|| checker.check(black_box(&problem), black_box(&qd_good)).expect("finite"))
    });
    g.finish();
}

fn hqp(c: &mut Criterion) {
    let plan = servo_plan();
    let model = Model::new(&plan).expect("world");
    let (problem, _) = gantry_problem(&plan, &model);
    let q = DVector::from_column_slice(&plan.start);
    let sensed = model.sense(&q).expect("image");
    let scene = taskseq::runtime::model::scene(&plan.objects);
    let tasks: Vec<_> = plan
        .stack
        .iter()
        .map(|&i| (model.task(&plan.tasks[i], &q, sensed.as_ref(), &scene).expect("task"), plan.tasks[i].gain))
        .collect();
    let tol = law::tolerance(plan.solver);
    let mut g = c.benchmark_group("hqp iteration (4 moment levels, k = 6)");
    // Side by side: each level by the active-set method (exact) — from the working set the
    // level ended on in the call before (as in a run, where periods in a row share their
    // active limits; here the same period again) or cold —, and by Clarabel at every level as
    // before issue 24 (now polished on its active set, so just as exact).
    for (name, gain) in [("limits inactive", 1.0), ("a speed limit active", 60.0)] {
        let levels: Vec<Level> = tasks.iter().map(|(t, l)| Level { j: &t.j, ed: &t.e * (-l * gain) }).collect();
        let methods = [
            ("active set, each level from its last working set", true, true),
            ("active set, cold", true, false),
            ("Clarabel at every level, polished", false, false),
        ];
        for (method, active_set, warm_start) in methods {
            let mut solver = HqpSolver::new(Settings::default());
            (solver.active_set, solver.warm_start) = (active_set, warm_start);
            let h = solver.resolve(&problem, &levels, tol).expect("finite");
            eprintln!(
                "hqp, {name}, {method}: steps {:?} (iterations {:?}) then {:?}, active {:?}, residuals {:?}",
                h.levels.iter().map(|l| l.step).collect::<Vec<_>>(),
                h.levels.iter().map(|l| l.iterations).collect::<Vec<_>>(),
                h.rest,
                h.active.iter().map(|b| b.to_string()).collect::<Vec<_>>(),
                h.levels.iter().map(|l| l.residual).collect::<Vec<_>>()
            );
            g.bench_function(format!("{name}, {method}"), |b| {
                b.iter(|| solver.resolve(black_box(&problem), black_box(&levels), tol).expect("finite"))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, qp_check, hqp);
criterion_main!(benches);
