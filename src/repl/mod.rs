//! `taskseq repl`: edit the stack while the robot moves. A thin shell over the same
//! [`Session`] as `taskseq run` — no second interpreter.
//!
//! ```text
//! line ─▶ Repl::exec ─┬─ ":cmd"       ─▶ command ─▶ Runner (act/up/down/protect/step) ─▶ view
//!                     │                  └─ :save, :trace ─▶ files ─▶ crate::output
//!                     └─ declaration  ─▶ script   ─▶ Session::plan ─▶ new Runner, journal replayed
//! ```
//!
//! The script is loaded by `Session::load_path`, as `taskseq run` loads it (one sandbox,
//! rooted at the script's folder, with the `--allow-import` folders); a typed input is
//! parsed by the session too, and a user's edit is compiled as the scenario action `:save`
//! writes for it. Nothing here parses or compiles on its own.
//!
//! Every command is a transaction: it succeeds and may be undone, or fails with a
//! [`ReplError`] and leaves the session as it was. Ctrl-C stops a command between two
//! steps ([`Repl::stop_flag`]).

pub mod command;
mod commands;
pub mod complete;
mod engine;
pub mod error;
mod files;
pub mod journal;
pub mod save;
pub mod script;
pub mod terminal;
pub mod view;

pub use engine::{Repl, Reply};
pub use error::{Kind, ReplError};
