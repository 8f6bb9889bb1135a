//! The canonical formatting of a file (`taskseq fmt`): a fixed point that keeps every comment.

use super::ast::*;

/// A comment as found in the text (byte offsets) — pest drops them, the formatter must not.
#[derive(Clone, Debug)]
struct Comment {
    start: usize,
    text: String,
}

/// Formats `file`, whose source text is `text`. Items are kept in the order written; a
/// comment in a place the formatter does not lay out keeps its item verbatim.
///
/// Layout rules beyond one item per line: a blank line between two items or comments is
/// kept (one, never at the start of a block); a settings block written over several lines
/// stays so; the trailing comments of consecutive lines start in one column, two spaces
/// past the longest code among those lines.
pub fn format_file(file: &File, text: &str) -> String {
    let mut p = Printer { text, comments: scan_comments(text), next: 0, out: String::new(), trailing: vec![] };
    p.items(&file.items, 0, text.len());
    let out = align_trailing(&p.out, &p.trailing);
    let mut out = out.trim_end().to_string();
    out.push('\n');
    out
}

/// Puts the trailing comments of consecutive lines in one column: two spaces past the
/// longest code of the run of lines. `at` holds, for each trailing comment, the offset in
/// `out` of the code's end (where `trailing` wrote its two spaces).
fn align_trailing(out: &str, at: &[usize]) -> String {
    // Each line as (code, Some(comment)) when a trailing comment was written on it.
    let mut lines: Vec<(&str, Option<&str>)> = vec![];
    let mut start = 0;
    let mut marks = at.iter().copied().peekable();
    for line in out.split_inclusive('\n') {
        let end = start + line.len();
        let body = line.strip_suffix('\n').unwrap_or(line);
        let mut entry = (body, None);
        while let Some(&m) = marks.peek() {
            if m >= end {
                break;
            }
            marks.next();
            if m >= start {
                let cut = m - start;
                entry = (&body[..cut], Some(body[cut..].trim_start()));
            }
        }
        lines.push(entry);
        start = end;
    }
    let mut text = String::with_capacity(out.len() + 64);
    let mut i = 0;
    while i < lines.len() {
        let mut j = i;
        while j < lines.len() && lines[j].1.is_some() {
            j += 1;
        }
        if j == i {
            text.push_str(lines[i].0);
            text.push('\n');
            i += 1;
            continue;
        }
        let column = lines[i..j].iter().map(|(code, _)| code.chars().count()).max().unwrap_or(0) + 2;
        for (code, comment) in &lines[i..j] {
            text.push_str(code);
            text.extend(std::iter::repeat_n(' ', column - code.chars().count()));
            text.push_str(comment.unwrap_or_default());
            text.push('\n');
        }
        i = j;
    }
    text
}

