//! The command line: `taskseq check | fmt | run | repl`, exit codes and output formats.

use crate::diag::{self, RenderOptions};
use crate::session::Session;
use clap::{Parser, Subcommand, ValueEnum};
use std::io::Write;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "taskseq", version, about = "Script stack-of-tasks robot controllers")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Colour diagnostics (auto: when stderr is a terminal and NO_COLOR is unset).
    #[arg(long, global = true, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Format {
    Text,
    Json,
}

#[derive(Subcommand)]
pub enum Command {
    /// Parse and check scripts; print every diagnostic.
    Check {
        #[arg(required = true)]
        files: Vec<String>,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Run a script: the event timeline, the outcome and every `expect`.
    Run {
        file: String,
        /// Run this variant of the script (`variant NAME { ... }`).
        #[arg(long)]
        variant: Option<String>,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Write the whole run: JSON Lines, or CSV when PATH ends in `.csv`.
        #[arg(long, value_name = "PATH")]
        trace: Option<String>,
        /// Override a `let` constant: `--set lambda=0.8` (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Override the iteration budget.
        #[arg(long)]
        steps: Option<usize>,
    },
    /// Measure the convergence domain: run the script and its variants on the samples of
    /// its `sweep { … }` (or `sweep merge DIR...`: combine shards).
    #[command(args_conflicts_with_subcommands = true)]
    Sweep {
        #[command(subcommand)]
        merge: Option<SweepCommand>,
        #[command(flatten)]
        args: SweepArgs,
    },
    /// Edit the stack while the robot moves: an interactive session over a script.
    Repl {
        file: Option<String>,
        /// With piped input: print each input after `> ` before its output (transcripts).
        #[arg(long)]
        echo: bool,
    },
    /// Print the canonical formatting of a script.
    Fmt {
        file: String,
        /// Rewrite the file in place (through a temporary file and a rename).
        #[arg(long)]
        write: bool,
    },
}

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Combine the folders of a sweep's shards into the folder of the whole sweep.
    Merge {
        #[arg(required = true)]
        dirs: Vec<String>,
        /// Write the merged sweep's files here.
        #[arg(long, value_name = "DIR")]
        out: Option<String>,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
}

#[derive(clap::Args)]
pub struct SweepArgs {
    /// The script to sweep.
    file: Option<String>,
    /// Number of samples (overrides the script's `samples:`).
    #[arg(long)]
    samples: Option<usize>,
    /// Run this variant beside the base script (repeatable; default: the sweep's `variants:`).
    #[arg(long = "variant", value_name = "V")]
    variants: Vec<String>,
    /// Seed of the samples (overrides the script's `seed:`).
    #[arg(long)]
    seed: Option<u64>,
    /// Run the I-th of N disjoint parts of the samples (`--shard 2/8`).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Vary a quantity: `--vary 'q4: 150 deg .. 356 deg'` (repeatable; replaces the script's).
    #[arg(long, value_name = "NAME: VALUES")]
    vary: Vec<String>,
    /// Override a `let` constant: `--set lambda=0.8` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    sets: Vec<String>,
    /// Write sweep.json, samples.jsonl, samples.csv, summary.json and map.svg here.
    #[arg(long, value_name = "DIR")]
    out: Option<String>,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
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
    match cli.command {
        Command::Check { files, format } => check(&files, format, opts),
        Command::Fmt { file, write } => fmt(&file, write, opts),
        Command::Sweep { merge: Some(SweepCommand::Merge { dirs, out, format }), .. } => {
            crate::cli_sweep::merge(&dirs, out.as_deref(), format == Format::Json)
        }
        Command::Sweep { merge: None, args } => sweep(args, opts),
        Command::Repl { file, echo } => repl(file.as_deref(), echo, cli.color),
        Command::Run { file, variant, format, trace, sets, steps } => {
            run(&file, variant.as_deref(), format, trace.as_deref(), &sets, steps, opts)
        }
    }
}

fn read_error(path: &str, e: &std::io::Error) -> ExitCode {
    eprintln!("error: cannot read `{path}`: {e}");
    ExitCode::from(2)
}

fn check(files: &[String], format: Format, opts: RenderOptions) -> ExitCode {
    let mut any_error = false;
    let mut json = vec![];
    for path in files {
        let mut s = Session::new();
        if let Err(e) = s.load_path(path) {
            return read_error(path, &e);
        }
        let diags = s.check_all();
        any_error |= diags.has_errors();
        match format {
            Format::Text => eprint!("{}", diag::render_all(&s.map, &diags, opts)),
            Format::Json => json.extend(diags.0.iter().map(|d| diag::to_json(&s.map, d))),
        }
    }
    if format == Format::Json {
        let out = serde_json::to_string_pretty(&json).unwrap_or_else(|_| "[]".into());
        println!("{out}");
    }
    ExitCode::from(u8::from(any_error))
}

fn fmt(path: &str, write: bool, opts: RenderOptions) -> ExitCode {
    let mut s = Session::new();
    if let Err(e) = s.load_path(path) {
        return read_error(path, &e);
    }
    match s.format() {
        Err(d) => {
            eprint!("{}", diag::render(&s.map, &d, opts));
            ExitCode::from(1)
        }
        Ok(text) if write => match write_atomic(path, &text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: cannot write `{path}`: {e}");
                ExitCode::from(2)
            }
        },
        Ok(text) => {
            let _ = std::io::stdout().write_all(text.as_bytes());
            ExitCode::SUCCESS
        }
    }
}

