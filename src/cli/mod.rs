//! The command line: `taskseq check | fmt | run | plot | sweep | repl`, exit codes and output formats.

mod out;
mod signals;

pub use out::Out;

use crate::diag::{self, RenderOptions};
use crate::output::{ForceHint, Incomplete, Output, TraceFile};
use crate::runtime::Outcome;
use crate::session::Session;
use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "taskseq", version, about = "Script stack-of-tasks robot controllers")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Colour diagnostics (auto: when stderr is a terminal and NO_COLOR is unset).
    #[arg(long, global = true, value_enum, default_value_t = Color::Auto)]
    pub color: Color,
    /// Let imports read this folder and below, besides the script's own folder (repeatable).
    #[arg(long = "allow-import", global = true, value_name = "DIR")]
    pub allow_import: Vec<std::path::PathBuf>,
    /// Replace an output file, or write into an output folder, that taskseq did not write
    /// (without it such a target is refused; an input of the run never is replaced).
    #[arg(long, global = true)]
    pub force: bool,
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
    #[command(after_help = "Examples:\n  taskseq check scripts/*.task\n  taskseq check --format json my_robot.task")]
    Check {
        #[arg(required = true)]
        /// The scripts to check (each with its imports).
        files: Vec<String>,
        /// `text`: rustc-style diagnostics on stderr; `json`: one array of them on stdout.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Run a script: the event timeline, the outcome and every `expect`.
    #[command(
        after_help = "Examples:\n  taskseq run scripts/experiment_c.task\n  taskseq run scripts/experiment_c.task --variant classical --trace c.jsonl --steps 500"
    )]
    Run {
        /// The script to run.
        file: String,
        /// Run this variant of the script (`variant NAME { ... }`).
        #[arg(long)]
        variant: Option<String>,
        /// `text`: the timeline and the report; `json`: one object with the outcome, events and expects.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Write the whole run: JSON Lines, or CSV when PATH ends in `.csv`.
        #[arg(long, value_name = "PATH")]
        trace: Option<String>,
        /// Override a `let` constant: `--set lambda=0.8` (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Override the iteration budget (at least 1: a run of no iteration proves nothing).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        steps: Option<u64>,
        #[command(flatten)]
        qp: QpArgs,
    },
    /// Draw the paper's figures of a run (a script, run in memory, or a JSON Lines trace):
    /// one SVG per figure and an index.html.
    #[command(
        after_help = "Examples:\n  taskseq plot scripts/experiment_c.task --out figures/c\n  taskseq run scripts/experiment_b.task --trace b.jsonl && taskseq plot b.jsonl"
    )]
    Plot {
        /// A script (`FILE.task`) or a trace written by `run --trace` (`TRACE.jsonl`).
        input: String,
        /// Run this variant of the script.
        #[arg(long)]
        variant: Option<String>,
        /// Override a `let` constant of the script (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Override the script's iteration budget (at least 1).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        steps: Option<u64>,
        /// The folder to write into [default: plots/NAME or plots/NAME-VARIANT].
        #[arg(long, value_name = "DIR")]
        out: Option<String>,
    },
    /// Measure the convergence domain: run the script and its variants on the samples of
    /// its `sweep { … }` (or `sweep merge DIR...`: combine shards).
    #[command(
        args_conflicts_with_subcommands = true,
        after_help = "Examples:\n  taskseq sweep scripts/experiment_c.task --samples 200 --out domain-c\n  taskseq sweep scripts/experiment_c.task --shard 2/8 --out parts/2 && taskseq sweep merge parts/* --out domain-c"
    )]
    Sweep {
        #[command(subcommand)]
        merge: Option<SweepCommand>,
        #[command(flatten)]
        args: SweepArgs,
    },
    /// Edit the stack while the robot moves: an interactive session over a script.
    #[command(
        after_help = "Examples:\n  taskseq repl scripts/experiment_a.task\n  printf ':step 100\\n:stack\\n' | taskseq repl scripts/servo.task --echo"
    )]
    Repl {
        /// The script to load (or `:load PATH` at the prompt).
        file: Option<String>,
        /// With piped input: print each input after `> ` before its output (transcripts).
        #[arg(long)]
        echo: bool,
    },
    /// Print the canonical formatting of a script.
    #[command(after_help = "Examples:\n  taskseq fmt scripts/servo.task\n  taskseq fmt --write my_robot.task")]
    Fmt {
        /// The script to format.
        file: String,
        /// Rewrite the file in place (through a temporary file and a rename; a symlink is
        /// written through to its target).
        #[arg(long)]
        write: bool,
    },
    /// Print a shell completion script: `source <(taskseq completions bash)`.
    #[command(
        after_help = "Examples:\n  source <(taskseq completions bash)\n  taskseq completions zsh > ~/.zfunc/_taskseq"
    )]
    Completions {
        /// The shell to complete for.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff): `taskseq man | man -l -`.
    #[command(after_help = "Example:\n  taskseq man > taskseq.1 && man -l taskseq.1")]
    Man,
}

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Combine the folders of a sweep's shards into the folder of the whole sweep.
    #[command(after_help = "Example:\n  taskseq sweep merge parts/1 parts/2 --out domain")]
    Merge {
        /// The shards' folders (`sweep --shard I/N --out DIR`).
        #[arg(required = true)]
        dirs: Vec<String>,
        /// Write the merged sweep's files here.
        #[arg(long, value_name = "DIR")]
        out: Option<String>,
        /// `text`: the table of the domain; `json`: the summary as one object.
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
    /// Run this variant beside the base script (repeatable; default: the sweep's `variants:`; `base` alone: the script only).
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
    /// `text`: the table of the domain; `json`: the summary as one object.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// Run sample K alone (of the first --variant, else the script) and print its start and its report, as `taskseq run` does
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    replay: Option<usize>,
    /// Finish the interrupted sweep in DIR (give the same options): only its missing runs
    /// run, and DIR (or --out) gets the whole sweep
    #[arg(long, value_name = "DIR")]
    resume: Option<String>,
    #[command(flatten)]
    qp: QpArgs,
}