fn scan_comments(text: &str) -> Vec<Comment> {
    let b = text.as_bytes();
    let (mut i, mut out, mut in_str) = (0, vec![], false);
    while i < b.len() {
        match b[i] {
            b'"' => in_str = !in_str,
            b'\n' | b'\r' => in_str = false,
            b'/' if !in_str && b.get(i + 1) == Some(&b'/') => {
                let end = text[i..].find(['\n', '\r']).map(|e| i + e).unwrap_or(b.len());
                out.push(Comment { start: i, text: text[i..end].trim_end().to_string() });
                i = end;
                continue;
            }
            b'/' if !in_str && b.get(i + 1) == Some(&b'*') => {
                let end = text[i + 2..].find("*/").map(|e| i + e + 4).unwrap_or(b.len());
                out.push(Comment { start: i, text: text[i..end].to_string() });
                i = end;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

struct Printer<'a> {
    text: &'a str,
    comments: Vec<Comment>,
    /// Index of the first comment not yet printed.
    next: usize,
    out: String,
    /// Where each trailing comment was written in `out` (before its two spaces), in order.
    trailing: Vec<usize>,
}

impl Printer<'_> {
    fn indent(&mut self, level: usize) {
        for _ in 0..level {
            self.out.push_str("  ");
        }
    }

    /// Prints the comments that start before `pos`, each on its own line.
    fn leading(&mut self, pos: usize, level: usize) {
        self.leading_from(None, pos, level, false);
    }

    /// Prints the comments that start before `pos`, each on its own line, keeping one blank
    /// line where the source has one between `from` (the end of what was printed last), the
    /// comments and, when `before_pos`, `pos`.
    fn leading_from(&mut self, from: Option<usize>, pos: usize, level: usize, before_pos: bool) {
        let mut last = from;
        while self.next < self.comments.len() && self.comments[self.next].start < pos {
            let c = self.comments[self.next].clone();
            if last.is_some_and(|l| blank_between(self.text, l, c.start)) {
                self.blank_line();
            }
            self.indent(level);
            self.out.push_str(&c.text);
            self.out.push('\n');
            self.next += 1;
            last = last.map(|_| c.start + c.text.len());
        }
        if before_pos && last.is_some_and(|l| blank_between(self.text, l, pos)) {
            self.blank_line();
        }
    }

    /// One blank line, but never at the start of the file or of a block, nor a second one.
    fn blank_line(&mut self) {
        if !self.out.is_empty() && !self.out.ends_with("{\n") && !self.out.ends_with("\n\n") {
            self.out.push('\n');
        }
    }

    /// Appends a comment that stands on the same line right after `end`.
    fn trailing(&mut self, end: usize) {
        if let Some(c) = self.comments.get(self.next) {
            let between = &self.text[end.min(c.start)..c.start];
            if c.start >= end && !between.contains(['\n', '\r']) {
                let t = c.text.clone();
                self.trailing.push(self.out.len());
                self.out.push_str("  ");
                self.out.push_str(&t);
                self.next += 1;
            }
        }
    }

    fn items(&mut self, items: &[Item], level: usize, end: usize) {
        let mut prev_end = 0;
        for item in items {
            let sp = item.span();
            let (start, stop) = (sp.start as usize, sp.end as usize);
            self.leading_from(Some(prev_end), start, level, true);
            self.indent(level);
            let mark = self.out.len();
            let first_comment = self.next;
            self.item(item, level);
            // A comment inside the item that was not laid out: keep the item as written.
            if self.next < self.comments.len() && self.comments[self.next].start < stop {
                self.out.truncate(mark);
                self.trailing.retain(|&t| t < mark);
                self.out.push_str(&self.text[start..stop]);
                self.next = first_comment;
                while self.next < self.comments.len() && self.comments[self.next].start < stop {
                    self.next += 1;
                }
            }
            self.trailing(stop);
            self.out.push('\n');
            prev_end = stop;
        }
        self.leading_from(Some(prev_end), end, level, false);
    }

    fn item(&mut self, item: &Item, level: usize) {
        match item {
            Item::Import(i) => {
                let path = match &i.path {
                    ImportPath::Std(n) => format!("std.{n}"),
                    ImportPath::Relative(p) => format!("\"{p}\""),
                };
                self.out.push_str(&format!("import {path}"));
            }
            Item::Let(l) => {
                let s = format!("let {} = {}", l.name.name, expr(&l.value));
                self.out.push_str(&s);
            }
            Item::Decl(d) => {
                let mut s = format!("{} {} = {}", d.kind.word(), d.name.name, call(&d.call));
                for m in &d.modifiers {
                    s.push_str(&format!(" {} {}", m.keyword.name, expr(&m.value)));
                }
                self.out.push_str(&s);
            }
            Item::Stack(s) => {
                let names: Vec<&str> = s.tasks.iter().map(|t| t.name.as_str()).collect();
                self.out.push_str(&format!("stack [{}]", names.join(", ")));
            }
            Item::Protect(p) => {
                let names: Vec<&str> = p.tasks.iter().map(|t| t.name.as_str()).collect();
                self.out.push_str(&format!("protect {}", names.join(", ")));
            }
            Item::Section(s) => self.section(s, level),
            Item::Scenario(s) => {
                self.out.push_str("scenario {\n");
                for t in &s.entries {
                    self.leading(t.span.start as usize, level + 1);
                    self.indent(level + 1);
                    let line = format!("at {}: {}", expr(&t.time), action(&t.action));
                    self.out.push_str(&line);
                    self.trailing(t.span.end as usize);
                    self.out.push('\n');
                }
                self.leading(s.span.end as usize - 1, level + 1);
                self.indent(level);
                self.out.push('}');
            }
            Item::Expect(e) => {
                let not = if e.negated { "not " } else { "" };
                let not = if e.negated && matches!(e.predicate, Predicate::Event(..)) { "no " } else { not };
                self.out.push_str(&format!("expect {not}{}", predicate(&e.predicate)));
            }
            Item::Sweep(sw) => {
                self.out.push_str("sweep {\n");
                for f in &sw.fields {
                    self.leading(f.span.start as usize, level + 1);
                    self.indent(level + 1);
                    self.out.push_str(&sweep_field(f));
                    self.trailing(f.span.end as usize);
                    self.out.push('\n');
                }
                self.leading(sw.span.end as usize - 1, level + 1);
                self.indent(level);
                self.out.push('}');
            }
            Item::Variant(v) => {
                self.out.push_str(&format!("variant {} {{\n", v.name.name));
                self.items(&v.items, level + 1, v.span.end as usize - 1);
                self.indent(level);
                self.out.push('}');
            }
        }
    }

    fn section(&mut self, s: &Section, level: usize) {
        let head = match (&s.model, &s.model_args) {
            (Some(m), Some(args)) => {
                let model = Call { name: m.clone(), args: args.clone(), parens: true, span: s.span };
                format!("{} {}", s.keyword.name, call(&model))
            }
            (Some(m), None) => format!("{} {}", s.keyword.name, m.name),
            _ => s.keyword.name.clone(),
        };
        let block_written = self.text[s.span.start as usize..s.span.end as usize].trim_end().ends_with('}');
        match &s.body {
            SectionBody::Fields(fields) if fields.is_empty() && s.model_args.is_some() && !block_written => {
                self.out.push_str(&head)
            }
            SectionBody::Off(_) => self.out.push_str(&format!("{head} off")),
            SectionBody::Fields(fields) if fields.is_empty() => self.out.push_str(&format!("{head} {{}}")),
            SectionBody::Fields(fields) => {
                let parts: Vec<String> = fields.iter().map(|f| format!("{}: {}", f.key.name, expr(&f.value))).collect();
                let one_line = format!("{head} {{ {} }}", parts.join(", "));
                let has_comment = self.comments[self.next..].first().is_some_and(|c| c.start < s.span.end as usize);
                // Written over several lines (a line break before the first field): kept so.
                let opened = &self.text
                    [(s.span.start as usize).min(fields[0].key.span.start as usize)..fields[0].key.span.start as usize];
                let multi_line = opened.contains(['\n', '\r']);
                if !has_comment && !multi_line && one_line.chars().count() + 2 * level <= 80 && parts.len() <= 4 {
                    self.out.push_str(&one_line);
                    return;
                }
                self.out.push_str(&format!("{head} {{\n"));
                for (f, part) in fields.iter().zip(parts) {
                    self.leading(f.key.span.start as usize, level + 1);
                    self.indent(level + 1);
                    self.out.push_str(&part);
                    self.trailing(f.value.span.end as usize);
                    self.out.push('\n');
                }
                self.leading(s.span.end as usize - 1, level + 1);
                self.indent(level);
                self.out.push('}');
            }
        }
    }
}

/// A blank line in `text[a..b]`: a line with nothing but spaces between two line breaks
/// (LF, CRLF or a lone CR).
fn blank_between(text: &str, a: usize, b: usize) -> bool {
    let gap = text[a.min(b)..b].replace("\r\n", "\n").replace('\r', "\n");
    let lines: Vec<&str> = gap.split('\n').collect();
    lines.len() > 2 && lines[1..lines.len() - 1].iter().any(|l| l.trim().is_empty())
}

/// `q4: 150 deg .. 356 deg`
pub fn sweep_field(f: &SweepField) -> String {
    match &f.value {
        SweepValue::Range(lo, hi) => format!("{}: {} .. {}", f.name.name, expr(lo), expr(hi)),
        SweepValue::Expr(e) => format!("{}: {}", f.name.name, expr(e)),
    }
}

fn action(a: &Action) -> String {
    match a {
        Action::Push(t) => format!("push {}", t.name),
        Action::Remove(t) => format!("remove {}", t.name),
        Action::Swap(a, b) => format!("swap {} {}", a.name, b.name),
        Action::Set { target, field, value } => format!("set {}.{} = {}", target.name, field.name, expr(value)),
        Action::Move { object, to, over } => match over {
            Some(o) => format!("move {} to {} over {}", object.name, expr(to), expr(o)),
            None => format!("move {} to {}", object.name, expr(to)),
        },
    }
}

pub fn predicate(p: &Predicate) -> String {
    let mut out = String::new();
    match p {
        Predicate::Bare(c) => push_call(&mut out, c),
        Predicate::Event(c, cmp) => {
            out.push_str("event ");
            push_call(&mut out, c);
            if let Some((op, e)) = cmp {
                push_cmp(&mut out, *op, e);
            }
        }
        Predicate::Never(i) => {
            out.push_str("never violated ");
            out.push_str(&i.name);
        }
        Predicate::FinalStack(names) => {
            out.push_str("final_stack [");
            for (k, t) in names.iter().enumerate() {
                if k > 0 {
                    out.push_str(", ");
                }
                out.push_str(&t.name);
            }
            out.push(']');
        }
        Predicate::Compare(c, op, e) => {
            push_call(&mut out, c);
            push_cmp(&mut out, *op, e);
        }
    }
    out
}

/// ` OP EXPR` after a call.
fn push_cmp(out: &mut String, op: CmpOp, e: &Expr) {
    out.push(' ');
    out.push_str(op.symbol());
    out.push(' ');
    push_expr(out, e);
}

pub fn call(c: &Call) -> String {
    let mut out = String::new();
    push_call(&mut out, c);
    out
}

/// An expression as canonical text.
pub fn expr(e: &Expr) -> String {
    let mut out = String::new();
    push_expr(&mut out, e);
    out
}

// The canonical text is written into one buffer: a string per node made the expectations'
// texts (one per `expect`) a good part of a check.
fn push_call(out: &mut String, c: &Call) {
    out.push_str(&c.name.name);
    if !c.parens {
        return;
    }
    out.push('(');
    for (k, a) in c.args.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        if let Some(n) = &a.name {
            out.push_str(&n.name);
            out.push_str(": ");
        }
        push_expr(out, &a.value);
    }
    out.push(')');
}

fn push_expr(out: &mut String, e: &Expr) {
    match &e.kind {
        ExprKind::Number { text, unit, .. } => {
            out.push_str(text);
            if let Some(u) = unit {
                out.push(' ');
                out.push_str(u.as_str());
            }
        }
        ExprKind::Name(n) => out.push_str(n),
        ExprKind::Str(s) => {
            out.push('"');
            out.push_str(s);
            out.push('"');
        }
        ExprKind::List(items) => {
            out.push('[');
            for (k, x) in items.iter().enumerate() {
                if k > 0 {
                    out.push_str(", ");
                }
                push_expr(out, x);
            }
            out.push(']');
        }
        ExprKind::Call(c) => push_call(out, c),
        ExprKind::Neg(x) => {
            out.push('-');
            push_expr(out, x);
        }
        ExprKind::Binary(op, a, b) => {
            let sym = match op {
                BinOp::Add => " + ",
                BinOp::Sub => " - ",
                BinOp::Mul => " * ",
                BinOp::Div => " / ",
            };
            push_expr(out, a);
            out.push_str(sym);
            push_expr(out, b);
        }
        ExprKind::Paren(x) => {
            out.push('(');
            push_expr(out, x);
            out.push(')');
        }
    }
}
