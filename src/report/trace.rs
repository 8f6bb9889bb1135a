//! The per-iteration trace as JSON Lines or CSV (schema in the README), written row by row
//! as the run produces them.

use crate::runtime::{TraceRow, TraceSink};
use std::io::Write;

/// One JSON object per iteration.
pub struct JsonlSink<W: Write> {
    out: W,
}

impl<W: Write> JsonlSink<W> {
    pub fn new(out: W) -> Self {
        JsonlSink { out }
    }
}

impl<W: Write> TraceSink for JsonlSink<W> {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        // Serialised whole first: a row that cannot be (a non-finite number) writes nothing.
        let mut line = serde_json::to_vec(row).map_err(std::io::Error::other)?;
        line.push(b'\n');
        self.out.write_all(&line)
    }

    fn finish(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// One header (from the first row) and one line per iteration.
pub struct CsvSink<W: Write> {
    out: W,
    header: bool,
}

impl<W: Write> CsvSink<W> {
    pub fn new(out: W) -> Self {
        CsvSink { out, header: false }
    }
}

impl<W: Write> TraceSink for CsvSink<W> {
    fn row(&mut self, row: &TraceRow) -> std::io::Result<()> {
        finite(row)?;
        if !std::mem::replace(&mut self.header, true) {
            writeln!(self.out, "{}", csv_header(row).join(","))?;
        }
        writeln!(self.out, "{}", csv_row(row).join(","))
    }

    fn finish(&mut self) -> std::io::Result<()> {
        if !self.header {
            writeln!(self.out, "it,t")?;
        }
        self.out.flush()
    }
}

/// Writes rows already in memory as JSON Lines.
pub fn write_jsonl(rows: &[TraceRow], out: &mut dyn Write) -> std::io::Result<()> {
    let mut sink = JsonlSink::new(out);
    rows.iter().try_for_each(|r| sink.row(r))?;
    sink.finish()
}

/// Writes rows already in memory as CSV.
pub fn write_csv(rows: &[TraceRow], out: &mut dyn Write) -> std::io::Result<()> {
    let mut sink = CsvSink::new(out);
    rows.iter().try_for_each(|r| sink.row(r))?;
    sink.finish()
}

/// A CSV cell holds no `inf` or `NaN`: a row with one is an error, as in JSON.
fn finite(r: &TraceRow) -> std::io::Result<()> {
    let tasks = r.tasks.iter().flat_map(|t| t.e.iter().chain([&t.norm]));
    let mut all = [&r.t].into_iter().chain(&r.q).chain(&r.qd).chain(tasks).chain(r.constraints.iter().map(|c| &c.v));
    match all.find(|x| !x.is_finite()) {
        Some(x) => Err(std::io::Error::other(format!("a non-finite number ({x}) where a number belongs"))),
        None => Ok(()),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

fn csv_header(first: &TraceRow) -> Vec<String> {
    let k = first.q.len();
    let mut header: Vec<String> = vec!["it".into(), "t".into()];
    header.extend((1..=k).map(|i| format!("q{i}")));
    header.extend((1..=k).map(|i| format!("qd{i}")));
    header.push("stack".into());
    for t in &first.tasks {
        header.push(format!("{}.norm", t.name));
        header.push(format!("{}.in_stack", t.name));
        header.extend((1..=t.e.len()).map(|i| format!("{}.e{i}", t.name)));
    }
    header.extend(first.constraints.iter().map(|c| format!("{}.v", c.name)));
    header.push("events".into());
    header
}

fn csv_row(r: &TraceRow) -> Vec<String> {
    let mut f: Vec<String> = vec![r.it.to_string(), r.t.to_string()];
    f.extend(r.q.iter().map(|x| x.to_string()));
    f.extend(r.qd.iter().map(|x| x.to_string()));
    f.push(csv_field(&r.stack.join("|")));
    for t in &r.tasks {
        f.push(t.norm.to_string());
        f.push(u8::from(t.in_stack).to_string());
        f.extend(t.e.iter().map(|x| x.to_string()));
    }
    f.extend(r.constraints.iter().map(|c| c.v.to_string()));
    let ev: Vec<String> =
        r.events.iter().map(|e| format!("{} {}", e.kind.name(), e.task.as_deref().unwrap_or("-"))).collect();
    f.push(csv_field(&ev.join(";")));
    f
}
