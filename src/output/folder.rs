//! An output of several files in one folder (a sweep, a merge, a plot): each file written
//! through a handle on the folder, so nothing planted inside it can redirect a write.

use super::handle::{Pending, open_dir};
use super::{FileId, ForceHint, Output, OutputError};
use cap_std::fs::Dir;
use std::path::{Path, PathBuf};

/// The file that marks a folder as taskseq's output (a rerun may write into it again).
pub const MARKER: &str = ".taskseq-output";

/// A folder being written.
pub struct Folder<'a> {
    out: &'a Output,
    dir: Dir,
    path: PathBuf,
    written: Vec<PathBuf>,
    /// The folder was made by this output: removed again if nothing was written into it.
    created: bool,
    finished: bool,
}

impl<'a> Folder<'a> {
    /// Refuses an empty path, a symlink, anything but a folder, an input of the session (a
    /// shard being merged), a folder where one of the `names` to be written is an input or
    /// not a file, and a folder holding files taskseq did not write (unless `force`) — all
    /// before anything is written; creates a missing folder.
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
        let mut created = false;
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
                std::fs::create_dir_all(path).map_err(|e| OutputError::io(path, e))?;
                created = true;
            }
            Err(e) => return Err(OutputError::io(path, e)),
        }
        let dir = open_dir(path)?;
        let f = Folder { out, dir, path: path.to_path_buf(), written: vec![], created, finished: false };
        for name in names {
            f.check(name)?;
        }
        if !force && !ours(&f.dir).map_err(|e| OutputError::io(path, e))? {
            return Err(OutputError::refused(path, "the folder holds files taskseq did not write").help(match hint {
                ForceHint::Flag => "choose a new or empty folder, or pass --force to write into it".to_string(),
                ForceHint::Bang(c) => format!("choose a new or empty folder, or `:{c}!` to write into it"),
            }));
        }
        Ok(f)
    }

    /// Refuses `name` when what is there now is an input or not a file (a symlink is fine:
    /// it is replaced).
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

    /// Marks the folder as taskseq's (a rerun may write into it again), last: a command that
    /// fails leaves no marker. Returns the files written.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let files = std::mem::take(&mut self.written);
        self.file(MARKER, b"This folder was written by taskseq; a rerun may replace its files.\n")?;
        self.finished = true;
        Ok(files)
    }

    /// Writes the file `name` (a plain name: no folder, no `..`) whole, or not at all. A
    /// symlink planted at `name` is replaced, never followed.
    pub fn file(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let mut p = self.stream(name)?;
        p.write_all(bytes)?;
        let path = p.path().to_path_buf();
        p.commit()?;
        self.written.push(path);
        Ok(())
    }

    /// Starts the file `name` to be written as it goes (a sweep's rows), through the
    /// folder's handle: nothing is at `name` until [`Pending::commit`].
    pub fn stream(&self, name: &str) -> Result<Pending, OutputError> {
        let path = self.path.join(name);
        let plain = !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\', '\0']);
        if !plain {
            return Err(OutputError::refused(&path, format!("`{name}` is not a plain file name")));
        }
        let dir = self.dir.try_clone().map_err(|e| OutputError::io(&path, e))?;
        if dir.symlink_metadata(name).is_ok_and(|m| m.file_type().is_symlink()) {
            dir.remove_file(name).map_err(|e| OutputError::io(&path, e))?;
        }
        Pending::in_dir(self.out, dir, name.into(), &path, None, true, ForceHint::Flag)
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

/// Is the folder empty, or marked as taskseq's output?
fn ours(dir: &Dir) -> std::io::Result<bool> {
    let mut empty = true;
    for e in dir.entries()? {
        let e = e?;
        if e.file_name() == MARKER {
            return Ok(true);
        }
        empty = false;
    }
    Ok(empty)
}

impl Drop for Folder<'_> {
    /// A folder this output made and nothing was written into is removed again.
    fn drop(&mut self) {
        if self.created && !self.finished && self.written.is_empty() {
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}
