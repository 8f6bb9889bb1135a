//! Syntax: the AST, the pest parser (the only user of pest) and the canonical formatter.

pub mod ast;
mod parser;
pub mod pretty;

pub use parser::{MAX_DEPTH, MAX_LEN, parse_expr, parse_file, parse_sweep_field};