/// Parses the command line and runs it; usage errors and `--help` go through [`Out`] too.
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
        Command::Check { files, format } => check(&ctx, &files, format, &mut out),
        Command::Fmt { file, write } => fmt(&ctx, &file, write, &mut out),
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
                Err(e) => fail(&mut out, format!("cannot render the manual page: {e}")),
            }
        }
        Command::Sweep { merge: Some(SweepCommand::Merge { dirs, out: dir, format }), .. } => {
            crate::cli_sweep::merge(&dirs, dir.as_deref(), format == Format::Json, ctx.force, &mut out)
        }
        Command::Sweep { merge: None, args } => sweep(&ctx, args, &mut out),
        Command::Run { file, variant, format, trace, sets, steps, qp } => {
            let steps = steps.map(|n| usize::try_from(n).unwrap_or(usize::MAX));
            let args = RunArgs { path: &file, variant: variant.as_deref(), format, trace: trace.as_deref(), steps, qp };
            run(&ctx, &args, &sets, &mut out)
        }
        Command::Repl { file, echo } => repl(file.as_deref(), echo, cli.color, &cli.allow_import, &mut out),
        Command::Plot { input, variant, sets, steps, out: dir } => {
            let steps = steps.map(|n| usize::try_from(n).unwrap_or(usize::MAX));
            plot(&ctx, &input, variant.as_deref(), &sets, steps, dir.as_deref(), &mut out)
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

/// One error line (and its help lines); text a user controls in it is escaped, so no
/// message sends the terminal an escape sequence.
fn fail(out: &mut Out, line: String) -> ExitCode {
    out.stderr(&format!("error: {}\n", diag::escape_lines(&line)));
    ExitCode::from(2)
}

/// Prints the diagnostics of a script that cannot run: exit 2 when the command line was at
/// fault (an unknown variant, a bad `--set`), 1 when the script was.
pub(crate) fn refused(s: &Session, diags: &diag::Diagnostics, opts: RenderOptions, out: &mut Out) -> ExitCode {
    out.stderr(&diag::render_all(&s.map, diags, opts));
    let usage = diags.0.iter().any(|d| matches!(d.code, diag::Code::UnknownVariant | diag::Code::BadOverride));
    ExitCode::from(if usage { 2 } else { 1 })
}

fn read_error(out: &mut Out, path: &str, e: &std::io::Error) -> ExitCode {
    fail(out, format!("cannot read `{path}`: {e}"))
}

/// Checks every file: each readable one is reported in full, each unreadable one in one
/// error line; `--format json` prints one array of every diagnostic found.
fn check(ctx: &Ctx, files: &[String], format: Format, out: &mut Out) -> ExitCode {
    let mut any_error = false;
    let mut unreadable = false;
    let mut json = vec![];
    for path in files {
        let mut s = ctx.session();
        if let Err(e) = s.load_path(path) {
            let _ = read_error(out, path, &e);
            unreadable = true;
            continue;
        }
        let diags = s.check_all();
        any_error |= diags.has_errors();
        match format {
            Format::Text => out.stderr(&diag::render_all(&s.map, &diags, ctx.opts)),
            Format::Json => json.extend(diags.0.iter().map(|d| diag::to_json(&s.map, d))),
        }
    }
    if format == Format::Json {
        match serde_json::to_string_pretty(&json) {
            Ok(text) => out.stdout(&(text + "\n")),
            Err(e) => return fail(out, format!("cannot write the diagnostics as JSON: {e}")),
        }
    }
    ExitCode::from(if unreadable { 2 } else { u8::from(any_error) })
}

fn fmt(ctx: &Ctx, path: &str, write: bool, out: &mut Out) -> ExitCode {
    // Refused before reading: a FIFO would block, a device would never end.
    if path.is_empty() {
        return fail(out, "the path is empty: name the script to format".into());
    }
    if write && !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return fail(out, format!("cannot rewrite `{path}`: it is not a regular file"));
    }
    let mut s = ctx.session();
    if let Err(e) = s.load_path(path) {
        return read_error(out, path, &e);
    }
    match s.format() {
        Err(d) => {
            out.stderr(&diag::render(&s.map, &d, ctx.opts));
            ExitCode::from(1)
        }
        Ok(text) if write => match Output::default().rewrite(std::path::Path::new(path), text.as_bytes()) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => fail(out, e.render()),
        },
        Ok(text) => {
            out.stdout(&text);
            ExitCode::SUCCESS
        }
    }
}

