//! A run in progress, stepped from Python: on the built-in simulation (`step()`), or on
//! the caller's measurements (`step(q=…, dots=…)`), the command then applied by the caller.

use crate::convert::{self, Event};
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};
use taskseq::compile::ActionPlan;
use taskseq::runtime::{self, Measured, Outcome};

/// A run in progress: its joints, its stack, its events, its trace. It may be used from any
/// thread, one call at a time; `run()` lets other threads and Ctrl-C in between its chunks.
#[pyclass(frozen, module = "taskseq")]
pub struct Runner {
    live: Mutex<Live>,
}

struct Live {
    inner: runtime::Runner,
    /// The joint velocity to apply until the next step (zero once the run has ended).
    command: Vec<f64>,
    /// The events of the last step.
    last: Vec<Event>,
    /// Whether the runner keeps its trace rows (`plan.runner(trace=True)`).
    traced: bool,
}

/// Iterations `run()` steps without the GIL between two looks at Ctrl-C.
const CHUNK: usize = 1000;

impl Runner {
    pub fn new(inner: runtime::Runner, traced: bool) -> Runner {
        let k = inner.plan().robot.dof();
        Runner { live: Mutex::new(Live { inner, command: vec![0.0; k], last: vec![], traced }) }
    }

    fn live(&self) -> PyResult<MutexGuard<'_, Live>> {
        self.live
            .lock()
            .map_err(|_| PyRuntimeError::new_err("a call on this runner failed half-way; make a new runner"))
    }
}

impl Live {
    fn task(&self, name: &str) -> PyResult<usize> {
        let tasks = &self.inner.plan().tasks;
        tasks.iter().position(|t| t.name == name).ok_or_else(|| {
            let names: Vec<&str> = tasks.iter().map(|t| t.name.as_str()).collect();
            PyValueError::new_err(format!("no subtask `{name}`; the script declares {}", names.join(", ")))
        })
    }

    /// An edit applies to a run that goes on; after its end it would change nothing the
    /// events, the trace or the outcome say.
    fn running(&self) -> PyResult<()> {
        match self.inner.outcome() {
            None => Ok(()),
            Some(o) => Err(PyRuntimeError::new_err(format!(
                "the run has ended ({} at it {}): an edit applies to a running one; make a new runner",
                o.name(),
                self.inner.state().it
            ))),
        }
    }

