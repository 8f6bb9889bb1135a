//! Layer 1 shown on numbers: priorities, exponential decrease, the transition, avoidance.

use nalgebra::{DMatrix, DVector};
use taskseq::compile::{Saturation, SolverPlan};
use taskseq::runtime::law::{Level, Transition, resolve, resolve_with};
use taskseq::runtime::{RunOptions, TraceRow};
use taskseq::session::Session;

mod common;

use common::rng::Rng;

const TOL: SolverPlan = SolverPlan { rel_tol: 1e-6, abs_tol: 1e-10, damping: 0.0, saturation: Saturation::Scale };

/// A random stack: full-rank, rank-deficient (a product of thin factors) and conflicting
/// (rows copied from a higher task) Jacobians.
fn random_stack(rng: &mut Rng, k: usize) -> Vec<(DMatrix<f64>, DVector<f64>)> {
    let n = 1 + rng.below(6);
    let mut out: Vec<(DMatrix<f64>, DVector<f64>)> = vec![];
    for _ in 0..n {
        let m = 1 + rng.below(k.min(6));
        let j = match rng.below(3) {
            0 => DMatrix::from_fn(m, k, |_, _| rng.normal()),
            1 => {
                let r = 1 + rng.below(m);
                DMatrix::from_fn(m, r, |_, _| rng.normal()) * DMatrix::from_fn(r, k, |_, _| rng.normal())
            }
            _ if !out.is_empty() => {
                let (h, _) = &out[rng.below(out.len())];
                DMatrix::from_fn(m, k, |r, c| h[(r % h.nrows(), c)] * (1.0 + rng.below(2) as f64) + 1e-3 * rng.normal())
            }
            _ => DMatrix::from_fn(m, k, |_, _| rng.normal()),
        };
        let ed = DVector::from_fn(m, |_, _| rng.normal());
        out.push((j, ed));
    }
    out
}

#[test]
fn a_lower_task_never_disturbs_a_higher_one_on_1000_random_stacks() {
    let mut rng = Rng::new(0x00C0_FFEE_1234_5678);
    let mut worst: f64 = 0.0;
    for case in 0..1000 {
        let k = 1 + rng.below(30);
        let stack = random_stack(&mut rng, k);
        let levels: Vec<Level> = stack.iter().map(|(j, ed)| Level { j, ed: ed.clone() }).collect();
        let mut qds: Vec<DVector<f64>> = vec![];
        let res = resolve_with(&levels, k, TOL, |_, qd| qds.push(qd.clone()));
        assert!(res.qd.iter().all(|x| x.is_finite()), "case {case}: non-finite qd");
        for (i, qd_i) in qds.iter().enumerate() {
            for (j, (jj, _)) in stack.iter().enumerate().take(i + 1) {
                let d = (jj * (&res.qd - qd_i)).norm();
                worst = worst.max(d);
                assert!(d < 1e-9, "case {case}: task {j} disturbed by lower tasks below level {i}: {d:e} (k = {k})");
            }
        }
        // P_n is the projector on the null space of the whole stack.
        for (jj, _) in &stack {
            assert!((jj * &res.p).norm() < 1e-8, "case {case}: P_n not in the null space");
        }
    }
    eprintln!("largest |J_j (qd_n − qd_i)|: {worst:e}");
}

#[test]
fn the_top_task_gets_exactly_what_it_asks_when_it_has_full_row_rank() {
    let mut rng = Rng::new(42);
    for _ in 0..200 {
        let k = 3 + rng.below(10);
        let m = 1 + rng.below(k - 1);
        let j = DMatrix::from_fn(m, k, |_, _| rng.normal());
        let ed = DVector::from_fn(m, |_, _| rng.normal());
        let other = DMatrix::from_fn(2, k, |_, _| rng.normal());
        let levels = [Level { j: &j, ed: ed.clone() }, Level { j: &other, ed: DVector::from_element(2, 1.0) }];
        let res = resolve(&levels, k, TOL);
        assert!((&j * &res.qd - &ed).norm() < 1e-9);
    }
}

