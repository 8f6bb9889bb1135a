//! An output of several files in one folder (a sweep, a merge, a plot): each file written
//! through a handle on the folder, so nothing planted inside it can redirect a write, and
//! a ledger (the marker file) of what taskseq wrote there, file by file.

use super::handle::{Pending, open_dir};
use super::{FileId, ForceHint, Output, OutputError};
use cap_std::fs::Dir;
use std::path::{Path, PathBuf};

/// The ledger that marks a folder as taskseq's output: one line per file taskseq wrote,
/// with its size and modification time, so a later command may replace exactly those
/// files as they were written, and nothing a user put or changed there.
pub const MARKER: &str = ".taskseq-output";

const LEDGER_HEAD: &str = "This folder was written by taskseq; each line below is a file it wrote (size, mtime, name).";

/// A folder being written.
pub struct Folder<'a> {
    out: &'a Output,
    dir: Dir,
    path: PathBuf,
    written: Vec<PathBuf>,
    /// The ledger's entries still true of the folder, and the names written since.
    ledger: Vec<Entry>,
    /// The folders this output made (the deepest last): removed again if the command
    /// writes nothing.
    created: Vec<PathBuf>,
    finished: bool,
}

/// One file of the ledger.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Entry {
    name: String,
    len: u64,
    mtime: (i64, i64),
}

impl Entry {
    #[cfg(unix)]
    fn of(name: &str, m: &cap_std::fs::Metadata) -> Entry {
        use cap_std::fs::MetadataExt;
        Entry { name: name.to_string(), len: m.len(), mtime: (m.mtime(), m.mtime_nsec()) }
    }

    fn parse(line: &str) -> Option<Entry> {
        let mut it = line.splitn(4, ' ');
        let len = it.next()?.parse().ok()?;
        let (s, ns) = (it.next()?.parse().ok()?, it.next()?.parse().ok()?);
        Some(Entry { name: it.next()?.to_string(), len, mtime: (s, ns) })
    }

    fn line(&self) -> String {
        format!("{} {} {} {}\n", self.len, self.mtime.0, self.mtime.1, self.name)
    }
}