    fn edit(&mut self, a: ActionPlan) -> PyResult<Event> {
        self.running()?;
        self.inner.act(&a).map(|e| Event::from(&e)).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn stepped(&mut self, s: &runtime::Step) {
        let k = self.command.len();
        self.command = if s.running() { self.inner.state().last_qd.iter().copied().collect() } else { vec![0.0; k] };
        self.last = convert::events(&s.events);
    }

    fn snapshot(&self) -> PyResult<taskseq::runtime::snapshot::Snapshot> {
        self.inner.snapshot().map_err(|f| PyRuntimeError::new_err(f.message))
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
    fn step(&self, q: Option<&Bound<'_, PyAny>>, dots: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Event>> {
        let measured = match (q, dots) {
            (Some(q), d) => {
                Some(Measured { q: convert::vector("q", q)?, dots: d.map(|d| convert::points("dots", d)).transpose()? })
            }
            (None, Some(_)) => {
                return Err(PyValueError::new_err("dots were measured without q: give the joint positions too"));
            }
            (None, None) => None,
        };
        let mut l = self.live()?;
        let step = match measured {
            Some(m) => {
                let c = l.inner.step_measured(&m).map_err(|e| PyValueError::new_err(e.to_string()))?;
                l.command = c.qd;
                l.last = convert::events(&c.step.events);
                return Ok(l.last.clone());
            }
            None => l.inner.step(),
        };
        l.stepped(&step);
        Ok(l.last.clone())
    }

    /// Steps the built-in simulation to the end, or `steps` iterations at most, in Rust
    /// (no Python call per iteration, other threads run meanwhile, Ctrl-C stops it between
    /// two iterations as KeyboardInterrupt); returns the outcome's name, or "running".
    #[pyo3(signature = (steps=None))]
    fn run(&self, py: Python<'_>, steps: Option<usize>) -> PyResult<String> {
        let mut left = steps.unwrap_or(usize::MAX);
        loop {
            let chunk = left.min(CHUNK);
            let ended = py.detach(|| -> PyResult<bool> {
                let mut l = self.live()?;
                let mut last = None;
                for _ in 0..chunk {
                    if l.inner.outcome().is_some() {
                        break;
                    }
                    last = Some(l.inner.step());
                }
                if let Some(s) = last {
                    l.stepped(&s);
                }
                Ok(l.inner.outcome().is_some())
            })?;
            left -= chunk;
            if ended || left == 0 {
                break;
            }
            py.check_signals()?;
        }
        let l = self.live()?;
        Ok(l.inner.outcome().map_or("running", |o| o.name()).to_string())
    }

    /// Whether the run goes on.
    #[getter]
    fn running(&self) -> PyResult<bool> {
        Ok(self.live()?.inner.outcome().is_none())
    }

    /// None while running; then `{"outcome": …}` and, for a failure, its `reason` and `message`.
    #[getter]
    fn outcome<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.live()?.inner.outcome().map(|o| outcome_dict(py, o)).transpose()
    }

    #[getter]
    fn it(&self) -> PyResult<usize> {
        Ok(self.live()?.inner.state().it)
    }

    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.live()?.inner.state().t())
    }

    /// The joint positions (the simulation's, or the last measured).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::array(py, self.live()?.inner.state().q.as_slice()))
    }

    /// The command of the last step: the joint velocity to apply until the next one.
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(convert::array(py, &self.live()?.command))
    }

    /// The stack, highest priority first (a look-ahead task last).
    #[getter]
    fn stack(&self) -> PyResult<Vec<String>> {
        Ok(self.live()?.inner.stack().names())
    }

    /// The subtasks removed by a constraint and not yet pushed back, oldest first.
    #[getter]
    fn removed(&self) -> PyResult<Vec<String>> {
        let l = self.live()?;
        let plan = l.inner.plan();
        Ok(l.inner.stack().out().iter().map(|o| plan.tasks[o.task].name.clone()).collect())
    }

    /// Every event so far.
    #[getter]
    fn events(&self) -> PyResult<Vec<Event>> {
        Ok(convert::events(self.live()?.inner.events()))
    }

    /// The events of the last step.
    #[getter]
    fn last_events(&self) -> PyResult<Vec<Event>> {
        Ok(self.live()?.last.clone())
    }

    /// Each subtask's error e = s − s* at the current state: `{name: array}`.
    #[getter]
    fn errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = self.live()?;
        let snap = l.snapshot()?;
        let d = PyDict::new(py);
        for (t, e) in l.inner.plan().tasks.iter().zip(&snap.tasks) {
            d.set_item(&t.name, convert::array(py, e.e.as_slice()))?;
        }
        Ok(d)
    }

    /// ‖e‖ of every subtask, in `plan.tasks` order.
    #[getter]
    fn error_norms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let snap = self.live()?.snapshot()?;
        Ok(convert::array(py, &snap.tasks.iter().map(|e| e.e.norm()).collect::<Vec<f64>>()))
    }

    /// The cost V of every constraint, in `plan.constraints` order.
    #[getter]
    fn costs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let snap = self.live()?.snapshot()?;
        Ok(convert::array(py, &snap.constraints.iter().map(|c| c.v).collect::<Vec<f64>>()))
    }

    /// Pushes a subtask on the stack at the lowest priority (the scenario's and the REPL's `push`).
    fn push(&self, task: &str) -> PyResult<Event> {
        let mut l = self.live()?;
        let i = l.task(task)?;
        l.edit(ActionPlan::Push(i))
    }

    /// Takes a subtask out of the stack; layer 3 never pushes it back.
    fn remove(&self, task: &str) -> PyResult<Event> {
        let mut l = self.live()?;
        let i = l.task(task)?;
        l.edit(ActionPlan::Remove(i))
    }

    /// Exchanges the priorities of two subtasks.
    fn swap(&self, a: &str, b: &str) -> PyResult<Event> {
        let mut l = self.live()?;
        let (i, j) = (l.task(a)?, l.task(b)?);
        l.edit(ActionPlan::Swap(i, j))
    }

    /// Raises a subtask one level.
    fn up(&self, task: &str) -> PyResult<Event> {
        let mut l = self.live()?;
        let i = l.task(task)?;
        l.running()?;
        l.inner.up(i).map(|e| Event::from(&e)).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Lowers a subtask one level.
    fn down(&self, task: &str) -> PyResult<Event> {
        let mut l = self.live()?;
        let i = l.task(task)?;
        l.running()?;
        l.inner.down(i).map(|e| Event::from(&e)).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Protects a subtask from layer 2's removals (or lifts the protection).
    #[pyo3(signature = (task, on=true))]
    fn protect(&self, task: &str, on: bool) -> PyResult<()> {
        let mut l = self.live()?;
        let i = l.task(task)?;
        l.running()?;
        l.inner.protect(i, on).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// One flat record per iteration, ready for `pandas.DataFrame(runner.trace())`: `it`,
    /// `t`, `q1…`, `qd1…`, `stack`, `e.NAME` (‖e‖), `in.NAME`, `c.NAME` (the cost), `events`.
    /// Only a runner made with `plan.runner(trace=True)` keeps them.
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let l = self.live()?;
        if !l.traced {
            return Err(PyRuntimeError::new_err(
                "this runner keeps no trace: make it with plan.runner(trace=True) (one row per iteration, kept in memory)",
            ));
        }
        l.inner.trace().iter().map(|row| record(py, row)).collect()
    }

    fn __repr__(&self) -> PyResult<String> {
        let l = self.live()?;
        let state = l.inner.outcome().map_or("running", |o| o.name());
        Ok(format!(
            "<taskseq.Runner it {} ({state}), stack [{}]>",
            l.inner.state().it,
            l.inner.stack().names().join(", ")
        ))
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
