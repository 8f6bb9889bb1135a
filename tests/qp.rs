//! The QP check and the hierarchical-QP resolution on numbers: the limits hold, the command
//! is kept when nothing is active, the HQP is the law without limits, conflicts are named.

use nalgebra::{DMatrix, DVector};
use std::sync::Arc;
use taskseq::compile::{Saturation, SolverPlan};
use taskseq::math::Tolerance;
use taskseq::qp::hqp::Step;
use taskseq::qp::{Checker, HqpSolver, Level, Problem, RowName, Settings, Verdict, Window};
use taskseq::runtime::law::{self, resolve};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() * n as f64) as usize % n.max(1)
    }
}

const TOL: SolverPlan = SolverPlan { rel_tol: 1e-6, abs_tol: 1e-10, damping: 0.0, saturation: Saturation::Scale };

/// A random problem with a known interior point `x0`: joint rows (one side or two) and
/// dense rows, each bound a random distance from `a·x0`.
fn random_problem(rng: &mut Rng, k: usize) -> (Problem, DVector<f64>) {
    let x0 = DVector::from_fn(k, |_, _| rng.normal());
    let mut p = Problem::new(k);
    let dt = 0.04;
    let q: Vec<f64> = (0..k).map(|_| rng.normal()).collect();
    // q + dt·x0 strictly inside [q_min, q_max].
    let q_min: Vec<f64> = (0..k).map(|j| q[j] + dt * x0[j] - dt * (0.01 + rng.next())).collect();
    let q_max: Vec<f64> = (0..k)
        .map(|j| if rng.below(4) == 0 { f64::INFINITY } else { q[j] + dt * x0[j] + dt * (0.01 + rng.next()) })
        .collect();
    p.joint_positions(&q, &q_min, &q_max, dt);
    for i in 0..rng.below(2 * k + 1) {
        let a: Vec<f64> = (0..k).map(|_| rng.normal()).collect();
        let v: f64 = a.iter().zip(x0.iter()).map(|(x, y)| x * y).sum();
        let lo = if rng.below(3) == 0 { f64::NEG_INFINITY } else { v - 0.01 - rng.next() };
        p.push(RowName::Other(Arc::from(format!("row{i}"))), &a, lo, v + 0.01 + rng.next());
    }
    (p, x0)
}

#[test]
fn the_qp_meets_every_limit_and_is_the_closest_velocity_on_500_random_problems() {
    let mut rng = Rng(0x5EED_0015);
    let mut checker = Checker::new(Settings::default());
    let mut corrected = 0;
    for case in 0..500 {
        let k = 1 + rng.below(10);
        let (p, x0) = random_problem(&mut rng, k);
        let qd_sot = &x0 + DVector::from_fn(k, |_, _| 3.0 * rng.normal());
        let c = checker.check(&p, &qd_sot).expect("finite");
        assert!(p.holds(&c.qd, 1e-7), "case {case}: {:?} breaks {:?}", c.qd, p.excess(&c.qd).collect::<Vec<_>>());
        assert!((c.distance - (&c.qd - &qd_sot).norm()).abs() < 1e-12);
        if c.broken.is_empty() {
            assert_eq!(c.verdict, Verdict::Satisfied);
            assert_eq!(c.qd, qd_sot, "case {case}: nothing broken, the command is kept");
            continue;
        }
        corrected += 1;
        assert_eq!(c.verdict, Verdict::Corrected, "case {case}");
        assert!(!c.active.is_empty(), "case {case}: a corrected command sits on some limit");
        // The projection on a convex set: (qd_sot − qd_qp)·(y − qd_qp) ≤ 0 for every
        // feasible y; x0 and the points between x0 and qd_qp are feasible.
        for s in [0.0, 0.5, 0.9] {
            let y = &x0 * (1.0 - s) + &c.qd * s;
            let vi = (&qd_sot - &c.qd).dot(&(&y - &c.qd));
            assert!(vi < 1e-6 * (1.0 + qd_sot.norm()), "case {case}: not the closest feasible velocity ({vi:e})");
        }
        assert!(c.distance <= (&x0 - &qd_sot).norm() + 1e-9);
    }
    assert!(corrected > 200, "the random commands break a limit often enough ({corrected})");
}

