//! The crate's values as Python objects: diagnostics, events, NumPy arrays.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::type_object::PyTypeInfo;
use pyo3::types::PyDict;
use taskseq::diag::{self, Diagnostics, RenderOptions};
use taskseq::source::SourceMap;

/// One diagnostic of a script: its stable code, where it points, and the fix when one is known.
#[pyclass(frozen, get_all, module = "taskseq")]
#[derive(Clone)]
pub struct Diagnostic {
    pub code: String,
    pub name: String,
    /// "error" or "warning".
    pub severity: String,
    pub message: String,
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub help: Option<String>,
}

#[pymethods]
impl Diagnostic {
    /// Pickling (an error raised in a worker process reaches its caller whole).
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn py_new(
        code: String,
        name: String,
        severity: String,
        message: String,
        file: String,
        line: usize,
        column: usize,
        help: Option<String>,
    ) -> Diagnostic {
        Diagnostic { code, name, severity, message, file, line, column, help }
    }

    #[allow(clippy::type_complexity)]
    fn __getnewargs__(&self) -> (String, String, String, String, String, usize, usize, Option<String>) {
        let s = self.clone();
        (s.code, s.name, s.severity, s.message, s.file, s.line, s.column, s.help)
    }

    fn __repr__(&self) -> String {
        format!("<{} {} at {}:{}:{}: {}>", self.severity, self.code, self.file, self.line, self.column, self.message)
    }
}

pub fn diagnostics(map: &SourceMap, d: &Diagnostics) -> Vec<Diagnostic> {
    d.0.iter()
        .map(|d| {
            let j = diag::to_json(map, d);
            Diagnostic {
                code: j.code.to_string(),
                name: j.name.to_string(),
                severity: if d.is_error() { "error" } else { "warning" }.to_string(),
                message: j.message,
                file: j.file,
                line: j.line,
                column: j.column,
                help: j.help,
            }
        })
        .collect()
}

/// `TaskseqError` with the rendered text as its message and the diagnostics as data.
pub fn refused(py: Python<'_>, map: &SourceMap, d: &Diagnostics) -> PyErr {
    let text = diag::render_all(map, d, RenderOptions::default());
    let err = crate::TaskseqError::new_err(text.trim_end().to_string());
    let list = diagnostics(map, d);
    if let Err(e) = err.value(py).setattr("diagnostics", list) {
        return e;
    }
    err
}

/// What happened in one iteration and why.
#[pyclass(frozen, eq, get_all, module = "taskseq")]
#[derive(Clone, PartialEq)]
pub struct Event {
    pub it: usize,
    pub t: f64,
    /// "push", "remove", "pushback", "lookahead_start", …: the words of `expect event(…)`.
    pub kind: String,
    pub task: Option<String>,
    /// The constraint behind it, if any.
    pub by: Option<String>,
    pub why: String,
    pub predicted: Option<f64>,
    pub threshold: Option<f64>,
}

#[pymethods]
impl Event {
    fn __repr__(&self) -> String {
        let task = self.task.as_deref().map(|t| format!(" {t}")).unwrap_or_default();
        format!("<it {} t {:.2} s: {}{task}: {}>", self.it, self.t, self.kind, self.why)
    }

    /// The event as a plain dict (a DataFrame row).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("it", self.it)?;
        d.set_item("t", self.t)?;
        d.set_item("kind", &self.kind)?;
        d.set_item("task", &self.task)?;
        d.set_item("by", &self.by)?;
        d.set_item("why", &self.why)?;
        d.set_item("predicted", self.predicted)?;
        d.set_item("threshold", self.threshold)?;
        Ok(d)
    }
}

impl From<&taskseq::runtime::Event> for Event {
    fn from(e: &taskseq::runtime::Event) -> Event {
        Event {
            it: e.it,
            t: e.t,
            kind: e.kind.name().to_string(),
            task: e.task.clone(),
            by: e.by.clone(),
            why: e.why.clone(),
            predicted: e.predicted,
            threshold: e.threshold,
        }
    }
}

pub fn events(e: &[taskseq::runtime::Event]) -> Vec<Event> {
    e.iter().map(Event::from).collect()
}

/// A NumPy array of `v`.
pub fn array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A NumPy array of `rows` (all of one length).
pub fn matrix<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray2::from_vec2(py, rows).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `v` as a float64 NumPy array (read in place when it already is one): a refusal names
/// the argument `what`.
fn floats<'py>(what: &str, v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyUntypedArray>> {
    let np = v.py().import("numpy")?;
    if v.hasattr("mask")? && np.getattr("ma")?.call_method1("is_masked", (v,))?.extract::<bool>()? {
        return Err(PyValueError::new_err(format!("{what}: a masked array with masked values; give every value")));
    }
    let a = np.call_method1("asarray", (v,)).map_err(|e| PyTypeError::new_err(format!("{what}: {e}")))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let m = format!("{what}: numbers expected, found an array of dtype {}", a.getattr("dtype")?.str()?);
        return Err(PyTypeError::new_err(m));
    }
    let a = np.call_method1("ascontiguousarray", (a, "float64"))?;
    Ok(a.cast_into::<PyUntypedArray>()?)
}

fn shape(a: &Bound<'_, PyUntypedArray>) -> String {
    let s: Vec<String> = a.shape().iter().map(usize::to_string).collect();
    if s.len() == 1 { format!("({},)", s[0]) } else { format!("({})", s.join(", ")) }
}

/// A vector from a 1-D array or sequence of numbers (`what` names it in a refusal).
pub fn vector(what: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    // A plain float64 ndarray (exactly: not a masked array) is read in place; anything
    // else goes through the checks.
    let plain = v.get_type().is(PyUntypedArray::type_object(v.py()));
    if let Some(a) = v.cast::<PyArray1<f64>>().ok().filter(|_| plain) {
        return Ok(a.readonly().as_array().to_vec());
    }
    let a = floats(what, v)?;
    match a.cast::<PyArray1<f64>>() {
        Ok(a) => Ok(a.readonly().as_array().to_vec()),
        Err(_) => Err(PyValueError::new_err(format!("{what}: a 1-D array expected, found shape {}", shape(&a)))),
    }
}

/// N × 2 points from an array or sequence of (x, y) pairs (`what` names it in a refusal).
pub fn points(what: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    let a = floats(what, v)?;
    let bad = || PyValueError::new_err(format!("{what}: one (x, y) row per dot expected, found shape {}", shape(&a)));
    let a2 = a.cast::<PyArray2<f64>>().map_err(|_| bad())?;
    let r = a2.readonly();
    let m = r.as_array();
    if m.ncols() != 2 {
        return Err(bad());
    }
    Ok(m.rows().into_iter().map(|r| [r[0], r[1]]).collect())
}
