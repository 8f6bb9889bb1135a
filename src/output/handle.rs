//! One file being written: an exclusive temporary file opened through a handle on the
//! target's folder, renamed over the target on commit, removed if the write is abandoned.

use super::{FileId, ForceHint, Kind, Output, OutputError, Stamp, kind_of, split};
use cap_std::fs::{Dir, OpenOptions, OpenOptionsExt};
use std::ffi::{OsStr, OsString};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// How many bytes of an existing file are read to recognise an earlier output.
const HEAD: usize = 64;

/// A file being written; nothing is at its path until [`Pending::commit`].
pub struct Pending {
    path: PathBuf,
    dir: Dir,
    name: OsString,
    tmp: OsString,
    file: std::fs::File,
    /// The replaced file's mode and owner.
    keep: Option<Keep>,
    /// What was at the path when it was checked (`None`: nothing): the commit replaces
    /// only that, never a file that appeared or changed since.
    seen: Option<Stamp>,
    made: Arc<Mutex<Vec<Stamp>>>,
    committed: bool,
}

#[derive(Clone, Copy)]
struct Keep {
    mode: u32,
    uid: u32,
    gid: u32,
}

impl Keep {
    #[cfg(unix)]
    fn of(m: &cap_std::fs::Metadata) -> Keep {
        use cap_std::fs::MetadataExt;
        Keep { mode: m.mode() & 0o7777, uid: m.uid(), gid: m.gid() }
    }
}

/// Opens the folder of an output (it must exist).
pub(super) fn open_dir(dir: &Path) -> Result<Dir, OutputError> {
    Dir::open_ambient_dir(dir, cap_std::ambient_authority()).map_err(|e| {
        let e = if e.kind() == std::io::ErrorKind::NotFound {
            std::io::Error::new(e.kind(), format!("there is no folder `{}`", super::shown(dir)))
        } else {
            e
        };
        OutputError::io(dir, e)
    })
}

/// An unpredictable suffix for temporary names.
fn random() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos()));
    h.finish()
}

/// Creates `.NAME.RANDOM.partial` in `dir`, exclusively (never an existing entry).
pub(super) fn create_temp(dir: &Dir, name: &OsStr, path: &Path) -> Result<(OsString, std::fs::File), OutputError> {
    let mut last = None;
    for _ in 0..16 {
        let mut tmp = OsString::from(".");
        tmp.push(name);
        tmp.push(format!(".{:016x}.partial", random()));
        let mut o = OpenOptions::new();
        o.read(true).write(true).create_new(true);
        #[cfg(unix)]
        o.mode(0o600);
        match dir.open_with(&tmp, &o) {
            Ok(f) => return Ok((tmp, f.into_std())),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(OutputError::io(path, e)),
        }
    }
    Err(OutputError::io(path, last.unwrap_or_else(|| std::io::Error::other("no temporary name was free"))))
}

/// Reads the first bytes of `name` without blocking (a FIFO swapped in answers at once).
fn head(dir: &Dir, name: &OsStr) -> std::io::Result<Vec<u8>> {
    let mut o = OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    o.custom_flags(libc::O_NONBLOCK);
    let f = dir.open_with(name, &o)?;
    let mut buf = Vec::with_capacity(HEAD);
    f.into_std().take(HEAD as u64).read_to_end(&mut buf)?;
    Ok(buf)
}

/// Why an existing entry of `dir` may not be replaced by an output of `kind`, if it may not.
pub(super) fn may_replace(
    out: &Output,
    dir: &Dir,
    name: &OsStr,
    path: &Path,
    kind: Option<Kind>,
    force: bool,
    hint: ForceHint,
) -> Result<Option<cap_std::fs::Metadata>, OutputError> {
    let meta = match dir.symlink_metadata(name) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(OutputError::io(path, e)),
    };
    let t = meta.file_type();
    if t.is_symlink() {
        return Err(OutputError::refused(path, "it is a symlink").help("give the path of the file itself"));
    }
    if !t.is_file() {
        return Err(OutputError::refused(path, format!("it is {}, not a regular file", kind_of(t))));
    }
    let id = FileId::of_cap(&meta);
    if out.is_input(id) {
        return Err(OutputError::refused(path, "it is an input of this session (the script or one of its imports)")
            .help("write to another path"));
    }
    if force || out.made_here(&meta) || meta.len() == 0 {
        return Ok(Some(meta));
    }
    let ours = kind.is_some_and(|k| head(dir, name).is_ok_and(|h| k.recognises(&h)));
    if !ours {
        return Err(OutputError::refused(path, "it exists and taskseq did not write it").help(hint.help()));
    }
    Ok(Some(meta))
}

