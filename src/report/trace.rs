//! The per-iteration trace as JSON Lines or CSV (schema in the README), written row by row
//! as the run produces them.

use crate::compile::{ConstraintKind, Plan, RobotModel};
use crate::runtime::finite::{list, num};
use crate::runtime::trace::TraceEnd;
use crate::runtime::{RunResult, TraceRow, TraceSink};
use serde::Serialize;
use std::io::Write;

/// The version of the JSON Lines layout; the first line of a trace carries it.
pub const SCHEMA: u32 = 2;

/// The first line of a JSON Lines trace: what the rows refer to.
#[derive(Clone, Debug, Serialize)]
pub struct Header {
    pub schema: u32,
    /// The script as it was named on the command line, and the variant run.
    pub script: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// `gantry` or `generic`.
    pub robot: &'static str,
    /// The period (s).
    #[serde(serialize_with = "num")]
    pub dt: f64,
    pub joints: Joints,
    /// The activation bands of the joint-limit constraint (43): `[q_min, q_min + ρΔq]` and
    /// `[q_max − ρΔq, q_max]`; absent without a joint-limit constraint.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "crate::runtime::finite::opt")]
    pub rho: Option<f64>,
    pub tasks: Vec<TaskHead>,
    pub constraints: Vec<ConstraintHead>,
    /// The scene objects, in the order of each row's `occluder`.
    pub objects: Vec<String>,
    /// The initial stack, highest priority first.
    pub stack: Vec<String>,
    /// The gantry's camera; absent on a generic robot.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraHead>,
}

/// The joint limits and which joints are prismatic (m). A joint without a limit has `null`
/// in its place: the one `null` of a trace, documented in the README's schema, so that a
/// reader (the joints figure) knows to scale that joint by its travel; every limit there
/// is finite.
#[derive(Clone, Debug, Serialize)]
pub struct Joints {
    pub q_min: Vec<Option<f64>>,
    pub q_max: Vec<Option<f64>>,
    pub prismatic: Vec<bool>,
}

