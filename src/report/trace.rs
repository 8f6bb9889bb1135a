//! The per-iteration trace as JSON Lines or CSV (schema in the README).

use crate::runtime::TraceRow;
use std::io::Write;

/// Writes one JSON object per iteration.
pub fn write_jsonl(rows: &[TraceRow], out: &mut dyn Write) -> std::io::Result<()> {
    for r in rows {
        let line = serde_json::to_string(r).map_err(std::io::Error::other)?;
        writeln!(out, "{line}")?;
    }
    Ok(())
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// Writes one header and one row per iteration.
pub fn write_csv(rows: &[TraceRow], out: &mut dyn Write) -> std::io::Result<()> {
    let Some(first) = rows.first() else {
        return writeln!(out, "it,t");
    };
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
    writeln!(out, "{}", header.join(","))?;
    for r in rows {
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
        writeln!(out, "{}", f.join(","))?;
    }
    Ok(())
}