impl Pending {
    pub(super) fn start(
        out: &Output,
        path: &Path,
        kind: Kind,
        force: bool,
        hint: ForceHint,
    ) -> Result<Pending, OutputError> {
        let (dir, name) = split(path)?;
        let dir = open_dir(&dir)?;
        Pending::in_dir(out, dir, name, path, Some(kind), force, hint)
    }

    /// A file `name` of the open folder `dir` (a folder output's files).
    pub(super) fn in_dir(
        out: &Output,
        dir: Dir,
        name: OsString,
        path: &Path,
        kind: Option<Kind>,
        force: bool,
        hint: ForceHint,
    ) -> Result<Pending, OutputError> {
        let existing = may_replace(out, &dir, &name, path, kind, force, hint)?;
        let (tmp, file) = create_temp(&dir, &name, path)?;
        Ok(Pending {
            path: path.to_path_buf(),
            dir,
            name,
            tmp,
            file,
            keep: existing.as_ref().map(Keep::of),
            seen: existing.as_ref().map(Stamp::of_cap),
            made: out.made.clone(),
            committed: false,
        })
    }

    /// The path the file will have.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file (a trace streams its rows into a clone of it).
    pub fn file(&self) -> &std::fs::File {
        &self.file
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), OutputError> {
        self.file.write_all(bytes).map_err(|e| OutputError::io(&self.path, e))
    }

    /// Flushes to disk and renames over the target, with the replaced file's mode and owner
    /// — only when the target is still what was checked when the output started (nothing,
    /// or the same file unchanged). A file that appeared or changed at the path since is left
    /// as it is: the new bytes go to a visible sibling `NAME.taskseq-N`, and the error
    /// ([`OutputError::Kept`]) names both, so nothing is lost.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let io = |e| OutputError::io(&self.path, e);
        finish(&self.file, self.keep).map_err(io)?;
        let placed = rename_checked(&self.dir, &self.tmp, &self.name, self.seen);
        let result = match placed {
            Ok(None) => Ok(()),
            Ok(Some(why)) => Err(self.keep_beside(why)),
            Err(e) => Err(OutputError::io(&self.path, e)),
        };
        if let Err(e) = &result {
            // Only a failed rename of the temporary file leaves it to be removed.
            self.committed = matches!(e, OutputError::Kept { .. });
            return result;
        }
        self.committed = true;
        if let (Ok(m), Ok(mut made)) = (self.file.metadata(), self.made.lock()) {
            made.push(Stamp::of(&m));
        }
        sync_dir(&self.dir).map_err(|e| {
            OutputError::io(
                &self.path,
                std::io::Error::new(
                    e.kind(),
                    format!("the file is in place, but its folder could not be flushed to disk: {e}"),
                ),
            )
        })
    }

    /// The target changed since it was checked (`why`): the temporary file is renamed to a
    /// free sibling `NAME.taskseq-N` (or, if none can be had, left where it is).
    fn keep_beside(&self, why: &'static str) -> OutputError {
        let mut kept = self.tmp.clone();
        for n in 1..=999u32 {
            let mut sibling = self.name.clone();
            sibling.push(format!(".taskseq-{n}"));
            match rename_noreplace(&self.dir, &self.tmp, &sibling) {
                Ok(()) => {
                    kept = sibling;
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(_) => break,
            }
        }
        let kept = self.path.with_file_name(kept);
        OutputError::Kept { path: super::shown(&self.path), kept: super::shown(&kept), why }
    }
}

/// Renames `tmp` to `name` when what is at `name` is still `seen` (`None`: nothing, and then
/// the rename never replaces). `Some(why)` when it is not: the target `appeared` or `changed`.
fn rename_checked(dir: &Dir, tmp: &OsStr, name: &OsStr, seen: Option<Stamp>) -> std::io::Result<Option<&'static str>> {
    let Some(stamp) = seen else {
        return match rename_noreplace(dir, tmp, name) {
            Ok(()) => Ok(None),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(Some("appeared")),
            Err(e) => Err(e),
        };
    };
    match dir.symlink_metadata(name) {
        Ok(m) if Stamp::of_cap(&m) == stamp => dir.rename(tmp, dir, name).map(|()| None),
        Ok(_) => Ok(Some("changed")),
        // Removed since: nothing is replaced, as for a new file.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => rename_checked(dir, tmp, name, None),
        Err(e) => Err(e),
    }
}

