//! `taskseq.load` and the plan it gives: the script checked and compiled, every override
//! applied in one place (`Session::plan_for`, as `taskseq run` does).

use crate::convert::{self, Diagnostic};
use crate::runner::Runner;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};
use std::sync::Arc;
use taskseq::compile::{QpMode, Resolution, RobotModel};
use taskseq::runtime::RunOptions;
use taskseq::session::{Request, Session};
use taskseq::vocab::Word;

/// A script checked and compiled: ready to make runners.
#[pyclass(frozen, module = "taskseq")]
pub struct Plan {
    pub plan: Arc<taskseq::compile::Plan>,
    warnings: Vec<Diagnostic>,
}

/// `sets={"name": value}` as the command line's `--set name=value`: a value is the
/// script's own text (`"2 cm"`) or a finite number (int, float, a NumPy scalar).
fn sets(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, String)>> {
    let Some(d) = d else { return Ok(vec![]) };
    d.iter()
        .map(|(k, v)| {
            let name: String =
                k.extract().map_err(|_| PyTypeError::new_err(format!("sets: the name {k} is not a string")))?;
            let text = if v.is_instance_of::<PyString>() {
                v.extract::<String>()?
            } else {
                let boolean = v.is_instance_of::<PyBool>() || v.get_type().name()?.to_string().contains("bool");
                let Some(x) = v.extract::<f64>().ok().filter(|_| !boolean) else {
                    let m =
                        format!("sets[{name:?}] = {}: a value is the script's text (\"2 cm\") or a number", v.repr()?);
                    return Err(PyTypeError::new_err(m));
                };
                if !x.is_finite() {
                    return Err(PyValueError::new_err(format!("sets[{name:?}] = {x}: a value must be finite")));
                }
                v.str()?.to_string()
            };
            Ok((name, text))
        })
        .collect()
}

/// A word of one of the language's vocabularies (`qp_check="enforce"`).
fn choice<T: Word>(what: &str, v: Option<&str>) -> PyResult<Option<T>> {
    let bad = |w: &str| PyValueError::new_err(format!("{what} {w:?}: one of {}", T::VARIANTS.join(", ")));
    v.map(|w| w.parse::<T>().map_err(|_| bad(w))).transpose()
}

#[allow(clippy::too_many_arguments)]
fn planned(
    py: Python<'_>,
    mut s: Session,
    sets_: Option<&Bound<'_, PyDict>>,
    variant: Option<String>,
    steps: Option<usize>,
    qp_check: Option<&str>,
    resolution: Option<&str>,
) -> PyResult<Plan> {
    let req = Request {
        steps,
        qp_check: choice::<QpMode>("qp_check", qp_check)?,
        resolution: choice::<Resolution>("resolution", resolution)?,
        ..Request::new(variant.as_deref(), &sets(sets_)?)
    };
    match s.plan_for(&req) {
        Ok(p) => Ok(Plan { warnings: convert::diagnostics(&s.map, &p.warnings), plan: p.value }),
        Err(d) => Err(convert::refused(py, &s.map, &d)),
    }
}

/// Loads, checks and compiles a script file: a plan, or `TaskseqError` with every
/// diagnostic. Imports are read inside the script's folder tree and `allow_import`.
#[pyfunction]
#[pyo3(signature = (path, sets=None, variant=None, allow_import=None, steps=None, qp_check=None, resolution=None))]
#[allow(clippy::too_many_arguments)]
pub fn load(
    py: Python<'_>,
    path: std::path::PathBuf,
    sets: Option<&Bound<'_, PyDict>>,
    variant: Option<String>,
    allow_import: Option<Vec<std::path::PathBuf>>,
    steps: Option<usize>,
    qp_check: Option<&str>,
    resolution: Option<&str>,
) -> PyResult<Plan> {
    let mut s = Session::new();
    for dir in allow_import.unwrap_or_default() {
        s.allow_import(dir);
    }
    let text = path.to_string_lossy().into_owned();
    s.load_path(&text).map_err(|e| PyOSError::new_err(format!("{text}: {e}")))?;
    planned(py, s, sets, variant, steps, qp_check, resolution)
}

