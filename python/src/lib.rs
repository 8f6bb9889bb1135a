//! taskseq from Python: load a script into a plan (or an exception carrying its
//! diagnostics), make a runner, step it — on the built-in simulation or on the caller's
//! measurements — and edit its stack through the same `Stack` as the REPL.

use pyo3::prelude::*;

mod convert;
mod plan;
mod runner;

pyo3::create_exception!(
    taskseq,
    TaskseqError,
    pyo3::exceptions::PyException,
    "A script that does not check or compile: `diagnostics` holds every diagnostic, and str() renders them as the command line does."
);

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TaskseqError", m.py().get_type::<TaskseqError>())?;
    m.add_class::<convert::Diagnostic>()?;
    m.add_class::<convert::Event>()?;
    m.add_class::<plan::Plan>()?;
    m.add_class::<runner::Runner>()?;
    m.add_function(wrap_pyfunction!(plan::load, m)?)?;
    m.add_function(wrap_pyfunction!(plan::loads, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