/// Renames `from` to `to` in `dir`, never over an existing entry (`AlreadyExists` then):
/// `renameat2(RENAME_NOREPLACE)` on Linux; where the system or the filesystem lacks it, a
/// check right before the rename.
fn rename_noreplace(dir: &Dir, from: &OsStr, to: &OsStr) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{RenameFlags, renameat_with};
        match renameat_with(dir, from, dir, to, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(()),
            Err(rustix::io::Errno::INVAL | rustix::io::Errno::NOSYS) => {}
            Err(e) => return Err(e.into()),
        }
    }
    match dir.symlink_metadata(to) {
        Ok(_) => Err(std::io::Error::new(std::io::ErrorKind::AlreadyExists, "the target exists")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => dir.rename(from, dir, to),
        Err(e) => Err(e),
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.committed {
            let _ = self.dir.remove_file(&self.tmp);
        }
    }
}

/// Mode and owner of the file it replaces (0644 for a new file), then to disk.
fn finish(file: &std::fs::File, keep: Option<Keep>) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = keep.map_or(0o644, |k| k.mode);
        file.set_permissions(std::fs::Permissions::from_mode(mode))?;
        if let Some(k) = keep {
            // Only a privileged user can give a file away: elsewhere the owner is the writer.
            let _ = std::os::unix::fs::fchown(file, Some(k.uid), Some(k.gid));
            file.set_permissions(std::fs::Permissions::from_mode(mode))?;
        }
    }
    file.sync_all()
}

/// Makes a rename durable: fsync of the folder, through a read-only handle opened on it
/// (the [`Dir`] itself is an `O_PATH` handle, which cannot be synced). A filesystem that
/// cannot sync a folder (`EINVAL`) is best effort; any other failure is returned.
pub(super) fn sync_dir(dir: &Dir) -> std::io::Result<()> {
    let mut o = OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    o.custom_flags(libc::O_DIRECTORY);
    let d = dir.open_with(".", &o)?.into_std();
    match d.sync_all() {
        Err(e) if e.raw_os_error() == Some(libc::EINVAL) => Ok(()),
        r => r,
    }
}

/// `fmt --write`: see [`Output::rewrite`].
pub(super) fn rewrite(path: &Path, text: &[u8]) -> Result<bool, OutputError> {
    let target = std::fs::canonicalize(path).map_err(|e| OutputError::io(path, e))?;
    let (dir, name) = split(&target)?;
    let dir = open_dir(&dir)?;
    let meta = dir.symlink_metadata(&name).map_err(|e| OutputError::io(path, e))?;
    if !meta.is_file() {
        return Err(OutputError::refused(path, format!("it is {}, not a regular file", kind_of(meta.file_type()))));
    }
    let mut o = OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    o.custom_flags(libc::O_NONBLOCK);
    let mut old = vec![];
    let f = dir.open_with(&name, &o).map_err(|e| OutputError::io(path, e))?.into_std();
    f.take(meta.len().saturating_add(1)).read_to_end(&mut old).map_err(|e| OutputError::io(path, e))?;
    if old == text {
        return Ok(false);
    }
    let keep = Keep::of(&meta);
    #[cfg(unix)]
    let links = {
        use cap_std::fs::MetadataExt;
        meta.nlink()
    };
    #[cfg(not(unix))]
    let links = 1;
    if links > 1 {
        in_place(&dir, &name, path, &old, text)?;
    } else {
        let (tmp, file) = create_temp(&dir, &name, path)?;
        let written = (&file).write_all(text).and_then(|()| finish(&file, Some(keep)));
        if let Err(e) = written.and_then(|()| dir.rename(&tmp, &dir, &name)) {
            let _ = dir.remove_file(&tmp);
            return Err(OutputError::io(path, e));
        }
        sync_dir(&dir).map_err(|e| OutputError::io(path, e))?;
    }
    Ok(true)
}

/// A file with other hard links is rewritten in place (a rename would split the links):
/// a backup of the old text is made first and removed once the new text is on disk.
fn in_place(dir: &Dir, name: &OsStr, path: &Path, old: &[u8], text: &[u8]) -> Result<(), OutputError> {
    let io = |e| OutputError::io(path, e);
    let (backup, b) = create_temp(dir, name, path)?;
    (&b).write_all(old).and_then(|()| b.sync_all()).map_err(io)?;
    let mut o = OpenOptions::new();
    o.write(true);
    let f = dir.open_with(name, &o).map_err(io)?.into_std();
    f.set_len(0).and_then(|()| (&f).write_all(text)).and_then(|()| f.sync_all()).map_err(|e| {
        OutputError::io(
            path,
            std::io::Error::new(e.kind(), format!("{e} (the old text is kept in `{}`)", backup.to_string_lossy())),
        )
    })?;
    let _ = dir.remove_file(&backup);
    Ok(())
}
