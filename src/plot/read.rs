//! Reading a JSON Lines trace line by line, bounded: a file of at most [`MAX_BYTES`], lines
//! of at most [`MAX_LINE`], each row checked and handed to the thinner as it is parsed, so
//! nothing is allocated in proportion to the length of the run. A script's run feeds the
//! same reader through a trace sink ([`collector`]), row by row.

use super::data::{EndLine, Header, Row, SCHEMA, Trace, TraceError, header_in_range, row_in_range};
use super::thin::Thinner;
use crate::runtime::trace::TraceEnd;
use crate::runtime::{TraceRow, TraceSink};
use std::io::{BufRead, Read};
use std::sync::{Arc, Mutex, PoisonError};

/// The largest trace file `taskseq plot` reads (about two million rows of experiment C).
pub const MAX_BYTES: u64 = 2 << 30;
/// The longest line of a trace, newline included.
pub const MAX_LINE: u64 = 1 << 20;

/// The trace being read: the header once the first line is in, then rows up to the `end`.
pub struct Reader {
    head: Option<(Header, Thinner)>,
    end: Option<super::data::End>,
}

impl Default for Reader {
    fn default() -> Self {
        Reader::new()
    }
}

impl Reader {
    pub fn new() -> Self {
        Reader { head: None, end: None }
    }

    /// Line `n` (from 1) of the trace.
    pub fn line(&mut self, n: usize, l: &str) -> Result<(), TraceError> {
        if l.trim().is_empty() {
            return Ok(());
        }
        let Some((_, thin)) = &mut self.head else {
            let header = header(l)?;
            let thin = Thinner::new(header.constraints.iter().map(|c| c.threshold).collect());
            self.head = Some((header, thin));
            return Ok(());
        };
        let bad = |e: serde_json::Error| TraceError::Line { line: n, message: e.to_string() };
        // A trace cut short says so on its last line (README, "Trace schema").
        if l.trim_start().starts_with("{\"incomplete\"") {
            return Ok(());
        }
        if self.end.is_some() {
            return Err(TraceError::Line { line: n, message: "a line after the `end` line".into() });
        }
        if l.trim_start().starts_with("{\"end\"") {
            self.end = Some(serde_json::from_str::<EndLine>(l).map_err(bad)?.end);
            return Ok(());
        }
        let row: Row = serde_json::from_str(l).map_err(bad)?;
        row_in_range(&row, n)?;
        thin.push(row, l.len(), n)
    }

    /// The whole trace, once every line is in.
    pub fn finish(self) -> Result<Trace, TraceError> {
        let (header, thin) = self.head.ok_or(TraceError::Empty)?;
        let end = self.end.ok_or(TraceError::NoEnd)?;
        let (rows, thinning) = thin.finish()?;
        Ok(Trace { header, rows, end, thinning })
    }
}

/// The first line: a header of the schema this module reads.
fn header(first: &str) -> Result<Header, TraceError> {
    let value: serde_json::Value =
        serde_json::from_str(first).map_err(|e| TraceError::Line { line: 1, message: e.to_string() })?;
    let schema = match value.get("schema").and_then(serde_json::Value::as_u64) {
        Some(s) => s,
        None => return Err(TraceError::NoHeader),
    };
    if schema != u64::from(SCHEMA) {
        return Err(TraceError::Schema(u32::try_from(schema).unwrap_or(u32::MAX)));
    }
    let header: Header =
        serde_json::from_value(value).map_err(|e| TraceError::Line { line: 1, message: e.to_string() })?;
    header_in_range(&header)?;
    Ok(header)
}

/// Parses a JSON Lines trace held in memory: the header, the rows, the `end` line.
pub fn parse(text: &str) -> Result<Trace, TraceError> {
    let mut reader = Reader::new();
    for (i, l) in text.lines().enumerate() {
        reader.line(i + 1, l)?;
    }
    reader.finish()
}

/// Reads a JSON Lines trace of `size` bytes (when known: refused before anything is read
/// if it is over [`MAX_BYTES`]), never more than [`MAX_BYTES`] nor a line over [`MAX_LINE`].
pub fn read(input: impl Read, size: Option<u64>) -> Result<Trace, TraceError> {
    if size.is_some_and(|s| s > MAX_BYTES) {
        return Err(TraceError::TooLarge { limit: MAX_BYTES });
    }
    let mut input = std::io::BufReader::with_capacity(1 << 16, input.take(MAX_BYTES + 1));
    let (mut reader, mut buf, mut total, mut n) = (Reader::new(), Vec::new(), 0u64, 0usize);
    loop {
        buf.clear();
        let got = (&mut input).take(MAX_LINE + 1).read_until(b'\n', &mut buf);
        let len = got.map_err(|e| TraceError::Io(e.to_string()))?;
        if len == 0 {
            break;
        }
        n += 1;
        total += len as u64;
        if total > MAX_BYTES {
            return Err(TraceError::TooLarge { limit: MAX_BYTES });
        }
        if len as u64 > MAX_LINE {
            return Err(TraceError::LineTooLong { line: n, limit: MAX_LINE });
        }
        let text =
            std::str::from_utf8(&buf).map_err(|_| TraceError::Line { line: n, message: "not UTF-8 text".into() })?;
        reader.line(n, text.trim_end_matches(['\n', '\r']))?;
    }
    reader.finish()
}

/// What a [`collector`] sink has read of the run so far.
type Shared = Arc<Mutex<Result<(Reader, usize), TraceError>>>;

/// The trace of a run as it runs: a sink for [`Session::run_plan`](crate::session::Session)
/// that hands each row's JSON Lines text to a [`Reader`] (the figures are the same as
/// from the trace file), and the handle that takes the trace once the run is over.
pub fn collector(header: &crate::report::trace::Header) -> Result<(Box<dyn TraceSink + Send>, Collected), TraceError> {
    let text = serde_json::to_string(header).map_err(|e| TraceError::Line { line: 1, message: e.to_string() })?;
    let mut reader = Reader::new();
    reader.line(1, &text)?;
    let shared: Shared = Arc::new(Mutex::new(Ok((reader, 1))));
    Ok((Box::new(Collector(shared.clone())), Collected(shared)))
}

/// The handle of a [`collector`].
pub struct Collected(Shared);

impl Collected {
    /// The trace of the finished run, or why it could not be read.
    pub fn trace(self) -> Result<Trace, TraceError> {
        let state =
            std::mem::replace(&mut *self.0.lock().unwrap_or_else(PoisonError::into_inner), Err(TraceError::Empty));
        state.and_then(|(reader, _)| reader.finish())
    }
}

struct Collector(Shared);

impl Collector {
    /// Serialises one line and reads it; the first error is kept for [`Collected::trace`].
    fn feed<T: serde::Serialize>(&mut self, v: &T) -> std::io::Result<()> {
        let mut state = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        let Ok((reader, n)) = &mut *state else { return Err(std::io::Error::other("the trace failed before")) };
        *n += 1;
        let line = *n;
        let read = serde_json::to_string(v)
            .map_err(|e| TraceError::Line { line, message: e.to_string() })
            .and_then(|text| reader.line(line, &text));
        read.map_err(|e| {
            let io = std::io::Error::other(e.to_string());
            *state = Err(e);
            io
        })
    }
}

impl TraceSink for Collector {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        self.feed(row)
    }

    fn end(&mut self, end: &TraceEnd) -> std::io::Result<()> {
        #[derive(serde::Serialize)]
        struct EndLine<'a> {
            end: &'a TraceEnd,
        }
        self.feed(&EndLine { end })
    }
}