fn sweep(ctx: &Ctx, a: SweepArgs, out: &mut Out) -> ExitCode {
    let Some(file) = a.file else {
        return fail(out, "taskseq sweep needs a script (or `taskseq sweep merge DIR...`)".into());
    };
    let sets = match overrides(&a.sets) {
        Ok(s) => s,
        Err(e) => return fail(out, e),
    };
    let shard = match a.shard.as_deref().map(crate::cli_sweep::parse_shard).transpose() {
        Ok(s) => s,
        Err(e) => return fail(out, e),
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
        stop: None,
    };
    if let Some(k) = a.replay {
        return replay(ctx, &file, &sweep_opts, k, a.format, out);
    }
    // SIGINT/SIGTERM: the runs in flight finish, the finished ones are written (exit 130/143).
    let signals = signals::Signals::install();
    let sweep_opts = crate::sweep::SweepOptions { stop: Some(signals.stop.clone()), ..sweep_opts };
    let dest = crate::cli_sweep::Dest {
        dir: a.out.as_deref(),
        json: a.format == Format::Json,
        force: ctx.force,
        resume: a.resume.as_deref(),
    };
    match crate::cli_sweep::run(ctx.session(), &file, &sweep_opts, dest, ctx.opts, out) {
        crate::cli_sweep::Ended::Code(c) => c,
        crate::cli_sweep::Ended::Interrupted => ExitCode::from(signals.exit_code().unwrap_or(130)),
    }
}

/// `taskseq sweep FILE --replay K`: one sample's start, then its run's report.
fn replay(
    ctx: &Ctx,
    file: &str,
    opts: &crate::sweep::SweepOptions,
    k: usize,
    format: Format,
    out: &mut Out,
) -> ExitCode {
    let mut s = ctx.session();
    if let Err(e) = s.load_path(file) {
        return read_error(out, file, &e);
    }
    let variant = opts.variants.first().map_or("base", String::as_str);
    let (planned, values) = match crate::sweep::replay(&mut s, file, opts, variant, k) {
        Ok(r) => r,
        Err(crate::sweep::SweepError::Diagnostics(d)) => return refused(&s, &d, ctx.opts, out),
        Err(crate::sweep::SweepError::Usage(m) | crate::sweep::SweepError::Rows(m)) => return fail(out, m),
    };
    // The plan in force: `--qp-check`, `--resolution` and the sample's start are applied.
    let run_opts = crate::runtime::RunOptions::default();
    let start = crate::report::start_line(&planned.plan);
    let run = Session::run_plan(planned, &run_opts, None);
    let code = ExitCode::from(u8::from(!run.passed()));
    match format {
        Format::Text => {
            let axes: Vec<String> = values.iter().map(|(n, v)| format!("{n} = {v}")).collect();
            out.stdout(&format!("sample {k} of {variant}: {}\nstart: {start}\n", axes.join(", ")));
            out.stdout(&crate::report::text(&s.map, &run.plan, &run.result, &run.expects));
        }
        Format::Json => match crate::report::json(&s.map, &run.plan, &run.result, &run.expects) {
            Ok(j) => out.stdout(&(j + "\n")),
            Err(e) => return fail(out, format!("cannot write the report as JSON: {e}")),
        },
    }
    code
}

