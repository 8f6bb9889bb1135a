//! Where imports may come from (the root script's folder tree and `--allow-import` folders)
//! and how much may be read: sizes are checked before reading and bounded while reading.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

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
            Refusal::Outside(p) => write!(f, "it resolves to `{}`, outside the allowed folders", shown(p).display()),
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

/// One allowed folder: as written (for lexical checks) and resolved (for symlinks).
#[derive(Clone, Debug)]
struct Folder {
    lexical: PathBuf,
    canonical: Option<PathBuf>,
}

/// The folders imports may read, and the limits of one load.
#[derive(Clone, Debug, Default)]
pub struct Sandbox {
    folders: Vec<Folder>,
    pub limits: Limits,
}

impl Sandbox {
    pub fn new(limits: Limits) -> Sandbox {
        Sandbox { folders: vec![], limits }
    }

    /// Allows the folder `dir` and everything below it.
    pub fn allow(&mut self, dir: &Path) {
        let lexical = normalise(dir);
        let on_disk = if lexical.as_os_str().is_empty() { Path::new(".") } else { lexical.as_path() };
        let canonical = std::fs::canonicalize(on_disk).ok();
        self.folders.push(Folder { lexical, canonical });
    }

    /// Is the (normalised) path below an allowed folder, by its name alone?
    pub fn contains_lexically(&self, p: &Path) -> bool {
        self.folders.iter().any(|f| within(p, &f.lexical))
    }

    /// Is the resolved path below an allowed folder, once resolved?
    pub fn contains_resolved(&self, p: &Path) -> bool {
        self.folders.iter().any(|f| f.canonical.as_ref().is_some_and(|c| p.starts_with(c)))
    }
}

fn within(p: &Path, dir: &Path) -> bool {
    if dir.as_os_str().is_empty() {
        return p.is_relative() && !matches!(p.components().next(), Some(Component::ParentDir));
    }
    match p.strip_prefix(dir) {
        Ok(rest) => !matches!(rest.components().next(), Some(Component::ParentDir)),
        Err(_) => false,
    }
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
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO");
        }
        if t.is_char_device() || t.is_block_device() {
            return Some("a device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// Reads a regular file of at most `file_limit` bytes and at most `budget` bytes: the
/// size is checked before opening, the opened file is checked again, and reading stops
/// one byte past the limit (a file that grows meanwhile cannot exceed it).
pub fn read_bounded(path: &Path, file_limit: u64, budget: u64) -> Result<String, Refusal> {
    let meta = std::fs::metadata(path).map_err(Refusal::Io)?;
    check_meta(&meta, file_limit, budget)?;
    let file = std::fs::File::open(path).map_err(Refusal::Io)?;
    check_meta(&file.metadata().map_err(Refusal::Io)?, file_limit, budget)?;
    read_to_limit(file, file_limit, budget)
}

fn check_meta(meta: &std::fs::Metadata, file_limit: u64, budget: u64) -> Result<(), Refusal> {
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
        assert!(within(Path::new("a/b.task"), Path::new("a")));
        assert!(!within(Path::new("b.task"), Path::new("a")));
        assert!(within(Path::new("b.task"), Path::new("")));
        assert!(!within(Path::new("../b.task"), Path::new("")));
        assert!(!within(Path::new("/etc/passwd"), Path::new("")));
        assert!(within(Path::new("../lib/m.task"), Path::new("../lib")));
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
