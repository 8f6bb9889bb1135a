//! `taskseq repl`: edit the stack while the robot moves. A thin shell over the same
//! [`Session`] as `taskseq run` — no second interpreter.
//!
//! ```text
//! line ─▶ Repl::exec ─┬─ ":cmd"       ─▶ command ─▶ Runner (act/up/down/protect/step) ─▶ view
//!                     └─ declaration  ─▶ script   ─▶ Session::plan ─▶ new Runner, journal replayed
//! ```
//!
//! Every command is a transaction: it succeeds and may be undone, or fails with a
//! [`ReplError`] and leaves the session as it was.

pub mod command;
mod commands;
pub mod complete;
mod engine;
pub mod error;
pub mod journal;
pub mod save;
pub mod script;
pub mod terminal;
pub mod view;

pub use engine::{Repl, Reply};
pub use error::{Kind, ReplError};
