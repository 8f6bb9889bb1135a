//! taskseq: a task-scripting language for stack-of-tasks robot control.
//!
//! ```text
//!  source ──parse──▶ AST ──check──▶ Program ──compile──▶ Plan ──run──▶ Outcome + trace
//!  (syntax)          (syntax::ast)  (check)              (compile)     (runtime ◀── sim)
//! ```
//!
//! One `pub fn` per stage, each returning `Result<_, Diagnostics>` (a stage that can warn
//! gives its value with its warnings, [`diag::Checked`]): [`parse`], [`load`], [`check`],
//! [`compile`], [`run`]. The CLI, the tests and the REPL ([`repl`]) drive them through the
//! same [`session::Session`], which keeps the sources and applies a command's overrides.
#![forbid(unsafe_code)]
// Nested `if`s read better than long let-chains in the checker.
#![allow(clippy::collapsible_if)]

pub mod check;
pub mod cli;
pub mod compile;
pub mod diag;
pub mod math;
pub mod output;
pub mod plot;
pub mod qp;
pub mod repl;
pub mod report;
pub mod robot;
pub mod runtime;
pub mod session;
pub mod sim;
pub mod source;
pub mod stdlib;
pub mod sweep;
pub mod syntax;
pub mod vocab;

use diag::{Checked, Diagnostics};
use std::sync::Arc;

/// Stage 1: one file's text → its syntax tree.
pub fn parse(source: source::SourceId, text: &str) -> Result<syntax::ast::File, Diagnostics> {
    syntax::parse_file(source, text).map_err(|d| Diagnostics(vec![d]))
}

/// Stage 2: the root file and what it imports, read beneath the sandbox and parsed
/// (imports first, the root last).
pub fn load(
    map: &mut source::SourceMap,
    loader: &dyn check::Loader,
    sandbox: &check::Sandbox,
    root: source::SourceId,
) -> Result<Checked<check::Loaded>, Diagnostics> {
    let (loaded, diags) = check::load(map, loader, sandbox, root);
    if diags.has_errors() { Err(diags) } else { Ok(Checked::new(loaded, diags)) }
}

/// Stage 3: the loaded files → the checked program of the base script or of a variant.
pub fn check(loaded: &check::Loaded, variant: Option<&str>) -> Result<Checked<check::Program>, Diagnostics> {
    check::build(loaded, variant, &[])
}

/// Stage 4: the checked program → the runtime's plan (names as indices, built-ins lowered).
pub fn compile(program: &check::Program) -> Result<compile::Plan, Diagnostics> {
    compile::compile(program)
}

/// Stage 5: the plan, run to its end against the simulation. A run that fails is an
/// outcome (`failed[R0101]` and the declaration at fault), not an error of a stage.
pub fn run(plan: Arc<compile::Plan>, opts: &runtime::RunOptions) -> runtime::RunResult {
    runtime::run_with(plan, opts, None)
}

#[cfg(test)]
mod tests {
    /// The stages composed by hand, as `lib.rs` shows them, give what a session gives.
    #[test]
    fn the_pipeline_runs_a_script_stage_by_stage() {
        let text =
            "robot generic { dof: 2, start: [0, 0] }\ntask a = joint(j: 1, target: 0.3) gain 2 tol 1e-4\nstack [a]\n";
        let mut map = crate::source::SourceMap::new();
        let root = map.add("pipeline.task", text);
        assert!(super::parse(root, text).is_ok());
        let sandbox = crate::check::Sandbox::new(crate::check::Limits::default());
        let files = super::load(&mut map, &crate::check::FsLoader, &sandbox, root).expect("loads").value;
        let program = super::check(&files, None).expect("checks");
        assert!(program.warnings.0.is_empty(), "{:?}", program.warnings.0);
        let plan = super::compile(&program.value).expect("compiles");
        let result = super::run(std::sync::Arc::new(plan), &Default::default());
        assert_eq!(result.outcome, crate::runtime::Outcome::Converged);
        // A bad script stops at the stage that finds it, with a coded diagnostic.
        let bad = "robot generic { dof: 2 }\ntask a = joint(j: 3, target: 0)\nstack [a]\n";
        let id = map.add("bad.task", bad);
        let files = crate::check::Loaded { files: vec![super::parse(id, bad).expect("parses")], ..Default::default() };
        let d = super::check(&files, None).expect_err("joint 3 of 2");
        assert_eq!(d.0[0].code, crate::diag::Code::OutOfRange);
    }
}
