//! The `taskseq` binary: parses the command line and hands over to [`taskseq::cli`].
#![forbid(unsafe_code)]

use clap::Parser;

fn main() -> std::process::ExitCode {
    taskseq::cli::main_with(taskseq::cli::Cli::parse())
}