struct RunArgs<'a> {
    path: &'a str,
    variant: Option<&'a str>,
    format: Format,
    trace: Option<&'a str>,
    steps: Option<usize>,
    qp: QpArgs,
}

fn overrides(sets: &[String]) -> Result<Vec<(String, String)>, String> {
    sets.iter()
        .map(|s| match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.to_string())),
            _ => Err(format!("--set takes NAME=VALUE, got `{s}`")),
        })
        .collect()
}

fn run(ctx: &Ctx, a: &RunArgs, sets: &[String], out: &mut Out) -> ExitCode {
    let overrides = match overrides(sets) {
        Ok(o) => o,
        Err(e) => return fail(out, e),
    };
    let mut s = ctx.session();
    if let Err(e) = s.load_path(a.path) {
        return read_error(out, a.path, &e);
    }
    let req = crate::session::Request {
        steps: a.steps,
        qp_check: a.qp.qp_check(),
        resolution: a.qp.resolution(),
        ..crate::session::Request::new(a.variant, &overrides)
    };
    // The plan in force: the run, its report and the trace header read the same settings.
    let planned = match s.plan_for(&req) {
        Ok(p) => p,
        Err(diags) => return refused(&s, &diags, ctx.opts, out),
    };
    if !planned.warnings.0.is_empty() {
        out.stderr(&diag::render_all(&s.map, &planned.warnings, ctx.opts));
    }
    let writer = Output::new(&s.input_paths());
    let trace = match a.trace.map(|p| TraceFile::create(&writer, std::path::Path::new(p), ctx.force, ForceHint::Flag)) {
        Some(Ok(t)) => Some(t),
        None => None,
        Some(Err(e)) => return fail(out, format!("the trace: {}", e.render())),
    };
    let header = crate::report::trace::header(&planned.plan, a.path);
    let sink = match trace.as_ref().map(|t| t.sink(&header)).transpose() {
        Ok(sink) => sink,
        Err(e) => return fail(out, format!("cannot write the trace `{}`: {e}", a.trace.unwrap_or_default())),
    };
    let signals = signals::Signals::install();
    let run_opts = crate::runtime::RunOptions { stop: Some(signals.stop.clone()), ..Default::default() };
    let run = Session::run_plan(planned, &run_opts, sink);
    let mut code = ExitCode::from(u8::from(!run.passed()));
    let report = match a.format {
        Format::Text => Ok(crate::report::text(&s.map, &run.plan, &run.result, &run.expects)),
        Format::Json => crate::report::json(&s.map, &run.plan, &run.result, &run.expects).map(|j| j + "\n"),
    };
    if let Some(t) = trace {
        let why = incomplete(&run.result, &signals);
        let closed = t.close(why.as_ref());
        let p = crate::output::shown(std::path::Path::new(a.trace.unwrap_or_default()));
        if let Some(e) = &run.result.trace_error {
            code = fail(out, format!("cannot write the trace `{p}`: {e} (the rows before are kept)"));
        } else if let Err(e) = closed {
            code = fail(out, format!("the trace: {}", e.render()));
        }
    }
    match report {
        Ok(text) => out.stdout(&text),
        Err(e) => code = fail(out, format!("cannot write the report as JSON: {e}")),
    }
    match signals.exit_code() {
        Some(c) if run.result.outcome == Outcome::Interrupted => ExitCode::from(c),
        _ => code,
    }
}