#[test]
fn the_active_set_guess_agrees_with_clarabel_on_500_random_problems() {
    let mut rng = Rng(0xAC7_1FE);
    let mut guess = Checker::new(Settings::default());
    let mut clarabel = Checker::new(Settings::default());
    clarabel.active_set = false;
    let mut corrected = 0;
    for case in 0..500 {
        let k = 1 + rng.below(10);
        let (p, x0) = random_problem(&mut rng, k);
        let qd_sot = &x0 + DVector::from_fn(k, |_, _| 2.0 * rng.normal());
        let (g, c) = (guess.check(&p, &qd_sot).expect("finite"), clarabel.check(&p, &qd_sot).expect("finite"));
        assert_eq!(g.verdict, c.verdict, "case {case}");
        assert!(p.holds(&g.qd, 1e-7), "case {case}: the guess breaks {:?}", p.excess(&g.qd).collect::<Vec<_>>());
        assert!((&g.qd - &c.qd).norm() < 1e-6 * (1.0 + c.qd.norm()), "case {case}: {} vs {}", g.qd, c.qd);
        corrected += usize::from(c.verdict == Verdict::Corrected);
    }
    assert!(corrected > 200, "{corrected} corrections");
    eprintln!("the guess settled {} of {corrected} corrections", guess.guessed);
    assert!(guess.guessed > 100, "the guess settles many of them ({} of {corrected})", guess.guessed);
    assert!(guess.guessed < corrected, "and leaves some to Clarabel ({} of {corrected})", guess.guessed);
}

#[test]
fn when_no_limit_is_active_the_qp_returns_the_stacks_command() {
    let mut rng = Rng(7);
    let mut checker = Checker::new(Settings::default());
    for case in 0..200 {
        let k = 1 + rng.below(8);
        let (p, x0) = random_problem(&mut rng, k);
        // The fast path: no solve at all.
        let c = checker.check(&p, &x0).expect("finite");
        assert_eq!((c.verdict, c.iterations, &c.qd), (Verdict::Satisfied, 0, &x0), "case {case}");
        // The solve itself agrees: an interior command is its own projection.
        let s = checker.solve(&p, &x0).expect("finite");
        assert!(s.iterations > 0 && s.active.is_empty(), "case {case}: {:?}", s.active);
        assert!((&s.qd - &x0).norm() < 1e-6, "case {case}: |qd_qp − qd_sot| = {:e}", (&s.qd - &x0).norm());
    }
}

#[test]
fn the_solver_is_built_once_per_shape_and_updated_after() {
    let mut rng = Rng(11);
    let mut checker = Checker::new(Settings::default());
    checker.active_set = false; // the guess would settle these boxes without the solver
    for _ in 0..50 {
        let mut p = Problem::new(3);
        let q = [rng.normal(), rng.normal(), rng.normal()];
        p.joint_positions(&q, &[-5.0; 3], &[5.0; 3], 0.04);
        p.joint_velocities(&[1.0, 1.0, 1.0]);
        let c = checker.check(&p, &DVector::from_element(3, 2.0)).expect("finite");
        assert_eq!(c.verdict, Verdict::Corrected);
        assert!(p.holds(&c.qd, 1e-7));
    }
    assert_eq!(checker.builds(), (1, 0), "one shape, one build");
    let mut p = Problem::new(3);
    p.joint_velocities(&[1.0, 1.0, f64::INFINITY]);
    checker.check(&p, &DVector::from_element(3, 2.0)).expect("finite");
    assert_eq!(checker.builds(), (2, 0), "a new shape builds again");
}

