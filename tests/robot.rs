//! URDF robots: the chain's Jacobian against finite differences of its pose, and the gantry's
//! URDF against the hand-written gantry.

use nalgebra::{DMatrix, Isometry3};
use taskseq::robot::chain::Named;
use taskseq::robot::{Chain, urdf};
use taskseq::sim::gantry::Gantry;
use taskseq::source::SourceId;

fn chain(text: &str, tip: Option<&str>) -> Chain {
    let u = urdf::parse(SourceId(0), text).unwrap_or_else(|d| panic!("{}", d.message));
    Chain::new(&u, None, tip, Named::default()).unwrap_or_else(|d| panic!("{}", d.message))
}

fn panda() -> Chain {
    chain(include_str!("../scripts/robots/panda.urdf"), None)
}

fn gantry_urdf() -> Chain {
    chain(taskseq::stdlib::urdf("std/gantry.urdf").unwrap(), None)
}

/// A small LCG: the same configurations every run.
fn configurations(c: &Chain, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut s = seed;
    let mut next = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            c.joints
                .iter()
                .map(|j| {
                    let (lo, hi) = if j.lower.is_finite() { (j.lower, j.upper) } else { (-3.0, 3.0) };
                    lo + (hi - lo) * next()
                })
                .collect()
        })
        .collect()
}

/// Central differences of the pose: linear velocity of the origin, angular velocity ω with
/// Ṙ = [ω]× R, both in the base frame.                                               (6, n)
fn fd_jacobian(c: &Chain, q: &[f64]) -> DMatrix<f64> {
    let h = 1e-6;
    let mut j = DMatrix::zeros(6, q.len());
    for i in 0..q.len() {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[i] += h;
        qm[i] -= h;
        let (p, m): (Isometry3<f64>, Isometry3<f64>) = (c.pose(&qp), c.pose(&qm));
        let v = (p.translation.vector - m.translation.vector) / (2.0 * h);
        let w = (p.rotation * m.rotation.inverse()).scaled_axis() / (2.0 * h);
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
    }
    j
}

#[test]
fn the_chain_jacobian_is_the_derivative_of_its_pose() {
    for (name, c) in [("panda", panda()), ("gantry", gantry_urdf())] {
        for q in configurations(&c, 50, 7) {
            let (j, fd) = (c.jacobian(&q), fd_jacobian(&c, &q));
            let err = (&j - &fd).abs().max();
            assert!(err < 1e-7, "{name} at q = {q:?}: |J − J_fd| = {err:e}\nJ = {j}\nfd = {fd}");
        }
    }
}

#[test]
fn every_link_jacobian_is_the_derivative_of_its_frame() {
    let c = panda();
    for q in configurations(&c, 10, 3) {
        for l in 0..c.links.len() {
            let j = c.link_jacobian(&q, l);
            let h = 1e-6;
            for i in 0..q.len() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                let (p, m) = (c.frame(&qp, l), c.frame(&qm, l));
                let v = (p.translation.vector - m.translation.vector) / (2.0 * h);
                let w = (p.rotation * m.rotation.inverse()).scaled_axis() / (2.0 * h);
                let col = j.column(i);
                let err = (col.fixed_rows::<3>(0) - v).abs().max().max((col.fixed_rows::<3>(3) - w).abs().max());
                assert!(err < 1e-7, "link {} joint {i}: {err:e}", c.links[l].name);
            }
        }
    }
}

