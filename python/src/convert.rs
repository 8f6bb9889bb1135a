//! The crate's values as Python objects: diagnostics, events, NumPy arrays.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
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
    PyArray2::from_vec2(py, rows).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A vector from a NumPy array of floats (read in place) or any sequence of numbers.
pub fn vector(v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    match v.cast::<PyArray1<f64>>() {
        Ok(a) => Ok(a.readonly().as_slice()?.to_vec()),
        Err(_) => v.extract(),
    }
}

/// N × 2 points from a NumPy array of floats or any sequence of pairs.
pub fn points(v: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    if let Ok(a) = v.cast::<PyArray2<f64>>() {
        let a = a.readonly();
        let a = a.as_array();
        if a.ncols() != 2 {
            let m = format!("dots of shape ({}, {}): one (x, y) row per dot", a.nrows(), a.ncols());
            return Err(pyo3::exceptions::PyValueError::new_err(m));
        }
        return Ok(a.rows().into_iter().map(|r| [r[0], r[1]]).collect());
    }
    v.extract()
}