impl<'a> Folder<'a> {
    /// Refuses an empty path, a symlink, anything but a folder, an input of the session (a
    /// shard being merged), a folder where one of the `names` to be written is an input or
    /// not a file, and (unless `force`) a folder holding anything taskseq did not write —
    /// all before anything is written; creates a missing folder.
    pub(super) fn open(
        out: &'a Output,
        path: &Path,
        names: &[&str],
        force: bool,
        hint: ForceHint,
    ) -> Result<Folder<'a>, OutputError> {
        if path.as_os_str().is_empty() {
            return Err(
                OutputError::refused(path, "the folder's path is empty").help("name a folder, e.g. `--out results`")
            );
        }
        let mut created = vec![];
        match std::fs::symlink_metadata(path) {
            Ok(m) if m.file_type().is_symlink() => {
                return Err(OutputError::refused(path, "it is a symlink").help("give the path of the folder itself"));
            }
            Ok(m) if !m.is_dir() => {
                return Err(OutputError::refused(path, "it is a file, not a folder").help("name a new or empty folder"));
            }
            Ok(m) if out.is_input(FileId::of(&m)) => {
                return Err(OutputError::refused(path, "it is an input of this command (a folder it reads)")
                    .help("write into another folder"));
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                created = missing(path);
                std::fs::create_dir_all(path).map_err(|e| OutputError::io(path, e))?;
            }
            Err(e) => return Err(OutputError::io(path, e)),
        }
        let dir = open_dir(path)?;
        let ledger = read_ledger(&dir);
        let mut f = Folder { out, dir, path: path.to_path_buf(), written: vec![], ledger, created, finished: false };
        for name in names {
            f.check(name)?;
        }
        let foreign = f.foreign(names).map_err(|e| OutputError::io(path, e))?;
        if let Some(name) = foreign.first().filter(|_| !force) {
            let more = if foreign.len() > 1 { format!(" (and {} more)", foreign.len() - 1) } else { String::new() };
            return Err(OutputError::refused(
                path,
                format!(
                    "the folder holds files taskseq did not write, or changed since: `{}`{more}",
                    super::shown(Path::new(name))
                ),
            )
            .help(match hint {
                ForceHint::Flag => "choose a new or empty folder, or pass --force to write into it".to_string(),
                ForceHint::Bang(c) => format!("choose a new or empty folder, or `:{c}!` to write into it"),
            }));
        }
        Ok(f)
    }

    /// Refuses `name` when what is there now is an input or not a file (a symlink is
    /// replaced, never followed).
    fn check(&self, name: &str) -> Result<(), OutputError> {
        let path = self.path.join(name);
        match self.dir.symlink_metadata(name) {
            Ok(m) if m.file_type().is_symlink() => Ok(()),
            Ok(m) if !m.is_file() => Err(OutputError::refused(&path, "it is not a regular file")),
            Ok(m) if self.out.is_input(FileId::of_cap(&m)) => {
                Err(OutputError::refused(&path, "it is an input of this session (the script or one of its imports)")
                    .help("write into another folder"))
            }
            _ => Ok(()),
        }
    }

    /// The entries of the folder taskseq did not write (or that changed since it did),
    /// after the temporary files a killed command left for the files of `names` are removed.
    fn foreign(&mut self, names: &[&str]) -> std::io::Result<Vec<String>> {
        let mut foreign = vec![];
        let mut still = vec![];
        for e in self.dir.entries()? {
            let e = e?;
            let name = e.file_name().to_string_lossy().to_string();
            if name == MARKER {
                continue;
            }
            if names.iter().any(|n| name.starts_with(&format!(".{n}.")) && name.ends_with(".partial")) {
                let _ = self.dir.remove_file(&name);
                continue;
            }
            let now = self.dir.symlink_metadata(&name).ok().filter(|m| m.is_file()).map(|m| Entry::of(&name, &m));
            match now.filter(|n| self.ledger.contains(n)) {
                Some(n) => still.push(n),
                None => foreign.push(name),
            }
        }
        self.ledger = still;
        foreign.sort();
        Ok(foreign)
    }

    /// Writes the ledger, last: a command that fails leaves none. Returns the files written.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let mut text = format!("{LEDGER_HEAD}\n");
        for e in &self.ledger {
            text.push_str(&e.line());
        }
        let files = std::mem::take(&mut self.written);
        self.file(MARKER, text.as_bytes())?;
        self.finished = true;
        Ok(files)
    }

    /// Writes the file `name` (a plain name: no folder, no `..`) whole, or not at all.
    pub fn file(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let mut p = self.stream(name)?;
        p.write_all(bytes)?;
        self.commit(p)
    }

    /// Starts the file `name` to be written as it goes (a sweep's rows), through the
    /// folder's handle: nothing is at `name` until [`Folder::commit`].
    pub fn stream(&self, name: &str) -> Result<Pending, OutputError> {
        let path = self.path.join(name);
        let plain = !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\', '\0', '\n']);
        if !plain {
            return Err(OutputError::refused(&path, format!("`{name}` is not a plain file name")));
        }
        let dir = self.dir.try_clone().map_err(|e| OutputError::io(&path, e))?;
        if dir.symlink_metadata(name).is_ok_and(|m| m.file_type().is_symlink()) {
            dir.remove_file(name).map_err(|e| OutputError::io(&path, e))?;
        }
        Pending::in_dir(self.out, dir, name.into(), &path, None, true, ForceHint::Flag)
    }

    /// Renames a streamed file into place and enters it in the ledger.
    pub fn commit(&mut self, p: Pending) -> Result<(), OutputError> {
        let path = p.path().to_path_buf();
        let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        p.commit()?;
        if name != MARKER {
            self.ledger.retain(|e| e.name != name);
            if let Ok(m) = self.dir.symlink_metadata(&name) {
                self.ledger.push(Entry::of(&name, &m));
            }
            self.written.push(path);
        }
        Ok(())
    }

    /// The folder's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The files written so far, in order.
    pub fn written(&self) -> &[PathBuf] {
        &self.written
    }
}

/// The folders `create_dir_all(path)` will make, outermost first.
fn missing(path: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut p = Some(path);
    while let Some(d) = p.filter(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err()) {
        out.push(d.to_path_buf());
        p = d.parent();
    }
    out.reverse();
    out
}

/// The ledger of an earlier output, when the folder has one.
fn read_ledger(dir: &Dir) -> Vec<Entry> {
    let Ok(text) = dir.read_to_string(MARKER) else { return vec![] };
    text.lines().skip(1).filter_map(Entry::parse).collect()
}

impl Drop for Folder<'_> {
    /// The folders this output made are removed again if nothing was written into them.
    fn drop(&mut self) {
        if !self.finished && self.written.is_empty() {
            for d in self.created.iter().rev() {
                if std::fs::remove_dir(d).is_err() {
                    break;
                }
            }
        }
    }
}
