//! `taskseq robot FILE.urdf`: the user's first look at a model — its chain and joints with
//! their limits, and at `--q` the tip pose and the Jacobian (text, or one JSON object).

use super::fail::{fail, read_error};
use super::{Ctx, Format, Out};
use crate::check::loader::{FsLoader, Limits, Loader};
use crate::diag::{self, number};
use crate::robot::chain::Named;
use crate::robot::{Chain, urdf};
use crate::source::SourceMap;
use serde::Serialize;
use std::process::ExitCode;

pub struct RobotArgs<'a> {
    pub file: &'a str,
    pub base: Option<&'a str>,
    pub tip: Option<&'a str>,
    pub q: Option<&'a str>,
    pub format: Format,
}

#[derive(Serialize)]
struct JointJson<'a> {
    name: &'a str,
    kind: &'a str,
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: Option<f64>,
}

#[derive(Serialize)]
struct RobotJson<'a> {
    robot: &'a str,
    base: &'a str,
    tip: &'a str,
    joints: Vec<JointJson<'a>>,
    q: &'a [f64],
    position: [f64; 3],
    rotation: [[f64; 3]; 3],
    jacobian: Vec<Vec<f64>>,
}

pub(super) fn robot(ctx: &Ctx, a: &RobotArgs, out: &mut Out) -> ExitCode {
    let text = match crate::stdlib::urdf(a.file) {
        Some(t) => t.to_string(),
        None => {
            // Refused before opening: a FIFO would block, a device never end.
            if std::fs::metadata(a.file).is_ok_and(|m| !m.is_file()) {
                return fail(out, format!("cannot read `{}`: it is not a regular file", diag::escape(a.file)));
            }
            match FsLoader.read_root(std::path::Path::new(a.file), &Limits::default()) {
                Ok(t) => t,
                Err(e) => return read_error(out, a.file, &e),
            }
        }
    };
    let mut map = SourceMap::new();
    let id = map.add(a.file, text.clone());
    let chain =
        urdf::parse(id, &text).and_then(|u| Chain::new(&u, a.base, a.tip, Named { cli: true, ..Named::default() }));
    let chain = match chain {
        Ok(c) => c,
        Err(d) => {
            out.stderr(&diag::render(&map, &d, ctx.opts));
            return ExitCode::from(1);
        }
    };
    let q = match configuration(a.q, &chain) {
        Ok(q) => q,
        Err(e) => return fail(out, e),
    };
    let pose = chain.pose(&q);
    let r = pose.rotation.to_rotation_matrix().into_inner();
    let jac = chain.jacobian(&q);
    let rotation = [0, 1, 2].map(|i| [0, 1, 2].map(|k| r[(i, k)]));
    let t = pose.translation.vector;
    let jacobian: Vec<Vec<f64>> = (0..6).map(|i| jac.row(i).iter().copied().collect()).collect();
    let finite = t.iter().chain(r.iter()).chain(jac.iter()).all(|x| x.is_finite());
    if !finite {
        return fail(
            out,
            "the pose or the Jacobian at this --q is not finite (a value of the model or of --q too large)\n  \
             help: lengths in metres and angles in radians of a physical robot are far below 1e100"
                .into(),
        );
    }
    match a.format {
        Format::Json => {
            let finite = |v: f64| v.is_finite().then_some(v);
            let joints = chain
                .joints
                .iter()
                .map(|j| JointJson {
                    name: &j.name,
                    kind: j.kind.word(),
                    lower: finite(j.lower),
                    upper: finite(j.upper),
                    velocity: finite(j.velocity),
                })
                .collect();
            let json = RobotJson {
                robot: &chain.robot,
                base: &chain.base,
                tip: &chain.tip,
                joints,
                q: &q,
                position: [t.x, t.y, t.z],
                rotation,
                jacobian,
            };
            match serde_json::to_string_pretty(&json) {
                Ok(s) => out.stdout(&(s + "\n")),
                Err(e) => return fail(out, format!("cannot write the robot as JSON: {e}")),
            }
        }
        Format::Text => out.stdout(&text_report(&chain, &q, [t.x, t.y, t.z], rotation, &jacobian)),
    }
    ExitCode::SUCCESS
}

/// `--q V,V,…`: one finite value per joint (radians, metres); zeros when absent.
fn configuration(q: Option<&str>, c: &Chain) -> Result<Vec<f64>, String> {
    let Some(s) = q else { return Ok(vec![0.0; c.dof()]) };
    let vals: Result<Vec<f64>, String> = s
        .split(',')
        .map(|v| {
            let v = v.trim();
            match v.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(format!(
                    "--q: `{v}` is not a finite number\n  help: write radians and metres, e.g. --q 0,0.5,-1"
                )),
            }
        })
        .collect();
    let vals = vals?;
    if vals.len() != c.dof() {
        let names: Vec<&str> = c.joints.iter().map(|j| j.name.as_str()).collect();
        return Err(format!(
            "--q has {} value{} for {} joints\n  help: one value per joint, in chain order: {}",
            vals.len(),
            if vals.len() == 1 { "" } else { "s" },
            c.dof(),
            names.join(", ")
        ));
    }
    Ok(vals)
}

fn text_report(c: &Chain, q: &[f64], t: [f64; 3], r: [[f64; 3]; 3], jac: &[Vec<f64>]) -> String {
    use crate::diag::escape;
    use crate::robot::JointMotion;
    let plural = if c.dof() == 1 { "" } else { "s" };
    let mut s = format!(
        "robot `{}`: {} joint{plural} from `{}` to `{}`\n\n",
        escape(&c.robot),
        c.dof(),
        escape(&c.base),
        escape(&c.tip)
    );
    // Names as they will be printed (a control character escaped).
    let names: Vec<String> = c.joints.iter().map(|j| escape(&j.name).into_owned()).collect();
    let w = names.iter().map(|n| n.chars().count()).max().unwrap_or(5).max(5);
    s += &format!("  #  {:<w$}  kind        lower        upper        velocity\n", "joint");
    for (i, j) in c.joints.iter().enumerate() {
        let (unit, speed) = match j.motion {
            JointMotion::Revolute => ("rad", "rad/s"),
            JointMotion::Prismatic => ("m", "m/s"),
        };
        let val = |v: f64| if v.is_finite() { format!("{} {unit}", number(v)) } else { "none".to_string() };
        let vel = if j.velocity.is_finite() { format!("{} {speed}", number(j.velocity)) } else { "none".into() };
        s += &format!(
            "  {:<2} {:<w$}  {:<10}  {:<11}  {:<11}  {vel}\n",
            i + 1,
            names[i],
            j.kind.word(),
            val(j.lower),
            val(j.upper)
        );
    }
    let cell = |x: f64| match x.abs() {
        a if a < 5e-6 => format!("{:>9.5}", 0.0),
        a if a >= 1e4 => format!("{x:>9.2e}"),
        _ => format!("{x:>9.5}"),
    };
    let list = |v: &[f64]| v.iter().map(|x| cell(*x)).collect::<Vec<_>>().join(" ");
    s += &format!("\nat q = [{}]\n", q.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", "));
    s += &format!("tip position (m, base frame)  {}\n", list(&t));
    s += "tip rotation (base frame)\n";
    for row in r {
        s += &format!("  {}\n", list(&row));
    }
    s += "Jacobian (rows vx vy vz wx wy wz in the base frame; one column per joint)\n";
    for (name, row) in ["vx", "vy", "vz", "wx", "wy", "wz"].iter().zip(jac) {
        s += &format!("  {name} {}\n", list(row));
    }
    s
}
