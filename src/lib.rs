//! taskseq: a task-scripting language for stack-of-tasks robot control.
//!
//! ```text
//!  source ──parse──▶ AST ──check──▶ Program ──compile──▶ Plan ──run──▶ Outcome + trace
//!  (syntax)          (syntax::ast)  (check)              (compile)     (runtime ◀── sim)
//! ```
//!
//! The CLI, the tests and the REPL ([`repl`]) all drive the same [`session::Session`].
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
pub mod runtime;
pub mod session;
pub mod sim;
pub mod source;
pub mod stdlib;
pub mod sweep;
pub mod syntax;
pub mod vocab;