#[test]
fn a_joint_past_its_limit_that_its_speed_cannot_bring_back_names_the_conflict() {
    // q3 is 0.1 rad past q_max: back inside in one period of 40 ms needs qd3 ≤ −2.5 rad/s,
    // and v_max is 0.5 rad/s.
    let mut p = Problem::new(4);
    p.joint_positions(&[0.0, 0.0, 1.1, 0.0], &[-1.0; 4], &[1.0; 4], 0.04);
    p.joint_velocities(&[0.5; 4]);
    let mut checker = Checker::new(Settings::default());
    let c = checker.check(&p, &DVector::from_column_slice(&[0.1, 0.0, 0.2, 0.0])).expect("finite");
    assert_eq!(c.verdict, Verdict::Infeasible);
    assert!(!c.feasible());
    let names: Vec<String> = c.conflict.iter().map(|b| b.to_string()).collect();
    assert_eq!(names, ["q3 ≤ q_max", "qd3 ≥ −v_max"]);
    // The least-violating command: q3 back as fast as allowed, the rest kept.
    assert!((c.qd[2] + 0.5).abs() < 1e-6 && (c.qd[0] - 0.1).abs() < 1e-6, "{:?}", c.qd);
}

#[test]
fn a_dot_leaving_the_image_and_an_obstacle_are_named_when_active() {
    let k = 6;
    let mut p = Problem::new(k);
    // Dot 1 at x = 0.39 of a window ending at 0.4; its x moves with qd1.
    let mut lj = DMatrix::zeros(2, k);
    lj[(0, 0)] = 1.0;
    lj[(1, 1)] = 1.0;
    let w = Window { x: [-0.4, 0.4], y: [-0.3, 0.3] };
    p.dot(0, [0.39, 0.0], &lj, w, 0.04);
    // 2 cm from the wall, margin 1 cm; qd2 moves towards it.
    let grad = [0.0, -1.0, 0.0, 0.0, 0.0, 0.0];
    p.clearance(Arc::from("wall"), 0.02, &grad, 0.01, 0.04);
    let mut checker = Checker::new(Settings::default());
    let qd_sot = DVector::from_column_slice(&[1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let c = checker.check(&p, &qd_sot).expect("finite");
    let broken: Vec<String> = c.broken.iter().map(|b| b.to_string()).collect();
    let active: Vec<String> = c.active.iter().map(|b| b.to_string()).collect();
    assert_eq!(broken, ["dot 1 inside the right edge", "clearance to `wall` ≥ margin"]);
    assert_eq!(active, broken);
    assert!((c.qd[0] - 0.25).abs() < 1e-7 && (c.qd[1] - 0.25).abs() < 1e-7, "{:?}", c.qd);
}

#[test]
fn a_non_finite_row_is_an_error_that_names_it() {
    let mut p = Problem::new(2);
    p.joint_positions(&[f64::NAN, 0.0], &[-1.0; 2], &[1.0; 2], 0.04);
    let err = Checker::new(Settings::default()).check(&p, &DVector::zeros(2)).expect_err("NaN row");
    assert_eq!(err.message, "the row of `q1 ≤ q_max` is not finite");
}

#[test]
fn the_null_space_is_orthonormal_annihilated_and_of_the_right_dimension() {
    let mut rng = Rng(99);
    for case in 0..300 {
        let (m, c) = (1 + rng.below(8), 1 + rng.below(8));
        let r = 1 + rng.below(m.min(c));
        let a = DMatrix::from_fn(m, r, |_, _| rng.normal()) * DMatrix::from_fn(r, c, |_, _| rng.normal());
        let n = taskseq::math::null_space(&a, Tolerance::default(), None);
        assert_eq!(n.ncols(), c - r, "case {case}: {m}×{c} of rank {r}");
        assert!((&a * &n).norm() < 1e-9 * a.norm(), "case {case}: A N ≠ 0");
        assert!((n.transpose() * &n - DMatrix::identity(c - r, c - r)).norm() < 1e-9, "case {case}: NᵀN ≠ I");
    }
}

/// A random equality stack: full-rank and rank-deficient levels.
fn random_levels(rng: &mut Rng, k: usize) -> Vec<(DMatrix<f64>, DVector<f64>)> {
    (0..1 + rng.below(5))
        .map(|_| {
            let m = 1 + rng.below(k.min(4));
            let j = if rng.below(3) == 0 {
                let r = 1 + rng.below(m);
                DMatrix::from_fn(m, r, |_, _| rng.normal()) * DMatrix::from_fn(r, k, |_, _| rng.normal())
            } else {
                DMatrix::from_fn(m, k, |_, _| rng.normal())
            };
            (j, DVector::from_fn(m, |_, _| rng.normal()))
        })
        .collect()
}

#[test]
fn on_equality_only_stacks_the_hqp_is_the_layer_1_law() {
    let mut rng = Rng(0xC1A2_ABE1);
    let mut closed = HqpSolver::new(Settings::default());
    let mut every_level_a_qp = HqpSolver::new(Settings::default());
    every_level_a_qp.active_set = false;
    let (mut qp_levels, mut levels_seen) = (0, 0);
    for case in 0..300 {
        let k = 1 + rng.below(12);
        let stack = random_levels(&mut rng, k);
        let levels: Vec<Level> = stack.iter().map(|(j, ed)| Level { j, ed: ed.clone() }).collect();
        let law_levels: Vec<law::Level> = stack.iter().map(|(j, ed)| law::Level { j, ed: ed.clone() }).collect();
        let want = resolve(&law_levels, k, TOL).qd;
        let tol = law::tolerance(TOL);
        // No limits at all.
        let got = closed.resolve(&Problem::new(k), &levels, tol).expect("finite").qd;
        assert!((&got - &want).norm() < 1e-6 * (1.0 + want.norm()), "case {case}: {got} ≠ {want}");
        // Limits far away, and a QP at every level.
        let mut loose = Problem::new(k);
        loose.joint_velocities(&vec![10.0 * (1.0 + want.amax()); k]);
        let h = every_level_a_qp.resolve(&loose, &levels, tol).expect("finite");
        assert!(h.levels.iter().all(|l| l.step.solved()), "case {case}: {:?}", h.levels);
        qp_levels += h.levels.iter().filter(|l| l.step == Step::Qp).count();
        levels_seen += h.levels.iter().filter(|l| l.step != Step::NoFreedom).count();
        let d = (&h.qd - &want).norm();
        assert!(d < 1e-6 * (1.0 + want.norm()), "case {case}: |qd_hqp − qd_law| = {d:e} (k = {k})");
    }
    // Clarabel solved (nearly) every level; the active set took the few it failed on.
    assert!(qp_levels * 100 > levels_seen * 98, "{qp_levels} of {levels_seen} levels by Clarabel");
}

#[test]
fn a_limit_above_the_tasks_bounds_the_top_task_and_the_next_keeps_its_freedom() {
    // Level 1: qd1 + qd2 = 2; level 2: qd1 = 1; the limit qd1 ≤ 0.5 is above both.
    let j1 = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    let j2 = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let levels =
        [Level { j: &j1, ed: DVector::from_element(1, 2.0) }, Level { j: &j2, ed: DVector::from_element(1, 1.0) }];
    let mut rows = Problem::new(2);
    rows.joint_velocities(&[0.5, 10.0]);
    let h = HqpSolver::new(Settings::default()).resolve(&rows, &levels, Tolerance::default()).expect("finite");
    assert!((h.qd[0] - 0.5).abs() < 1e-7 && (h.qd[1] - 1.5).abs() < 1e-7, "{}", h.qd);
    assert!(h.levels[0].residual < 1e-7, "the top task still gets what it asks");
    assert!((h.levels[1].residual - 0.5).abs() < 1e-7);
    assert_eq!(h.active.iter().map(|b| b.to_string()).collect::<Vec<_>>(), ["qd1 ≤ v_max"]);
    // The law alone would break the limit.
    let law_levels = [
        law::Level { j: &j1, ed: DVector::from_element(1, 2.0) },
        law::Level { j: &j2, ed: DVector::from_element(1, 1.0) },
    ];
    assert!(resolve(&law_levels, 2, TOL).qd[0] > 0.9);
}

#[test]
fn hqp_under_limits_that_cannot_all_hold_loosens_and_names_them() {
    let mut rows = Problem::new(2);
    rows.joint_positions(&[1.1, 0.0], &[-1.0; 2], &[1.0; 2], 0.04);
    rows.joint_velocities(&[0.5, 0.5]);
    let j = DMatrix::identity(2, 2);
    let levels = [Level { j: &j, ed: DVector::from_column_slice(&[0.0, 0.3]) }];
    let h = HqpSolver::new(Settings::default()).resolve(&rows, &levels, Tolerance::default()).expect("finite");
    let relaxed: Vec<String> = h.relaxed.iter().map(|b| b.to_string()).collect();
    assert_eq!(relaxed, ["q1 ≤ q_max", "qd1 ≥ −v_max"]);
    assert!((h.qd[0] + 0.5).abs() < 1e-6 && (h.qd[1] - 0.3).abs() < 1e-6, "{}", h.qd);
}

/// Levels `(J_i, ed_i)`, highest priority first.
type Equalities = Vec<(DMatrix<f64>, DVector<f64>)>;

/// The exact lexicographic optimum by enumeration, for small problems: every row free, at
/// its lower or at its upper bound. On each choice (a face `C x = d`) the hierarchy of
/// equalities is solved exactly — the law (6) in the face's coordinates `x = x_F + N_F y`,
/// with `(I, rest)` as its last level, gives the hierarchy's optimum nearest `rest` —; of
/// the faces whose point meets every row, the lexicographically smallest residuals win.
/// (The optimum lies on the face of the rows it is on, and there the limits it is not on
/// are locally inactive: each level's optimum over the face is the face's own, by convexity.)
/// Returns `qd` and the residuals `‖J_i qd − ed_i‖`, the last one `‖qd − rest‖`.
fn lexicographic_reference(p: &Problem, levels: &[(DMatrix<f64>, DVector<f64>)]) -> (DVector<f64>, Vec<f64>) {
    let k = p.dof();
    let sides: Vec<(usize, f64)> = (0..p.rows().len())
        .flat_map(|i| [(i, p.rows()[i].lo), (i, p.rows()[i].hi)])
        .filter(|(_, b)| b.is_finite())
        .collect();
    let residuals = |x: &DVector<f64>| -> Vec<f64> { levels.iter().map(|(j, ed)| (j * x - ed).norm()).collect() };
    let mut best: Option<(DVector<f64>, Vec<f64>)> = None;
    // Each face: a set of sides, at most one per row and at most k of them.
    let mut chosen: Vec<usize> = vec![];
    fn faces(sides: &[(usize, f64)], from: usize, k: usize, chosen: &mut Vec<usize>, each: &mut dyn FnMut(&[usize])) {
        each(chosen);
        if chosen.len() == k {
            return;
        }
        for s in from..sides.len() {
            if chosen.iter().any(|&c| sides[c].0 == sides[s].0) {
                continue;
            }
            chosen.push(s);
            faces(sides, s + 1, k, chosen, each);
            chosen.pop();
        }
    }
    let tight = Tolerance { rel: 1e-12, abs: 0.0, damping: 0.0 };
    faces(&sides, 0, k, &mut chosen, &mut |face| {
        let c = DMatrix::from_fn(face.len(), k, |r, col| p.a(sides[face[r]].0)[col]); //  (a, k)
        let d = DVector::from_fn(face.len(), |r, _| sides[face[r]].1); //              (a)
        let x_f = taskseq::math::pinv(&c, tight) * &d; //                               (k)
        if (&c * &x_f - &d).norm() > 1e-9 * (1.0 + d.norm()) {
            return; // dependent rows at inconsistent bounds: no such face
        }
        let n_f = taskseq::math::null_space(&c, tight, None); //                        (k, k − a)
        let mut x = x_f.clone();
        if n_f.ncols() > 0 {
            let reduced: Vec<(DMatrix<f64>, DVector<f64>)> =
                levels.iter().map(|(j, ed)| (j * &n_f, ed - j * &x_f)).collect();
            let law_levels: Vec<law::Level> = reduced.iter().map(|(j, ed)| law::Level { j, ed: ed.clone() }).collect();
            x += &n_f * resolve(&law_levels, n_f.ncols(), TOL).qd;
        }
        if !p.holds(&x, 1e-10) {
            return;
        }
        let r = residuals(&x);
        if best.as_ref().is_none_or(|(_, b)| lexicographically_below(&r, b, 1e-11)) {
            best = Some((x, r));
        }
    });
    best.expect("the limits hold somewhere")
}

/// Is `a` below `b`, compared level by level (equal to within `tie`)?
fn lexicographically_below(a: &[f64], b: &[f64], tie: f64) -> bool {
    for (x, y) in a.iter().zip(b) {
        if x < &(y - tie * (1.0 + y)) {
            return true;
        }
        if x > &(y + tie * (1.0 + y)) {
            return false;
        }
    }
    false
}

/// A small random hierarchy under limits that bind: per joint a box (a side sometimes
/// missing), a dense row or two (sometimes with 0 outside it), levels full rank, rank
/// deficient, joint tasks (a unit row: the joint's box no longer moves below it) or
/// conflicting with a level above (rows of it asked for other values), and a rest velocity.
/// Returns the problem, the levels (the rest level last) and what kinds it has.
fn random_hierarchy(rng: &mut Rng) -> (Problem, Equalities, [bool; 2]) {
    let k = 2 + rng.below(3);
    let mut p = Problem::new(k);
    let lo: Vec<f64> = (0..k).map(|_| if rng.below(6) == 0 { f64::NEG_INFINITY } else { -0.05 - rng.next() }).collect();
    let hi: Vec<f64> = (0..k).map(|_| if rng.below(6) == 0 { f64::INFINITY } else { 0.05 + rng.next() }).collect();
    p.joint_positions(&vec![0.0; k], &lo, &hi, 1.0);
    // A point inside the boxes, and dense rows around it (0 need not meet them).
    let x0 =
        DVector::from_fn(k, |j, _| 0.5 * rng.next() * if rng.below(2) == 0 { lo[j].max(-1.0) } else { hi[j].min(1.0) });
    for i in 0..rng.below(3).min(4 - k.min(3)) {
        let a: Vec<f64> = (0..k).map(|_| rng.normal()).collect();
        let v: f64 = a.iter().zip(x0.iter()).map(|(x, y)| x * y).sum();
        let lo = if rng.below(3) == 0 { f64::NEG_INFINITY } else { v - 0.02 - 0.3 * rng.next() };
        p.push(RowName::Other(Arc::from(format!("row{i}"))), &a, lo, v + 0.02 + 0.3 * rng.next());
    }
    let (mut deficient, mut conflicting) = (false, false);
    let mut levels: Equalities = vec![];
    for _ in 0..1 + rng.below(4) {
        let m = 1 + rng.below(k.min(3));
        let j = match rng.below(5) {
            0 if m > 1 => {
                deficient = true;
                DMatrix::from_fn(m, 1, |_, _| rng.normal()) * DMatrix::from_fn(1, k, |_, _| rng.normal())
            }
            2 => {
                // Joint tasks, as `joint(j:)`: a box row dead in the levels below.
                let joints: Vec<usize> = (0..m).map(|_| rng.below(k)).collect();
                DMatrix::from_fn(m, k, |i, c| if c == joints[i] { 1.0 } else { 0.0 })
            }
            1 if !levels.is_empty() => {
                conflicting = true;
                let (above, _) = &levels[rng.below(levels.len())];
                let r = rng.below(above.nrows());
                DMatrix::from_fn(m, k, |i, c| if i == 0 { above[(r, c)] } else { rng.normal() })
            }
            _ => DMatrix::from_fn(m, k, |_, _| rng.normal()),
        };
        levels.push((j, DVector::from_fn(m, |_, _| 3.0 * rng.normal())));
    }
    let rest = if rng.below(2) == 0 { DVector::zeros(k) } else { DVector::from_fn(k, |_, _| rng.normal()) };
    levels.push((DMatrix::identity(k, k), rest));
    (p, levels, [deficient, conflicting])
}

#[test]
fn the_hqp_is_the_exact_lexicographic_optimum_of_an_enumeration_on_250_random_hierarchies() {
    let mut rng = Rng(0x1EC0_5EED);
    let mut solvers = [HqpSolver::new(Settings::default()), HqpSolver::new(Settings::default())];
    solvers[1].active_set = false; // Clarabel at every level, polished on its active set
    let (mut binding, mut deficient, mut conflicting, mut worst) = (0, 0, 0, [0.0f64; 2]);
    let (mut warm_iterations, mut cold_iterations) = (0, 0);
    let cases = 250;
    for case in 0..cases {
        let (p, stack, kinds) = random_hierarchy(&mut rng);
        let (want, reference) = lexicographic_reference(&p, &stack);
        let (rest, task_levels) = stack.split_last().expect("a rest level");
        let levels: Vec<Level> = task_levels.iter().map(|(j, ed)| Level { j, ed: ed.clone() }).collect();
        for (s, solver) in solvers.iter_mut().enumerate() {
            let h = solver.resolve_toward(&p, &levels, Tolerance::default(), Some(&rest.1)).expect("finite");
            assert!(
                h.levels.iter().all(|l| l.step.solved()) && h.rest.solved(),
                "case {case}, solver {s}: {:?} then {:?}",
                h.levels,
                h.rest
            );
            assert!(p.holds(&h.qd, 1e-10), "case {case}: {:?}", p.excess(&h.qd).collect::<Vec<_>>());
            let got: Vec<f64> = stack.iter().map(|(j, ed)| (j * &h.qd - ed).norm()).collect();
            // No level is better than the reference's at the price of a higher one.
            for i in 0..got.len() {
                let better = got[i] < reference[i] - 1e-9;
                let dearer = (0..i).find(|&j| got[j] > reference[j] + 1e-9);
                assert!(
                    !(better && dearer.is_some()),
                    "case {case}: level {i} better at the price of {dearer:?}: {got:?} vs {reference:?}"
                );
            }
            for i in 0..got.len() {
                let d = (got[i] - reference[i]).abs();
                worst[s] = worst[s].max(d);
                assert!(
                    d < 1e-9 * (1.0 + reference[i]),
                    "case {case}, solver {s}: level {} residual {} vs {} (|Δ| = {d:e}); {:?} then {:?}",
                    i + 1,
                    got[i],
                    reference[i],
                    h.levels,
                    h.rest
                );
            }
            assert!(
                (&h.qd - &want).norm() < 1e-8 * (1.0 + want.norm()),
                "case {case}, solver {s}: {} vs {}",
                h.qd,
                want
            );
            if s == 0 && !h.active.is_empty() {
                binding += 1;
            }
            // Solved again, each level starts from the working set it ended on (the guesses
            // the other cases left were wrong ones, and refused).
            let again = solver.resolve_toward(&p, &levels, Tolerance::default(), Some(&rest.1)).expect("finite");
            let ga: Vec<f64> = stack.iter().map(|(j, ed)| (j * &again.qd - ed).norm()).collect();
            assert!(
                (&again.qd - &h.qd).norm() < 1e-10 * (1.0 + h.qd.norm()),
                "case {case}, solver {s}: |Δqd| {:e}; {ga:?} vs {got:?} ref {reference:?}; steps {:?} / {:?}",
                (&again.qd - &h.qd).norm(),
                again.levels,
                h.levels
            );
            if s == 0 {
                warm_iterations += again.levels.iter().map(|l| l.iterations).sum::<u32>();
                cold_iterations += h.levels.iter().map(|l| l.iterations).sum::<u32>();
            }
        }
        deficient += usize::from(kinds[0]);
        conflicting += usize::from(kinds[1]);
    }
    eprintln!(
        "{cases} hierarchies: {binding} with a limit binding, {deficient} with a rank-deficient level, {conflicting} with conflicting levels; worst per-level |Δ residual|: active set {:e}, Clarabel polished {:e}",
        worst[0], worst[1]
    );
    assert!(binding > cases / 2, "the limits bind often enough ({binding})");
    eprintln!("least-squares solves of the task levels: {cold_iterations} first, {warm_iterations} solved again");
    assert!(warm_iterations < cold_iterations, "the working set kept saves solves");
    assert!(deficient > 20 && conflicting > 20, "{deficient} rank-deficient, {conflicting} conflicting");
}
