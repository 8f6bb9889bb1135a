//! The one writer of files: every file a command or the REPL writes goes through here.
//!
//! The rules, for every output (a trace, `fmt --write`, a sweep's folder, `merge --out`, a
//! plot folder, the REPL's `:save`, `:trace` and history):
//!
//! * never an input of the session (the script or any import, compared by file identity,
//!   so a hard link or another spelling of the path is caught too), never a symlink, never
//!   anything but a regular file (a FIFO, a device, a folder);
//! * atomic: the bytes go into an exclusive temporary file beside the target, opened
//!   through a handle on the target's folder (no symlink followed), flushed to disk, then
//!   renamed over the target — a failed write leaves the old file whole and no new one;
//!   the rename replaces only what was checked when the output started (nothing, or the
//!   same file unchanged): a file that appeared or changed there since (during a long
//!   trace) is left whole, and the output lands beside it as `NAME.taskseq-N`;
//! * an existing file that taskseq did not write (by this session, or by an earlier run
//!   whose output it recognises) is replaced only when asked explicitly (`--force`,
//!   `:save!`); the replaced file's mode, and its owner where the system allows, are kept;
//! * the name of a file inside an output folder is a plain name chosen by the program,
//!   never a path taken from data.

mod folder;
mod handle;
mod trace;

pub use folder::{Folder, MARKER};
pub use handle::Pending;
pub use trace::{Incomplete, TraceFile};

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Why an output was not written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A rule of this module refused the target.
    #[error("cannot write `{path}`: {why}")]
    Refused { path: String, why: String, help: Option<String> },
    /// The system refused.
    #[error("cannot write `{path}`: {err}")]
    Io { path: String, err: std::io::Error },
    /// A file appeared at the path, or the file there changed, while the output was being
    /// written: it is left as it is, and the output is kept beside it in `kept`.
    #[error("`{path}` {why} since taskseq started writing it: left as it is; the new file is `{kept}`")]
    Kept { path: String, kept: String, why: &'static str },
}

impl OutputError {
    pub(crate) fn refused(path: &Path, why: impl Into<String>) -> OutputError {
        OutputError::Refused { path: shown(path), why: why.into(), help: None }
    }

    pub(crate) fn io(path: &Path, err: std::io::Error) -> OutputError {
        OutputError::Io { path: shown(path), err }
    }

    fn help(mut self, text: impl Into<String>) -> OutputError {
        if let OutputError::Refused { help, .. } = &mut self {
            *help = Some(text.into());
        }
        self
    }

    /// The fix, when one is known (`--force`, another path).
    pub fn help_text(&self) -> Option<&str> {
        match self {
            OutputError::Refused { help, .. } => help.as_deref(),
            OutputError::Io { .. } => None,
            OutputError::Kept { .. } => Some("compare the two files and keep the one you want"),
        }
    }

    /// The error and its fix on one line each, as the CLI and the REPL print them.
    pub fn render(&self) -> String {
        match self.help_text() {
            Some(h) => format!("{self}\n  help: {h}"),
            None => self.to_string(),
        }
    }
}

/// A path as printed in a message: control characters escaped, so a hostile name cannot
/// drive the terminal.
pub fn shown(path: &Path) -> String {
    crate::diag::escape(&path.to_string_lossy()).into_owned()
}

/// A file on disk, by identity: the same file under any name or link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileId {
    dev: u64,
    ino: u64,
}

impl FileId {
    #[cfg(unix)]
    pub fn of(meta: &std::fs::Metadata) -> FileId {
        use std::os::unix::fs::MetadataExt;
        FileId { dev: meta.dev(), ino: meta.ino() }
    }

    #[cfg(unix)]
    pub(crate) fn of_cap(meta: &cap_std::fs::Metadata) -> FileId {
        use cap_std::fs::MetadataExt;
        FileId { dev: meta.dev(), ino: meta.ino() }
    }
}

/// A file as this session left it: its identity, size and modification time. A file the
/// session wrote and someone changed since, or a new file that reuses a freed inode, no
/// longer matches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Stamp {
    id: FileId,
    len: u64,
    mtime: (i64, i64),
}

impl Stamp {
    #[cfg(unix)]
    pub(crate) fn of(meta: &std::fs::Metadata) -> Stamp {
        use std::os::unix::fs::MetadataExt;
        Stamp { id: FileId::of(meta), len: meta.len(), mtime: (meta.mtime(), meta.mtime_nsec()) }
    }

    #[cfg(unix)]
    fn of_cap(meta: &cap_std::fs::Metadata) -> Stamp {
        use cap_std::fs::MetadataExt;
        Stamp { id: FileId::of_cap(meta), len: meta.len(), mtime: (meta.mtime(), meta.mtime_nsec()) }
    }
}

/// What is being written: how an earlier output of the same kind is recognised (so a rerun
/// may replace it), and how the user asks to replace anything else.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `run --trace` or `:trace`: JSON Lines (a header with `schema`) or CSV (`it,t,…`).
    Trace,
    /// A script written by the REPL's `:save`.
    SavedScript,
    /// The REPL's history file.
    History,
}

