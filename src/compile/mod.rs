//! compile: checked [`Program`] → runtime [`Plan`]. The checker has bound every argument
//! (defaults from the built-in table filled in); compile maps names to indices.

pub mod plan;
mod read;
pub mod sweep;
mod world;

use crate::check::program::{ActionDecl, Declared, MeasureArg, PredDecl, Program};
use crate::diag::Diagnostics;
pub use plan::*;
use read::Missing;

/// Compiles a checked program. A clean check compiles: a value the checker should have
/// filled in and did not is reported as an internal error, never replaced by a default.
pub fn compile(p: &Program) -> Result<Plan, Diagnostics> {
    let mut diags = Diagnostics::default();
    let m = Missing::default();
    let robot = world::robot(p, &m);
    let world = world::world(p, &m);
    let start = world::start(p, &m);
    let index = |names: &[Declared], n: &str| names.iter().position(|d| d.name == n);
    let tasks: Vec<TaskPlan> = p
        .tasks
        .iter()
        .map(|t| TaskPlan {
            name: t.name.clone(),
            kind: task_kind(t, &m),
            gain: t.modifier("gain"),
            tol: t.modifier("tol"),
            rows: p.rows(t),
            span: t.span,
        })
        .collect();
    let objects: Vec<ObjectPlan> = p.objects.iter().map(|o| world::object(o, &m)).collect();
    let constraints: Vec<ConstraintPlan> = p
        .constraints
        .iter()
        .map(|c| {
            let a = m.of(&c.name, &c.args, c.span);
            let object = || index(&p.objects, a.word("object")).unwrap_or(0);
            let kind = match c.kind.name {
                "joint_limits" => ConstraintKind::JointLimits { rho: a.num("rho") },
                "occlusion" => ConstraintKind::Occlusion { object: object(), beta: a.num("beta") },
                "field_of_view" => ConstraintKind::FieldOfView { margin: a.num("margin") },
                _ => ConstraintKind::Obstacle {
                    object: object(),
                    n_bar: a.num("n_bar"),
                    k1: a.num("k1"),
                    k2: a.num("k2"),
                },
            };
            ConstraintPlan {
                name: c.name.clone(),
                kind,
                weight: c.modifier("weight"),
                threshold: c.modifier("threshold"),
                span: c.span,
            }
        })
        .collect();
    let stack: Vec<usize> = p.stack.iter().filter_map(|(n, _)| index(&p.tasks, n)).collect();
    let mut protected = vec![false; tasks.len()];
    for (n, _) in &p.protect {
        if let Some(i) = index(&p.tasks, n) {
            protected[i] = true;
        }
    }
    let section = |s: &'static str| {
        let sec = p.section(s);
        (!sec.off).then(|| m.of(s, &sec.fields, sec.span))
    };
    // The transition's default is a rule, not a number: μ = 10 · the largest gain (17).
    let max_gain = stack.iter().map(|&i| tasks[i].gain).fold(0.0, f64::max);
    let transition = section("transition").map(|t| t.opt("mu").unwrap_or(10.0 * max_gain));
    let kappa = section("avoidance").map(|a| a.num("kappa"));
    let remove = section("remove").map(|r| RemovePlan {
        horizon: r.num("horizon"),
        cosine: r.word("c1") == "cosine",
        criterion: match r.word("criterion") {
            "c1" => Criterion::C1,
            "c2" => Criterion::C2,
            _ => Criterion::Both,
        },
    });
    let pushback = section("pushback").map(|b| PushbackPlan {
        samples: b.count("samples"),
        full_model: b.word("predict") == "full",
        delay: b.count("delay"),
        hysteresis: b.num("hysteresis"),
    });
    let run_s = p.section("run");
    let r = m.of("run", &run_s.fields, run_s.span);
    let run = RunPlan {
        dt: r.num("dt"),
        max_steps: r.count("max_steps"),
        seed: r.num("seed") as u64,
        settle: r.count("settle"),
    };
    let lookahead = section("lookahead").map(|l| lookahead(&l, &run, &m));
    let sv = p.section("solver");
    let sv = m.of("solver", &sv.fields, sv.span);
    let solver = SolverPlan { rel_tol: sv.num("rel_tol"), abs_tol: sv.num("abs_tol"), damping: sv.num("damping") };
    let qp_check = qp_check(p);
    let resolution =
        match p.section("resolution").fields.get("method").and_then(crate::check::value::Val::name).unwrap_or("") {
            "hqp" => Resolution::Hqp,
            "hqp_layers" => Resolution::HqpLayers,
            _ => Resolution::Paper,
        };
    let scenario = p
        .scenario
        .iter()
        .filter_map(|t| {
            let action = match &t.action {
                ActionDecl::Push(n) => ActionPlan::Push(index(&p.tasks, n)?),
                ActionDecl::Remove(n) => ActionPlan::Remove(index(&p.tasks, n)?),
                ActionDecl::Swap(a, b) => ActionPlan::Swap(index(&p.tasks, a)?, index(&p.tasks, b)?),
                ActionDecl::Set(target, f, v) => match index(&p.tasks, target) {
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
                ActionDecl::Move(o, to, over) => {
                    ActionPlan::Move { object: index(&p.objects, o)?, to: *to, over: *over }
                }
            };
            Some(TimedAction { time: t.time, action, span: t.span })
        })
        .collect();
    let expects = p
        .expects
        .iter()
        .map(|e| {
            let task = |n: &Option<String>| n.as_deref().and_then(|n| index(&p.tasks, n));
            let pred = match &e.pred {
                PredDecl::Converged => ExpectPred::Converged,
                PredDecl::BudgetExhausted => ExpectPred::BudgetExhausted,
                PredDecl::Failed(r) => ExpectPred::Failed(r.clone()),
                PredDecl::AllInStack => ExpectPred::AllInStack,
                PredDecl::Event { kind, task: t, by, count } => ExpectPred::Event {
                    kind: kind.clone(),
                    task: task(t),
                    by: by.as_deref().and_then(|n| index(&p.constraints, n)),
                    count: *count,
                },
                PredDecl::Never(c) => ExpectPred::Never(index(&p.constraints, c).unwrap_or(0)),
                PredDecl::FinalStack(names) => {
                    ExpectPred::FinalStack(names.iter().filter_map(|n| index(&p.tasks, n)).collect())
                }
                PredDecl::Measure { measure, arg, op, value } => {
                    let name = |a: &Option<MeasureArg>, list: &[Declared]| match a {
                        Some(MeasureArg::Name(n)) => index(list, n).unwrap_or(0),
                        _ => 0,
                    };
                    let joint = match arg {
                        Some(MeasureArg::Index(j)) => j.saturating_sub(1),
                        _ => 0,
                    };
                    let m = match measure.as_str() {
                        "error" => Measure::Error(name(arg, &p.tasks)),
                        "max_error" => Measure::MaxError(name(arg, &p.tasks)),
                        "travel" => Measure::Travel(joint),
                        "final_joint" => Measure::FinalJoint(joint),
                        "max_cost" => Measure::MaxCost(name(arg, &p.constraints)),
                        "events" => Measure::Events(match arg {
                            Some(MeasureArg::Name(n)) => n.clone(),
                            _ => String::new(),
                        }),
                        _ => Measure::Iterations,
                    };
                    ExpectPred::Measure { measure: m, op: *op, value: *value }
                }
            };
            ExpectPlan { negated: e.negated, pred, text: e.text.clone(), span: e.span }
        })
        .collect();
    m.into_diags(&mut diags);
    if diags.has_errors() {
        return Err(diags);
    }
    Ok(Plan {
        robot,
        world,
        start,
        tasks,
        constraints,
        objects,
        stack,
        protected,
        transition,
        kappa,
        remove,
        pushback,
        lookahead,
        solver,
        qp_check,
        resolution,
        run,
        scenario,
        expects,
        variant: p.variant.clone(),
        sweep: sweep::sweep(p),
        span: p.root_span,
    })
}

