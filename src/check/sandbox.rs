//! Where imports may come from (the root script's folder tree and `--allow-import` folders)
//! and how much may be read. An import is opened beneath a handle on its folder, resolved
//! and opened in one step (no symlink swapped in meanwhile leads out); its size is checked
//! from the opened file and bounded while reading.

use std::io::Read;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

/// How much a load may read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Bytes of one file (1 MiB).
    pub file_bytes: u64,
    /// Bytes of the root and all its imports together (8 MiB).
    pub total_bytes: u64,
    /// Files imported, each counted once (256).
    pub imports: usize,
    /// Length of an import chain below the root (64).
    pub depth: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { file_bytes: 1 << 20, total_bytes: 8 << 20, imports: 256, depth: 64 }
    }
}

/// Why an import was not read.
#[derive(Debug)]
pub enum Refusal {
    /// The file does not exist or cannot be opened.
    Io(std::io::Error),
    /// It resolves (through a symlink) to this path, outside the allowed folders.
    Outside(PathBuf),
    /// A folder, a FIFO, a device, a socket: what it is.
    NotRegular(&'static str),
    /// Larger than the per-file limit: (at least) its size, and the limit.
    TooLarge(u64, u64),
    /// Would take the load over what is left of its total: the file's size, what is left.
    TotalTooLarge(u64, u64),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Io(e) => write!(f, "{e}"),
            Refusal::Outside(p) => {
                let to = shown(p);
                write!(
                    f,
                    "it resolves to `{}`, outside the allowed folders",
                    crate::diag::escape(&to.to_string_lossy())
                )
            }
            Refusal::NotRegular(kind) => write!(f, "it is {kind}, not a regular file"),
            Refusal::TooLarge(n, max) => write!(f, "it has {n} bytes or more; a file may have {max}"),
            Refusal::TotalTooLarge(n, left) => {
                write!(f, "its {n} bytes or more take the script and its imports over their total ({left} bytes left)")
            }
        }
    }
}

/// A resolved path as a person reads it: relative to the current folder when below it.
fn shown(p: &Path) -> PathBuf {
    let here = std::env::current_dir().ok().and_then(|d| std::fs::canonicalize(d).ok());
    here.and_then(|d| p.strip_prefix(d).ok().map(Path::to_path_buf)).unwrap_or_else(|| p.to_path_buf())
}

/// One allowed folder: its absolute name (for the check by name), its resolved path (to
/// say where a symlink leads) and a handle on it, opened once: imports are opened beneath
/// the handle, so no symlink swapped in meanwhile can lead a read out of the folder.
#[derive(Clone, Debug)]
struct Folder {
    absolute: PathBuf,
    canonical: Option<PathBuf>,
    dir: Option<Arc<cap_std::fs::Dir>>,
}

/// The folders imports may read, and the limits of one load.
#[derive(Clone, Debug, Default)]
pub struct Sandbox {
    folders: Vec<Folder>,
    pub limits: Limits,
    /// The current folder when the sandbox was made: relative names are made absolute
    /// against it, without asking the system again for every import of a load.
    here: Option<PathBuf>,
}

impl Sandbox {
    pub fn new(limits: Limits) -> Sandbox {
        Sandbox { folders: vec![], limits, here: std::env::current_dir().ok() }
    }

    /// `p` made absolute against the current folder (lexically: `..` and `.` folded).
    fn absolute(&self, p: &Path) -> PathBuf {
        match &self.here {
            Some(here) if p.is_relative() => normalise(&here.join(p)),
            Some(_) => normalise(p),
            None => absolute(p),
        }
    }

    /// Allows the folder `dir` and everything below it, however it is written (relative or
    /// absolute, `./lib` or `lib/`): it is made absolute, resolved and opened here, once.
    pub fn allow(&mut self, dir: &Path) {
        let on_disk = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
        let canonical = std::fs::canonicalize(on_disk).ok();
        let dir = cap_std::fs::Dir::open_ambient_dir(on_disk, cap_std::ambient_authority()).ok().map(Arc::new);
        self.folders.push(Folder { absolute: self.absolute(on_disk), canonical, dir });
    }

    /// Is the (normalised) path below an allowed folder, by its name alone?
    pub fn contains_lexically(&self, p: &Path) -> bool {
        let p = self.absolute(p);
        self.folders.iter().any(|f| f.below(&p).is_some())
    }

