//! compile: checked [`Program`] → runtime [`Plan`] (numbers, indices, spans; no AST).

pub mod plan;
pub mod sweep;

use crate::check::program::{ActionDecl, Declared, MeasureArg, PredDecl, Program};
use crate::check::value::{Val, ValKind};
use crate::diag::{Code, Diagnostic, Diagnostics};
pub use plan::*;

/// Compiles a checked program. Fails only on what the checker cannot know in general
/// (a run with no stack, limits a constraint needs but the robot lacks).
pub fn compile(p: &Program) -> Result<Plan, Diagnostics> {
    let mut diags = Diagnostics::default();
    let robot = robot(p);
    let dof = robot.dof();
    let world = world(p);
    let start = match (&robot.model, p.robot.fields.get("start")) {
        (RobotModel::Gantry { .. }, _) => {
            p.section("scene").fields.get("start").and_then(Val::numbers).unwrap_or_else(|| vec![0.0; dof])
        }
        (RobotModel::Generic, Some(v)) => v.numbers().unwrap_or_else(|| vec![0.0; dof]),
        (RobotModel::Generic, None) => vec![0.0; dof],
    };
    let index = |names: &[Declared], n: &str| names.iter().position(|d| d.name == n);
    let tasks: Vec<TaskPlan> = p
        .tasks
        .iter()
        .map(|t| TaskPlan {
            name: t.name.clone(),
            kind: task_kind(t),
            gain: t.modifier("gain"),
            tol: t.modifier("tol"),
            rows: p.rows(t),
            span: t.span,
        })
        .collect();
    let objects: Vec<ObjectPlan> = p.objects.iter().map(object).collect();
    let mut constraints = vec![];
    for c in &p.constraints {
        let obj =
            |c: &Declared| c.args.get("object").and_then(Val::name).and_then(|n| index(&p.objects, n)).unwrap_or(0);
        let num = |k: &str| c.args.get(k).and_then(Val::num).unwrap_or(0.0);
        let kind = match c.kind.name {
            "joint_limits" => {
                if robot.q_min.iter().chain(&robot.q_max).any(|x| !x.is_finite()) {
                    diags.push(
                        Diagnostic::new(Code::MissingArgument, c.span, "`joint_limits` needs finite joint limits")
                            .label("the robot has unlimited joints")
                            .help("give the robot `q_min` and `q_max`"),
                    );
                }
                ConstraintKind::JointLimits { rho: num("rho") }
            }
            "occlusion" => ConstraintKind::Occlusion { object: obj(c), beta: num("beta") },
            "field_of_view" => ConstraintKind::FieldOfView { margin: num("margin") },
            _ => ConstraintKind::Obstacle { object: obj(c), n_bar: num("n_bar"), k1: num("k1"), k2: num("k2") },
        };
        constraints.push(ConstraintPlan {
            name: c.name.clone(),
            kind,
            weight: c.modifier("weight"),
            threshold: c.modifier("threshold"),
            span: c.span,
        });
    }
    if p.stack.is_empty() {
        diags.push(
            Diagnostic::new(Code::NoStack, p.root_span, "nothing to run: the script has no `stack`")
                .help("add `stack [task, ...]`, highest priority first"),
        );
    }
    let stack: Vec<usize> = p.stack.iter().filter_map(|(n, _)| index(&p.tasks, n)).collect();
    let mut protected = vec![false; tasks.len()];
    for (n, _) in &p.protect {
        if let Some(i) = index(&p.tasks, n) {
            protected[i] = true;
        }
    }
    let on = |s: &str| !p.section(s).off;
    let field = |s: &str, k: &str| p.section(s).fields.get(k).and_then(Val::num);
    let word = |s: &str, k: &str| p.section(s).fields.get(k).and_then(Val::name).unwrap_or("").to_string();
    let max_gain = stack.iter().map(|&i| tasks[i].gain).fold(0.0, f64::max);
    let transition = on("transition").then(|| field("transition", "mu").unwrap_or(10.0 * max_gain));
    let kappa = on("avoidance").then(|| field("avoidance", "kappa").unwrap_or(0.5));
    let remove = on("remove").then(|| RemovePlan {
        horizon: field("remove", "horizon").unwrap_or(0.08),
        cosine: word("remove", "c1") == "cosine",
        criterion: match word("remove", "criterion").as_str() {
            "c1" => Criterion::C1,
            "c2" => Criterion::C2,
            _ => Criterion::Both,
        },
    });
    let pushback = on("pushback").then(|| PushbackPlan {
        samples: field("pushback", "samples").unwrap_or(20.0) as usize,
        full_model: word("pushback", "predict") == "full",
        delay: field("pushback", "delay").unwrap_or(0.0) as usize,
        hysteresis: field("pushback", "hysteresis").unwrap_or(0.25),
    });
    let lookahead = on("lookahead").then(|| lookahead(p, dof));
    let run = RunPlan {
        dt: field("run", "dt").unwrap_or(0.04),
        max_steps: field("run", "max_steps").unwrap_or(2000.0) as usize,
        seed: field("run", "seed").unwrap_or(1.0) as u64,
        settle: field("run", "settle").unwrap_or(3.0) as usize,
    };
    let solver = SolverPlan {
        rel_tol: field("solver", "rel_tol").unwrap_or(1e-6),
        abs_tol: field("solver", "abs_tol").unwrap_or(1e-10),
        damping: field("solver", "damping").unwrap_or(0.0),
    };
    let qp_check = qp_check(p);
    let resolution = match word("resolution", "method").as_str() {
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
                ActionDecl::Remove(n) => ActionPlan::Pop(index(&p.tasks, n)?),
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

fn nums(v: Option<&Val>) -> Option<Vec<f64>> {
    v.and_then(Val::numbers)
}

fn arr3(v: Option<&Val>) -> [f64; 3] {
    let x = nums(v).unwrap_or_default();
    [x.first().copied().unwrap_or(0.0), x.get(1).copied().unwrap_or(0.0), x.get(2).copied().unwrap_or(0.0)]
}

fn robot(p: &Program) -> RobotPlan {
    let f = &p.robot.fields;
    let num = |k: &str| f.get(k).and_then(Val::num).unwrap_or(0.0);
    match p.robot.model.as_str() {
        "gantry" => {
            let (v, w) = (num("v_max"), num("w_max"));
            RobotPlan {
                model: RobotModel::Gantry {
                    coupling: num("coupling"),
                    wrist_offset: num("wrist_offset"),
                    emc_t: arr3(f.get("emc_t")),
                    emc_r: arr3(f.get("emc_r")),
                },
                q_min: nums(f.get("q_min")).unwrap_or_else(|| vec![f64::NEG_INFINITY; 6]),
                q_max: nums(f.get("q_max")).unwrap_or_else(|| vec![f64::INFINITY; 6]),
                v_max: vec![v, v, v, w, w, w],
                prismatic: vec![true, true, true, false, false, false],
                span: p.robot.span,
            }
        }
        _ => {
            let dof = p.dof();
            RobotPlan {
                model: RobotModel::Generic,
                q_min: nums(f.get("q_min")).unwrap_or_else(|| vec![f64::NEG_INFINITY; dof]),
                q_max: nums(f.get("q_max")).unwrap_or_else(|| vec![f64::INFINITY; dof]),
                v_max: vec![f.get("v_max").and_then(Val::num).unwrap_or(f64::INFINITY); dof],
                prismatic: vec![false; dof],
                span: p.robot.span,
            }
        }
    }
}

fn world(p: &Program) -> Option<WorldPlan> {
    if p.robot.model != "gantry" {
        return None;
    }
    let cam = &p.section("camera").fields;
    let c = |k: &str| cam.get(k).and_then(Val::num).unwrap_or(0.0);
    let scene = p.section("scene");
    let target = match scene.fields.get("target").map(|v| &v.kind) {
        Some(ValKind::Call(call)) => {
            let arg = |k: &str| call.args.iter().find(|(n, _)| n.as_ref().is_some_and(|(n, _)| n == k)).map(|(_, v)| v);
            let pos =
                |k: &str, i: usize| arg(k).or_else(|| call.args.get(i).filter(|(n, _)| n.is_none()).map(|(_, v)| v));
            let center = arr3(pos("center", if call.name == "rectangle" { 2 } else { 1 }));
            let offsets: Vec<[f64; 2]> = if call.name == "rectangle" {
                let w = pos("width", 0).and_then(Val::num).unwrap_or(0.1) / 2.0;
                let h = pos("height", 1).and_then(Val::num).unwrap_or(0.1) / 2.0;
                vec![[-w, -h], [w, -h], [w, h], [-w, h]]
            } else {
                pos("points", 0)
                    .and_then(Val::elements)
                    .unwrap_or_default()
                    .iter()
                    .map(|r| {
                        let x = r.numbers().unwrap_or_default();
                        [x.first().copied().unwrap_or(0.0), x.get(1).copied().unwrap_or(0.0)]
                    })
                    .collect()
            };
            offsets.iter().map(|o| [center[0] + o[0], center[1] + o[1], center[2]]).collect()
        }
        _ => vec![],
    };
    let desired = match scene.fields.get("desired").map(|v| &v.kind) {
        Some(ValKind::Call(call)) => {
            let names = ["x", "y", "z", "rx", "ry", "rz"];
            let mut out = [0.0; 6];
            let mut pos = 0;
            for (n, v) in &call.args {
                let i = match n {
                    Some((n, _)) => names.iter().position(|x| x == n).unwrap_or(0),
                    None => {
                        pos += 1;
                        pos - 1
                    }
                };
                if i < 6 {
                    out[i] = v.num().unwrap_or(0.0);
                }
            }
            out
        }
        _ => [0.0, 0.0, -0.5, 0.0, 0.0, 0.0],
    };
    Some(WorldPlan {
        intrinsics: [c("px"), c("py"), c("u0"), c("v0")],
        image: [c("width"), c("height")],
        target,
        desired,
        span: scene.span,
    })
}

fn task_kind(t: &Declared) -> TaskKind {
    let num = |k: &str| t.args.get(k).and_then(Val::num).unwrap_or(0.0);
    match t.kind.name {
        "linear" => TaskKind::Linear {
            a: t.args
                .get("A")
                .and_then(Val::elements)
                .unwrap_or_default()
                .iter()
                .map(|r| r.numbers().unwrap_or_default())
                .collect(),
            b: nums(t.args.get("b")).unwrap_or_default(),
        },
        "joint" => TaskKind::Joint { j: (num("j") as usize).saturating_sub(1), target: num("target") },
        "posture" => TaskKind::Posture { q: nums(t.args.get("q")).unwrap_or_default() },
        "centroid" => TaskKind::Centroid,
        "area" => TaskKind::Area,
        "orientation" => TaskKind::Orientation,
        "moments3" => TaskKind::Moments3,
        "point" => TaskKind::Point((num("k") as usize).saturating_sub(1)),
        _ => TaskKind::Pose,
    }
}

fn object(o: &Declared) -> ObjectPlan {
    let num = |k: &str| o.args.get(k).and_then(Val::num).unwrap_or(0.0);
    let (shape, center) = match o.kind.name {
        "ball" => (ShapePlan::Ball { radius: num("radius") }, arr3(o.args.get("center"))),
        "cuboid" => (ShapePlan::Cuboid { half: arr3(o.args.get("half")) }, arr3(o.args.get("center"))),
        _ => {
            let (a, b) = (arr3(o.args.get("a")), arr3(o.args.get("b")));
            let c = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0];
            let rel = |p: [f64; 3]| [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            (ShapePlan::Capsule { a: rel(a), b: rel(b), radius: num("radius") }, c)
        }
    };
    ObjectPlan { name: o.name.clone(), shape, center, span: o.span }
}

fn lookahead(p: &Program, dof: usize) -> LookaheadPlan {
    let s = p.section("lookahead");
    let num = |k: &str, d: f64| s.fields.get(k).and_then(Val::num).unwrap_or(d);
    let when: Vec<String> = match s.fields.get("when").map(|v| &v.kind) {
        Some(ValKind::List(items)) => items.iter().filter_map(|i| i.name().map(str::to_string)).collect(),
        Some(_) => s.fields.get("when").and_then(Val::name).map(|n| vec![n.to_string()]).unwrap_or_default(),
        None => vec!["local_minimum".into()],
    };
    let bare;
    let call = match s.fields.get("strategy").map(|v| &v.kind) {
        Some(ValKind::Call(c)) => Some(c),
        Some(ValKind::Name(n)) => {
            bare = crate::check::value::CallVal { name: n.clone(), name_span: s.span, args: vec![] };
            Some(&bare)
        }
        _ => None,
    };
    let strategy = match call {
        Some(c) => {
            let arg = |k: &str| c.args.iter().find(|(n, _)| n.as_ref().is_some_and(|(n, _)| n == k)).map(|(_, v)| v);
            let gain = arg("gain").and_then(Val::num);
            match c.name.as_str() {
                "intermediate" => match arg("joints").and_then(Val::numbers) {
                    Some(q) => Strategy::IntermediateJoints { q, gain },
                    None => {
                        let mut pose = [0.0, 0.0, -0.5, 0.0, 0.0, 0.0];
                        if let Some(ValKind::Call(pc)) = arg("camera").map(|v| &v.kind) {
                            for (i, (_, v)) in pc.args.iter().enumerate().take(6) {
                                pose[i] = v.num().unwrap_or(0.0);
                            }
                        }
                        Strategy::IntermediateCamera { pose, gain }
                    }
                },
                "path" => Strategy::Path {
                    waypoints: arg("waypoints")
                        .and_then(Val::elements)
                        .unwrap_or_default()
                        .iter()
                        .map(|w| w.numbers().unwrap_or_else(|| vec![0.0; dof]))
                        .collect(),
                    gain,
                },
                "random" => Strategy::Random {
                    seed: arg("seed").and_then(Val::num).unwrap_or(1.0) as u64,
                    amplitude: arg("amplitude").and_then(Val::num).unwrap_or(0.2),
                    duration: arg("duration").and_then(Val::num).unwrap_or(2.0),
                },
                _ => Strategy::OppositeJointLimit { gain },
            }
        }
        None => Strategy::OppositeJointLimit { gain: None },
    };
    LookaheadPlan {
        local_minimum: when.iter().any(|w| w == "local_minimum"),
        deadlock: when.iter().any(|w| w == "deadlock"),
        strategy,
        stop_when_safe: s.fields.get("stop").and_then(Val::name) == Some("safe"),
        window: num("window", 5.0) as usize,
        settle: num("settle", 10.0) as usize,
        cycles: num("cycles", 3.0) as usize,
        epsilon: num("epsilon", 1e-3),
        min_duration: num("min_duration", 0.0) as usize,
    }
}

/// The `qp_check` block: on when the script writes any of its fields (and not `off`).
fn qp_check(p: &Program) -> QpCheckPlan {
    let sec = p.section("qp_check");
    let d = QpCheckPlan::default();
    if sec.off || sec.fields.is_empty() {
        return d;
    }
    let num = |k: &str| sec.fields.get(k).and_then(Val::num);
    QpCheckPlan {
        mode: match sec.fields.get("mode").and_then(Val::name) {
            Some("enforce") => QpMode::Enforce,
            _ => QpMode::Monitor,
        },
        tol_feas: num("tol_feas").unwrap_or(d.tol_feas),
        tol_gap: num("tol_gap").unwrap_or(d.tol_gap),
        max_iter: num("max_iter").map_or(d.max_iter, |n| n as u32),
        margin: num("margin").unwrap_or(d.margin),
    }
}
