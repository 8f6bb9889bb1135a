//! What a file declares, as plain records read from the parse a [`Session`] made of it: how
//! the REPL learns what an input declared without seeing the AST.
//!
//! Nothing here parses: [`of_root`] reads `Session::root_file`, the file the session's
//! last `load_path` / `load_text` parsed.

use crate::session::Session;
use crate::source::Span;
use crate::syntax::ast::{ImportPath, Item as Ast, SectionBody};

/// One item of a file, by what it is.
#[derive(Clone, Debug, PartialEq)]
pub enum What {
    /// `import std.NAME` (`None`) or `import "PATH"` (the path as written and its span).
    Import(Option<(String, Span)>),
    Let(String),
    /// `task`, `constraint` or `object`, and its name.
    Decl(&'static str, String),
    Stack,
    Protect,
    Section(Section),
    Scenario,
    Expect,
    Variant(String),
    Sweep,
}

/// A settings block: `robot gantry { dof: 6 }`, `lookahead off`.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    pub keyword: String,
    pub model: Option<String>,
    pub off: bool,
    /// Each field's key and the span of its value.
    pub fields: Vec<(String, Span)>,
}

/// One item and the span of its whole text.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub what: What,
    pub span: Span,
}

/// The items of the file the session's last load parsed; `None` when it did not parse.
pub fn of_root(session: &Session) -> Option<Vec<Item>> {
    let file = session.root_file()?;
    let text = session.map.get(file.source).map_or("", |f| f.text.as_str());
    Some(file.items.iter().map(|i| item(i, text)).collect())
}

/// A span as the parser gives it ends at its last inner token, so a string's closing quote
/// is outside it: the span with that quote, for a text that can be copied.
fn whole(text: &str, s: Span) -> Span {
    let (start, end) = (s.start as usize, s.end as usize);
    let inside = text.get(start..end).unwrap_or("");
    if inside.matches('"').count() % 2 == 1 && text.get(end..end + 1) == Some("\"") {
        return Span::new(s.file, start, end + 1);
    }
    s
}

fn item(i: &Ast, text: &str) -> Item {
    let what = match i {
        Ast::Import(imp) => What::Import(match &imp.path {
            ImportPath::Std(_) => None,
            ImportPath::Relative(p) => Some((p.clone(), whole(text, imp.path_span))),
        }),
        Ast::Let(l) => What::Let(l.name.name.clone()),
        Ast::Decl(d) => What::Decl(d.kind.word(), d.name.name.clone()),
        Ast::Stack(_) => What::Stack,
        Ast::Protect(_) => What::Protect,
        Ast::Section(s) => What::Section(Section {
            keyword: s.keyword.name.clone(),
            model: s.model.as_ref().map(|m| m.name.clone()),
            off: matches!(s.body, SectionBody::Off(_)),
            fields: match &s.body {
                SectionBody::Off(_) => vec![],
                SectionBody::Fields(f) => f.iter().map(|f| (f.key.name.clone(), whole(text, f.value.span))).collect(),
            },
        }),
        Ast::Scenario(_) => What::Scenario,
        Ast::Expect(_) => What::Expect,
        Ast::Variant(v) => What::Variant(v.name.name.clone()),
        Ast::Sweep(_) => What::Sweep,
    };
    Item { what, span: whole(text, i.span()) }
}

/// What an input declares, in words (`task eP`, `transition settings`), for the
/// acknowledgement.
pub fn declared(items: &[Item]) -> Vec<String> {
    items
        .iter()
        .map(|i| match &i.what {
            What::Import(_) => "an import".to_string(),
            What::Let(n) => format!("constant {n}"),
            What::Decl(kind, n) => format!("{kind} {n}"),
            What::Stack => "the stack".into(),
            What::Protect => "a protect".into(),
            What::Section(s) if s.off => format!("{} off", s.keyword),
            What::Section(s) => format!("{} settings", s.keyword),
            What::Scenario => "a scenario".into(),
            What::Expect => "an expect".into(),
            What::Variant(n) => format!("variant {n}"),
            What::Sweep => "a sweep".into(),
        })
        .collect()
}
