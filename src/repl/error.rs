//! What can go wrong at the prompt: every error has a kind, one line saying what, and a
//! help line with the fix. An error leaves the session as it was.

/// The kinds of REPL errors (a declaration's errors are the checker's own diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A `:name` that is no command.
    UnknownCommand,
    /// Too many or too few arguments.
    Usage,
    /// A task, constraint, object, field, section or event kind that is not declared.
    UnknownName,
    /// A stack edit the stack cannot make (already in, not in, at the top …).
    Stack,
    /// A value that is not a number, or not in its range.
    Value,
    /// A declaration the checker rejects (its diagnostics say why).
    Declaration,
    /// Nothing to run: the script does not check yet, or nothing is loaded.
    NotRunnable,
    /// The run is over.
    RunOver,
    /// A file that cannot be read or written.
    Io,
    /// `:undo` with nothing to undo.
    Undo,
    /// A change that would alter the run so far in a way its edits no longer fit.
    Replay,
}

impl Kind {
    pub const ALL: [Kind; 11] = [
        Kind::UnknownCommand,
        Kind::Usage,
        Kind::UnknownName,
        Kind::Stack,
        Kind::Value,
        Kind::Declaration,
        Kind::NotRunnable,
        Kind::RunOver,
        Kind::Io,
        Kind::Undo,
        Kind::Replay,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::UnknownCommand => "unknown_command",
            Kind::Usage => "usage",
            Kind::UnknownName => "unknown_name",
            Kind::Stack => "stack",
            Kind::Value => "value",
            Kind::Declaration => "declaration",
            Kind::NotRunnable => "not_runnable",
            Kind::RunOver => "run_over",
            Kind::Io => "io",
            Kind::Undo => "undo",
            Kind::Replay => "replay",
        }
    }
}

#[derive(Clone, Debug)]
pub struct ReplError {
    pub kind: Kind,
    pub message: String,
    pub help: Option<String>,
    /// The checker's rendered diagnostics, for [`Kind::Declaration`].
    pub detail: Option<String>,
}

impl ReplError {
    pub fn new(kind: Kind, message: impl Into<String>) -> ReplError {
        ReplError { kind, message: message.into(), help: None, detail: None }
    }

    pub fn help(mut self, help: impl Into<String>) -> ReplError {
        self.help = Some(help.into());
        self
    }

    pub fn detail(mut self, detail: String) -> ReplError {
        self.detail = Some(detail);
        self
    }

    /// `error[kind]: message`, the help line, then any diagnostics.
    pub fn render(&self) -> String {
        // What a user typed may be in the message or the help: no control character of it
        // reaches the terminal.
        let mut out = format!("error[{}]: {}\n", self.kind.name(), clean(&self.message));
        if let Some(h) = &self.help {
            out.push_str(&format!("  help: {}\n", clean(h)));
        }
        if let Some(d) = &self.detail {
            out.push_str(d);
        }
        out
    }
}

/// `text` with its control characters escaped (`\x1b` …), line by line, so that the
/// lines of a message stay lines.
pub fn clean(text: &str) -> String {
    text.split('\n').map(crate::diag::escape).collect::<Vec<_>>().join("\n")
}
