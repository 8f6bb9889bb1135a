//! Completion, hints and the "is this input finished?" test, as plain functions over the
//! words a session knows (the terminal helper and the tests share them).

use super::command::{COMMANDS, find};
use crate::vocab::{EventKind, Section, Word};

/// Every word the prompt can complete.
#[derive(Clone, Debug, Default)]
pub struct Words {
    pub tasks: Vec<String>,
    pub constraints: Vec<String>,
    pub objects: Vec<String>,
}

/// The language's keywords and the words of its settings and actions.
pub const KEYWORDS: &[&str] = &[
    "let",
    "task",
    "constraint",
    "object",
    "stack",
    "protect",
    "scenario",
    "expect",
    "variant",
    "import",
    "at",
    "off",
    "gain",
    "tol",
    "weight",
    "threshold",
    "push",
    "remove",
    "swap",
    "set",
    "move",
    "to",
    "over",
    "not",
    "no",
    "never",
    "violated",
    "event",
    "final_stack",
];

/// `:until done`: the end of the run, not an event.
pub const UNTIL_END: &str = "done";

/// What `:until` waits for: every event kind, or the end of the run.
pub fn until() -> Vec<&'static str> {
    EventKind::WORDS.iter().copied().chain([UNTIL_END]).collect()
}

fn builtins() -> impl Iterator<Item = &'static str> {
    crate::check::builtins::BUILTINS.iter().map(|b| b.name)
}

fn sections() -> impl Iterator<Item = &'static str> {
    Section::WORDS.iter().copied()
}

/// How many brackets are still open (outside strings and comments); negative when more
/// close than open.
pub fn open_brackets(text: &str) -> i64 {
    let (mut depth, mut chars) = (0i64, text.chars().peekable());
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                for d in chars.by_ref() {
                    if d == '"' || d == '\n' {
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'/') => {
                for d in chars.by_ref() {
                    if d == '\n' {
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                let mut star = false;
                for d in chars.by_ref() {
                    if star && d == '/' {
                        break;
                    }
                    star = d == '*';
                }
            }
            '{' | '[' | '(' => depth += 1,
            '}' | ']' | ')' => depth -= 1,
            _ => {}
        }
    }
    depth
}

/// Whether an input is finished: a command always is; a declaration when every bracket
/// it opened is closed.
pub fn complete_input(text: &str) -> bool {
    text.trim_start().starts_with(':') || open_brackets(text) <= 0
}

/// The start of the word under the cursor and its candidates.
pub fn complete(line: &str, pos: usize, words: &Words) -> (usize, Vec<String>) {
    let before = &line[..pos.min(line.len())];
    let start = before.rfind(|c: char| !(c.is_alphanumeric() || "_.:".contains(c))).map_or(0, |i| i + 1);
    let word = &before[start..];
    let candidates: Vec<String> = if let Some(cmd) = before.trim_start().strip_prefix(':') {
        match cmd.split_once(char::is_whitespace) {
            None => COMMANDS.iter().map(|c| format!(":{}", c.name)).collect(),
            Some((name, _)) => arguments(name, words),
        }
    } else {
        KEYWORDS
            .iter()
            .copied()
            .chain(builtins())
            .chain(sections())
            .map(String::from)
            // The standard library's modules, from the embedded files.
            .chain(crate::stdlib::FILES.iter().map(|(name, _)| format!("std.{name}")))
            .chain(words.tasks.iter().chain(&words.constraints).chain(&words.objects).cloned())
            .collect()
    };
    let mut out: Vec<String> = candidates.into_iter().filter(|c| c.starts_with(word) && c != word).collect();
    out.sort();
    out.dedup();
    (start, out)
}

fn arguments(command: &str, w: &Words) -> Vec<String> {
    let tasks = w.tasks.clone();
    match command {
        "push" | "remove" | "swap" | "up" | "down" | "protect" => tasks,
        "show" => tasks.into_iter().chain(w.constraints.iter().cloned()).chain(w.objects.iter().cloned()).collect(),
        "set" => {
            let mut v: Vec<String> = vec![];
            for t in &w.tasks {
                v.extend([format!("{t}.gain"), format!("{t}.tol")]);
            }
            for c in &w.constraints {
                v.extend([format!("{c}.weight"), format!("{c}.threshold")]);
            }
            for s in crate::check::builtins::SETTINGS {
                v.push(format!("{}.{}", s.section, s.param.name));
            }
            v
        }
        "until" => until().into_iter().map(str::to_string).collect(),
        "help" => COMMANDS.iter().map(|c| c.name.to_string()).collect(),
        "trace" => vec!["off".into()],
        _ => vec![],
    }
}

/// A grey hint after the cursor: the rest of a command's name and its arguments.
pub fn hint(line: &str, pos: usize) -> Option<String> {
    if pos < line.len() {
        return None;
    }
    let cmd = line.trim_start().strip_prefix(':')?;
    match cmd.split_once(' ') {
        None => {
            let mut matching = COMMANDS.iter().filter(|c| c.name.starts_with(cmd));
            let c = matching.next()?;
            if matching.next().is_some() && c.name != cmd {
                return None;
            }
            let rest = &c.name[cmd.len()..];
            Some(if c.args.is_empty() { rest.to_string() } else { format!("{rest} {}", c.args) })
        }
        Some((name, "")) => find(name).map(|c| c.args.to_string()).filter(|a| !a.is_empty()),
        _ => None,
    }
}
