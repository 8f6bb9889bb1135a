//! Property tests: generated valid scripts check clean, format to a fixed point that keeps
//! the program, compile and run; generated broken scripts get a diagnostic, never a panic.
//!
//! proptest drives both generators with a fixed seed, so every `cargo test` runs the same
//! cases (VALID_CASES + GANTRY_CASES + BROKEN_CASES + NOISE_CASES of them: 800) and a
//! failure replays exactly.

mod common;

use common::strip_spans;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::fmt::Write as _;
use taskseq::runtime::{Failure, Outcome, RunOptions};
use taskseq::session::Session;

const VALID_CASES: u32 = 256;
const GANTRY_CASES: u32 = 32;
const BROKEN_CASES: u32 = 256;
const NOISE_CASES: u32 = 256;

fn config(cases: u32) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(0x07A5_C5E9), failure_persistence: None, ..Config::default() }
}

/// A lookahead strategy, as written.
#[derive(Clone, Debug)]
enum StrategySpec {
    Opposite,
    Random { seed: u32, amplitude: f64, positional: bool },
    Path,
    Intermediate,
}

/// Everything a generated generic-robot script says, chosen so that it checks clean: every
/// constant used, every task in the stack, no more stack rows than DOF, λ·dt < 1.
#[derive(Clone, Debug)]
struct Spec {
    dof: usize,
    limits: Vec<(f64, f64)>,
    /// Where each joint starts, as a fraction of the way from q_min to q_max.
    start: Vec<f64>,
    /// Joint tasks: (joint, target offset from the start in degrees).
    joints: Vec<(usize, f64)>,
    /// A linear task of this many rows, at the top of the stack.
    linear: Option<usize>,
    posture: bool,
    gain: f64,
    dt_ms: u32,
    seed: u32,
    constraint: Option<(f64, f64)>,
    transition: Option<f64>,
    avoidance: bool,
    remove: Option<(u32, &'static str)>,
    lookahead: Option<(StrategySpec, &'static str)>,
    scenario: Vec<u8>,
    comment: bool,
}

fn spec() -> impl Strategy<Value = Spec> {
    (2usize..=6)
        .prop_flat_map(|dof| {
            let linear = prop::option::of(1usize..dof.min(3));
            (
                Just(dof),
                prop::collection::vec((-3.0f64..-0.5, 0.5f64..3.0), dof),
                prop::collection::vec(0.3f64..0.7, dof),
                linear,
            )
        })
        .prop_flat_map(|(dof, limits, start, linear)| {
            let free = dof - linear.unwrap_or(0);
            let joints = prop::sample::subsequence((1..=dof).collect::<Vec<_>>(), 1..=free)
                .prop_flat_map(|js| {
                    let n = js.len();
                    (Just(js), prop::collection::vec(prop_oneof![-20.0f64..-5.0, 5.0f64..20.0], n))
                })
                .prop_map(|(js, t)| js.into_iter().zip(t).collect::<Vec<_>>());
            let strategy = prop_oneof![
                Just(StrategySpec::Opposite),
                (1u32..1000, 0.05f64..0.5, any::<bool>())
                    .prop_map(|(seed, amplitude, positional)| StrategySpec::Random { seed, amplitude, positional }),
                Just(StrategySpec::Path),
                Just(StrategySpec::Intermediate),
            ];
            let when = prop::sample::select(vec!["local_minimum", "deadlock", "[local_minimum, deadlock]"]);
            (
                (Just(dof), Just(limits), Just(start), joints, Just(linear), any::<bool>()),
                (0.2f64..5.0, 5u32..=50, 0u32..100),
                prop::option::of((0.02f64..0.4, 0.05f64..1.0)),
                prop::option::of(2.0f64..20.0),
                any::<bool>(),
                prop::option::of((20u32..200, prop::sample::select(vec!["c1", "c2", "both"]))),
                prop::option::of((strategy, when)),
                prop::collection::vec(any::<u8>(), 0..4),
                any::<bool>(),
            )
        })
        .prop_map(
            |(
                (dof, limits, start, joints, linear, posture),
                (gain, dt_ms, seed),
                constraint,
                transition,
                avoidance,
                remove,
                lookahead,
                scenario,
                comment,
            )| Spec {
                dof,
                limits,
                start,
                joints,
                linear,
                posture,
                gain,
                dt_ms,
                seed,
                constraint,
                transition,
                avoidance,
                remove,
                lookahead,
                scenario,
                comment,
            },
        )
}

fn list(xs: impl IntoIterator<Item = f64>) -> String {
    let parts: Vec<String> = xs.into_iter().map(|x| format!("{x:.3}")).collect();
    format!("[{}]", parts.join(", "))
}

impl Spec {
    fn start_q(&self) -> Vec<f64> {
        self.limits.iter().zip(&self.start).map(|((lo, hi), f)| lo + (hi - lo) * f).collect()
    }

    fn task_names(&self) -> Vec<String> {
        let mut names = vec![];
        if self.linear.is_some() {
            names.push("reach".to_string());
        }
        names.extend(self.joints.iter().map(|(j, _)| format!("j{j}")));
        if self.posture {
            names.push("rest".into());
        }
        names
    }

    /// The script, in the canonical layout or not (`fmt` must lay it out either way).
    fn render(&self) -> String {
        let mut s = String::new();
        let q0 = self.start_q();
        if self.comment {
            s.push_str("// generated by tests/props.rs\n");
        }
        let (lo, hi): (Vec<f64>, Vec<f64>) = self.limits.iter().copied().unzip();
        let _ = writeln!(
            s,
            "robot generic {{\n  dof: {}\n  q_min: {}\n  q_max: {}\n  start: {}\n}}",
            self.dof,
            list(lo),
            list(hi),
            list(q0.clone())
        );
        let _ = writeln!(s, "let lam = {:.3}\nlet period = {} ms", self.gain, self.dt_ms);
        if let Some(rows) = self.linear {
            let a: Vec<String> =
                (0..rows).map(|r| list((0..self.dof).map(|c| if c % rows == r { 1.0 } else { 0.0 }))).collect();
            let b: Vec<f64> =
                (0..rows).map(|r| (0..self.dof).filter(|c| c % rows == r).map(|c| q0[c]).sum::<f64>() + 0.2).collect();
            let _ = writeln!(s, "task reach = linear(A: [{}], b: {}) gain lam", a.join(", "), list(b));
        }
        for (j, off) in &self.joints {
            let target = q0[j - 1].to_degrees() + off;
            let _ = writeln!(s, "task j{j} = joint(j: {j}, target: {target:.2} deg) gain lam tol 1e-3");
        }
        if self.posture {
            let _ = writeln!(s, "task rest = posture(q: {}) gain lam / 2", list(q0.iter().map(|x| x * 0.5)));
        }
        if let Some((rho, threshold)) = self.constraint {
            let _ = writeln!(s, "constraint limits = joint_limits(rho: {rho:.3}) weight 1 threshold {threshold:.3}");
        }
        let _ = writeln!(s, "stack [{}]", self.task_names().join(", "));
        let _ = writeln!(s, "run {{ dt: period, max_steps: 400, seed: {} }}", self.seed);
        match self.transition {
            Some(f) => {
                let _ = writeln!(s, "transition {{ mu: {:.3} * lam }}", f.max(1.5));
            }
            None => s.push_str("transition off\n"),
        }
        // A constraint needs avoidance or remove to act on it (W0004).
        if !self.avoidance && (self.remove.is_some() || self.constraint.is_none()) {
            s.push_str("avoidance off\n");
        }
        match self.remove {
            Some((h, c)) => {
                let _ = writeln!(s, "remove {{ horizon: {h} ms, criterion: {c} }}");
            }
            None => s.push_str("remove off\n"),
        }
        match &self.lookahead {
            Some((st, when)) => {
                let strategy = match st {
                    StrategySpec::Opposite => "opposite_joint_limit()".to_string(),
                    StrategySpec::Random { seed, amplitude, positional: true } => {
                        format!("random({seed}, {amplitude:.3}, 1 s)")
                    }
                    StrategySpec::Random { seed, amplitude, .. } => {
                        format!("random(seed: {seed}, amplitude: {amplitude:.3})")
                    }
                    StrategySpec::Path => format!("path([{}, {}])", list(q0.clone()), list(q0.iter().map(|x| x * 0.5))),
                    StrategySpec::Intermediate => format!("intermediate(joints: {}, gain: 1)", list(q0.clone())),
                };
                let _ = writeln!(s, "lookahead {{ when: {when}, strategy: {strategy} }}");
            }
            None => s.push_str("lookahead off\n"),
        }
        let names = self.task_names();
        if !self.scenario.is_empty() {
            s.push_str("scenario {\n");
            for (i, b) in self.scenario.iter().enumerate() {
                let t = &names[*b as usize % names.len()];
                let at = 100 * (i + 1);
                let _ = writeln!(s, "  at {at} ms: set {t}.gain = lam * 0.5");
            }
            s.push_str("}\n");
        }
        let j = self.joints[0].0;
        let _ =
            writeln!(s, "expect iterations >= 1\nexpect travel(joint: {j}) < 100\nexpect error({}) < 100", names[0]);
        if self.constraint.is_some() {
            s.push_str("expect max_cost(limits) >= 0\n");
        }
        s
    }
}

/// Runs a short run of the script; the outcome may be anything but an internal error.
fn short_run(s: &mut Session, text: &str) {
    let run = s.run(None, &[], &RunOptions { max_steps: Some(20), ..Default::default() }).unwrap_or_else(|d| {
        panic!("a clean check does not compile:\n{}\n{text}", taskseq::diag::render_all(&s.map, &d, Default::default()))
    });
    assert!(run.result.iterations >= 1, "no iteration:\n{text}");
    if let Outcome::Failed { reason: Failure::Numeric, message, .. } = &run.result.outcome {
        panic!("internal error `{message}`:\n{text}");
    }
}

fn plan_of(text: &str) -> String {
    let mut s = Session::new();
    s.load_text("gen.task", text);
    let p = s.program(None, &[]).unwrap_or_else(|d| panic!("{:?}\n{text}", d.0)).value;
    strip_spans(&format!("{:?}", taskseq::compile::compile(&p).map_err(|d| d.0)))
}

proptest! {
    #![proptest_config(config(VALID_CASES))]
    #[test]
    fn a_valid_script_checks_clean_formats_to_a_fixed_point_compiles_and_runs(spec in spec()) {
        let text = spec.render();
        let mut s = Session::new();
        s.load_text("gen.task", &text);
        let d = s.check_all();
        prop_assert!(d.0.is_empty(), "not clean:\n{}\n{text}", taskseq::diag::render_all(&s.map, &d, Default::default()));
        let once = s.format().map_err(|d| TestCaseError::fail(d.message))?;
        let mut f = Session::new();
        f.load_text("gen.task", &once);
        prop_assert_eq!(f.format().map_err(|d| TestCaseError::fail(d.message))?, once.clone(), "fmt is not a fixed point");
        prop_assert_eq!(plan_of(&text), plan_of(&once), "fmt changed the program");
        short_run(&mut s, &text);
    }
}

/// A gantry script over the four moment subtasks: their order, the layers' settings, an
/// occluder, a look-ahead goal given as a camera pose by name or by position.
fn gantry() -> impl Strategy<Value = String> {
    (
        Just(vec!["eG", "eAlpha", "eR", "eZ"]).prop_shuffle(),
        prop::option::of((10u32..40, -3.0f64..3.0)),
        any::<bool>(),
        prop::option::of(5.0f64..20.0),
        prop::option::of((-0.6f64..-0.4, -30.0f64..30.0, any::<bool>())),
        0.0f64..0.03,
    )
        .prop_map(|(order, occluder, protect, mu, goal, offset)| {
            let mut s = format!("import std.moments\n\nlet shift = {:.1} mm\n", offset * 1000.0);
            s.push_str("scene { start: joints(shift, 0 m, 0 m, 0 deg, 0 deg, 0 deg) }\n");
            let _ = writeln!(s, "stack [{}]", order.join(", "));
            if protect {
                let _ = writeln!(s, "protect {}", order[0]);
            }
            if let Some((r, y)) = occluder {
                let _ = writeln!(s, "object blocker = ball(radius: {r} mm, center: [{y:.2} m, 0.3 m, 0.3 m])");
                s.push_str("constraint occ = occlusion(object: blocker) threshold 0.5\n");
                s.push_str("expect max_cost(occ) >= 0\n");
            }
            if let Some(m) = mu {
                let _ = writeln!(s, "transition {{ mu: {m:.2} }}");
            }
            if let Some((z, rz, named)) = goal {
                let pose = if named {
                    format!("camera_pose(rz: {rz:.1} deg, z: {z:.2} m)")
                } else {
                    format!("camera_pose(0 m, 0 m, {z:.2} m, 0 deg, 0 deg, {rz:.1} deg)")
                };
                let _ = writeln!(s, "lookahead {{ strategy: intermediate(camera: {pose}) }}");
            }
            s.push_str("expect travel(joint: 4) < 10 rad\nexpect event remove >= 0\n");
            s
        })
}

proptest! {
    #![proptest_config(config(GANTRY_CASES))]
    #[test]
    fn a_valid_gantry_script_checks_clean_and_runs(text in gantry()) {
        let mut s = Session::new();
        s.load_text("gen.task", &text);
        let d = s.check_all();
        prop_assert!(d.0.is_empty(), "not clean:\n{}\n{text}", taskseq::diag::render_all(&s.map, &d, Default::default()));
        let once = s.format().map_err(|d| TestCaseError::fail(d.message))?;
        prop_assert_eq!(plan_of(&text), plan_of(&once), "fmt changed the program");
        short_run(&mut s, &text);
    }
}

/// One mistake that must be an error, put into a valid script.
fn break_script(text: &str, spec: &Spec, how: u8) -> String {
    let first = spec.task_names()[0].clone();
    match how % 9 {
        0 => text.replacen(&format!("stack [{first}"), &format!("stack [{first}_typo"), 1),
        1 => text.replacen("let period = ", "let period = 3 m + ", 1),
        2 => format!("{text}qp {{ tol: 1e-6 }}\n"),
        3 => format!("{text}expect final_joint(joint: {}) < 1\n", spec.dof + 1),
        4 => text.replacen("q_min: [", "q_min: [5, ", 1),
        5 => text.replacen("let lam = ", "let lam = 1 / 0 * ", 1),
        6 => format!("{text}expect error(nobody) < 1\n"),
        7 => text.replacen("gain lam", "gain lam lam", 1),
        _ => format!("{text}lookahead {{ strategy: intermediate(camera: camera_pose(z: -0.5 m)) }}\n"),
    }
}

proptest! {
    #![proptest_config(config(BROKEN_CASES))]
    #[test]
    fn a_broken_script_gets_an_error_never_a_panic(spec in spec(), how in any::<u8>()) {
        let text = break_script(&spec.render(), &spec, how);
        let mut s = Session::new();
        s.load_text("broken.task", &text);
        let d = s.check_all();
        prop_assert!(d.has_errors(), "no error for:\n{text}");
    }
}

proptest! {
    #![proptest_config(config(NOISE_CASES))]
    #[test]
    fn a_cut_or_spliced_script_never_panics(spec in spec(), cut in any::<prop::sample::Index>(), splice in "[ -~\r\n]{0,12}") {
        let text = spec.render();
        let mut at = cut.index(text.len() + 1);
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        let noisy = format!("{}{splice}{}", &text[..at], &text[at..at + (text.len() - at) / 2]);
        let mut s = Session::new();
        s.load_text("noisy.task", &noisy);
        let d = s.check_all();
        if !d.has_errors() {
            let _ = s.run(None, &[], &RunOptions { max_steps: Some(5), ..Default::default() });
        }
    }
}
