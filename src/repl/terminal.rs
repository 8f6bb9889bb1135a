//! The two ways to drive a [`Repl`]: a terminal (rustyline: completion, hints, history,
//! multi-line input while a bracket is open, Ctrl-C) or piped lines (plain output, no
//! prompt).
//!
//! On a terminal, Ctrl-C at the prompt is a key rustyline reads (it cancels the line; a
//! second one at an empty prompt says how to leave); Ctrl-C while a command runs is a
//! SIGINT, which sets the REPL's stop flag instead of ending the process: the command stops
//! at the start of its next step and the prompt comes back.

use super::Repl;
use super::complete::{self, Words};
use rustyline::completion::{Completer, FilenameCompleter, Pair};
use rustyline::error::ReadlineError;
use rustyline::highlight::Highlighter;
use rustyline::hint::Hinter;
use rustyline::validate::{ValidationContext, ValidationResult, Validator};
use rustyline::{Context, Editor, Helper};
use std::borrow::Cow;
use std::cell::{Cell, RefCell};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::atomic::Ordering;

/// What a second Ctrl-C at an empty prompt prints.
pub const QUIT_HINT: &str = "(to leave, type :quit or press Ctrl-D)";

/// Ctrl-C at the prompt: the first cancels the line (or does nothing at an empty prompt);
/// one at an empty prompt right after another Ctrl-C (at the prompt, or one that stopped a
/// command) says how to leave.
#[derive(Debug, Default)]
pub struct CtrlC {
    armed: bool,
}

impl CtrlC {
    /// Ctrl-C at the prompt, whose line was empty or not: the hint to print, if any.
    pub fn at_prompt(&mut self, line_was_empty: bool) -> Option<&'static str> {
        let hint = line_was_empty && self.armed;
        self.armed = true;
        hint.then_some(QUIT_HINT)
    }

    /// Ctrl-C stopped a command.
    pub fn stopped_a_command(&mut self) {
        self.armed = true;
    }

    /// An input was entered.
    pub fn input(&mut self) {
        self.armed = false;
    }
}

/// The environment variable that names the history file (tests point it into a temporary
/// folder).
pub const HISTORY_VAR: &str = "TASKSEQ_HISTORY";

/// Where the history is kept: `$TASKSEQ_HISTORY`, else `$XDG_STATE_HOME/taskseq/history`,
/// else `~/.local/state/taskseq/history`. `None` when there is no home to keep it in.
pub fn history_path() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    var(HISTORY_VAR)
        .or_else(|| var("XDG_STATE_HOME").map(|d| d.join("taskseq/history")))
        .or_else(|| var("HOME").map(|h| h.join(".local/state/taskseq/history")))
}

/// Reads piped lines until the end; an input whose brackets are still open goes on to the
/// next line. `echo` prints each input after `> ` (the golden transcripts). Returns
/// whether every input succeeded.
pub fn piped(repl: &mut Repl, input: impl BufRead, out: &mut dyn Write, echo: bool) -> std::io::Result<bool> {
    let mut all_ok = true;
    let mut buffer = String::new();
    let mut lines = input.lines();
    loop {
        let line = lines.next().transpose()?;
        let end = line.is_none();
        let mut next = None;
        if let Some(l) = line {
            // A command ends an unfinished declaration (its error says what is open).
            if !buffer.is_empty() && l.trim_start().starts_with(':') {
                next = Some(l);
            } else {
                if !buffer.is_empty() {
                    buffer.push('\n');
                }
                buffer.push_str(&l);
                if !complete::complete_input(&buffer) {
                    continue;
                }
            }
        }
        for input in [Some(std::mem::take(&mut buffer)), next].into_iter().flatten() {
            if input.trim().is_empty() {
                continue;
            }
            if echo {
                for (i, l) in input.lines().enumerate() {
                    writeln!(out, "{} {l}", if i == 0 { ">" } else { "." })?;
                }
            }
            let reply = repl.exec(&input);
            out.write_all(reply.text.as_bytes())?;
            all_ok &= reply.ok;
            if reply.quit {
                return Ok(all_ok);
            }
        }
        if end {
            break;
        }
    }
    out.write_all(repl.exec(":quit").text.as_bytes())?;
    Ok(all_ok)
}

/// The rustyline helper: completion, hints, and "unfinished while a bracket is open".
pub struct PromptHelper {
    words: Rc<RefCell<Words>>,
    files: FilenameCompleter,
    /// Whether the line is empty, as the last hint saw it (rustyline asks for a hint at
    /// every change of the line), for what Ctrl-C at the prompt does.
    empty: Rc<Cell<bool>>,
}