impl Kind {
    /// Is `head` (the first bytes of an existing file) an output of this kind?
    fn recognises(self, head: &[u8]) -> bool {
        let head = String::from_utf8_lossy(head);
        match self {
            Kind::Trace => head.starts_with("{\"schema\":") || head.starts_with("it,t,"),
            Kind::SavedScript => head.starts_with(SAVED_MARK),
            // rustyline's own header line.
            Kind::History => head.starts_with("#V2"),
        }
    }
}

/// The first line of every script the REPL saves.
pub const SAVED_MARK: &str = "// Saved by `taskseq repl`";

/// How the user asks to replace a file taskseq did not write, for the refusal's help.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForceHint {
    /// A command-line option: `--force`.
    Flag,
    /// The REPL's `:save!` / `:trace!`.
    Bang(&'static str),
}

impl ForceHint {
    fn help(self) -> String {
        match self {
            ForceHint::Flag => "pass --force to replace it, or write to another path".into(),
            ForceHint::Bang(cmd) => format!("`:{cmd}! PATH` replaces it; or choose another path"),
        }
    }
}

/// The writer of one session: it knows the session's inputs, and the files it made itself.
#[derive(Debug, Default)]
pub struct Output {
    inputs: Vec<FileId>,
    made: Arc<Mutex<Vec<Stamp>>>,
}

impl Output {
    /// A writer that will never write over any of `inputs` (the script and its imports).
    pub fn new(inputs: &[PathBuf]) -> Output {
        let mut out = Output::default();
        out.protect(inputs);
        out
    }

    /// Adds files to the inputs nothing may be written over (a `:load`ed script).
    pub fn protect(&mut self, inputs: &[PathBuf]) {
        for id in inputs.iter().filter_map(|p| std::fs::metadata(p).ok()).map(|m| FileId::of(&m)) {
            // Asked at every REPL input: the list stays one entry per file.
            if !self.inputs.contains(&id) {
                self.inputs.push(id);
            }
        }
    }

    pub(crate) fn is_input(&self, id: FileId) -> bool {
        self.inputs.contains(&id)
    }

    /// Is the file as this session wrote it (not changed since, not a reused inode)?
    pub(crate) fn made_here(&self, meta: &cap_std::fs::Metadata) -> bool {
        let stamp = Stamp::of_cap(meta);
        self.made.lock().is_ok_and(|m| m.contains(&stamp))
    }

    /// Starts writing the file `path` (see the module's rules); nothing is at `path` until
    /// [`Pending::commit`]. `force` replaces a file taskseq did not write.
    pub fn file(&self, path: &Path, kind: Kind, force: bool, hint: ForceHint) -> Result<Pending, OutputError> {
        Pending::start(self, path, kind, force, hint)
    }

    /// Writes `bytes` to `path` whole, or not at all.
    pub fn write(
        &self,
        path: &Path,
        kind: Kind,
        force: bool,
        hint: ForceHint,
        bytes: &[u8],
    ) -> Result<(), OutputError> {
        let mut p = self.file(path, kind, force, hint)?;
        p.write_all(bytes)?;
        p.commit()
    }

    /// Opens the folder `path` for an output of the files `names` (created when missing);
    /// every rule is checked for each of them before anything is written.
    /// [`Folder::finish`] marks it as taskseq's.
    pub fn folder(&self, path: &Path, names: &[&str], force: bool, hint: ForceHint) -> Result<Folder<'_>, OutputError> {
        Folder::open(self, path, names, force, hint)
    }

    /// `fmt --write`: rewrites an input in place with `text` (a symlink is written through to
    /// its file; mode and owner kept; a file with other hard links is rewritten in place, so
    /// every link sees the new text). Returns whether anything changed.
    pub fn rewrite(&self, path: &Path, text: &[u8]) -> Result<bool, OutputError> {
        handle::rewrite(path, text)
    }
}

/// Refuses what no output may be: an empty path, a path naming no file.
fn split(path: &Path) -> Result<(PathBuf, std::ffi::OsString), OutputError> {
    if path.as_os_str().is_empty() {
        return Err(OutputError::refused(path, "the path is empty").help("name a file, e.g. `out/run.jsonl`"));
    }
    let name =
        path.file_name().ok_or_else(|| OutputError::refused(path, "it names no file (it ends in `..` or `/`)"))?;
    if path.to_string_lossy().ends_with('/') {
        return Err(OutputError::refused(path, "it names a folder, not a file"));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    Ok((dir.to_path_buf(), name.to_os_string()))
}

/// What a file is when it is not a regular file, for a refusal: the import sandbox's
/// words, and a symlink (which an output never follows).
fn kind_of(t: cap_std::fs::FileType) -> &'static str {
    if t.is_symlink() {
        return "a symlink";
    }
    crate::check::file_kind(t).unwrap_or("a regular file")
}

/// Makes the folders above `path` that are missing (the REPL's history folder): the one
/// place besides the outputs themselves that creates anything on disk.
pub fn make_parent(path: &Path) -> std::io::Result<()> {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => std::fs::create_dir_all(dir),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;