/// The URDF's q6 is the flange angle q6 − c56 q5 of the hand-written gantry: with that map,
/// the same pose and the same Jacobian (columns mapped by the chain rule) to 1e-12.
#[test]
fn the_gantry_urdf_is_the_hand_written_gantry() {
    let c = gantry_urdf();
    let emc = std::f64::consts::PI / 180.0;
    let g = Gantry::new(0.009091, -0.06924, [0.0117, 0.0033, 0.2272], [164.35 * emc, 89.64 * emc, -73.05 * emc]);
    assert_eq!(c.dof(), 6);
    for q in configurations(&c, 200, 11) {
        let mut qu = q.clone();
        qu[5] = q[5] - g.coupling * q[4];
        let (a, b) = (c.pose(&qu), g.f_m_e(&q));
        let dt = (a.translation.vector - b.translation.vector).abs().max();
        let dr =
            (a.rotation.to_rotation_matrix().into_inner() - b.rotation.to_rotation_matrix().into_inner()).abs().max();
        assert!(dt < 1e-12 && dr < 1e-12, "pose at {q:?}: Δt {dt:e}, ΔR {dr:e}");
        // J_gantry = J_urdf · ∂qu/∂q, where ∂qu6/∂q5 = −c56.
        let mut map = DMatrix::<f64>::identity(6, 6);
        map[(5, 4)] = -g.coupling;
        let ju = c.jacobian(&qu) * map;
        let jg = g.f_j_e(&q);
        let err = (0..6)
            .flat_map(|r| (0..6).map(move |k| (r, k)))
            .map(|(r, k)| (ju[(r, k)] - jg[(r, k)]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "Jacobian at {q:?}: {err:e}");
    }
}

#[test]
fn the_panda_chain_reads_its_limits_and_folds_the_flange() {
    let c = panda();
    assert_eq!(c.dof(), 7);
    assert_eq!((c.base.as_str(), c.tip.as_str()), ("panda_link0", "panda_link8"));
    assert_eq!(c.joints[3].lower, -3.0718);
    assert_eq!(c.joints[6].velocity, 2.61);
    // At q = 0 the arm stands upright: the flange 0.333 + 0.316 + 0.384 − 0.107 m up,
    // 0.088 m forward (the published zero pose).
    let p = c.pose(&[0.0; 7]).translation.vector;
    assert!((p - nalgebra::Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12, "{p}");
}

/// The frame tasks' Jacobians against central differences of their errors.
#[test]
fn frame_task_jacobians_are_the_derivatives_of_their_errors() {
    use nalgebra::Rotation3;
    use taskseq::robot::tasks;
    let c = panda();
    let goal = Rotation3::from_euler_angles(2.9, 0.3, -1.0);
    type Task<'a> = Box<dyn Fn(&[f64]) -> (nalgebra::DVector<f64>, DMatrix<f64>) + 'a>;
    let tasks: Vec<(&str, Task)> = vec![
        ("position", Box::new(|q: &[f64]| tasks::position(&c, 8, q, [0.4, 0.1, 0.3]))),
        ("orientation", Box::new(|q: &[f64]| tasks::orientation(&c, 8, q, &goal))),
        ("pose", Box::new(|q: &[f64]| tasks::pose(&c, 5, q, [0.3, -0.2, 0.5], &goal))),
        ("look_at", Box::new(|q: &[f64]| tasks::look_at(&c, 8, q, [0.5, 0.0, 0.0]).unwrap())),
    ];
    for (name, f) in &tasks {
        for q in configurations(&c, 20, 5) {
            let (e, j) = f(&q);
            assert!(e.iter().all(|x| x.is_finite()));
            let h = 1e-6;
            for i in 0..q.len() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                let fd = (f(&qp).0 - f(&qm).0) / (2.0 * h);
                let err = (j.column(i) - fd).abs().max();
                // The orientation error's log map has a kink at θ = π: away from it only.
                if matches!(*name, "orientation" | "pose")
                    && (f(&q).0.rows(e.len() - 3, 3).norm() - std::f64::consts::PI).abs() < 1e-3
                {
                    continue;
                }
                assert!(err < 1e-6, "{name}, joint {i} at q = {q:?}: {err:e}");
            }
        }
    }
}

fn robot_json(args: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq")).arg("robot").args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// `taskseq robot --format json`: the schema, and its Jacobian's columns are the
/// derivatives of its printed position and rotation (central differences over calls).
#[test]
fn the_robot_command_prints_a_jacobian_that_differentiates_its_pose() {
    let file = "scripts/robots/panda.urdf";
    let q = [0.3, -0.5, 0.2, -2.0, 0.4, 1.5, 0.8];
    let at = |q: &[f64]| {
        let s: Vec<String> = q.iter().map(|x| format!("{x:e}")).collect();
        robot_json(&[file, "--q", &s.join(","), "--format", "json"])
    };
    let j = at(&q);
    assert_eq!(j["robot"], "panda");
    assert_eq!((j["base"].as_str(), j["tip"].as_str()), (Some("panda_link0"), Some("panda_link8")));
    let joints = j["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 7);
    assert_eq!(joints[3]["name"], "panda_joint4");
    assert_eq!(joints[3]["kind"], "revolute");
    assert_eq!((joints[3]["lower"].as_f64(), joints[3]["upper"].as_f64()), (Some(-3.0718), Some(-0.0698)));
    assert_eq!(floats(&j["q"]), q.to_vec());
    let jac: Vec<Vec<f64>> = j["jacobian"].as_array().unwrap().iter().map(floats).collect();
    assert_eq!((jac.len(), jac[0].len()), (6, 7));
    let rot = |v: &serde_json::Value| {
        let r: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(floats).collect();
        nalgebra::Matrix3::from_fn(|i, k| r[i][k])
    };
    let h = 1e-6;
    for i in 0..7 {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[i] += h;
        qm[i] -= h;
        let (p, m) = (at(&qp), at(&qm));
        let (pp, pm) = (floats(&p["position"]), floats(&m["position"]));
        // The small rotation between the two: its skew part (acos of the trace loses digits).
        let d = rot(&p["rotation"]) * rot(&m["rotation"]).transpose();
        let w = nalgebra::Vector3::new(d[(2, 1)] - d[(1, 2)], d[(0, 2)] - d[(2, 0)], d[(1, 0)] - d[(0, 1)]) / (4.0 * h);
        for r in 0..3 {
            let v = (pp[r] - pm[r]) / (2.0 * h);
            assert!((jac[r][i] - v).abs() < 1e-7, "row {r}, joint {i}: {} vs {v}", jac[r][i]);
            assert!((jac[r + 3][i] - w[r]).abs() < 1e-7, "row {}, joint {i}: {} vs {}", r + 3, jac[r + 3][i], w[r]);
        }
    }
}

#[test]
fn the_robot_command_refuses_bad_input_with_a_reason() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_taskseq")).arg("robot").args(args).output().unwrap()
    };
    let out = run(&["scripts/robots/panda.urdf", "--q", "1,2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--q has 2 values for 7 joints"));
    let out = run(&["scripts/robots/panda.urdf", "--q", "0,0,0,nan,0,0,0"]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&["tests/golden/check/urdf/unclosed.urdf", "--color", "never"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error[E1001]"));
    let out = run(&["tests/golden/check/urdf/two_branches.urdf", "--color", "never"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error[E1005]") && err.contains("`left`, `right`"), "{err}");
    // Two roots: the command line's help names the option, not the script's field.
    let roots = tempfile::tempdir().unwrap();
    let two = roots.path().join("two.urdf");
    std::fs::write(&two, "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/></robot>").unwrap();
    let err = String::from_utf8_lossy(&run(&[two.to_str().unwrap(), "--color", "never"]).stderr).to_string();
    assert!(err.contains("error[E1004]") && err.contains("`--base LINK`"), "{err}");
    // The gantry's URDF is built in.
    let j = robot_json(&["std/gantry.urdf", "--format", "json"]);
    assert_eq!(j["joints"].as_array().unwrap().len(), 6);
}

/// The links' collision shapes are the ground truth of contact: an arm driven through a
/// ball fails with the link named, and the same arm clear of it converges.
#[test]
fn a_link_that_touches_an_object_ends_the_run() {
    use taskseq::runtime::{Outcome, RunOptions};
    use taskseq::session::Session;
    let script = |ball: &str| {
        format!(
            "robot urdf(\"robots/panda.urdf\", tip: \"panda_link8\")\n\
             scene {{ start: joints(0 rad, -0.785 rad, 0 rad, -2.356 rad, 0 rad, 1.571 rad, 0.785 rad) }}\n\
             object ball = ball(radius: 3 cm, center: {ball})\n\
             task reach = link_position(link: \"panda_link8\", target: [0.45 m, 0.2 m, 0.4 m]) gain 0.8\n\
             stack [reach]\n\
             remove {{ hold: never }}\n"
        )
    };
    let run = |ball: &str| {
        let mut s = Session::new();
        // Named as if in scripts/: the URDF path is relative to it.
        s.load_text("scripts/link_contact.task", &script(ball));
        let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0));
        Session::run_plan(planned, &RunOptions::default(), None)
    };
    // On the flange's way from (0.31, 0, 0.59) to (0.45, 0.2, 0.4).
    let hit = run("[0.38 m, 0.1 m, 0.5 m]");
    match &hit.result.outcome {
        Outcome::Failed { reason, message, .. } => {
            assert_eq!(*reason, taskseq::vocab::Failure::Collision);
            assert!(message.contains("touches `ball`") && message.contains("link `panda_link"), "{message}");
        }
        o => panic!("expected a collision, got {o:?}"),
    }
    assert_eq!(run("[0.0 m, -0.5 m, 0.2 m]").result.outcome, Outcome::Converged);
    // Safe first (the default `hold: still`): one period before the contact the model sees
    // it, and the arm holds still; nothing is touched.
    let mut s = Session::new();
    let held = script("[0.38 m, 0.1 m, 0.5 m]").replace("remove { hold: never }\n", "run { max_steps: 300 }\n");
    s.load_text("scripts/link_contact.task", &held);
    let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0));
    let r = Session::run_plan(planned, &RunOptions::default(), None).result;
    assert_eq!(r.outcome, Outcome::BudgetExhausted);
    let hold: Vec<_> = r.events.iter().filter(|e| e.kind == taskseq::runtime::EventKind::Hold).collect();
    // Said once per episode: the first, then once after each rung of the ladder (README,
    // "When the layers stall"), whose restarted stack drives into the ball again.
    let climbs = r.events.iter().filter(|e| e.kind == taskseq::runtime::EventKind::Fallback).count();
    assert_eq!(hold.len(), 1 + climbs, "{:?}", r.events);
    assert!(hold.iter().all(|h| h.why.contains("touches `ball`")), "{hold:?}");
    assert!(r.violated.iter().all(|v| !v), "nothing touched");
}

/// `std/gantry.urdf` runs by the same path as any arm: the servo scene of `servo.task`, the
/// camera on the flange at the gantry's eMc, converges to the same view as the hand-written
/// gantry (the two differ only by the 5–6 coupling, a URDF joint having none).
#[test]
fn the_gantry_urdf_runs_the_servo_scene_like_the_gantry() {
    use taskseq::runtime::{Outcome, RunOptions};
    use taskseq::session::Session;
    let scene = "scene {\n  target: dots(points: [[-6 cm, -4 cm], [5 cm, -3.5 cm], [6 cm, 4 cm], [-4.5 cm, 3 cm]], \
                 center: [-0.0667 m, 0.2242 m, 0.5117 m])\n  \
                 start: joints(0.181 m, 0.097 m, -0.167 m, 28.6 deg, 1.6 deg, -6.7 deg)\n  \
                 desired: camera_pose(0 m, 0 m, -0.5 m, 0 rad, 0 rad, 0 rad)\n}\n";
    let camera = "px: 1109.57 px, py: 1112.15 px, u0: 320 px, v0: 240 px, width: 640 px, height: 480 px";
    let urdf = format!(
        "import std.features\nrobot urdf(\"std/gantry.urdf\")\n\
         camera {{ on: \"flange\", pose: camera_pose(0.0117 m, 0.0033 m, 0.2272 m, 164.35 deg, 89.64 deg, -73.05 deg), {camera} }}\n\
         {scene}stack [eG, eAlpha, eR, eZ]\nrun {{ max_steps: 1500 }}\n"
    );
    let gantry = format!("import std.moments\n{scene}stack [eG, eAlpha, eR, eZ]\nrun {{ max_steps: 1500 }}\n");
    let run = |name: &str, text: &str| {
        let mut s = Session::new();
        s.load_text(name, text);
        let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{name}: {:?}", d.0));
        let opts = RunOptions { trace: true, ..Default::default() };
        Session::run_plan(planned, &opts, None)
    };
    let (a, b) = (run("scripts/gantry_urdf.task", &urdf), run("scripts/gantry_hand.task", &gantry));
    assert_eq!(a.result.outcome, Outcome::Converged);
    assert_eq!(b.result.outcome, Outcome::Converged);
    let last = |r: &taskseq::session::Run| r.result.trace.last().and_then(|s| s.camera).unwrap();
    let (ca, cb) = (last(&a), last(&b));
    let d = ca.iter().zip(&cb).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(d < 2e-3, "final camera poses {ca:?} vs {cb:?}");
}

/// `obstacle(object:, link:)`: the distance from a link's collision shapes to the object
/// and its Jacobian (row 0 of ∂Φ/∂q) against central differences.
#[test]
fn a_link_obstacle_measures_the_link_and_its_derivative() {
    use taskseq::runtime::model::{Model, scene};
    use taskseq::session::Session;
    let text = "robot urdf(\"robots/panda.urdf\", tip: \"panda_link8\")\n\
                object ball = ball(radius: 3 cm, center: [0.35 m, 0.25 m, 0.45 m])\n\
                constraint wall = obstacle(object: ball, link: \"panda_link5\", n_bar: 30 cm) threshold 1\n\
                task rest = posture(q: [0, 0, 0, -1.5, 0, 1.5, 0])\nstack [rest]\n";
    let mut s = Session::new();
    s.load_text("scripts/link_obstacle.task", text);
    let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0));
    let plan = planned.value;
    let model = Model::new(&plan).unwrap();
    let world = scene(&plan.objects);
    let c = panda();
    let at = |q: &[f64]| model.constraint(&plan.constraints[0], &nalgebra::DVector::from_column_slice(q), None, &world);
    let mut checked = 0;
    for q in configurations(&c, 20, 9) {
        let Ok(e) = at(&q) else { continue };
        assert!(e.phi[0] > 0.0 && e.phi[0].is_finite());
        checked += 1;
        let h = 1e-6;
        for i in 0..q.len() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[i] += h;
            qm[i] -= h;
            let (Ok(p), Ok(m)) = (at(&qp), at(&qm)) else { continue };
            let fd = (p.phi[0] - m.phi[0]) / (2.0 * h);
            assert!((e.dphi[(0, i)] - fd).abs() < 1e-5, "joint {i} at {q:?}: {} vs {fd}", e.dphi[(0, i)]);
        }
    }
    assert!(checked >= 15, "only {checked} of 20 configurations clear of the ball");
}