fn run_trace(script: &str) -> (taskseq::session::Run, Vec<TraceRow>) {
    let mut s = Session::new();
    s.load_text("law.task", script);
    let run =
        s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap_or_else(|d| panic!("{:?}", d.0));
    let trace = run.result.trace.clone();
    (run, trace)
}

#[test]
fn a_task_alone_decreases_as_one_minus_lambda_dt() {
    let (run, trace) = run_trace(
        "robot generic { dof: 4, start: [0.3, -0.2, 0.5, 0.1] }
         task t = linear(A: [[1, 2, 0, 1], [0, 1, 1, -1]], b: [1, -1]) gain 1.5 tol 1e-8
         stack [t]
         run { dt: 20 ms, max_steps: 2000 }",
    );
    assert!(run.passed());
    let lambda_dt = 1.5 * 0.02;
    for w in trace.windows(2) {
        let (a, b) = (&w[0].tasks[0], &w[1].tasks[0]);
        for (x, y) in a.e.iter().zip(&b.e) {
            assert!(
                (y - (1.0 - lambda_dt) * x).abs() < 1e-12,
                "e(t+dt) = {y}, (1 − λdt) e(t) = {}",
                (1.0 - lambda_dt) * x
            );
        }
    }
}

const CHANGE: &str = "robot generic { dof: 4, start: [0, 0, 0, 0] }
    task a = linear(A: [[1, 1, 0, 0], [0, 0, 1, 1]], b: [1, -1]) gain 1 tol 1e-6
    task j1 = joint(j: 1, target: 0.8) gain 1 tol 1e-6
    task j3 = joint(j: 3, target: -0.7) gain 1 tol 1e-6
    stack [a]
    TRANSITION
    scenario {
      at 0.5 s: push j1
      at 1 s: push j3
      at 1.5 s: swap a j3
      at 2 s: remove j1
    }
    run { dt: 10 ms, max_steps: 3000 }";

/// The law's own output `qd_n` at a trace row, recomputed from q and the stack.
fn qd_n(row: &TraceRow) -> DVector<f64> {
    let q = DVector::from_column_slice(&row.q);
    let mats: Vec<(DMatrix<f64>, f64)> = row
        .stack
        .iter()
        .map(|n| match n.as_str() {
            "a" => (DMatrix::from_row_slice(2, 4, &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0]), 0.0),
            "j1" => (DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 0.0, 0.0]), 0.8),
            _ => (DMatrix::from_row_slice(1, 4, &[0.0, 0.0, 1.0, 0.0]), -0.7),
        })
        .collect();
    let levels: Vec<Level> = row
        .stack
        .iter()
        .zip(&mats)
        .map(|(n, (j, target))| {
            let e = if n == "a" {
                j * &q - DVector::from_column_slice(&[1.0, -1.0])
            } else {
                j * &q - DVector::from_element(1, *target)
            };
            Level { j, ed: e * -1.0 }
        })
        .collect();
    resolve(&levels, 4, TOL).qd
}

#[test]
fn the_transition_keeps_qd_continuous_and_its_transient_dies_at_rate_mu() {
    let (on, t_on) = run_trace(&CHANGE.replace("TRANSITION", "transition { mu: 10 }"));
    let (off, t_off) = run_trace(&CHANGE.replace("TRANSITION", "transition off"));
    assert!(on.passed() && off.passed());
    let changes: Vec<usize> =
        t_on.iter().filter(|r| r.events.iter().any(|e| e.kind.changes_stack())).map(|r| r.it).collect();
    assert_eq!(changes.len(), 4, "four stack changes");
    let jump = |trace: &[TraceRow], it: usize| {
        let (a, b) = (&trace[it - 1].qd, &trace[it].qd);
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    };
    for &it in &changes {
        assert!(jump(&t_on, it) < 1e-9, "jump {:e} at it {it} with the transition", jump(&t_on, it));
        assert!(jump(&t_off, it) > 1e-3, "jump {:e} at it {it} without the transition is too small", jump(&t_off, it));
        // The transient |qd − qd_n| decays as exp(−μ (t − τ)).
        let d0 = (DVector::from_column_slice(&t_on[it].qd) - qd_n(&t_on[it])).norm();
        for s in 1..30 {
            let row = &t_on[it + s];
            if row.events.iter().any(|e| e.kind.changes_stack()) {
                break;
            }
            let d = (DVector::from_column_slice(&row.qd) - qd_n(row)).norm();
            let want = d0 * (-10.0 * 0.01 * s as f64).exp();
            assert!((d - want).abs() < 1e-9 + 1e-6 * want, "transient {d:e} ≠ {want:e} at {s} steps after it {it}");
        }
    }
}