fn task_kind(t: &Declared, m: &Missing) -> TaskKind {
    let a = m.of(&t.name, &t.args, t.span);
    match t.kind.name {
        "linear" => TaskKind::Linear { a: a.rows("A"), b: a.nums("b") },
        "joint" => TaskKind::Joint { j: a.count("j").saturating_sub(1), target: a.num("target") },
        "posture" => TaskKind::Posture { q: a.nums("q") },
        "centroid" => TaskKind::Centroid,
        "area" => TaskKind::Area,
        "orientation" => TaskKind::Orientation,
        "moments3" => TaskKind::Moments3,
        "point" => TaskKind::Point(a.count("k").saturating_sub(1)),
        _ => TaskKind::Pose,
    }
}

fn lookahead(l: &read::Read, run: &RunPlan, m: &Missing) -> LookaheadPlan {
    let when = l.words("when");
    let strategy = match l.bound("strategy") {
        Some(b) => strategy(b, run, m),
        None => Strategy::OppositeJointLimit { gain: None },
    };
    LookaheadPlan {
        local_minimum: when.contains(&"local_minimum"),
        deadlock: when.contains(&"deadlock"),
        strategy,
        stop_when_safe: l.word("stop") == "safe",
        window: l.count("window"),
        settle: l.count("settle"),
        cycles: l.count("cycles"),
        epsilon: l.num("epsilon"),
        min_duration: l.count("min_duration"),
    }
}

fn strategy(b: &crate::check::value::Bound, run: &RunPlan, m: &Missing) -> Strategy {
    let a = m.of(b.name, &b.args, Default::default());
    let gain = a.opt("gain");
    match b.name {
        // The checker accepts exactly one of `joints` and `camera`.
        "intermediate" => match (a.opt_nums("joints"), a.opt_bound("camera")) {
            (Some(q), _) => Strategy::IntermediateJoints { q, gain },
            (None, camera) => {
                Strategy::IntermediateCamera { pose: camera.map(|c| world::pose(c, m)).unwrap_or_default(), gain }
            }
        },
        "path" => Strategy::Path { waypoints: a.rows("waypoints"), gain },
        // `seed` inherits the run's seed (the table's default for it).
        "random" => Strategy::Random {
            seed: a.opt("seed").map(|s| s as u64).unwrap_or(run.seed),
            amplitude: a.num("amplitude"),
            duration: a.num("duration"),
        },
        _ => Strategy::OppositeJointLimit { gain },
    }
}

/// The `qp_check` block: on when the script writes any of its fields (and not `off`).
fn qp_check(p: &Program) -> QpCheckPlan {
    let sec = p.section("qp_check");
    let d = QpCheckPlan::default();
    if sec.off || sec.fields.is_empty() {
        return d;
    }
    let num = |k: &str| sec.fields.get(k).and_then(crate::check::value::Val::num);
    QpCheckPlan {
        mode: match sec.fields.get("mode").and_then(crate::check::value::Val::name) {
            Some("enforce") => QpMode::Enforce,
            _ => QpMode::Monitor,
        },
        tol_feas: num("tol_feas").unwrap_or(d.tol_feas),
        tol_gap: num("tol_gap").unwrap_or(d.tol_gap),
        max_iter: num("max_iter").map_or(d.max_iter, |n| n as u32),
        margin: num("margin").unwrap_or(d.margin),
    }
}
