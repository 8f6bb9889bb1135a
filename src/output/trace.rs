//! A trace being written (`run --trace`, the REPL's `:trace`): rows stream into the
//! temporary file of a [`Pending`], which is renamed over the target when the run ends,
//! however it ends; a run that ends early gets a last line saying why.

use super::{ForceHint, Kind, Output, OutputError, Pending};
use crate::report::trace::{CsvSink, Header, JsonlSink};
use crate::runtime::TraceSink;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Why a trace ends before the run's natural end: the last line of the file says so.
pub struct Incomplete {
    /// `interrupted`, `failed` or `write_error`.
    pub reason: &'static str,
    pub message: String,
}

/// A trace being written.
pub struct TraceFile {
    pending: Pending,
    csv: bool,
}

impl TraceFile {
    /// Starts a trace at `path` under the rules of [`Output`]: CSV when it ends in `.csv`,
    /// JSON Lines otherwise.
    pub fn create(out: &Output, path: &Path, force: bool, hint: ForceHint) -> Result<TraceFile, OutputError> {
        let pending = out.file(path, Kind::Trace, force, hint)?;
        Ok(TraceFile { csv: path.to_string_lossy().ends_with(".csv"), pending })
    }

    /// The sink the runner streams rows into.
    pub fn sink(&self, header: &Header) -> std::io::Result<Box<dyn TraceSink + Send>> {
        let w = std::io::BufWriter::new(self.pending.file().try_clone()?);
        Ok(if self.csv { Box::new(CsvSink::new(w)) } else { Box::new(JsonlSink::new(w, header)?) })
    }

    pub fn path(&self) -> &Path {
        self.pending.path()
    }

    /// Ends the trace: a last line when it is `incomplete` (a cut row is dropped first, and
    /// room is made for the line by dropping whole rows if the disk is full), flushed and
    /// renamed over the target. The rows are kept even when the last line cannot be written.
    pub fn close(self, incomplete: Option<&Incomplete>) -> Result<(), OutputError> {
        let mut result = Ok(());
        if let Some(why) = incomplete {
            result =
                append_end(self.pending.file(), self.csv, why).map_err(|e| OutputError::io(self.pending.path(), e));
        }
        let committed = self.pending.commit();
        result.and(committed)
    }
}

fn end_line(csv: bool, why: &Incomplete) -> String {
    if csv {
        format!("# incomplete ({}): {}\n", why.reason, why.message.replace(['\n', '\r'], " "))
    } else {
        let v = serde_json::json!({ "incomplete": true, "reason": why.reason, "message": why.message });
        format!("{v}\n")
    }
}

/// Writes the end line whole: when it cannot be (a full disk), the last rows are dropped
/// one by one to make room, so the file never ends in a cut marker.
fn append_end(mut f: &File, csv: bool, why: &Incomplete) -> std::io::Result<()> {
    let line = end_line(csv, why);
    let mut first_error = None;
    for _ in 0..64 {
        let len = cut_to_last_line(f)?;
        f.seek(SeekFrom::Start(len))?;
        match f.write_all(line.as_bytes()).and_then(|()| f.flush()) {
            Ok(()) => return first_error.map_or(Ok(()), Err),
            Err(e) => {
                // Take back what was written of the line, and the row before it.
                f.set_len(len)?;
                if len == 0 {
                    return Err(e);
                }
                f.set_len(len - 1)?;
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error.unwrap_or_else(|| std::io::Error::other("the trace's last line could not be written")))
}

/// Drops a cut last row (a write that failed half-way), so every line is whole; the
/// file's new length.
fn cut_to_last_line(mut f: &File) -> std::io::Result<u64> {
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
            return Ok(keep);
        }
        end = start;
    }
    f.set_len(0)?;
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_cut_by_a_write_error_is_dropped_before_the_last_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let out = Output::default();
        let t = TraceFile::create(&out, &path, false, ForceHint::Flag).unwrap();
        t.pending.file().write_all(b"{\"it\":0}\n{\"it\":1,\"q\":[0.1").unwrap();
        let why = Incomplete { reason: "write_error", message: "No space left on device".into() };
        t.close(Some(&why)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "{\"it\":0}");
        assert_eq!(lines[1], r#"{"incomplete":true,"message":"No space left on device","reason":"write_error"}"#);
        assert_eq!(lines.len(), 2);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "the temporary file was renamed");
    }
}
