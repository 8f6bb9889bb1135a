//! compile: checked [`Program`] → runtime [`Plan`]. The checker has bound every argument
//! (defaults from the built-in table filled in), and each built-in lowers itself
//! (`check::lower`): compile calls the row's lowering, maps names to indices and reads the
//! settings blocks into their plan types. It matches no built-in's name.

pub mod plan;
pub mod sweep;
mod world;

use crate::check::lower::{Lower, Missing, Read};
use crate::check::program::{ActionDecl, Declared, ExpectDecl, PredDecl, Program, TimedDecl};
use crate::diag::Diagnostics;
use crate::vocab::{Section, Word};
pub use plan::*;

/// Compiles a checked program. A clean check compiles: a value the checker should have
/// filled in and did not is reported as an internal error, never replaced by a default.
pub fn compile(p: &Program) -> Result<Plan, Diagnostics> {
    let m = Missing::default();
    let tasks: Vec<TaskPlan> = p.tasks.iter().map(|t| task(p, t, &m)).collect();
    let constraints = p.constraints.iter().map(|c| constraint(p, c, &m)).collect();
    let objects = p.objects.iter().map(|o| world::object(p, o, &m)).collect();
    let stack: Vec<usize> = p.stack.iter().filter_map(|(n, _)| index(&p.tasks, n)).collect();
    let mut protected = vec![false; tasks.len()];
    for i in p.protect.iter().filter_map(|(n, _)| index(&p.tasks, n)) {
        protected[i] = true;
    }
    let section = |s: Section| {
        let sec = p.section(s);
        (!sec.off).then(|| m.of(s.word(), &sec.fields, sec.span, p))
    };
    // The transition's default is a rule, not a number: μ = 10 · the largest gain (17).
    let max_gain = stack.iter().map(|&i| tasks[i].gain).fold(0.0, f64::max);
    let run = run(p, &m);
    let plan = Plan {
        robot: world::robot(p, &m),
        world: world::world(p, &m),
        start: world::start(p, &m),
        constraints,
        objects,
        protected,
        transition: section(Section::Transition).map(|t| t.opt("mu").unwrap_or(10.0 * max_gain)),
        kappa: section(Section::Avoidance).map(|a| a.num("kappa")),
        remove: section(Section::Remove).map(|r| remove(&r)),
        pushback: section(Section::Pushback).map(|b| pushback(&b)),
        lookahead: section(Section::Lookahead).map(|l| lookahead(&l)),
        solver: solver(p, &m),
        qp_check: qp_check(p, &m),
        resolution: m
            .of("resolution", &p.section(Section::Resolution).fields, p.root_span, p)
            .opt_choice("method")
            .unwrap_or_default(),
        fallback: section(Section::Fallback).map(|f| FallbackPlan {
            after: f.num("after"),
            then: f.num("then"),
            progress: f.num("progress"),
        }),
        run,
        scenario: p.scenario.iter().filter_map(|t| timed(p, t)).collect(),
        expects: p.expects.iter().map(|e| expect(p, e, &m)).collect(),
        tasks,
        stack,
        variant: p.variant.clone(),
        sweep: sweep::sweep(p),
        span: p.root_span,
    };
    let mut diags = Diagnostics::default();
    m.into_diags(&mut diags);
    if diags.has_errors() { Err(diags) } else { Ok(plan) }
}

fn index(names: &[Declared], n: &str) -> Option<usize> {
    names.iter().position(|d| d.name == n)
}

/// A task: its built-in's lowering, gain, tolerance and rows.
fn task(p: &Program, t: &Declared, m: &Missing) -> TaskPlan {
    let r = m.of(&t.name, &t.args, t.span, p);
    let kind = match t.kind.lower {
        Lower::Task(lower) => lower(&r),
        _ => internal(&r, "a task of a feature", TaskKind::Centroid),
    };
    let modifiers = m.of(&t.name, &t.modifiers, t.span, p);
    TaskPlan {
        name: t.name.clone(),
        kind,
        gain: modifiers.num("gain"),
        tol: modifiers.num("tol"),
        rows: p.rows(t),
        span: t.span,
    }
}