    /// Is the resolved path below an allowed folder, once resolved?
    pub fn contains_resolved(&self, p: &Path) -> bool {
        self.folders.iter().any(|f| f.canonical.as_ref().is_some_and(|c| p.starts_with(c)))
    }

    /// Opens an import for reading, resolved beneath the allowed folder its name is in (or,
    /// through a symlink, beneath the allowed folder it leads into) in the same step as the
    /// open: refused when it leads out of them or is not a regular file.
    pub fn open(&self, p: &Path) -> Result<std::fs::File, Refusal> {
        let abs = self.absolute(p);
        let mut failed = None;
        for f in &self.folders {
            let (Some(rel), Some(dir)) = (f.below(&abs), &f.dir) else { continue };
            match beneath(dir, rel) {
                Ok(file) => return Ok(file),
                Err(Beneath::Refused(r)) => return Err(r),
                Err(Beneath::Io(e)) => failed = failed.or(Some(e)),
                Err(Beneath::Escapes) => {}
            }
        }
        if let Some(e) = failed {
            return Err(Refusal::Io(e));
        }
        // It leads out of the folder of its name. Where to is resolved here only to name the
        // place and to find the allowed folder it may lead into; the open is again beneath.
        let Ok(resolved) = std::fs::canonicalize(p) else {
            return Err(Refusal::Outside(abs));
        };
        for f in &self.folders {
            let (Some(c), Some(dir)) = (&f.canonical, &f.dir) else { continue };
            let Ok(rel) = resolved.strip_prefix(c) else { continue };
            match beneath(dir, rel) {
                Ok(file) => return Ok(file),
                Err(Beneath::Refused(r)) => return Err(r),
                Err(Beneath::Io(e)) => return Err(Refusal::Io(e)),
                Err(Beneath::Escapes) => {}
            }
        }
        Err(Refusal::Outside(resolved))
    }
}

impl Folder {
    /// The rest of an absolute, normalised path below this folder, by its absolute name or
    /// by its resolved path (the current folder may have been reached through a symlink).
    fn below<'p>(&self, p: &'p Path) -> Option<&'p Path> {
        let rest = |dir: &Path| p.strip_prefix(dir).ok().filter(|r| !starts_with_parent(r));
        rest(&self.absolute).or_else(|| self.canonical.as_deref().and_then(rest))
    }
}

fn starts_with_parent(p: &Path) -> bool {
    matches!(p.components().next(), Some(Component::ParentDir))
}

/// `p` made absolute against the current folder and normalised (no symlink resolved); as
/// written when the current folder cannot be known.
fn absolute(p: &Path) -> PathBuf {
    match std::env::current_dir() {
        Ok(here) if p.is_relative() => normalise(&here.join(p)),
        _ => normalise(p),
    }
}

/// Why an open beneath a folder gave no file.
enum Beneath {
    /// The path, or a symlink on it, leads out of the folder.
    Escapes,
    Refused(Refusal),
    Io(std::io::Error),
}

/// Opens `rel` beneath `dir`: cap-std refuses a path or symlink that leads out during the
/// resolution itself (`openat2` with `RESOLVE_BENEATH` where the kernel has it). What it is
/// is checked before the open (a FIFO is never opened) and again from the opened file.
fn beneath(dir: &cap_std::fs::Dir, rel: &Path) -> Result<std::fs::File, Beneath> {
    let rel = if rel.as_os_str().is_empty() { Path::new(".") } else { rel };
    // cap-std tells an escape as `PermissionDenied` ("a path led outside of the filesystem");
    // a file the user may not read is then told by the second try, through its resolved path.
    let io = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::PermissionDenied { Beneath::Escapes } else { Beneath::Io(e) }
    };
    if let Some(k) = kind_of(dir.metadata(rel).map_err(io)?.file_type()) {
        return Err(Beneath::Refused(Refusal::NotRegular(k)));
    }
    let file = dir.open_with(rel, &read_only()).map_err(io)?.into_std();
    if let Some(k) = kind(&file.metadata().map_err(Beneath::Io)?) {
        return Err(Beneath::Refused(Refusal::NotRegular(k)));
    }
    Ok(file)
}

