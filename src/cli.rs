//! The command line: `taskseq check | fmt | run | plot`, exit codes and output formats.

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

/// `--qp-check`: the QP check of the stack's command, over the script's `qp_check`.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum QpCheckArg {
    Off,
    Monitor,
    Enforce,
}

/// `--resolution`: how layer 1 resolves the stack, over the script's `resolution`.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ResolutionArg {
    Paper,
    Hqp,
    #[value(name = "hqp_layers")]
    HqpLayers,
}

/// What `taskseq run` and `taskseq sweep` take over the script's QP settings.
#[derive(clap::Args, Clone, Copy)]
pub struct QpArgs {
    /// Check each command against the hard limits of the period (monitor: record; enforce:
    /// apply the QP's command).
    #[arg(long = "qp-check", value_enum, value_name = "MODE")]
    qp_check: Option<QpCheckArg>,
    /// Resolve the stack by the paper's law, or as a hierarchy of QPs (layers 2–4 off, or
    /// kept with hqp_layers).
    #[arg(long, value_enum, value_name = "METHOD")]
    resolution: Option<ResolutionArg>,
}

impl QpArgs {
    fn qp_check(self) -> Option<crate::compile::QpMode> {
        use crate::compile::QpMode;
        self.qp_check.map(|m| match m {
            QpCheckArg::Off => QpMode::Off,
            QpCheckArg::Monitor => QpMode::Monitor,
            QpCheckArg::Enforce => QpMode::Enforce,
        })
    }