/// What a hostile file found (and what must stay fixed): a long chain reads (in linear
/// time), a huge axis is a direction, names reach the terminal escaped, a FIFO is refused.
#[test]
fn hostile_urdfs_are_read_or_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let n = 5000;
    let mut s = String::from("<robot name=\"chain\">\n");
    for i in 0..=n {
        s += &format!("<link name=\"l{i}\"/>\n");
    }
    for i in 0..n {
        s += &format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{i}\"/><child link=\"l{}\"/>\
             <axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/></joint>\n",
            i + 1
        );
    }
    s += "</robot>\n";
    assert_eq!(chain(&s, None).dof(), n);
    // An axis of 1e200 is the x axis: the rotation stays a rotation.
    let c = chain(
        "<robot name=\"a\"><link name=\"b\"/><link name=\"t\"/><joint name=\"j\" type=\"revolute\">\
         <parent link=\"b\"/><child link=\"t\"/><axis xyz=\"1e200 0 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/></joint></robot>",
        None,
    );
    let r = c.pose(&[0.5]).rotation.to_rotation_matrix().into_inner();
    assert!((r * r.transpose() - nalgebra::Matrix3::identity()).abs().max() < 1e-12);
    assert!((c.jacobian(&[0.5])[(3, 0)] - 1.0).abs() < 1e-12);
    // A name with a terminal control (the 8-bit CSI) and a newline is printed escaped.
    let esc = dir.path().join("esc.urdf");
    std::fs::write(
        &esc,
        "<robot name=\"r&#x9b;31m&#10;tip position\"><link name=\"b\"/><link name=\"t\"/><joint name=\"j&#x9b;x\" \
         type=\"revolute\"><parent link=\"b\"/><child link=\"t\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\"/></joint></robot>",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq")).arg("robot").arg(&esc).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && !text.contains('\u{1b}') && !text.contains('\u{9b}'), "{text:?}");
    assert!(text.starts_with("robot `r\\u{9b}31m\\ntip position`: 1 joint from"), "{text}");
    // A FIFO is refused at once, not waited on.
    let fifo = dir.path().join("pipe.urdf");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq")).arg("robot").arg(&fifo).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a regular file"));
}