/// Read only; on Linux also `O_NONBLOCK`, so that a FIFO swapped in between the check and
/// the open cannot hang it (a regular file reads the same).
fn read_only() -> cap_std::fs::OpenOptions {
    let mut o = cap_std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(all(
        target_os = "linux",
        any(
            target_arch = "x86_64",
            target_arch = "aarch64",
            target_arch = "x86",
            target_arch = "arm",
            target_arch = "riscv64"
        )
    ))]
    {
        use cap_std::fs::OpenOptionsExt;
        const O_NONBLOCK: i32 = 0o4000;
        o.custom_flags(O_NONBLOCK);
    }
    o
}

/// `a/./b` → `a/b`, `a/x/../b` → `a/b`; a leading `..` stays.
pub fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.components().next_back(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}

/// What a file is when it is not a regular file.
fn kind(meta: &std::fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    #[cfg(unix)]
    let special = {
        use std::os::unix::fs::FileTypeExt;
        (t.is_fifo(), t.is_char_device() || t.is_block_device(), t.is_socket())
    };
    #[cfg(not(unix))]
    let special = (false, false, false);
    describe(t.is_file(), t.is_dir(), special)
}

/// [`kind`], from the type cap-std gives before the open (the output module's refusals
/// say it the same way).
pub fn kind_of(t: cap_std::fs::FileType) -> Option<&'static str> {
    #[cfg(unix)]
    let special = {
        use cap_std::fs::FileTypeExt;
        (t.is_fifo(), t.is_char_device() || t.is_block_device(), t.is_socket())
    };
    #[cfg(not(unix))]
    let special = (false, false, false);
    describe(t.is_file(), t.is_dir(), special)
}

fn describe(file: bool, dir: bool, (fifo, device, socket): (bool, bool, bool)) -> Option<&'static str> {
    match () {
        _ if file => None,
        _ if dir => Some("a folder"),
        _ if fifo => Some("a FIFO"),
        _ if device => Some("a device"),
        _ if socket => Some("a socket"),
        _ => Some("not a regular file"),
    }
}

/// Refuses a file that is not regular or over the limits, from its metadata.
pub(super) fn check_meta(meta: &std::fs::Metadata, file_limit: u64, budget: u64) -> Result<(), Refusal> {
    if let Some(k) = kind(meta) {
        return Err(Refusal::NotRegular(k));
    }
    if meta.len() > file_limit {
        return Err(Refusal::TooLarge(meta.len(), file_limit));
    }
    if meta.len() > budget {
        return Err(Refusal::TotalTooLarge(meta.len(), budget));
    }
    Ok(())
}

/// Reads at most one byte past the smaller limit, then says which one was crossed.
pub fn read_to_limit(r: impl Read, file_limit: u64, budget: u64) -> Result<String, Refusal> {
    let mut buf = Vec::new();
    r.take(file_limit.min(budget).saturating_add(1)).read_to_end(&mut buf).map_err(Refusal::Io)?;
    let n = buf.len() as u64;
    if n > file_limit {
        return Err(Refusal::TooLarge(n, file_limit));
    }
    if n > budget {
        return Err(Refusal::TotalTooLarge(n, budget));
    }
    String::from_utf8(buf)
        .map_err(|_| Refusal::Io(std::io::Error::new(std::io::ErrorKind::InvalidData, "the file is not UTF-8 text")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lexical_containment_stops_at_parent_dirs() {
        let mut s = Sandbox::default();
        s.allow(Path::new(""));
        assert!(s.contains_lexically(Path::new("a/b.task")));
        assert!(s.contains_lexically(Path::new("./a/../b.task")));
        assert!(!s.contains_lexically(Path::new("../b.task")));
        assert!(!s.contains_lexically(Path::new("/etc/passwd")));
        let mut lib = Sandbox::default();
        lib.allow(Path::new("../lib/"));
        assert!(lib.contains_lexically(Path::new("../lib/m.task")));
        assert!(!lib.contains_lexically(Path::new("m.task")));
        assert_eq!(normalise(Path::new("a/./x/../b")), PathBuf::from("a/b"));
        assert_eq!(normalise(Path::new("a/../../b")), PathBuf::from("../b"));
    }

    #[test]
    fn reading_stops_past_the_limit() {
        let zeros = std::io::repeat(b' ');
        assert!(matches!(read_to_limit(zeros, 100, 1000), Err(Refusal::TooLarge(101, 100))));
        assert!(matches!(read_to_limit(&b"abc"[..], 100, 2), Err(Refusal::TotalTooLarge(3, 2))));
        assert_eq!(read_to_limit(&b"abc"[..], 100, 100).unwrap(), "abc");
    }
}