#[test]
fn transition_term_is_zero_when_off() {
    let mut t = Transition::new(None, 3);
    t.change(1.0, &DVector::from_element(3, 1.0), &DVector::zeros(3));
    assert_eq!(t.term(1.0), DVector::zeros(3));
}

const LIMITS: &str = "robot generic { dof: 3, q_min: [-1, -1, -1], q_max: [1, 1, 1], start: [0, 0.3, 0] }
    task sum = TASK
    constraint limits = joint_limits(rho: 0.1) threshold 1
    stack [sum]
    AVOID
    remove off
    pushback off
    lookahead off
    run { dt: 10 ms, max_steps: 1500 }
    expect never violated limits";

fn max_q2(trace: &[TraceRow]) -> f64 {
    trace.iter().map(|r| r.q[1]).fold(f64::MIN, f64::max)
}

#[test]
fn avoidance_keeps_a_joint_out_of_its_band_when_free_dof_remain() {
    let task = "linear(A: [[1, 1, 1]], b: [2.0]) gain 2 tol 1e-6";
    let (_, with) = run_trace(&LIMITS.replace("TASK", task).replace("AVOID", "avoidance { kappa: 20 }"));
    let (_, without) = run_trace(&LIMITS.replace("TASK", task).replace("AVOID", "avoidance off"));
    // The band starts at 1 − 0.1·2 = 0.8: the cost (zero outside) pushes the joint back
    // out of it as soon as it enters, well before the limit at 1.
    assert!(max_q2(&with) < 0.85, "with avoidance q2 reached {}", max_q2(&with));
    assert!(with.last().unwrap().q[1] < 0.805, "with avoidance q2 ends at {}", with.last().unwrap().q[1]);
    assert!(without.last().unwrap().q[1] > 0.86, "without avoidance q2 only reached {}", max_q2(&without));
}

#[test]
fn avoidance_has_no_effect_when_the_stack_uses_every_dof() {
    let task = "linear(A: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], b: [0.2, 0.95, -0.3]) gain 2 tol 1e-6";
    let (_, with) = run_trace(&LIMITS.replace("TASK", task).replace("AVOID", "avoidance { kappa: 20 }"));
    let (_, without) = run_trace(&LIMITS.replace("TASK", task).replace("AVOID", "avoidance off"));
    assert_eq!(with.len(), without.len());
    assert!(with.last().unwrap().constraints[0].v > 0.0, "the joint is in its band");
    for (a, b) in with.iter().zip(&without) {
        for (x, y) in a.qd.iter().zip(&b.qd) {
            assert!((x - y).abs() < 1e-12);
        }
    }
}

#[test]
fn damping_bounds_the_velocity_near_a_singularity_and_keeps_priorities() {
    // The second task nearly repeats the first: its projection has σ = 1e-4.
    let j1 = DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 0.0]);
    let j2 = DMatrix::from_row_slice(1, 3, &[1.0, 1e-4, 0.0]);
    let levels =
        [Level { j: &j1, ed: DVector::from_element(1, 0.1) }, Level { j: &j2, ed: DVector::from_element(1, -0.1) }];
    let plain = resolve(&levels, 3, TOL).qd;
    let damped = resolve(&levels, 3, SolverPlan { damping: 0.01, ..TOL }).qd;
    assert!(plain.norm() > 1e3, "undamped: |qd| = {}", plain.norm());
    // |step| ≤ |residual| / (2 · damping · |J|) = 0.2 / (2 · 0.01 · 1)
    assert!(damped.norm() < 10.1, "damped: |qd| = {}", damped.norm());
    assert!((&j1 * &damped)[0] - 0.1 < 1e-12, "the top task still gets exactly what it asks");
}
