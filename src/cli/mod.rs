//! The command line: `taskseq check | fmt | run | plot | sweep | repl | robot`, exit codes and output formats.
//! One file per command; `args.rs` holds what clap parses, `fail.rs` how a command fails.

mod args;
mod check;
mod fail;
mod out;
mod plot;
mod repl;
mod robot;
mod run;
mod signals;
mod sweep;

pub use args::*;
pub use out::Out;

use crate::diag::RenderOptions;
use crate::session::Session;
use clap::Parser;
use std::process::ExitCode;

pub fn main() -> ExitCode {
    match Cli::try_parse() {
        Ok(cli) => main_with(cli),
        Err(e) => {
            let mut out = Out::default();
            let text = e.render().to_string();
            if e.use_stderr() {
                out.stderr(&text);
            } else {
                out.stdout(&text);
            }
            out.finish(ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2)))
        }
    }
}

pub fn main_with(cli: Cli) -> ExitCode {
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => {
            use std::io::IsTerminal;
            std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
        }
    };
    let opts = RenderOptions { color, width: 100 };
    let mut out = Out::default();
    let ctx = Ctx { opts, allow: &cli.allow_import, force: cli.force };
    let code = match cli.command {
        Command::Check { files, format } => check::check(&ctx, &files, format, &mut out),
        Command::Fmt { file, write } => check::fmt(&ctx, &file, write, &mut out),
        Command::Completions { shell } => {
            let mut text = Vec::new();
            clap_complete::generate(shell, &mut <Cli as clap::CommandFactory>::command(), "taskseq", &mut text);
            out.stdout(&String::from_utf8_lossy(&text));
            ExitCode::SUCCESS
        }
        Command::Man => {
            let mut text = Vec::new();
            match clap_mangen::Man::new(<Cli as clap::CommandFactory>::command()).render(&mut text) {
                Ok(()) => {
                    out.stdout(&String::from_utf8_lossy(&text));
                    ExitCode::SUCCESS
                }
                Err(e) => fail::fail(&mut out, format!("cannot render the manual page: {e}")),
            }
        }
        Command::Sweep { merge: Some(SweepCommand::Merge { dirs, out: dir, format }), .. } => {
            sweep::merge(&dirs, dir.as_deref(), format == Format::Json, ctx.force, &mut out)
        }
        Command::Sweep { merge: None, args } => sweep::sweep(&ctx, args, &mut out),
        Command::Run { file, variant, format, trace, sets, steps, qp } => {
            let steps = steps.map(|n| usize::try_from(n).unwrap_or(usize::MAX));
            let args =
                run::RunArgs { path: &file, variant: variant.as_deref(), format, trace: trace.as_deref(), steps, qp };
            run::run(&ctx, &args, &sets, &mut out)
        }
        Command::Robot { file, base, tip, q, format } => {
            let args =
                robot::RobotArgs { file: &file, base: base.as_deref(), tip: tip.as_deref(), q: q.as_deref(), format };
            robot::robot(&ctx, &args, &mut out)
        }
        Command::Repl { file, echo } => {
            repl::repl(file.as_deref(), echo, cli.color, &cli.allow_import, cli.force, &mut out)
        }
        Command::Plot { input, variant, sets, steps, out: dir } => {
            let steps = steps.map(|n| usize::try_from(n).unwrap_or(usize::MAX));
            plot::plot(&ctx, &input, variant.as_deref(), &sets, steps, dir.as_deref(), &mut out)
        }
    };
    out.finish(code)
}

/// What every command shares: the rendering of diagnostics and the allowed import folders.
struct Ctx<'a> {
    opts: RenderOptions,
    allow: &'a [std::path::PathBuf],
    /// `--force`: replace outputs taskseq did not write.
    force: bool,
}

impl Ctx<'_> {
    fn session(&self) -> Session {
        let mut s = Session::new();
        for d in self.allow {
            s.allow_import(d);
        }
        s
    }
}