/// The trace to draw: read from a `.jsonl` file (bounded, thinned as it is read), or the
/// `.task` script run with its rows streamed into the same reader; anything else is refused.
fn plot_trace(
    ctx: &Ctx,
    input: &str,
    variant: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    out: &mut Out,
    inputs: &mut Vec<std::path::PathBuf>,
) -> Result<crate::plot::Trace, ExitCode> {
    let parsed = match std::path::Path::new(input).extension().and_then(|e| e.to_str()) {
        Some("jsonl") => {
            if variant.is_some() || !sets.is_empty() || steps.is_some() {
                return Err(fail(out, "--variant, --set and --steps apply to a script, not to a trace".into()));
            }
            // Only a regular file: a FIFO would block, a device would never end.
            let size = match std::fs::metadata(input) {
                Ok(m) if m.is_file() => m.len(),
                Ok(_) => return Err(fail(out, format!("cannot read `{input}`: it is not a regular file"))),
                Err(e) => return Err(read_error(out, input, &e)),
            };
            let file = std::fs::File::open(input).map_err(|e| read_error(out, input, &e))?;
            inputs.push(input.into());
            crate::plot::read(file, Some(size))
        }
        Some("task") => {
            let overrides = overrides(sets).map_err(|e| fail(out, e))?;
            let mut s = ctx.session();
            s.load_path(input).map_err(|e| read_error(out, input, &e))?;
            let req = crate::session::Request { steps, ..crate::session::Request::new(variant, &overrides) };
            let planned = s.plan_for(&req).map_err(|diags| refused(&s, &diags, ctx.opts, out))?;
            inputs.extend(s.input_paths());
            let header = crate::report::trace::header(&planned.plan, input);
            crate::plot::collector(&header).and_then(|(sink, collected)| {
                Session::run_plan(planned, &crate::runtime::RunOptions::default(), Some(sink));
                collected.trace()
            })
        }
        _ => {
            return Err(fail(
                out,
                format!(
                    "cannot plot `{input}`: only a JSON Lines trace (`taskseq run FILE.task --trace T.jsonl`, \
                     then `taskseq plot T.jsonl`) or a script (`FILE.task`) plots"
                ),
            ));
        }
    };
    parsed.map_err(|e| {
        out.stderr(&format!("error: {}\n", diag::escape_lines(&format!("cannot read the trace `{input}`: {e}"))));
        ExitCode::from(1)
    })
}

fn plot(
    ctx: &Ctx,
    input: &str,
    variant: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    dir: Option<&str>,
    out: &mut Out,
) -> ExitCode {
    let mut inputs = vec![];
    let trace = match plot_trace(ctx, input, variant, sets, steps, out, &mut inputs) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let dir = dir.map_or_else(|| crate::plot::default_dir(&trace), std::path::PathBuf::from);
    // The script, its imports or the trace read are never written over.
    let writer = Output::new(&inputs);
    match crate::plot::write(&trace, &writer, &dir, ctx.force) {
        Ok(files) => {
            let mut text = format!("{}\n", diag::escape(&crate::plot::html::title(&trace)));
            for f in files {
                text.push_str(&format!("wrote {}\n", crate::output::shown(&f)));
            }
            out.stdout(&text);
            ExitCode::SUCCESS
        }
        Err(crate::plot::PlotError::Output(e)) => fail(out, e.render()),
        Err(e) => fail(out, e.to_string()),
    }
}

/// Why a trace ends early, for its last line: a signal, a failed run, a write error.
fn incomplete(r: &crate::runtime::RunResult, signals: &signals::Signals) -> Option<Incomplete> {
    if let Some(e) = &r.trace_error {
        return Some(Incomplete { reason: "write_error", message: e.clone() });
    }
    match &r.outcome {
        Outcome::Interrupted => Some(Incomplete {
            reason: "interrupted",
            message: format!("{} after {} iterations", signals.name(), r.iterations),
        }),
        Outcome::Failed { reason, message, .. } => Some(Incomplete {
            reason: "failed",
            message: format!("failed[{}] ({}): {message}", reason.code(), reason.name()),
        }),
        _ => None,
    }
}

/// `taskseq repl [FILE]`: rustyline on a terminal; piped input line by line, plain output.
/// Piped, the exit code is 1 when an input failed. Imports read the script's folder and
/// the `--allow-import` folders, as for `run`.
fn repl(file: Option<&str>, echo: bool, color: Color, allow: &[std::path::PathBuf], out: &mut Out) -> ExitCode {
    use std::io::IsTerminal;
    let tty = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let color = match color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => tty && std::env::var_os("NO_COLOR").is_none(),
    };
    let opts = RenderOptions { color, width: 100 };
    let mut r = crate::repl::Repl::new(opts);
    for d in allow {
        r.allow_import(d.clone());
    }
    let opened = match file {
        Some(path) => r.open_file(path),
        None => crate::repl::Reply { ok: true, ..Default::default() },
    };
    if tty {
        return match crate::repl::terminal::interactive(&mut r, &opened.text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(out, format!("the terminal failed: {e}")),
        };
    }
    let mut text = Vec::new();
    let piped = crate::repl::terminal::piped(&mut r, std::io::stdin().lock(), &mut text, echo);
    out.stdout(&opened.text);
    out.stdout(&String::from_utf8_lossy(&text));
    match piped {
        Ok(ok) => ExitCode::from(u8::from(!(ok && opened.ok))),
        Err(e) => fail(out, format!("cannot read the input: {e}")),
    }
}