fn constraint(p: &Program, c: &Declared, m: &Missing) -> ConstraintPlan {
    let r = m.of(&c.name, &c.args, c.span, p);
    let kind = match c.kind.lower {
        Lower::Constraint(lower) => lower(&r),
        _ => internal(&r, "a constraint kind", ConstraintKind::JointLimits { rho: 0.0 }),
    };
    let modifiers = m.of(&c.name, &c.modifiers, c.span, p);
    ConstraintPlan {
        name: c.name.clone(),
        kind,
        weight: modifiers.num("weight"),
        threshold: modifiers.num("threshold"),
        span: c.span,
    }
}

/// A row whose lowering is not of the kind its place asks for: the checker let through
/// what it should not have (an internal error, reported through `Missing`).
fn internal<T>(r: &Read, what: &str, none: T) -> T {
    r.missing(what);
    none
}

fn run(p: &Program, m: &Missing) -> RunPlan {
    let s = p.section(Section::Run);
    let r = m.of("run", &s.fields, s.span, p);
    RunPlan { dt: r.num("dt"), max_steps: r.count("max_steps"), seed: r.num("seed") as u64, settle: r.count("settle") }
}

fn solver(p: &Program, m: &Missing) -> SolverPlan {
    let s = p.section(Section::Solver);
    let r = m.of("solver", &s.fields, s.span, p);
    SolverPlan {
        rel_tol: r.num("rel_tol"),
        abs_tol: r.num("abs_tol"),
        damping: r.num("damping"),
        saturation: r.choice("saturation").unwrap_or(Saturation::Damp),
    }
}

fn remove(r: &Read) -> RemovePlan {
    RemovePlan {
        horizon: r.num("horizon"),
        c1: r.choice("c1").unwrap_or(C1Form::Printed),
        criterion: r.choice("criterion").unwrap_or(Criterion::Both),
        hold: r.choice("hold").unwrap_or(HoldRule::Still) == HoldRule::Still,
        during_lookahead: r.choice("during_lookahead").unwrap_or(DuringLookahead::StopLookahead),
        scene_ahead: r.choice("scene").unwrap_or(PredictedScene::Ahead) == PredictedScene::Ahead,
    }
}

fn pushback(r: &Read) -> PushbackPlan {
    PushbackPlan {
        samples: r.count("samples"),
        predict: r.choice("predict").unwrap_or(Predictor::Linear),
        delay: r.count("delay"),
        hysteresis: r.num("hysteresis"),
        check: r.choice("check").unwrap_or(PushbackCheck::Prediction),
        order: r.choice("order").unwrap_or(PushbackOrder::PerConstraint),
    }
}

fn lookahead(l: &Read) -> LookaheadPlan {
    let strategy = match l.bound("strategy").map(|b| (b.builtin.lower, b)) {
        Some((Lower::Strategy(lower), b)) => lower(&l.nested(b)),
        _ => internal(l, "a look-ahead strategy", Strategy::OppositeJointLimit { gain: None }),
    };
    LookaheadPlan {
        when: l.choices("when"),
        strategy,
        stop: l.choice("stop").unwrap_or(StopRule::Decreasing),
        then: l.choice("then").unwrap_or(AfterLookahead::Pushback),
        window: l.count("window"),
        settle: l.count("settle"),
        cycles: l.count("cycles"),
        epsilon: l.num("epsilon"),
        min_duration: l.count("min_duration"),
    }
}

/// The `qp_check` block: on when the script writes any of its fields (and not `off`).
fn qp_check(p: &Program, m: &Missing) -> QpCheckPlan {
    let sec = p.section(Section::QpCheck);
    let d = QpCheckPlan::default();
    if sec.off || sec.fields.is_empty() {
        return d;
    }
    let r = m.of("qp_check", &sec.fields, sec.span, p);
    QpCheckPlan {
        mode: r.opt_choice("mode").unwrap_or(QpMode::Monitor),
        tol_feas: r.opt("tol_feas").unwrap_or(d.tol_feas),
        tol_gap: r.opt("tol_gap").unwrap_or(d.tol_gap),
        max_iter: r.opt("max_iter").map_or(d.max_iter, |n| n as u32),
        margin: r.opt("margin").unwrap_or(d.margin),
    }
}

