//! Text rendering of diagnostics, rustc-style, through miette's graphical handler.
//!
//! miette is given only a window of the file around the labels, with its line numbers
//! taken from the source map: rendering costs the size of the window, not of the file, and
//! the lines (ends at `\n`, `\r\n` or a lone `\r`) are the ones the JSON output gives.

use super::place;
use super::{Diagnostic, Diagnostics, Severity, escape};
use crate::source::{SourceFile, SourceMap};
use miette::{MietteError, MietteSpanContents, SourceCode, SourceSpan, SpanContents};
use std::fmt::Write as _;

/// Lines of context the window keeps on each side (miette shows one).
const CONTEXT: usize = 2;

/// The lines of a file around a diagnostic's labels.
struct Window {
    name: String,
    /// The window's text, lone `\r` made `\n` (same length, so offsets hold).
    text: Vec<u8>,
    /// Byte offset and 0-based line of the window's start in the file.
    base: usize,
    line: usize,
}

impl Window {
    fn new(file: &SourceFile, from: usize, to: usize) -> Window {
        let first = file.line_of(from).saturating_sub(CONTEXT);
        let last = (file.line_of(to) + CONTEXT + 1).min(file.line_count());
        let (base, end) = (file.line_start(first), file.line_start(last));
        let mut text = file.text.as_bytes()[base..end].to_vec();
        for i in 0..text.len() {
            if text[i] == b'\r' && text.get(i + 1) != Some(&b'\n') {
                text[i] = b'\n';
            }
        }
        defuse(&mut text);
        Window { name: escape(&file.name).into_owned(), text, base, line: first }
    }
}

/// Replaces each byte of a control character (but tab and line ends) or a bidirectional
/// override by `?`: the snippet keeps its length, so offsets hold, and sends a terminal no
/// escape sequence of the file.
fn defuse(text: &mut [u8]) {
    let mut i = 0;
    while i < text.len() {
        let n = match text[i] {
            b'\t' | b'\n' | b'\r' => 0,
            0..=0x1f | 0x7f => 1,
            // U+0080..U+009F (C1 controls, CSI among them).
            0xc2 if matches!(text.get(i + 1), Some(0x80..=0x9f)) => 2,
            // U+202A..U+202E and U+2066..U+2069.
            0xe2 if matches!(
                (text.get(i + 1), text.get(i + 2)),
                (Some(0x80), Some(0xaa..=0xae)) | (Some(0x81), Some(0xa6..=0xa9))
            ) =>
            {
                3
            }
            _ => 0,
        };
        text[i..i + n].fill(b'?');
        i += n.max(1);
    }
}

impl SourceCode for Window {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, MietteError> {
        let start = span.offset().checked_sub(self.base).ok_or(MietteError::OutOfBounds)?;
        let local = SourceSpan::new(start.into(), span.len());
        let c = self.text.as_slice().read_span(&local, before, after)?;
        let at = SourceSpan::new((c.span().offset() + self.base).into(), c.span().len());
        Ok(Box::new(MietteSpanContents::new_named(
            self.name.clone(),
            c.data(),
            at,
            c.line() + self.line,
            c.column(),
            c.line_count(),
        )))
    }
}

struct MietteView<'a> {
    diag: &'a Diagnostic,
    source: Window,
}

impl std::fmt::Debug for MietteView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.diag.message)
    }
}

impl std::fmt::Display for MietteView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}[{}]: {}", severity_word(self.diag), self.diag.code.as_str(), escape(&self.diag.message))
    }
}

impl std::error::Error for MietteView<'_> {}

impl miette::Diagnostic for MietteView<'_> {
    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diag.severity() {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }

    fn help<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
        self.diag.help.as_ref().map(|h| Box::new(escape(h)) as Box<dyn std::fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&self.source)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let main = &self.diag;
        let mut labels = vec![miette::LabeledSpan::new_primary_with_span(
            (!main.label.is_empty()).then(|| escape(&main.label).into_owned()),
            (main.span.start as usize, main.span.len()),
        )];
        for n in main.notes.iter().filter(|n| n.span.file == main.span.file) {
            labels.push(miette::LabeledSpan::new_with_span(
                Some(escape(&n.label).into_owned()),
                (n.span.start as usize, n.span.len()),
            ));
        }
        Some(Box::new(labels.into_iter()))
    }
}