    fn resolution(self) -> Option<crate::compile::Resolution> {
        use crate::compile::Resolution;
        self.resolution.map(|r| match r {
            ResolutionArg::Paper => Resolution::Paper,
            ResolutionArg::Hqp => Resolution::Hqp,
            ResolutionArg::HqpLayers => Resolution::HqpLayers,
        })
    }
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
        #[command(flatten)]
        qp: QpArgs,
    },
    /// Draw the paper's figures of a run (a script, run in memory, or a JSON Lines trace):
    /// one SVG per figure and an index.html.
    Plot {
        /// A script (`FILE.task`) or a trace written by `run --trace` (`TRACE.jsonl`).
        input: String,
        /// Run this variant of the script.
        #[arg(long)]
        variant: Option<String>,
        /// Override a `let` constant of the script (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Override the script's iteration budget.
        #[arg(long)]
        steps: Option<usize>,
        /// The folder to write into [default: plots/NAME or plots/NAME-VARIANT].
        #[arg(long, value_name = "DIR")]
        out: Option<String>,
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
    #[command(flatten)]
    qp: QpArgs,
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
        Command::Run { file, variant, format, trace, sets, steps, qp } => {
            run(&file, variant.as_deref(), format, trace.as_deref(), &sets, steps, qp, opts)
        }
        Command::Plot { input, variant, sets, steps, out } => {
            plot(&input, variant.as_deref(), &sets, steps, out.as_deref(), opts)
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

/// `--set NAME=VALUE` pairs, or the usage error.
fn parse_sets(sets: &[String]) -> Result<Vec<(String, String)>, ExitCode> {
    let mut overrides = vec![];
    for s in sets {
        match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => overrides.push((k.trim().to_string(), v.to_string())),
            _ => {
                eprintln!("error: --set takes NAME=VALUE, got `{s}`");
                return Err(ExitCode::from(2));
            }
        }
    }
    Ok(overrides)
}

/// Loads, checks and compiles a script; the diagnostics and the exit code when it cannot run.
fn plan(
    s: &mut Session,
    path: &str,
    variant: Option<&str>,
    overrides: &[(String, String)],
    opts: RenderOptions,
) -> Result<crate::session::Planned, ExitCode> {
    if let Err(e) = s.load_path(path) {
        return Err(read_error(path, &e));
    }
    match s.plan(variant, overrides) {
        Ok(p) => {
            if !p.warnings.0.is_empty() {
                eprint!("{}", diag::render_all(&s.map, &p.warnings, opts));
            }
            Ok(p)
        }
        Err(diags) => {
            eprint!("{}", diag::render_all(&s.map, &diags, opts));
            let usage = diags
                .0
                .iter()
                .any(|d| matches!(d.code, crate::diag::Code::UnknownVariant | crate::diag::Code::BadOverride));
            Err(ExitCode::from(if usage { 2 } else { 1 }))
        }
    }
}

/// The trace to draw: read from a `.jsonl` file, or the script run in memory.
fn plot_trace(
    input: &str,
    variant: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    opts: RenderOptions,
) -> Result<crate::plot::Trace, ExitCode> {
    let parsed = if input.ends_with(".jsonl") {
        if variant.is_some() || !sets.is_empty() || steps.is_some() {
            eprintln!("error: --variant, --set and --steps apply to a script, not to a trace");
            return Err(ExitCode::from(2));
        }
        let text = std::fs::read_to_string(input).map_err(|e| read_error(input, &e))?;
        crate::plot::parse(&text)
    } else {
        let overrides = parse_sets(sets)?;
        let planned = plan(&mut Session::new(), input, variant, &overrides, opts)?;
        let run_opts = crate::runtime::RunOptions { trace: true, max_steps: steps, ..Default::default() };
        crate::plot::trace_of(input, &Session::run_plan(planned, &run_opts, None))
    };
    parsed.map_err(|e| {
        eprintln!("error: cannot read the trace `{input}`: {e}");
        ExitCode::from(1)
    })
}

fn plot(
    input: &str,
    variant: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    out: Option<&str>,
    opts: RenderOptions,
) -> ExitCode {
    let trace = match plot_trace(input, variant, sets, steps, opts) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let dir = out.map_or_else(|| crate::plot::default_dir(&trace), std::path::PathBuf::from);
    match crate::plot::write(&trace, &dir) {
        Ok(files) => {
            let mut text = format!("{}\n", crate::plot::html::title(&trace));
            for f in files {
                text.push_str(&format!("wrote {}\n", f.display()));
            }
            // A closed stdout (`| head`) is not an error of the plot.
            let _ = std::io::stdout().write_all(text.as_bytes());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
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
        qp_check: a.qp.qp_check(),
        resolution: a.qp.resolution(),
    };
    crate::cli_sweep::run(&file, &sweep_opts, a.out.as_deref(), a.format == Format::Json, opts)
}

#[allow(clippy::too_many_arguments)]
fn run(
    path: &str,
    variant: Option<&str>,
    format: Format,
    trace: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    qp: QpArgs,
    opts: RenderOptions,
) -> ExitCode {
    let overrides = match parse_sets(sets) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let mut s = Session::new();
    let planned = match plan(&mut s, path, variant, &overrides, opts) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let sink: Option<Box<dyn crate::runtime::TraceSink + Send>> = match trace {
        None => None,
        Some(p) => match std::fs::File::create(p) {
            Ok(f) => {
                let w = std::io::BufWriter::new(f);
                if p.ends_with(".csv") {
                    Some(Box::new(crate::report::trace::CsvSink::new(w)))
                } else {
                    let header = crate::report::trace::header(&planned.plan, path);
                    match crate::report::trace::JsonlSink::new(w, &header) {
                        Ok(sink) => Some(Box::new(sink)),
                        Err(e) => {
                            eprintln!("error: cannot write the trace `{p}`: {e}");
                            return ExitCode::from(2);
                        }
                    }
                }
            }
            Err(e) => {
                eprintln!("error: cannot write the trace `{p}`: {e}");
                return ExitCode::from(2);
            }
        },
    };
    let run_opts = crate::runtime::RunOptions {
        max_steps: steps,
        qp_check: qp.qp_check(),
        resolution: qp.resolution(),
        ..Default::default()
    };
    // The report names the resolution and the check that ran, so the plan carries them.
    let planned = crate::session::Planned { plan: crate::runtime::with_overrides(planned.plan, &run_opts), ..planned };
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
