//! The report page: a title with the script, the variant and the outcome, every figure
//! (with the paper's figure numbers), and the table of events with their marker numbers.

use super::Figure;
use super::data::Trace;
use super::style::Mark;
use crate::vocab::Word;
use std::fmt::Write as _;

/// `&`, `<`, `>` and `"` escaped for HTML text and attributes.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page title: `scripts/experiment_c.task, variant no_lookahead: converged at it 627 (t 25.08 s)`.
pub fn title(trace: &Trace) -> String {
    let variant = trace.header.variant.as_deref().map_or("the base script".to_string(), |v| format!("variant {v}"));
    format!("{}, {variant}: {}", trace.header.script, trace.outcome_text())
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1240px}\
figure{margin:1.5em 0}figcaption{color:#444;margin-top:.3em}img{max-width:100%;border:1px solid #ddd}\
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}\
td.n{text-align:right}";

pub fn index(trace: &Trace, marks: &[Mark], figures: &[Figure]) -> String {
    let title = escape(&title(trace));
    let mut out = String::new();
    let _ = writeln!(out, "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">");
    let _ = writeln!(out, "<title>{title}</title>\n<style>{STYLE}</style>\n</head>\n<body>");
    let _ = writeln!(out, "<h1>{title}</h1>");
    if let Some(m) = &trace.end.message {
        let _ = writeln!(out, "<p>{}</p>", escape(m));
    }
    let _ = writeln!(
        out,
        "<p>Initial stack [{}], dt {} ms, {} iterations. Vertical lines: the numbered events of the table below.</p>",
        escape(&trace.header.stack.join(", ")),
        trace.header.dt * 1000.0,
        trace.end.iterations
    );
    if trace.thinning.dropped(trace.rows.len()) {
        let _ = writeln!(
            out,
            "<p>Drawn from {} of the trace's {} rows: every row with an event or a change of the stack, \
             the first and the last, and of each stretch of {} rows its first and the one closest to a \
             constraint's threshold.</p>",
            trace.rows.len(),
            trace.thinning.read,
            trace.thinning.stride
        );
    }
    for f in figures {
        let _ = writeln!(
            out,
            "<figure>\n<img src=\"{}.svg\" alt=\"{}\">\n<figcaption>{} (cf. the paper's figs {})</figcaption>\n</figure>",
            f.name, f.title, f.title, f.paper
        );
    }
    let _ = writeln!(
        out,
        "<h2 id=\"events\">Events</h2>\n<table>\n<tr><th>marker</th><th>it</th><th>t (s)</th><th>kind</th><th>task</th><th>by</th><th>why</th></tr>"
    );
    for (i, e) in trace.events().enumerate() {
        let n = marks.iter().find(|m| m.events.contains(&i)).map_or(String::new(), |m| m.n.to_string());
        let _ = writeln!(
            out,
            "<tr><td class=\"n\">{n}</td><td class=\"n\">{}</td><td class=\"n\">{:.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            e.it,
            e.t,
            escape(e.kind.word()),
            escape(e.task.as_deref().unwrap_or("")),
            escape(e.by.as_deref().unwrap_or("")),
            escape(&e.why)
        );
    }
    let _ = writeln!(out, "</table>\n</body>\n</html>");
    out
}