impl Completer for PromptHelper {
    type Candidate = Pair;

    fn complete(&self, line: &str, pos: usize, ctx: &Context<'_>) -> rustyline::Result<(usize, Vec<Pair>)> {
        let cmd = line.trim_start();
        if [":trace ", ":save ", ":trace! ", ":save! ", ":load "].iter().any(|c| cmd.starts_with(c)) {
            return self.files.complete(line, pos, ctx);
        }
        let (start, words) = complete::complete(line, pos, &self.words.borrow());
        Ok((start, words.into_iter().map(|w| Pair { display: w.clone(), replacement: w }).collect()))
    }
}

impl Hinter for PromptHelper {
    type Hint = String;

    fn hint(&self, line: &str, pos: usize, _ctx: &Context<'_>) -> Option<String> {
        self.empty.set(line.is_empty());
        complete::hint(line, pos)
    }
}

impl Highlighter for PromptHelper {
    fn highlight_hint<'h>(&self, hint: &'h str) -> Cow<'h, str> {
        Cow::Owned(format!("\x1b[2m{hint}\x1b[0m"))
    }
}

impl Validator for PromptHelper {
    fn validate(&self, ctx: &mut ValidationContext) -> rustyline::Result<ValidationResult> {
        Ok(if complete::complete_input(ctx.input()) {
            ValidationResult::Valid(None)
        } else {
            ValidationResult::Incomplete
        })
    }
}

impl Helper for PromptHelper {}

/// The interactive loop. Ctrl-C cancels the line, or stops the command that runs; Ctrl-D
/// (or `:quit`) leaves.
pub fn interactive(repl: &mut Repl, banner: &str) -> rustyline::Result<()> {
    let config = rustyline::Config::builder()
        .auto_add_history(true)
        .history_ignore_dups(true)?
        .completion_type(rustyline::CompletionType::List)
        .build();
    let mut rl: Editor<PromptHelper, rustyline::history::DefaultHistory> = Editor::with_config(config)?;
    let words = Rc::new(RefCell::new(repl.words()));
    let empty = Rc::new(Cell::new(true));
    rl.set_helper(Some(PromptHelper { words: words.clone(), files: FilenameCompleter::new(), empty: empty.clone() }));
    let history = history_path();
    if let Some(h) = &history {
        // No history yet is the normal first start; a FIFO or a device is never opened.
        if super::script::readable(h).is_ok() {
            let _ = rl.load_history(h);
        }
    }
    // While a command runs the terminal is in its normal mode, where Ctrl-C is a SIGINT:
    // it sets the stop flag (rustyline reads Ctrl-C at the prompt as a key).
    let stop = repl.stop_flag();
    let handler = signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone());
    if let Err(e) = &handler {
        eprintln!("warning: Ctrl-C will end the session, not the command: {e}");
    }
    print!("{banner}");
    println!("Type :help for the commands, Tab to complete, Ctrl-C to stop a command, Ctrl-D to leave.");
    let mut ctrl_c = CtrlC::default();
    let result = loop {
        empty.set(true);
        match rl.readline("taskseq> ") {
            Ok(line) => {
                ctrl_c.input();
                // A SIGINT that came while the prompt was shown (`kill -INT`) stops nothing.
                stop.store(false, Ordering::SeqCst);
                let reply = repl.exec(&line);
                stop.store(false, Ordering::SeqCst);
                if reply.interrupted {
                    ctrl_c.stopped_a_command();
                }
                print!("{}", reply.text);
                let _ = std::io::stdout().flush();
                *words.borrow_mut() = repl.words();
                if reply.quit {
                    break Ok(());
                }
            }
            Err(ReadlineError::Interrupted) => {
                if let Some(hint) = ctrl_c.at_prompt(empty.get()) {
                    println!("{hint}");
                }
            }
            Err(ReadlineError::Eof) => break Ok(()),
            Err(e) => break Err(e),
        }
    };
    if let Ok(id) = handler {
        signal_hook::low_level::unregister(id);
    }
    print!("{}", repl.exec(":quit").text);
    if let Some(h) = &history {
        // A missing folder is reported by the write below.
        let _ = crate::output::make_parent(h);
        let entries: Vec<String> = rl.history().iter().cloned().collect();
        if let Err(e) = repl.keep_history(h, &entries) {
            eprintln!("warning: {e}");
        }
    }
    result
}