fn timed(p: &Program, t: &TimedDecl) -> Option<TimedAction> {
    let task = |n: &str| index(&p.tasks, n);
    let action = match &t.action {
        ActionDecl::Push(n) => ActionPlan::Push(task(n)?),
        ActionDecl::Remove(n) => ActionPlan::Remove(task(n)?),
        ActionDecl::Swap(a, b) => ActionPlan::Swap(task(a)?, task(b)?),
        ActionDecl::Set(target, f, v) => match task(target) {
            Some(task) => ActionPlan::SetTask {
                task,
                field: if f == "gain" { TaskField::Gain } else { TaskField::Tol },
                value: *v,
            },
            None => ActionPlan::SetConstraint {
                constraint: index(&p.constraints, target)?,
                field: if f == "weight" { ConstraintField::Weight } else { ConstraintField::Threshold },
                value: *v,
            },
        },
        ActionDecl::Move(o, to, over) => ActionPlan::Move { object: index(&p.objects, o)?, to: *to, over: *over },
    };
    Some(TimedAction { time: t.time, action, span: t.span })
}

/// An `expect`: its built-in's lowering, with the comparison the checker read.
fn expect(p: &Program, e: &ExpectDecl, m: &Missing) -> ExpectPlan {
    let pred = match &e.pred {
        PredDecl::Never(c) => ExpectPred::Never(index(&p.constraints, c).unwrap_or(0)),
        PredDecl::FinalStack(names) => {
            ExpectPred::FinalStack(names.iter().filter_map(|n| index(&p.tasks, n)).collect())
        }
        PredDecl::Call { builtin, args, cmp } => {
            let r = m.of(builtin.name, args, e.span, p);
            match (builtin.lower, cmp) {
                (Lower::Outcome(lower), _) => lower(&r),
                (Lower::Event(kind), count) => ExpectPred::Event {
                    kind,
                    task: r.opt_task("task"),
                    by: r.opt_constraint("by"),
                    before: r.opt_choice("before"),
                    count: *count,
                },
                (Lower::Measure(lower), Some((op, value))) => {
                    ExpectPred::Measure { measure: lower(&r), op: *op, value: *value }
                }
                _ => internal(&r, "an expectation", ExpectPred::Converged),
            }
        }
    };
    ExpectPlan { negated: e.negated, pred, text: e.text.clone(), span: e.span }
}

#[cfg(test)]
mod tests {
    use crate::diag::Code;
    use crate::session::Session;
    use crate::vocab::Section;

    fn program(text: &str) -> crate::check::Program {
        let mut s = Session::new();
        s.load_text("t.task", text);
        s.program(None, &[]).unwrap_or_else(|d| panic!("{:?}", d.0)).value
    }

    const SCRIPT: &str = "import std.gantry\ntask eG = centroid()\nconstraint occ = occlusion(object: wall) threshold 0.5\nobject wall = ball(radius: 2 cm, center: [0, 0, 0.3])\nstack [eG]\n";

    /// A value the checker should have filled in is an internal error naming it, never a
    /// default put in its place.
    #[test]
    fn a_value_the_checker_left_out_is_an_internal_error() {
        let mut p = program(SCRIPT);
        p.sections.get_mut(&Section::Remove).unwrap().fields.remove("horizon");
        p.constraints[0].args.remove("object");
        let d = super::compile(&p).expect_err("refused");
        let shown: Vec<String> = d.0.iter().map(|d| format!("{} {}", d.code.as_str(), d.message)).collect();
        assert!(d.0.iter().all(|d| d.code == Code::Internal), "{shown:?}");
        assert!(shown.iter().any(|m| m.contains("`remove.horizon` was not checked")), "{shown:?}");
        assert!(shown.iter().any(|m| m.contains("`occ.object` was not checked")), "{shown:?}");
    }

    /// Each built-in lowers itself: the plan's nodes come from the table's rows.
    #[test]
    fn builtins_lower_to_their_typed_nodes() {
        let plan = super::compile(&program(SCRIPT)).expect("compiles");
        assert_eq!(plan.tasks[0].kind, super::TaskKind::Centroid);
        assert_eq!(plan.constraints[0].kind, super::ConstraintKind::Occlusion { object: 0, beta: 2000.0 });
        assert_eq!(plan.objects[0].shape, super::ShapePlan::Ball { radius: 0.02 });
        assert_eq!(plan.objects[0].center, [0.0, 0.0, 0.3]);
    }
}