#[derive(Clone, Debug, Serialize)]
pub struct TaskHead {
    pub name: String,
    pub rows: usize,
    #[serde(serialize_with = "num")]
    pub tol: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ConstraintHead {
    pub name: String,
    /// `joint_limits`, `occlusion` or `obstacle`.
    pub kind: &'static str,
    #[serde(serialize_with = "num")]
    pub threshold: f64,
}

/// The image size and the desired view.
#[derive(Clone, Debug, Serialize)]
pub struct CameraHead {
    #[serde(serialize_with = "num")]
    pub width: f64,
    #[serde(serialize_with = "num")]
    pub height: f64,
    /// The desired camera pose in the target frame, `[x, y, z, rx, ry, rz]`.
    #[serde(serialize_with = "list")]
    pub desired: [f64; 6],
    /// The dots in the desired image, px.
    #[serde(serialize_with = "points")]
    pub desired_image: Vec<[f64; 2]>,
}

/// Points `[[u, v], …]` of finite numbers (else an error, never a `null`).
fn points<S: serde::Serializer>(ps: &[[f64; 2]], s: S) -> Result<S::Ok, S::Error> {
    match ps.iter().flatten().find(|x| !x.is_finite()) {
        Some(x) => Err(serde::ser::Error::custom(format!("a non-finite number ({x}) where a number belongs"))),
        None => ps.serialize(s),
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The header of a run of `plan`, loaded from `script`.
pub fn header(plan: &Plan, script: &str) -> Header {
    let kind = |k: &ConstraintKind| match k {
        ConstraintKind::JointLimits { .. } => "joint_limits",
        ConstraintKind::Occlusion { .. } => "occlusion",
        ConstraintKind::Obstacle { .. } => "obstacle",
        ConstraintKind::FieldOfView { .. } => "field_of_view",
    };
    let rho = plan.constraints.iter().find_map(|c| match c.kind {
        ConstraintKind::JointLimits { rho } => Some(rho),
        _ => None,
    });
    let vision = crate::runtime::model::Model::new(plan).ok().and_then(|m| m.vision);
    let camera = plan.world.as_ref().zip(vision.as_ref()).map(|(w, v)| CameraHead {
        width: w.image[0],
        height: w.image[1],
        desired: w.desired,
        desired_image: v.pixels(&v.desired.points),
    });
    Header {
        schema: SCHEMA,
        script: script.to_string(),
        variant: plan.variant.clone(),
        robot: match plan.robot.model {
            RobotModel::Gantry { .. } => "gantry",
            RobotModel::Urdf { .. } => "urdf",
            RobotModel::Generic => "generic",
        },
        dt: plan.run.dt,
        joints: Joints {
            q_min: plan.robot.q_min.iter().map(|&x| finite(x)).collect(),
            q_max: plan.robot.q_max.iter().map(|&x| finite(x)).collect(),
            prismatic: plan.robot.prismatic.clone(),
        },
        rho,
        tasks: plan.tasks.iter().map(|t| TaskHead { name: t.name.clone(), rows: t.rows, tol: t.tol }).collect(),
        constraints: plan
            .constraints
            .iter()
            .map(|c| ConstraintHead { name: c.name.clone(), kind: kind(&c.kind), threshold: c.threshold })
            .collect(),
        objects: plan.objects.iter().map(|o| o.name.clone()).collect(),
        stack: plan.stack.iter().map(|&i| plan.tasks[i].name.clone()).collect(),
        camera,
    }
}

/// The header line, one JSON object per iteration, and the outcome line
/// `{"end": {outcome, reason, message, iterations, t}}`.
pub struct JsonlSink<W: Write> {
    out: W,
}

impl<W: Write> JsonlSink<W> {
    /// A sink that has written the header line.
    pub fn new(mut out: W, header: &Header) -> std::io::Result<Self> {
        line(&mut out, header)?;
        Ok(JsonlSink { out })
    }
}

/// One value as one JSON line, serialised whole first: a value that cannot be (a
/// non-finite number) writes nothing.
fn line<T: Serialize>(out: &mut impl Write, v: &T) -> std::io::Result<()> {
    let mut text = serde_json::to_vec(v).map_err(std::io::Error::other)?;
    text.push(b'\n');
    out.write_all(&text)
}

impl<W: Write> TraceSink for JsonlSink<W> {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        line(&mut self.out, row)
    }

    fn end(&mut self, end: &TraceEnd) -> std::io::Result<()> {
        #[derive(Serialize)]
        struct EndLine<'a> {
            end: &'a TraceEnd,
        }
        line(&mut self.out, &EndLine { end })
    }

    fn finish(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// One header (from the first row) and one line per iteration.
pub struct CsvSink<W: Write> {
    out: W,
    header: bool,
}

impl<W: Write> CsvSink<W> {
    pub fn new(out: W) -> Self {
        CsvSink { out, header: false }
    }
}

impl<W: Write> TraceSink for CsvSink<W> {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        all_finite(row)?;
        if !std::mem::replace(&mut self.header, true) {
            writeln!(self.out, "{}", csv_header(row).join(","))?;
        }
        writeln!(self.out, "{}", csv_row(row).join(","))
    }

    fn finish(&mut self) -> std::io::Result<()> {
        if !self.header {
            writeln!(self.out, "it,t")?;
        }
        self.out.flush()
    }
}

/// A finished run kept in memory ([`RunOptions::trace`](crate::runtime::RunOptions)) as
/// JSON Lines text: what `run --trace` writes.
/// Fails only on a number that is not finite (never written as `null`).
pub fn jsonl(header: &Header, run: &RunResult) -> std::io::Result<String> {
    let mut buf = vec![];
    let mut sink = JsonlSink::new(&mut buf, header)?;
    run.trace.iter().try_for_each(|r| sink.row(r))?;
    sink.end(&run.outcome.trace_end(run.iterations, run.t))?;
    sink.finish()?;
    Ok(String::from_utf8_lossy(&buf).into_owned())
}

/// Writes rows already in memory as CSV.
pub fn write_csv(rows: &[TraceRow], out: &mut dyn Write) -> std::io::Result<()> {
    let mut sink = CsvSink::new(out);
    rows.iter().try_for_each(|r| sink.row(r))?;
    sink.finish()
}

/// A CSV cell holds no `inf` or `NaN`: a row with one is an error, as in JSON.
fn all_finite(r: &TraceRow) -> std::io::Result<()> {
    let tasks = r.tasks.iter().flat_map(|t| t.e.iter().chain([&t.norm]));
    let mut all = [&r.t].into_iter().chain(&r.q).chain(&r.qd).chain(tasks).chain(r.constraints.iter().map(|c| &c.v));
    match all.find(|x| !x.is_finite()) {
        Some(x) => Err(std::io::Error::other(format!("a non-finite number ({x}) where a number belongs"))),
        None => Ok(()),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

fn csv_header(first: &TraceRow) -> Vec<String> {
    let k = first.q.len();
    let mut header: Vec<String> = vec!["it".into(), "t".into()];
    header.extend((1..=k).map(|i| format!("q{i}")));
    header.extend((1..=k).map(|i| format!("qd{i}")));
    header.push("stack".into());
    for t in &first.tasks {
        header.push(format!("{}.norm", t.name));
        header.push(format!("{}.in_stack", t.name));
        header.extend((1..=t.e.len()).map(|i| format!("{}.e{i}", t.name)));
    }
    header.extend(first.constraints.iter().map(|c| format!("{}.v", c.name)));
    header.push("events".into());
    header
}

fn csv_row(r: &TraceRow) -> Vec<String> {
    let mut f: Vec<String> = vec![r.it.to_string(), r.t.to_string()];
    f.extend(r.q.iter().map(|x| x.to_string()));
    f.extend(r.qd.iter().map(|x| x.to_string()));
    f.push(csv_field(&r.stack.join("|")));
    for t in &r.tasks {
        f.push(t.norm.to_string());
        f.push(u8::from(t.in_stack).to_string());
        f.extend(t.e.iter().map(|x| x.to_string()));
    }
    f.extend(r.constraints.iter().map(|c| c.v.to_string()));
    let ev: Vec<String> =
        r.events.iter().map(|e| format!("{} {}", e.kind.name(), e.task.as_deref().unwrap_or("-"))).collect();
    f.push(csv_field(&ev.join(";")));
    f
}
