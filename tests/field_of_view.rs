//! The field-of-view constraint as a user meets it: only on the gantry, violated when a dot
//! leaves the image (and not when one is hidden), kept by the avoidance term in `fov.task`.

use taskseq::compile::ConstraintKind;
use taskseq::diag::Code;
use taskseq::runtime::RunOptions;
use taskseq::runtime::fault::{Failure, Fault};
use taskseq::runtime::model::violates;
use taskseq::session::Session;
use taskseq::sim::world::{SimError, SimFault};

#[test]
fn field_of_view_needs_the_camera() {
    let mut s = Session::new();
    s.load_text(
        "generic.task",
        "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0, 0] }
         task a = joint(j: 1, target: 0.5)
         constraint fov = field_of_view(margin: 40 px) threshold 1
         stack [a]",
    );
    let diags = s.check_all();
    assert!(diags.0.iter().any(|d| d.code == Code::Unavailable && d.message.contains("field_of_view")), "{diags:?}");
}

#[test]
fn a_dot_leaving_the_image_violates_the_field_of_view_and_a_hidden_one_does_not() {
    let fault = |kind| Fault::from(SimError { kind, message: String::new(), object: None });
    let fov = ConstraintKind::FieldOfView { margin: 40.0 };
    let occ = ConstraintKind::Occlusion { object: 0, beta: 1.0 };
    let (left, hidden) = (fault(SimFault::OutOfImage), fault(SimFault::Hidden));
    assert_eq!((left.reason, hidden.reason), (Failure::Occlusion, Failure::Occlusion));
    assert!(violates(&fov, &left) && !violates(&fov, &hidden));
    assert!(violates(&occ, &left) && violates(&occ, &hidden));
}

#[test]
fn the_classical_servo_loses_a_dot_that_the_field_of_view_keeps() {
    let run = |variant| {
        let mut s = Session::new();
        s.load_path("scripts/fov.task").expect("scripts/fov.task");
        s.run(variant, &[], &RunOptions::default()).unwrap_or_else(|d| panic!("{:?}", d.0))
    };
    let (kept, lost) = (run(None), run(Some("classical")));
    assert_eq!(kept.result.violated, [false]);
    assert_eq!(lost.result.violated, [true], "the classical servo keeps every dot: the scene no longer shows anything");
}
