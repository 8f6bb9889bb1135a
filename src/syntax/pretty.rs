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
pub fn format_file(file: &File, text: &str) -> String {
    let mut p = Printer { text, comments: scan_comments(text), next: 0, out: String::new() };
    p.items(&file.items, 0, text.len());
    let mut out = p.out.trim_end().to_string();
    out.push('\n');
    out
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
}

impl Printer<'_> {
    fn indent(&mut self, level: usize) {
        for _ in 0..level {
            self.out.push_str("  ");
        }
    }

    /// Prints the comments that start before `pos`, each on its own line.
    fn leading(&mut self, pos: usize, level: usize) {
        while self.next < self.comments.len() && self.comments[self.next].start < pos {
            let c = self.comments[self.next].text.clone();
            self.indent(level);
            self.out.push_str(&c);
            self.out.push('\n');
            self.next += 1;
        }
    }

    /// Appends a comment that stands on the same line right after `end`.
    fn trailing(&mut self, end: usize) {
        if let Some(c) = self.comments.get(self.next) {
            let between = &self.text[end.min(c.start)..c.start];
            if c.start >= end && !between.contains(['\n', '\r']) {
                let t = c.text.clone();
                self.out.push_str("  ");
                self.out.push_str(&t);
                self.next += 1;
            }
        }
    }

    fn blank_before(&self, prev_end: usize, start: usize) -> bool {
        let gap = &self.text[prev_end.min(start)..start];
        // A blank line in the source: two newlines with only spaces (or comments) between.
        gap.lines().skip(1).any(|l| l.trim().is_empty()) && gap.matches('\n').count() >= 2
    }

    fn items(&mut self, items: &[Item], level: usize, end: usize) {
        let mut prev_end: Option<usize> = None;
        for item in items {
            let sp = item.span();
            let (start, stop) = (sp.start as usize, sp.end as usize);
            if let Some(pe) = prev_end {
                if self.blank_before(pe, start) {
                    self.out.push('\n');
                }
            }
            self.leading(start, level);
            self.indent(level);
            let mark = self.out.len();
            let first_comment = self.next;
            self.item(item, level);
            // A comment inside the item that was not laid out: keep the item as written.
            if self.next < self.comments.len() && self.comments[self.next].start < stop {
                self.out.truncate(mark);
                self.out.push_str(&self.text[start..stop]);
                self.next = first_comment;
                while self.next < self.comments.len() && self.comments[self.next].start < stop {
                    self.next += 1;
                }
            }
            self.trailing(stop);
            self.out.push('\n');
            prev_end = Some(stop);
        }
        self.leading(end, level);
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
        let head = match &s.model {
            Some(m) => format!("{} {}", s.keyword.name, m.name),
            None => s.keyword.name.clone(),
        };
        match &s.body {
            SectionBody::Off(_) => self.out.push_str(&format!("{head} off")),
            SectionBody::Fields(fields) if fields.is_empty() => self.out.push_str(&format!("{head} {{}}")),
            SectionBody::Fields(fields) => {
                let parts: Vec<String> = fields.iter().map(|f| format!("{}: {}", f.key.name, expr(&f.value))).collect();
                let one_line = format!("{head} {{ {} }}", parts.join(", "));
                let has_comment = self.comments[self.next..].first().is_some_and(|c| c.start < s.span.end as usize);
                if !has_comment && one_line.len() + 2 * level <= 80 && parts.len() <= 4 {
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
    match p {
        Predicate::Bare(c) => call(c),
        Predicate::Event(c, None) => format!("event {}", call(c)),
        Predicate::Event(c, Some((op, e))) => {
            format!("event {} {} {}", call(c), op.symbol(), expr(e))
        }
        Predicate::Never(i) => format!("never violated {}", i.name),
        Predicate::FinalStack(names) => {
            let n: Vec<&str> = names.iter().map(|t| t.name.as_str()).collect();
            format!("final_stack [{}]", n.join(", "))
        }
        Predicate::Compare(c, op, e) => format!("{} {} {}", call(c), op.symbol(), expr(e)),
    }
}

pub fn call(c: &Call) -> String {
    if !c.parens {
        return c.name.name.clone();
    }
    let args: Vec<String> = c
        .args
        .iter()
        .map(|a| match &a.name {
            Some(n) => format!("{}: {}", n.name, expr(&a.value)),
            None => expr(&a.value),
        })
        .collect();
    format!("{}({})", c.name.name, args.join(", "))
}

/// An expression as canonical text.
pub fn expr(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number { text, unit, .. } => match unit {
            Some(u) => format!("{text} {}", u.as_str()),
            None => text.clone(),
        },
        ExprKind::Name(n) => n.clone(),
        ExprKind::Str(s) => format!("\"{s}\""),
        ExprKind::List(items) => {
            let parts: Vec<String> = items.iter().map(expr).collect();
            format!("[{}]", parts.join(", "))
        }
        ExprKind::Call(c) => call(c),
        ExprKind::Neg(x) => format!("-{}", expr(x)),
        ExprKind::Binary(op, a, b) => {
            let sym = match op {
                BinOp::Add => "+",
                BinOp::Sub => "-",
                BinOp::Mul => "*",
                BinOp::Div => "/",
            };
            format!("{} {sym} {}", expr(a), expr(b))
        }
        ExprKind::Paren(x) => format!("({})", expr(x)),
    }
}
