//! The command line's arguments (clap): every command, option and its help, in one place.
//! Choices that are words of the language (`--qp-check`, `--resolution`) are read by the
//! vocabulary's own parser, so the command line and the script spell them alike.

use crate::vocab::{QpMode, Resolution, Word};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand, ValueEnum};

/// A word of a vocabulary: its words are the possible values (`--help`, completions), and
/// only they parse.
fn words<W: Word + Default + Clone + Send + Sync + 'static>() -> impl TypedValueParser<Value = W> {
    PossibleValuesParser::new(W::WORDS).map(|s| W::from_word(&s).unwrap_or_default())
}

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

/// What `taskseq run` and `taskseq sweep` take over the script's QP settings.
#[derive(clap::Args, Clone, Copy)]
pub struct QpArgs {
    /// Check each command against the hard limits of the period (monitor: record; enforce:
    /// apply the QP's command).
    #[arg(long = "qp-check", value_name = "MODE", value_parser = words::<QpMode>())]
    pub qp_check: Option<QpMode>,
    /// Resolve the stack by the paper's law, or as a hierarchy of QPs (layers 2–4 off, or
    /// kept with hqp_layers).
    #[arg(long, value_name = "METHOD", value_parser = words::<Resolution>())]
    pub resolution: Option<Resolution>,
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
    /// Look at a URDF model: its chain and joints with their limits, the tip pose and the
    /// Jacobian at a configuration.
    #[command(
        after_help = "Examples:\n  taskseq robot scripts/robots/panda.urdf\n  taskseq robot arm.urdf --tip tool0 --q 0,0.5,0,-1,0,1,0 --format json"
    )]
    Robot {
        /// The URDF file (`std/gantry.urdf`: the gantry's, built in).
        file: String,
        /// The chain's first link [default: the root link].
        #[arg(long, value_name = "LINK")]
        base: Option<String>,
        /// The chain's last link [default: the only leaf below the base].
        #[arg(long, value_name = "LINK")]
        tip: Option<String>,
        /// The configuration, one value per joint in chain order (radians, metres) [default: zeros].
        #[arg(long, value_name = "V,V,...", allow_hyphen_values = true)]
        q: Option<String>,
        /// `text`: a table and the matrices; `json`: one object (joints, q, position,
        /// rotation row-major, jacobian 6 rows).
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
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
    pub file: Option<String>,
    /// Number of samples (overrides the script's `samples:`).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Run this variant beside the base script (repeatable; default: the sweep's `variants:`; `base` alone: the script only).
    #[arg(long = "variant", value_name = "V")]
    pub variants: Vec<String>,
    /// Seed of the samples (overrides the script's `seed:`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run the I-th of N disjoint parts of the samples (`--shard 2/8`).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Vary a quantity: `--vary 'q4: 150 deg .. 356 deg'` (repeatable; replaces the script's).
    #[arg(long, value_name = "NAME: VALUES")]
    pub vary: Vec<String>,
    /// Override a `let` constant: `--set lambda=0.8` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Write sweep.json, samples.jsonl, samples.csv, summary.json and map.svg here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<String>,
    /// `text`: the table of the domain; `json`: the summary as one object.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Run sample K alone (of the first --variant, else the script) and print its start and its report, as `taskseq run` does
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub replay: Option<usize>,
    /// Finish the interrupted sweep in DIR (give the same options): only its missing runs
    /// run, and DIR (or --out) gets the whole sweep
    #[arg(long, value_name = "DIR")]
    pub resume: Option<String>,
    #[command(flatten)]
    pub qp: QpArgs,
}
