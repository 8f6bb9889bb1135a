//! A run in progress, stepped from Python: on the built-in simulation (`step()`), or on
//! the caller's measurements (`step(q=…, dots=…)`), the command then applied by the caller.

use crate::convert::{self, Event};
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use taskseq::compile::ActionPlan;
use taskseq::runtime::{self, Measured, Outcome};

/// A run in progress: its joints, its stack, its events, its trace.
#[pyclass(unsendable, module = "taskseq")]
pub struct Runner {
    inner: runtime::Runner,
    /// The joint velocity to apply until the next step (zero once the run has ended).
    command: Vec<f64>,
    /// The events of the last step.
    last: Vec<Event>,
}

impl Runner {
    pub fn new(inner: runtime::Runner) -> Runner {
        let k = inner.plan().robot.dof();
        Runner { inner, command: vec![0.0; k], last: vec![] }
    }

    fn task(&self, name: &str) -> PyResult<usize> {
        let tasks = &self.inner.plan().tasks;
        tasks.iter().position(|t| t.name == name).ok_or_else(|| {
            let names: Vec<&str> = tasks.iter().map(|t| t.name.as_str()).collect();
            PyValueError::new_err(format!("no subtask `{name}`; the script declares {}", names.join(", ")))
        })
    }

    fn edit(&mut self, a: ActionPlan) -> PyResult<Event> {
        self.inner.act(&a).map(|e| Event::from(&e)).map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

fn outcome_dict<'py>(py: Python<'py>, o: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("outcome", o.name())?;
    if let Outcome::Failed { reason, message, .. } = o {
        d.set_item("reason", reason.name())?;
        d.set_item("message", message)?;
    }
    Ok(d)
}

#[pymethods]
impl Runner {
    /// One control period; returns its events. Without arguments the built-in simulation
    /// integrates the command. With `q` (the measured joint positions) and, for image
    /// subtasks, `dots` (N × 2, normalised image coordinates x = X/Z, y = Y/Z, in the
    /// target's order; default: the model's projection at `q`), the ground truth is
    /// checked at that state and the command is left in `runner.qd` for the caller to apply.
    #[pyo3(signature = (q=None, dots=None))]
    fn step(&mut self, q: Option<&Bound<'_, PyAny>>, dots: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Event>> {
        let step = match q {
            Some(q) => {
                let m = Measured { q: convert::vector(q)?, dots: dots.map(convert::points).transpose()? };
                let c = self.inner.step_measured(&m).map_err(|e| PyValueError::new_err(e.to_string()))?;
                self.command = c.qd;
                c.step
            }
            None if dots.is_some() => {
                return Err(PyValueError::new_err("dots were measured without q: give the joint positions too"));
            }
            None => {
                let s = self.inner.step();
                let k = self.command.len();
                self.command =
                    if s.running() { self.inner.state().last_qd.iter().copied().collect() } else { vec![0.0; k] };
                s
            }
        };
        self.last = convert::events(&step.events);
        Ok(self.last.clone())
    }

    /// Steps the built-in simulation to the end, or `steps` iterations at most, in Rust
    /// (no Python call per iteration); returns the outcome's name, or "running".
    #[pyo3(signature = (steps=None))]
    fn run(&mut self, steps: Option<usize>) -> String {
        let mut left = steps.unwrap_or(usize::MAX);
        let mut last = None;
        while left > 0 && self.inner.outcome().is_none() {
            last = Some(self.inner.step());
            left -= 1;
        }
        if let Some(s) = last {
            let k = self.command.len();
            self.command =
                if s.running() { self.inner.state().last_qd.iter().copied().collect() } else { vec![0.0; k] };
            self.last = convert::events(&s.events);
        }
        self.inner.outcome().map_or("running", |o| o.name()).to_string()
    }

    /// Whether the run goes on.
    #[getter]
    fn running(&self) -> bool {
        self.inner.outcome().is_none()
    }

    /// None while running; then `{"outcome": …}` and, for a failure, its `reason` and `message`.
    #[getter]
    fn outcome<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.outcome().map(|o| outcome_dict(py, o)).transpose()
    }

    #[getter]
    fn it(&self) -> usize {
        self.inner.state().it
    }

    #[getter]
    fn t(&self) -> f64 {
        self.inner.state().t()
    }