/// Writes `text` to a temporary file beside `path`, then renames it over `path`.
pub fn write_atomic(path: &str, text: &str) -> std::io::Result<()> {
    let p = std::path::Path::new(path);
    let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let name = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.taskseq-tmp-{}", std::process::id()));
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, p).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

fn sweep(a: SweepArgs, opts: RenderOptions) -> ExitCode {
    let Some(file) = a.file else {
        eprintln!("error: taskseq sweep needs a script (or `taskseq sweep merge DIR...`)");
        return ExitCode::from(2);
    };
    let mut sets = vec![];
    for s in &a.sets {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => sets.push((k.trim().to_string(), v.to_string())),
            _ => {
                eprintln!("error: --set takes NAME=VALUE, got `{s}`");
                return ExitCode::from(2);
            }
        }
    }
    let shard = match a.shard.as_deref().map(crate::cli_sweep::parse_shard) {
        None => None,
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let sweep_opts = crate::sweep::SweepOptions {
        samples: a.samples,
        variants: a.variants,
        seed: a.seed,
        shard,
        vary: a.vary,
        sets,
        progress: true,
    };
    crate::cli_sweep::run(&file, &sweep_opts, a.out.as_deref(), a.format == Format::Json, opts)
}

fn run(
    path: &str,
    variant: Option<&str>,
    format: Format,
    trace: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    opts: RenderOptions,
) -> ExitCode {
    let mut overrides = vec![];
    for s in sets {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => overrides.push((k.trim().to_string(), v.to_string())),
            _ => {
                eprintln!("error: --set takes NAME=VALUE, got `{s}`");
                return ExitCode::from(2);
            }
        }
    }
    let mut s = Session::new();
    if let Err(e) = s.load_path(path) {
        return read_error(path, &e);
    }
    let planned = match s.plan(variant, &overrides) {
        Ok(p) => p,
        Err(diags) => {
            eprint!("{}", diag::render_all(&s.map, &diags, opts));
            let usage = diags
                .0
                .iter()
                .any(|d| matches!(d.code, crate::diag::Code::UnknownVariant | crate::diag::Code::BadOverride));
            return ExitCode::from(if usage { 2 } else { 1 });
        }
    };
    if !planned.warnings.0.is_empty() {
        eprint!("{}", diag::render_all(&s.map, &planned.warnings, opts));
    }
    let sink: Option<Box<dyn crate::runtime::TraceSink + Send>> = match trace {
        None => None,
        Some(p) => match std::fs::File::create(p) {
            Ok(f) => {
                let w = std::io::BufWriter::new(f);
                Some(if p.ends_with(".csv") {
                    Box::new(crate::report::trace::CsvSink::new(w))
                } else {
                    Box::new(crate::report::trace::JsonlSink::new(w))
                })
            }
            Err(e) => {
                eprintln!("error: cannot write the trace `{p}`: {e}");
                return ExitCode::from(2);
            }
        },
    };
    let run_opts = crate::runtime::RunOptions { max_steps: steps, ..Default::default() };
    let run = Session::run_plan(planned, &run_opts, sink);
    let mut code = ExitCode::from(u8::from(!run.passed()));
    if let (Some(p), Some(e)) = (trace, &run.result.trace_error) {
        eprintln!("error: cannot write the trace `{p}`: {e}");
        code = ExitCode::from(2);
    }
    let out = match format {
        Format::Text => crate::report::text(&s.map, &run.plan, &run.result, &run.expects),
        Format::Json => crate::report::json(&s.map, &run.plan, &run.result, &run.expects) + "\n",
    };
    let _ = std::io::stdout().write_all(out.as_bytes());
    code
}

/// `taskseq repl [FILE]`: rustyline on a terminal; piped input line by line, plain output.
/// Piped, the exit code is 1 when an input failed.
fn repl(file: Option<&str>, echo: bool, color: Color) -> ExitCode {
    use std::io::IsTerminal;
    let tty = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let color = match color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => tty && std::env::var_os("NO_COLOR").is_none(),
    };
    let opts = RenderOptions { color, width: 100 };
    let (mut r, opened) = match file {
        Some(path) => crate::repl::Repl::open(path, opts),
        None => (crate::repl::Repl::new(opts), crate::repl::Reply { text: String::new(), ok: true, quit: false }),
    };
    if tty {
        return match crate::repl::terminal::interactive(&mut r, &opened.text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: the terminal failed: {e}");
                ExitCode::from(2)
            }
        };
    }
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(opened.text.as_bytes());
    match crate::repl::terminal::piped(&mut r, std::io::stdin().lock(), &mut out, echo) {
        Ok(ok) => ExitCode::from(u8::from(!(ok && opened.ok))),
        Err(e) => {
            eprintln!("error: cannot read the input: {e}");
            ExitCode::from(2)
        }
    }
}
