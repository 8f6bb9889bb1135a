//! The runner driven from outside (`Runner::step_measured`): the caller measures the robot
//! and applies the command. Fed with the built-in simulation's own state it is the
//! built-in run; fed with a state the model does not predict it decides from that state.

use taskseq::runtime::model::Model;
use taskseq::runtime::{Command, EventKind, MeasureError, Measured, Outcome, RunOptions, Runner, StepStatus};
use taskseq::session::Session;

fn runner(path: &str) -> (Runner, std::sync::Arc<taskseq::compile::Plan>) {
    traced(path, false)
}

fn traced(path: &str, trace: bool) -> (Runner, std::sync::Arc<taskseq::compile::Plan>) {
    let mut s = Session::new();
    s.load_path(path).expect("the script reads");
    let planned = s.plan(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0));
    let plan = planned.value.clone();
    (Session::runner(&planned, &RunOptions { trace, ..Default::default() }).expect("a runner"), plan)
}

/// The dots the model projects at `q`: what an ideal camera of the caller's would measure.
fn dots(model: &Model, q: &[f64]) -> Option<Vec<[f64; 2]>> {
    let s = model.sense(&nalgebra::DVector::from_column_slice(q)).expect("the dots project")?;
    Some(s.points.iter().map(|p| [p.x, p.y]).collect())
}

/// Runs `path` in a loop of the caller's: Euler integration of the command for `dt`, the
/// dots projected by the model (`with_dots`) or left to the runner.
fn caller_loop(path: &str, with_dots: bool) -> (Vec<Command>, Vec<f64>, Runner) {
    let (mut r, plan) = runner(path);
    let model = Model::new(&plan).expect("a model");
    let mut q = plan.start.clone();
    let mut out = vec![];
    loop {
        let m = Measured { dots: if with_dots { dots(&model, &q) } else { None }, q: q.clone() };
        let c = r.step_measured(&m).expect("a valid measurement");
        let running = c.step.running();
        for (x, v) in q.iter_mut().zip(&c.qd) {
            *x += v * plan.run.dt;
        }
        out.push(c);
        if !running {
            break;
        }
    }
    (out, q, r)
}

#[test]
fn a_loop_of_the_callers_over_the_models_own_state_is_the_built_in_run() {
    for path in ["scripts/experiment_c.task", "scripts/panda_rotation.task"] {
        let (_, plan) = runner(path);
        let built_in = taskseq::runtime::run(&plan, &RunOptions::default());
        assert_eq!(built_in.outcome, Outcome::Converged, "{path}");
        for with_dots in [false, true] {
            let (commands, q, r) = caller_loop(path, with_dots);
            let events: Vec<_> = commands.iter().flat_map(|c| c.step.events.clone()).collect();
            assert_eq!(events, built_in.events, "{path}: the same events at the same iterations");
            assert!(built_in.events.iter().any(|e| e.kind == EventKind::Remove), "{path}: a story to compare");
            assert_eq!(r.outcome(), Some(&Outcome::Converged), "{path}");
            // The built-in run integrates q + qd·dt the same way: bit for bit.
            assert_eq!(q, built_in.final_q, "{path}: the same final joints");
            assert_eq!(commands.last().unwrap().qd, vec![0.0; q.len()], "a run that ended commands nothing");
        }
    }
}

#[test]
fn a_measurement_the_runner_cannot_use_is_the_callers_error_and_changes_nothing() {
    let (mut r, plan) = runner("scripts/experiment_c.task");
    let q = plan.start.clone();
    let bad = [
        (Measured { q: q[..5].to_vec(), dots: None }, MeasureError::Joints { got: 5, dof: 6 }),
        (Measured { q: vec![f64::NAN; 6], dots: None }, MeasureError::NonFinite { joint: 1, value: f64::NAN }),
        (Measured { q: q.clone(), dots: Some(vec![[0.0, 0.0]; 3]) }, MeasureError::Dots { got: 3, dots: 4 }),
    ];
    for (m, want) in bad {
        let got = r.step_measured(&m).expect_err("refused");
        // NaN ≠ NaN: compare the messages.
        assert_eq!(got.to_string(), want.to_string());
    }
    let dot = Measured { q: q.clone(), dots: Some(vec![[0.1, f64::INFINITY]; 4]) };
    assert!(matches!(r.step_measured(&dot), Err(MeasureError::NonFiniteDot { dot: 1, .. })));
    assert_eq!(r.state().it, 0, "nothing was stepped");
    let (mut generic, plan) = runner("scripts/generic_limits.task");
    let m = Measured { q: plan.start.clone(), dots: Some(vec![[0.0, 0.0]; 4]) };
    assert_eq!(generic.step_measured(&m), Err(MeasureError::NoCamera));
}

#[test]
fn the_ground_truth_is_checked_at_the_measured_state() {
    // A joint measured past its limit ends the run as the simulation's crossing does.
    let (mut r, plan) = runner("scripts/generic_limits.task");
    let mut q = plan.start.clone();
    q[0] = 1e3;
    let c = r.step_measured(&Measured { q, dots: None }).expect("a valid measurement");
    let StepStatus::Done(Outcome::Failed { reason, .. }) = &c.step.status else { panic!("{:?}", c.step.status) };
    assert_eq!(reason.name(), "joint_limit");
    assert_eq!(c.qd, vec![0.0; plan.start.len()]);
    // A dot measured outside the image ends the run, whatever the model projects.
    let (mut r, plan) = runner("scripts/experiment_c.task");
    let model = Model::new(&plan).expect("a model");
    let mut d = dots(&model, &plan.start).expect("a camera");
    d[2] = [5.0, 0.0];
    let c = r.step_measured(&Measured { q: plan.start.clone(), dots: Some(d) }).expect("a valid measurement");
    let StepStatus::Done(Outcome::Failed { reason, message, .. }) = &c.step.status else {
        panic!("{:?}", c.step.status)
    };
    assert_eq!(reason.name(), "occlusion", "a dot lost is an occlusion failure");
    assert!(message.starts_with("dot 3 left the image"), "{message}");
}

#[test]
fn the_features_follow_the_measured_dots() {
    // The same joints, the dots measured 1 cm to the side in the image: the centroid's
    // error moves with them, and so does the command.
    let (mut a, plan) = traced("scripts/servo.task", true);
    let (mut b, _) = traced("scripts/servo.task", true);
    let model = Model::new(&plan).expect("a model");
    let d = dots(&model, &plan.start).expect("a camera");
    let shifted: Vec<[f64; 2]> = d.iter().map(|p| [p[0] + 0.01, p[1]]).collect();
    let ca = a.step_measured(&Measured { q: plan.start.clone(), dots: Some(d) }).unwrap();
    let cb = b.step_measured(&Measured { q: plan.start.clone(), dots: Some(shifted) }).unwrap();
    let g = plan.tasks.iter().position(|t| t.name == "eG").expect("a centroid task");
    let dx = b.trace()[0].tasks[g].e[0] - a.trace()[0].tasks[g].e[0];
    assert!((dx - 0.01).abs() < 1e-12, "the centroid moved by {dx}");
    assert_ne!(ca.qd, cb.qd);
}
