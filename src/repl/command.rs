//! The REPL's commands: their table (names, arguments, help) and the parse of one line.

use super::error::{Kind, ReplError};
use crate::diag::did_you_mean;

/// One command of the table: `:help`, completion and hints read it.
pub struct CommandInfo {
    pub name: &'static str,
    pub args: &'static str,
    pub help: &'static str,
}

const fn c(name: &'static str, args: &'static str, help: &'static str) -> CommandInfo {
    CommandInfo { name, args, help }
}

/// Every command, in the order `:help` lists them.
pub const COMMANDS: &[CommandInfo] = &[
    c("stack", "", "the stack in order: protection, error norms, what is out and why, the look-ahead task"),
    c("push", "TASK", "push a task at the top of the stack (lowest priority)"),
    c("remove", "TASK", "take a task out of the stack for good (no controller puts it back)"),
    c("swap", "A B", "swap the priorities of two tasks of the stack"),
    c("up", "TASK", "raise a task one level (swap it with the one above)"),
    c("down", "TASK", "lower a task one level (swap it with the one below)"),
    c("protect", "TASK [off]", "keep layer 2 from removing a task (`off` lifts the protection)"),
    c(
        "set",
        "NAME VALUE",
        "TASK.gain, TASK.tol, CONSTRAINT.weight, CONSTRAINT.threshold now; SECTION.FIELD or SECTION off re-plan",
    ),
    c("step", "[N]", "run N control periods (1): their events and where the run stands"),
    c("run", "[N]", "run to the end (or N periods): the events, the outcome and every expect"),
    c("until", "EVENT [TASK]", "run until an event of that kind (remove, pushback, …) or `done`"),
    c("reset", "", "back to iteration 0 with the declarations and settings as they are"),
    c("events", "", "every event so far"),
    c("show", "NAME", "a task (error, Jacobian rank, removal criteria), a constraint or an object"),
    c(
        "trace",
        "PATH|off",
        "write every following iteration to PATH (JSON Lines, CSV for .csv); `:trace!` replaces a file taskseq did not write",
    ),
    c(
        "save",
        "PATH",
        "the state as a self-contained script `taskseq run` replays; `:save!` replaces a file taskseq did not write",
    ),
    c("load", "PATH", "load another script (the session starts over)"),
    c("undo", "", "undo the last command that changed the session"),
    c("help", "[CMD]", "the commands, or one in detail"),
    c("quit", "", "leave (Ctrl-D too)"),
];

pub fn find(name: &str) -> Option<&'static CommandInfo> {
    COMMANDS.iter().find(|c| c.name == name)
}

/// A command line split into its name and its arguments.
pub struct Parsed<'a> {
    pub name: &'static str,
    pub args: Vec<&'a str>,
    /// The text after the name, as typed (for values with spaces: `:set d 3 cm`).
    pub rest: &'a str,
    /// `:save!`, `:trace!`: replace a file taskseq did not write.
    pub bang: bool,
}

/// The commands that take a `!` (replace a file taskseq did not write).
const BANG: &[&str] = &["save", "trace"];

/// Parses `:name args…` (the text after the colon). An unknown name is an error with
/// did-you-mean.
pub fn parse(line: &str) -> Result<Parsed<'_>, ReplError> {
    let line = line.trim();
    let (name, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
    let (name, bang) = match name.strip_suffix('!') {
        Some(n) if BANG.contains(&n) => (n, true),
        _ => (name, false),
    };
    let info = find(name).or_else(|| if name == "q" { find("quit") } else { None });
    let Some(info) = info else {
        let help = match did_you_mean(name, COMMANDS.iter().map(|c| c.name)) {
            Some(c) => format!("did you mean `:{c}`?"),
            None => "`:help` lists the commands".into(),
        };
        return Err(ReplError::new(Kind::UnknownCommand, format!("unknown command `:{name}`")).help(help));
    };
    let rest = rest.trim();
    Ok(Parsed { name: info.name, args: rest.split_whitespace().collect(), rest, bang })
}

impl Parsed<'_> {
    /// Exactly `n` arguments, or a usage error.
    pub fn exactly(&self, n: usize) -> Result<(), ReplError> {
        if self.args.len() == n { Ok(()) } else { Err(self.usage()) }
    }

    /// At most `n` arguments.
    pub fn at_most(&self, n: usize) -> Result<(), ReplError> {
        if self.args.len() <= n { Ok(()) } else { Err(self.usage()) }
    }

    pub fn usage(&self) -> ReplError {
        let info = find(self.name).map_or("", |c| c.args);
        let got = match self.args.len() {
            0 => "no argument".to_string(),
            1 => "1 argument".to_string(),
            n => format!("{n} arguments"),
        };
        ReplError::new(Kind::Usage, format!("`:{}` takes {}, got {got}", self.name, describe(info)))
            .help(format!("write `{}`", format!(":{} {info}", self.name).trim_end()))
    }

    /// The optional count of `:step N` / `:run N`: a whole number ≥ 1.
    pub fn count(&self) -> Result<Option<usize>, ReplError> {
        self.at_most(1)?;
        match self.args.first() {
            None => Ok(None),
            Some(a) => match a.parse::<usize>() {
                Ok(n) if n >= 1 => Ok(Some(n)),
                _ => Err(ReplError::new(Kind::Value, format!("`{a}` is not a number of iterations"))
                    .help(format!("write a whole number ≥ 1, e.g. `:{} 10`", self.name))),
            },
        }
    }
}

fn describe(args: &str) -> String {
    if args.is_empty() {
        return "no argument".into();
    }
    format!("`{args}`")
}

/// `:help` or `:help CMD`.
pub fn help(topic: Option<&str>) -> Result<String, ReplError> {
    match topic {
        None => {
            let mut out = String::from("commands (a line without `:` is a declaration of the language):\n");
            for c in COMMANDS {
                let head = format!(":{} {}", c.name, c.args);
                out.push_str(&format!("  {:<22} {}\n", head.trim_end(), c.help));
            }
            Ok(out)
        }
        Some(t) => {
            let t = t.trim_start_matches(':').trim_end_matches('!');
            let info = find(t).ok_or_else(|| {
                let help = did_you_mean(t, COMMANDS.iter().map(|c| c.name))
                    .map(|c| format!("did you mean `:help {c}`?"))
                    .unwrap_or_else(|| "`:help` lists the commands".into());
                ReplError::new(Kind::UnknownCommand, format!("no command `:{t}`")).help(help)
            })?;
            Ok(format!(":{} {}\n  {}\n", info.name, info.args, info.help).replace(" \n", "\n"))
        }
    }
}
