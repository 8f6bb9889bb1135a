//! Static checking: imports, names, units, arguments, the stack — all errors at once.

pub mod alone;
mod build;
pub mod builtins;
mod conform;
mod durations;
mod eval;
mod fits;
mod limits;
mod lints;
pub mod loader;
pub mod lower;
pub mod program;
mod rules;
mod sandbox;
pub use sandbox::kind_of as file_kind;
pub mod sizes;
pub mod sweep;
pub mod typed;
pub mod value;

pub use build::{build, build_with};
pub use conform::Args;
pub use loader::{FsLoader, Limits, Loaded, Loader, Models, Refusal, Sandbox, load};
pub use program::*;
pub use sizes::{MAX_DOF, MAX_SAMPLES, MAX_STEPS};