    /// The joint positions (the simulation's, or the last measured).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        convert::array(py, self.inner.state().q.as_slice())
    }

    /// The command of the last step: the joint velocity to apply until the next one.
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        convert::array(py, &self.command)
    }

    /// The stack, highest priority first (a look-ahead task last).
    #[getter]
    fn stack(&self) -> Vec<String> {
        self.inner.stack().names()
    }

    /// The subtasks removed by a constraint and not yet pushed back, oldest first.
    #[getter]
    fn removed(&self) -> Vec<String> {
        let plan = self.inner.plan();
        self.inner.stack().out().iter().map(|o| plan.tasks[o.task].name.clone()).collect()
    }

    /// Every event so far.
    #[getter]
    fn events(&self) -> Vec<Event> {
        convert::events(self.inner.events())
    }

    /// The events of the last step.
    #[getter]
    fn last_events(&self) -> Vec<Event> {
        self.last.clone()
    }

    /// Each subtask's error e = s − s* at the current state: `{name: array}`.
    #[getter]
    fn errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let snap = self.inner.snapshot().map_err(|f| PyRuntimeError::new_err(f.message))?;
        let d = PyDict::new(py);
        for (t, e) in self.inner.plan().tasks.iter().zip(&snap.tasks) {
            d.set_item(&t.name, convert::array(py, e.e.as_slice()))?;
        }
        Ok(d)
    }

    /// ‖e‖ of every subtask, in `plan.tasks` order.
    #[getter]
    fn error_norms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let snap = self.inner.snapshot().map_err(|f| PyRuntimeError::new_err(f.message))?;
        Ok(convert::array(py, &snap.tasks.iter().map(|e| e.e.norm()).collect::<Vec<f64>>()))
    }

    /// The cost V of every constraint, in `plan.constraints` order.
    #[getter]
    fn costs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let snap = self.inner.snapshot().map_err(|f| PyRuntimeError::new_err(f.message))?;
        Ok(convert::array(py, &snap.constraints.iter().map(|c| c.v).collect::<Vec<f64>>()))
    }

    /// Pushes a subtask on the stack at the lowest priority (the scenario's and the REPL's `push`).
    fn push(&mut self, task: &str) -> PyResult<Event> {
        let i = self.task(task)?;
        self.edit(ActionPlan::Push(i))
    }

    /// Takes a subtask out of the stack; layer 3 never pushes it back.
    fn remove(&mut self, task: &str) -> PyResult<Event> {
        let i = self.task(task)?;
        self.edit(ActionPlan::Remove(i))
    }

    /// Exchanges the priorities of two subtasks.
    fn swap(&mut self, a: &str, b: &str) -> PyResult<Event> {
        let (i, j) = (self.task(a)?, self.task(b)?);
        self.edit(ActionPlan::Swap(i, j))
    }

    /// Raises a subtask one level.
    fn up(&mut self, task: &str) -> PyResult<Event> {
        let i = self.task(task)?;
        self.inner.up(i).map(|e| Event::from(&e)).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Lowers a subtask one level.
    fn down(&mut self, task: &str) -> PyResult<Event> {
        let i = self.task(task)?;
        self.inner.down(i).map(|e| Event::from(&e)).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Protects a subtask from layer 2's removals (or lifts the protection).
    #[pyo3(signature = (task, on=true))]
    fn protect(&mut self, task: &str, on: bool) -> PyResult<()> {
        let i = self.task(task)?;
        self.inner.protect(i, on).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// One flat record per iteration, ready for `pandas.DataFrame(runner.trace())`: `it`,
    /// `t`, `q1…`, `qd1…`, `stack`, `e.NAME` (‖e‖), `in.NAME`, `c.NAME` (the cost), `events`.
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner.trace().iter().map(|row| record(py, row)).collect()
    }

    fn __repr__(&self) -> String {
        let state = match self.inner.outcome() {
            Some(o) => o.name().to_string(),
            None => "running".to_string(),
        };
        format!("<taskseq.Runner it {} ({state}), stack [{}]>", self.it(), self.stack().join(", "))
    }
}

fn record<'py>(py: Python<'py>, row: &runtime::TraceRow) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("it", row.it)?;
    d.set_item("t", row.t)?;
    for (j, v) in row.q.iter().enumerate() {
        d.set_item(format!("q{}", j + 1), v)?;
    }
    for (j, v) in row.qd.iter().enumerate() {
        d.set_item(format!("qd{}", j + 1), v)?;
    }
    d.set_item("stack", row.stack.join(" "))?;
    for t in &row.tasks {
        d.set_item(format!("e.{}", t.name), t.norm)?;
        d.set_item(format!("in.{}", t.name), t.in_stack)?;
    }
    for c in &row.constraints {
        d.set_item(format!("c.{}", c.name), c.v)?;
    }
    let events: Vec<String> = row
        .events
        .iter()
        .map(|e| match &e.task {
            Some(t) => format!("{} {t}", e.kind.name()),
            None => e.kind.name().to_string(),
        })
        .collect();
    d.set_item("events", events.join("; "))?;
    Ok(d)
}
