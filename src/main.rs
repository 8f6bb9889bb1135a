//! The `taskseq` binary: hands the command line over to [`taskseq::cli`].
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    taskseq::cli::main()
}