/// How to draw diagnostics as text.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    pub color: bool,
    pub width: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { color: false, width: 100 }
    }
}

/// The window of a diagnostic's file that covers its span and its notes in that file.
fn window(map: &SourceMap, d: &Diagnostic) -> Window {
    let Some(file) = map.get(d.span.file) else {
        return Window { name: "<unknown>".into(), text: vec![], base: 0, line: 0 };
    };
    let same = d.notes.iter().filter(|n| n.span.file == d.span.file).map(|n| n.span);
    let (from, to) = same.fold((d.span.start, d.span.end), |(a, b), s| (a.min(s.start), b.max(s.end)));
    Window::new(file, from as usize, to as usize)
}

/// The longest source line shown as a snippet.
const MAX_SNIPPET_LINE: usize = 10_000;

/// The length in bytes of the line around a diagnostic's start.
fn line_len(map: &SourceMap, d: &Diagnostic) -> usize {
    map.get(d.span.file).map_or(0, |f| {
        let line = f.line_of(d.span.start as usize);
        f.line_start(line + 1) - f.line_start(line)
    })
}

/// A diagnostic without its snippet: the header, the place, the help.
fn plain(map: &SourceMap, d: &Diagnostic) -> String {
    let mut out =
        format!("{}[{}]: {}\n  --> {}\n", severity_word(d), d.code.as_str(), escape(&d.message), place(map, d.span));
    if let Some(h) = &d.help {
        let _ = writeln!(out, "  help: {}", escape(h));
    }
    out
}

/// Renders one diagnostic like rustc does: code, message, the source line, the label, help.
pub fn render(map: &SourceMap, d: &Diagnostic, opts: RenderOptions) -> String {
    // miette pads labels with a width argument, which must fit in a u16: a label far out
    // on a very long line is shown without its snippet.
    if line_len(map, d) > MAX_SNIPPET_LINE {
        return plain(map, d);
    }
    let view = MietteView { diag: d, source: window(map, d) };
    let mut theme =
        if opts.color { miette::GraphicalTheme::unicode() } else { miette::GraphicalTheme::unicode_nocolor() };
    // The severity word leads the message (`error[E0102]: …`), as in rustc.
    theme.characters.error = String::new();
    theme.characters.warning = String::new();
    let handler = miette::GraphicalReportHandler::new_themed(theme).with_width(opts.width).with_links(false);
    let mut out = String::new();
    if handler.render_report(&mut out, &view).is_err() {
        out = format!("{}[{}]: {}\n", severity_word(d), d.code.as_str(), escape(&d.message));
    }
    // The header line starts with the (empty) severity icon's indent: drop it.
    let trimmed = out.trim_start_matches(' ').len();
    out.drain(..out.len() - trimmed);
    // Notes in other files (an import's declaration) are listed after the snippet.
    for n in &d.notes {
        if n.span.file != d.span.file {
            let _ = writeln!(out, "  note: {} at {}", escape(&n.label), place(map, n.span));
        }
    }
    out
}

fn severity_word(d: &Diagnostic) -> &'static str {
    match d.severity() {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

/// Renders every diagnostic and a closing count line.
pub fn render_all(map: &SourceMap, diags: &Diagnostics, opts: RenderOptions) -> String {
    let mut out = String::new();
    for d in &diags.0 {
        out.push_str(&render(map, d, opts));
        out.push('\n');
    }
    let (e, w) = (diags.errors(), diags.warnings());
    if e + w > 0 {
        let _ = writeln!(out, "{}", summary(e, w));
    }
    out
}

pub fn summary(errors: usize, warnings: usize) -> String {
    let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
    match (errors, warnings) {
        (0, w) => plural(w, "warning"),
        (e, 0) => plural(e, "error"),
        (e, w) => format!("{}, {}", plural(e, "error"), plural(w, "warning")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_counts_errors_and_warnings() {
        assert_eq!(summary(1, 0), "1 error");
        assert_eq!(summary(2, 1), "2 errors, 1 warning");
        assert_eq!(summary(0, 3), "3 warnings");
    }
}