/// [`load`] of a script's text. `name` is how diagnostics call it, and where it would be
/// as a file: its imports are read as that file's would be (relative to its folder — the
/// working directory for a bare name — and inside that folder's tree).
#[pyfunction]
#[pyo3(signature = (text, name="<python>", sets=None, variant=None, steps=None, qp_check=None, resolution=None))]
#[allow(clippy::too_many_arguments)]
pub fn loads(
    py: Python<'_>,
    text: &str,
    name: &str,
    sets: Option<&Bound<'_, PyDict>>,
    variant: Option<String>,
    steps: Option<usize>,
    qp_check: Option<&str>,
    resolution: Option<&str>,
) -> PyResult<Plan> {
    let mut s = Session::new();
    s.load_text(name, text);
    planned(py, s, sets, variant, steps, qp_check, resolution)
}

#[pymethods]
impl Plan {
    /// A runner at the script's start (or `start`, joint positions). `trace=True` keeps
    /// every iteration's row in memory for `runner.trace()` (about 1 KB a row: off by
    /// default, for a control loop that runs for hours).
    #[pyo3(signature = (start=None, trace=false))]
    fn runner(&self, start: Option<&Bound<'_, PyAny>>, trace: bool) -> PyResult<Runner> {
        let start = start.map(|s| convert::vector("start", s)).transpose()?;
        let opts = RunOptions { trace, start, ..RunOptions::default() };
        taskseq::runtime::Runner::new(self.plan.clone(), &opts)
            .map(|r| Runner::new(r, trace))
            .map_err(|f| PyValueError::new_err(f.message))
    }

    /// The declared subtasks, in declaration order (the order of `runner.error_norms`).
    #[getter]
    fn tasks(&self) -> Vec<String> {
        self.plan.tasks.iter().map(|t| t.name.clone()).collect()
    }

    /// The declared constraints, in declaration order (the order of `runner.costs`).
    #[getter]
    fn constraints(&self) -> Vec<String> {
        self.plan.constraints.iter().map(|c| c.name.clone()).collect()
    }

    /// The initial stack, highest priority first.
    #[getter]
    fn stack(&self) -> Vec<String> {
        self.plan.stack.iter().map(|&i| self.plan.tasks[i].name.clone()).collect()
    }

    #[getter]
    fn dof(&self) -> usize {
        self.plan.robot.dof()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.plan.run.dt
    }

    #[getter]
    fn max_steps(&self) -> usize {
        self.plan.run.max_steps
    }

    #[getter]
    fn variant(&self) -> Option<String> {
        self.plan.variant.clone()
    }

    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        convert::array(py, &self.plan.start)
    }

    /// Joint limits (rad, or m for a prismatic joint) and velocity limits (inf: none).
    #[getter]
    fn q_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        convert::array(py, &self.plan.robot.q_min)
    }

    #[getter]
    fn q_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        convert::array(py, &self.plan.robot.q_max)
    }

    #[getter]
    fn v_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        convert::array(py, &self.plan.robot.v_max)
    }

    /// The joints of a URDF robot, base to tip (None for the gantry and a generic robot).
    #[getter]
    fn joints(&self) -> Option<Vec<String>> {
        match &self.plan.robot.model {
            RobotModel::Urdf { chain, .. } => Some(chain.joints.iter().map(|j| j.name.clone()).collect()),
            _ => None,
        }
    }

    /// The target's dots in the base frame (N × 3, metres), or None without a camera.
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let Some(w) = &self.plan.world else { return Ok(None) };
        let rows: Vec<Vec<f64>> = w.target.iter().map(|p| p.to_vec()).collect();
        convert::matrix(py, &rows).map(Some)
    }

    /// Where a URDF robot carries its camera: `{"link": name, "offset": 4×4}` (the camera
    /// frame in the link's: z the optical axis, x to the image's right, y down), or None.
    #[getter]
    fn camera<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let RobotModel::Urdf { chain, camera: Some(m) } = &self.plan.robot.model else { return Ok(None) };
        let l_m_c =
            taskseq::sim::gantry::isometry_xyz([m.pose[0], m.pose[1], m.pose[2]], [m.pose[3], m.pose[4], m.pose[5]]);
        let h = l_m_c.to_homogeneous();
        let rows: Vec<Vec<f64>> = (0..4).map(|r| (0..4).map(|c| h[(r, c)]).collect()).collect();
        let d = PyDict::new(py);
        d.set_item("link", &chain.links[m.link].name)?;
        d.set_item("offset", convert::matrix(py, &rows)?)?;
        Ok(Some(d))
    }

    /// The warnings of the check (a plan with errors is never made).
    #[getter]
    fn warnings(&self) -> Vec<Diagnostic> {
        self.warnings.clone()
    }

    fn __repr__(&self) -> String {
        format!("<taskseq.Plan: {} joints, stack [{}], dt {} s>", self.dof(), self.stack().join(", "), self.dt())
    }
}
