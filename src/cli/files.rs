//! The files a command writes: `fmt --write` and `run --trace`, each through a temporary
//! file (exclusive, unpredictable name) beside its target, flushed to disk and renamed.

use crate::report::trace::{CsvSink, JsonlSink};
use crate::runtime::TraceSink;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

fn refuse(why: impl Into<String>) -> std::io::Error {
    std::io::Error::other(why.into())
}

/// Rewrites `path` with `text`. A symlink is written through: the file it points to gets
/// the new text, the link stays. Anything that is not a regular file is refused. The
/// original's permissions are kept; nothing is written when the text is unchanged.
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let target = std::fs::canonicalize(path)?;
    let meta = std::fs::metadata(&target)?;
    if !meta.is_file() {
        return Err(refuse("it is not a regular file"));
    }
    if std::fs::read(&target).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(());
    }
    let dir = target.parent().unwrap_or(Path::new("."));
    let mut tmp = tempfile::Builder::new().prefix(".taskseq-fmt-").tempfile_in(dir)?;
    tmp.write_all(text.as_bytes())?;
    tmp.as_file().set_permissions(meta.permissions())?;
    tmp.as_file().sync_all()?;
    tmp.persist(&target).map_err(|e| e.error)?;
    sync_dir(dir);
    Ok(())
}

/// Makes a rename durable (best effort: not every system can sync a folder).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Why a trace ends before the run's natural end: the last line of the file says so.
pub struct Incomplete {
    /// `interrupted`, `failed` or `write_error`.
    pub reason: &'static str,
    pub message: String,
}

/// A trace being written: rows go to a temporary file beside the target, which is renamed
/// over the target when the run ends, however it ends.
pub struct TraceFile {
    target: PathBuf,
    tmp: tempfile::NamedTempFile,
    csv: bool,
}

impl TraceFile {
    /// Refuses a symlink, anything that is not a regular file, and a path that is one of
    /// the run's `inputs` (the script or an import, compared resolved).
    pub fn create(path: &str, inputs: &[PathBuf]) -> std::io::Result<TraceFile> {
        let target = PathBuf::from(path);
        let existing = match std::fs::symlink_metadata(&target) {
            Ok(m) if m.file_type().is_symlink() => return Err(refuse("it is a symlink; give the path of the file")),
            Ok(m) if !m.is_file() => return Err(refuse("it is not a regular file")),
            Ok(m) => Some(m),
            Err(_) => None,
        };
        let name = target.file_name().ok_or_else(|| refuse("it names no file"))?.to_string_lossy().to_string();
        let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let resolved = std::fs::canonicalize(dir)?.join(&name);
        if inputs.contains(&resolved) {
            return Err(refuse("it is an input of the run (the script or one of its imports)"));
        }
        let tmp = tempfile::Builder::new().prefix(&format!(".{name}.")).suffix(".partial").tempfile_in(dir)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = existing.map_or(0o644, |m| m.permissions().mode());
            tmp.as_file().set_permissions(std::fs::Permissions::from_mode(mode))?;
        }
        Ok(TraceFile { target, tmp, csv: path.ends_with(".csv") })
    }

    /// The sink the runner streams rows into (JSON Lines, or CSV for `.csv`).
    pub fn sink(&self, header: &crate::report::trace::Header) -> std::io::Result<Box<dyn TraceSink + Send>> {
        let w = std::io::BufWriter::new(self.tmp.as_file().try_clone()?);
        Ok(if self.csv { Box::new(CsvSink::new(w)) } else { Box::new(JsonlSink::new(w, header)?) })
    }

    /// Ends the trace: a last line when it is `incomplete` (a cut row is dropped first),
    /// flush to disk, rename over the target. The file is kept even when this fails.
    pub fn close(self, incomplete: Option<&Incomplete>) -> std::io::Result<()> {
        let mut result = Ok(());
        if let Some(why) = incomplete {
            result = self.append_end(why);
        }
        let synced = self.tmp.as_file().sync_all();
        let renamed = self.tmp.persist(&self.target).map(|_| ()).map_err(|e| e.error);
        if let Some(dir) = self.target.parent() {
            sync_dir(if dir.as_os_str().is_empty() { Path::new(".") } else { dir });
        }
        result.and(synced).and(renamed)
    }

    fn append_end(&self, why: &Incomplete) -> std::io::Result<()> {
        let mut f = self.tmp.as_file();
        cut_to_last_line(f)?;
        let line = if self.csv {
            format!("# incomplete ({}): {}\n", why.reason, why.message.replace('\n', " "))
        } else {
            let v = serde_json::json!({ "incomplete": true, "reason": why.reason, "message": why.message });
            format!("{v}\n")
        };
        f.seek(SeekFrom::End(0))?;
        f.write_all(line.as_bytes())
    }
}

/// Drops a cut last row (a write that failed half-way), so every line is whole.
fn cut_to_last_line(mut f: &File) -> std::io::Result<()> {
    let len = f.seek(SeekFrom::End(0))?;
    let mut end = len;
    let mut buf = vec![0u8; 64 * 1024];
    while end > 0 {
        let start = end.saturating_sub(buf.len() as u64);
        let n = (end - start) as usize;
        f.seek(SeekFrom::Start(start))?;
        f.read_exact(&mut buf[..n])?;
        if let Some(i) = buf[..n].iter().rposition(|&b| b == b'\n') {
            let keep = start + i as u64 + 1;
            if keep < len {
                f.set_len(keep)?;
            }
            return Ok(());
        }
        end = start;
    }
    f.set_len(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_cut_by_a_write_error_is_dropped_before_the_last_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let t = TraceFile::create(&path.to_string_lossy(), &[]).unwrap();
        t.tmp.as_file().write_all(b"{\"it\":0}\n{\"it\":1,\"q\":[0.1").unwrap();
        let why = Incomplete { reason: "write_error", message: "No space left on device".into() };
        t.close(Some(&why)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "{\"it\":0}");
        assert_eq!(lines[1], r#"{"incomplete":true,"message":"No space left on device","reason":"write_error"}"#);
        assert_eq!(lines.len(), 2);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "the temporary file was renamed");
    }

    #[test]
    fn fmt_write_refuses_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        assert!(write_atomic(dir.path(), "x").is_err());
    }
}
