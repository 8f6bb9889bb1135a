//! Text → AST. The only file that sees pest: rules are turned into `ast` nodes here.

use super::ast::*;
use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use crate::vocab::Word;
use pest::Parser as _;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/taskseq.pest"]
struct Grammar;

/// The deepest bracket nesting accepted; deeper input is refused before pest sees it.
pub const MAX_DEPTH: usize = 64;
/// The longest input accepted, in bytes.
pub const MAX_LEN: usize = 1 << 20;

/// The grammar's `keyword`: words that are not names.
const KEYWORDS: [&str; 12] =
    ["let", "task", "constraint", "object", "stack", "protect", "scenario", "expect", "variant", "import", "at", "off"];

/// Parses one file. On failure the single syntax diagnostic says where and what was expected.
///
/// First without the keyword check of names (`file_unchecked`); a tree with a keyword for a
/// name, or a syntax error, is parsed again by the whole grammar (`file`), whose tree or error
/// is the one returned.
pub fn parse_file(source: SourceId, text: &str) -> Result<File, Diagnostic> {
    bounds(source, text)?;
    if let Ok(mut pairs) = Grammar::parse(Rule::file_unchecked, text) {
        let top = pairs.next().ok_or_else(|| internal(source))?;
        let (file, keyword_named) = build_file(source, top);
        if !keyword_named {
            return file;
        }
    }
    let mut pairs = Grammar::parse(Rule::file, text).map_err(|e| syntax_error(source, text, e))?;
    let top = pairs.next().ok_or_else(|| internal(source))?;
    build_file(source, top).0
}

/// The file of a `file` or `file_unchecked` pair, and whether a name in it is a keyword.
fn build_file(source: SourceId, top: Pair<Rule>) -> (Result<File, Diagnostic>, bool) {
    let cx = Cx { source, too_long: Default::default(), depth: Default::default(), keyword_named: Default::default() };
    let items = top.into_inner().filter(not_punct).filter(|p| p.as_rule() != Rule::EOI).map(|p| cx.item(p)).collect();
    let keyword_named = cx.keyword_named.get();
    let file = match cx.too_long.into_inner() {
        Some(d) => Err(d),
        None => Ok(File { source, items }),
    };
    (file, keyword_named)
}

/// Parses a lone expression (`--set NAME=VALUE`, the REPL).
pub fn parse_expr(source: SourceId, text: &str) -> Result<Expr, Diagnostic> {
    bounds(source, text)?;
    let mut pairs = Grammar::parse(Rule::expr_only, text).map_err(|e| syntax_error(source, text, e))?;
    let top = pairs.next().ok_or_else(|| internal(source))?;
    let expr = top.into_inner().find(not_punct).ok_or_else(|| internal(source))?;
    let cx = Cx { source, too_long: Default::default(), depth: Default::default(), keyword_named: Default::default() };
    let e = cx.expr(expr);
    match cx.too_long.into_inner() {
        Some(d) => Err(d),
        None => Ok(e),
    }
}

/// Parses one `NAME: VALUES` of a sweep (`taskseq sweep --vary`).
pub fn parse_sweep_field(source: SourceId, text: &str) -> Result<SweepField, Diagnostic> {
    bounds(source, text)?;
    let mut pairs = Grammar::parse(Rule::sweep_field_only, text).map_err(|e| syntax_error(source, text, e))?;
    let top = pairs.next().ok_or_else(|| internal(source))?;
    let field = top.into_inner().find(not_punct).ok_or_else(|| internal(source))?;
    let cx = Cx { source, too_long: Default::default(), depth: Default::default(), keyword_named: Default::default() };
    let f = cx.sweep_field(field);
    match cx.too_long.into_inner() {
        Some(d) => Err(d),
        None => Ok(f),
    }
}

fn internal(source: SourceId) -> Diagnostic {
    Diagnostic::new(Code::Internal, Span::new(source, 0, 0), "internal error: the parser produced no tree")
}

/// Rejects input that would make the recursive-descent parser run too deep or too long.
fn bounds(source: SourceId, text: &str) -> Result<(), Diagnostic> {
    if text.len() > MAX_LEN {
        return Err(Diagnostic::new(
            Code::TooDeep,
            Span::new(source, 0, 0),
            format!("input is {} bytes, more than the {} accepted", text.len(), MAX_LEN),
        )
        .help("split the script into files joined with `import`"));
    }
    let (mut depth, mut in_string) = (0usize, false);
    let bytes = text.as_bytes();
    // From one byte that matters here to the next (a table lookup per byte in between).
    let mut from = 0;
    while let Some(k) = bytes[from..].iter().position(|&b| MATTERS[usize::from(b)]) {
        let i = from + k;
        from = i + 1;
        match bytes[i] {
            b'"' => in_string = !in_string,
            b'\n' | b'\r' => in_string = false,
            // A `//` comment: on past its line's end (that `\n` or `\r` is not looked at).
            b'/' if !in_string && bytes.get(i + 1) == Some(&b'/') => {
                match bytes[i..].iter().position(|&b| b == b'\n' || b == b'\r') {
                    Some(end) => from = i + end + 1,
                    None => break,
                }
            }
            b'(' | b'[' | b'{' if !in_string => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(Diagnostic::new(
                        Code::TooDeep,
                        Span::new(source, i, i + 1),
                        format!("brackets nested more than {MAX_DEPTH} deep"),
                    )
                    .label("too deep")
                    .help("name the inner part with a `let`"));
                }
            }
            b')' | b']' | b'}' if !in_string => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(())
}

/// The bytes [`bounds`] looks at: quotes, line ends, `/`, brackets.
const MATTERS: [bool; 256] = {
    let mut table = [false; 256];
    let bytes = b"\"\n\r/([{)]}";
    let mut k = 0;
    while k < bytes.len() {
        table[bytes[k] as usize] = true;
        k += 1;
    }
    table
};

fn syntax_error(source: SourceId, text: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    let (start, end) = match e.location {
        pest::error::InputLocation::Pos(p) => (p, p),
        pest::error::InputLocation::Span((s, e)) => (s, e),
    };
    let start = start.min(text.len());
    if let Some(d) = section_without_block(source, text, start) {
        return d;
    }
    // Point at the offending token (up to the next space), or at the end.
    let tok_end = text[start..]
        .char_indices()
        .find(|(_, c)| c.is_whitespace() || "()[]{},:".contains(*c))
        .map(|(i, c)| if i == 0 { c.len_utf8() } else { i })
        .unwrap_or(text.len() - start);
    let end = end.max(start + tok_end).min(text.len());
    let found = &text[start..end];
    let expected = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => {
            let mut names: Vec<&str> = positives.iter().filter_map(|r| rule_name(*r)).collect();
            names.sort();
            names.dedup();
            names
        }
        pest::error::ErrorVariant::CustomError { .. } => vec![],
    };
    let what = if found.is_empty() { "end of input".to_string() } else { format!("`{found}`") };
    let msg = format!("unexpected {what}");
    let label = if expected.is_empty() {
        "not understood here".to_string()
    } else {
        format!("expected {}", join_or(&expected))
    };
    let d = Diagnostic::new(Code::Syntax, Span::new(source, start, end), msg).label(label);
    match hint(found) {
        Some(h) => d.help(h),
        None => d,
    }
}

/// A section written without its block — `fallback`, `qp_check on` — is reported where it
/// is, not at the next declaration, where the parser notices it.
fn section_without_block(source: SourceId, text: &str, at: usize) -> Option<Diagnostic> {
    let words = last_words(&text[..at], 2);
    // A section keyword that begins its line: a declaration (not `at 2 s: remove` in a
    // scenario, where `remove` is an action).
    let begins_line = |k: usize| text[..k].rsplit(['\n', '\r']).next().is_some_and(|l| l.trim().is_empty());
    let is_section =
        |w: &str, k: usize| Grammar::parse(Rule::section_kw, w).is_ok_and(|p| p.as_str() == w) && begins_line(k);
    let switchable = |kw: &str| crate::vocab::Section::from_word(kw).is_some_and(|s| s.switchable());
    let fix = |kw: &str| match switchable(kw) {
        true => format!("write `{kw} {{ }}` for its defaults, or `{kw} off`"),
        false => format!("write `{kw} {{ ... }}` with the fields to set"),
    };
    // Nothing follows on the line of the word at `end`: the next declaration, or the end.
    let line_ends = |end: usize| at == text.len() || text[end..at].contains(['\n', '\r']);
    let missing = |span: Span, what: String| {
        Diagnostic::new(Code::Syntax, span, format!("`{what}` needs a block")).label("no block")
    };
    match words.as_slice() {
        [.., (kw, k), (word, w)]
            if is_section(kw, *k) && ["on", "true", "yes", "enabled"].contains(&word.to_lowercase().as_str()) =>
        {
            let span = Span::new(source, *k, *w + word.len());
            Some(
                Diagnostic::new(Code::Syntax, span, format!("`{kw} {word}` is not a form"))
                    .label(if switchable(kw) {
                        "a section is on when it is written"
                    } else {
                        "a section takes a block"
                    })
                    .help(fix(kw)),
            )
        }
        // `robot gantry` with no block: the model's name, then nothing.
        [.., (kw, k), (name, w)]
            if is_section(kw, *k)
                && line_ends(*w + name.len())
                && *name != "off"
                && name.chars().all(|c| c.is_alphanumeric() || c == '_') =>
        {
            let span = Span::new(source, *k, *w + name.len());
            Some(
                missing(span, format!("{kw} {name}"))
                    .help(format!("write `{kw} {name} {{ ... }}` with the fields to set")),
            )
        }
        [.., (kw, k)] if is_section(kw, *k) && line_ends(*k + kw.len()) => {
            Some(missing(Span::new(source, *k, *k + kw.len()), kw.to_string()).help(fix(kw)))
        }
        _ => None,
    }
}

/// The last `n` words before the end of `text`, with their offsets, skipping `//` comments.
fn last_words(text: &str, n: usize) -> Vec<(&str, usize)> {
    let mut words = Vec::new();
    let mut offset = text.len();
    for line in text.split_inclusive(['\n', '\r']).rev() {
        offset -= line.len();
        let code = line.find("//").map_or(line, |c| &line[..c]);
        let mut here: Vec<(&str, usize)> =
            code.split_whitespace().map(|w| (w, offset + w.as_ptr() as usize - line.as_ptr() as usize)).collect();
        while let Some(w) = here.pop() {
            words.push(w);
            if words.len() == n {
                words.reverse();
                return words;
            }
        }
    }
    words.reverse();
    words
}

fn hint(found: &str) -> Option<String> {
    match found {
        "=" => Some("fields inside `{ }` are written `name: value`".into()),
        ";" => Some("no semicolons are needed: one declaration per line".into()),
        "}" => Some("a `{` block ends here, but something before it is unfinished".into()),
        _ => None,
    }
}

fn join_or(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [a] => (*a).to_string(),
        _ => format!("{} or {}", names[..names.len() - 1].join(", "), names[names.len() - 1]),
    }
}

fn rule_name(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::ident | Rule::ident_raw | Rule::arg_name => "a name",
        Rule::expr | Rule::paren | Rule::quantity | Rule::number => "a value",
        Rule::call => "a call like `name(...)`",
        Rule::modifier | Rule::modifier_kw => "`gain`, `tol`, `weight` or `threshold`",
        Rule::field => "a field `name: value`",
        Rule::block => "`{`",
        Rule::off => "`off`",
        Rule::timed | Rule::kw_at => "`at TIME: ACTION`",
        Rule::push_action
        | Rule::remove_action
        | Rule::swap_action
        | Rule::set_action
        | Rule::move_action
        | Rule::kw_push
        | Rule::kw_remove
        | Rule::kw_swap
        | Rule::kw_set
        | Rule::kw_move => "an action (push, remove, swap, set, move)",
        Rule::kw_to => "`to`",
        Rule::kw_over => "`over`",
        Rule::kw_violated => "`violated`",
        Rule::import_path | Rule::std_path | Rule::string => "`std.NAME` or a \"path\"",
        Rule::cmp_op => "a comparison (<, <=, >, >=, ==, ~=)",
        Rule::add_op | Rule::mul_op => "an operator",
        Rule::unit => "a unit",
        Rule::arg => "an argument",
        Rule::list => "a list `[...]`",
        Rule::EOI => "end of input",
        Rule::comma => "`,`",
        Rule::rbracket => "`]`",
        Rule::rparen => "`)`",
        Rule::rbrace => "`}`",
        Rule::kw_let
        | Rule::kw_import
        | Rule::kw_task
        | Rule::kw_constraint
        | Rule::kw_object
        | Rule::kw_stack
        | Rule::kw_protect
        | Rule::kw_scenario
        | Rule::kw_expect
        | Rule::kw_variant
        | Rule::section_kw => "a declaration",
        Rule::event_pred
        | Rule::never_pred
        | Rule::stack_pred
        | Rule::cmp_pred
        | Rule::bare_pred
        | Rule::not_kw
        | Rule::kw_event
        | Rule::kw_never
        | Rule::kw_final_stack => "an expectation",
        _ => return None,
    })
}

/// The most operands in one expression and the most `-` in a row: longer chains would
/// make a tree too deep for the recursive passes after parsing.
pub const MAX_OPERANDS: usize = 256;
const MAX_NEGS: usize = 8;
/// The deepest expression tree accepted (operators and brackets in one another): every
/// pass after parsing recurses over the tree, within a thread's stack.
pub const MAX_TREE_DEPTH: usize = 320;

struct Cx {
    source: SourceId,
    too_long: std::cell::RefCell<Option<Diagnostic>>,
    /// The depth of the tree [`Cx::expr`] returned last.
    depth: std::cell::Cell<usize>,
    /// Whether a name (`ident`) is a keyword: `file_unchecked` lets one through.
    keyword_named: std::cell::Cell<bool>,
}

impl Cx {
    /// The span of a rule, ending at its last token (pest's span would also cover the
    /// whitespace and comments consumed after it).
    fn span(&self, p: &Pair<Rule>) -> Span {
        let (start, mut end) = (p.as_span().start(), p.as_span().end());
        // An atomic rule skips nothing: its span ends at its last character.
        if matches!(p.as_rule(), Rule::ident | Rule::quantity | Rule::arg_name | Rule::modifier_kw | Rule::section_kw) {
            return Span::new(self.source, start, end);
        }
        // A rule that ends in a repetition may end in the whitespace or comment skipped
        // before it: the span ends at its last token. Text that ends in a token and holds no
        // comment (no `/`) cannot, and most pairs are such.
        // Text that holds no comment (no `/`) ends at its last token once the blanks the
        // grammar skips (WHITESPACE) are trimmed: no walk down its last children.
        let text = p.as_str();
        if !text.contains('/') {
            let token_end = text.trim_end_matches([' ', '\t', '\r', '\n']).len();
            return Span::new(self.source, start, start + token_end);
        }
        let mut inner = p.clone().into_inner();
        while let Some(child) = inner.next_back() {
            end = child.as_span().end();
            inner = child.into_inner();
        }
        Span::new(self.source, start, end)
    }

    fn refuse(&self, span: Span, msg: String) {
        let mut slot = self.too_long.borrow_mut();
        if slot.is_none() {
            *slot =
                Some(Diagnostic::new(Code::TooDeep, span, msg).label("too long").help("split it with `let` constants"));
        }
    }

    fn ident(&self, p: Pair<Rule>) -> Ident {
        Ident { name: self.name(&p), span: self.span(&p) }
    }

    /// The text of a pair, noting a keyword where the grammar wants a name.
    fn name(&self, p: &Pair<Rule>) -> String {
        let text = p.as_str();
        if p.as_rule() == Rule::ident && KEYWORDS.contains(&text) {
            self.keyword_named.set(true);
        }
        text.to_string()
    }

    fn item(&self, p: Pair<Rule>) -> Item {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::import => {
                let path = p.into_inner().filter(not_punct).nth(1).and_then(|x| x.into_inner().find(not_punct));
                let (path, path_span) = match path {
                    Some(x) if x.as_rule() == Rule::std_path => {
                        (ImportPath::Std(x.as_str().trim_start_matches("std.").to_string()), self.span(&x))
                    }
                    Some(x) => (ImportPath::Relative(x.as_str().trim_matches('"').to_string()), self.span(&x)),
                    None => (ImportPath::Relative(String::new()), span),
                };
                Item::Import(Import { path, path_span, span })
            }
            Rule::let_decl => {
                let mut it = p.into_inner().filter(not_punct).skip(1);
                let name = self.ident(it.next().expect("grammar: let name"));
                let value = self.expr(it.next().expect("grammar: let value"));
                Item::Let(Let { name, value, span })
            }
            Rule::task_decl | Rule::constraint_decl | Rule::object_decl => {
                let kind = match p.as_rule() {
                    Rule::task_decl => DeclKind::Task,
                    Rule::constraint_decl => DeclKind::Constraint,
                    _ => DeclKind::Object,
                };
                let mut it = p.into_inner().filter(not_punct).skip(1);
                let name = self.ident(it.next().expect("grammar: decl name"));
                let call = self.call(it.next().expect("grammar: decl call"));
                let modifiers = it
                    .map(|m| {
                        let mut mi = m.into_inner().filter(not_punct);
                        let keyword = self.ident(mi.next().expect("grammar: modifier kw"));
                        let value = self.expr(mi.next().expect("grammar: modifier value"));
                        Modifier { keyword, value }
                    })
                    .collect();
                Item::Decl(Decl { kind, name, call, modifiers, span })
            }
            Rule::stack_decl => Item::Stack(Stack {
                tasks: p.into_inner().filter(not_punct).skip(1).map(|x| self.ident(x)).collect(),
                span,
            }),
            Rule::protect_decl => Item::Protect(Protect {
                tasks: p.into_inner().filter(not_punct).skip(1).map(|x| self.ident(x)).collect(),
                span,
            }),
            Rule::section => {
                let mut it = p.into_inner().filter(not_punct);
                let keyword = self.ident(it.next().expect("grammar: section kw"));
                let mut model = None;
                let mut model_args = None;
                let mut body = SectionBody::Fields(vec![]);
                for x in it {
                    match x.as_rule() {
                        Rule::ident => model = Some(self.ident(x)),
                        Rule::call => {
                            let c = self.call(x);
                            model = Some(c.name);
                            model_args = Some(c.args);
                        }
                        Rule::off => body = SectionBody::Off(self.span(&x)),
                        _ => {
                            body = SectionBody::Fields(
                                x.into_inner()
                                    .filter(not_punct)
                                    .map(|f| {
                                        let mut fi = f.into_inner().filter(not_punct);
                                        let key = self.ident(fi.next().expect("grammar: key"));
                                        let value = self.expr(fi.next().expect("grammar: value"));
                                        Field { key, value }
                                    })
                                    .collect(),
                            )
                        }
                    }
                }
                Item::Section(Section { keyword, model, model_args, body, span })
            }
            Rule::scenario => Item::Scenario(Scenario {
                entries: p.into_inner().filter(not_punct).skip(1).map(|t| self.timed(t)).collect(),
                span,
            }),
            Rule::expect_decl => {
                let mut negated = false;
                let mut predicate = None;
                for x in p.into_inner().filter(not_punct).skip(1) {
                    match x.as_rule() {
                        Rule::not_kw => negated = true,
                        _ => predicate = Some(self.predicate(x)),
                    }
                }
                Item::Expect(Expect { negated, predicate: predicate.expect("grammar: expect predicate"), span })
            }
            Rule::variant => {
                let mut it = p.into_inner().filter(not_punct).skip(1);
                let name = self.ident(it.next().expect("grammar: variant name"));
                Item::Variant(Variant { name, items: it.map(|x| self.item(x)).collect(), span })
            }
            Rule::sweep_decl => Item::Sweep(Sweep {
                fields: p.into_inner().filter(not_punct).skip(1).map(|f| self.sweep_field(f)).collect(),
                span,
            }),
            r => unreachable!("grammar: unexpected item rule {r:?}"),
        }
    }

    fn sweep_field(&self, p: Pair<Rule>) -> SweepField {
        let span = self.span(&p);
        let mut it = p.into_inner().filter(not_punct);
        let name = self.ident(it.next().expect("grammar: sweep name"));
        let v = it.next().expect("grammar: sweep value");
        let value = match v.as_rule() {
            Rule::range => {
                let mut ends = v.into_inner().filter(not_punct).map(|e| self.expr(e));
                let lo = ends.next().expect("grammar: range start");
                let hi = ends.next().expect("grammar: range end");
                SweepValue::Range(lo, hi)
            }
            _ => SweepValue::Expr(self.expr(v)),
        };
        SweepField { name, value, span }
    }

    fn timed(&self, p: Pair<Rule>) -> Timed {
        let span = self.span(&p);
        let mut it = p.into_inner().filter(not_punct).skip(1);
        let time = self.expr(it.next().expect("grammar: time"));
        let a = it.next().expect("grammar: action");
        let rule = a.as_rule();
        let mut ai = a.into_inner().filter(not_punct);
        let action = match rule {
            Rule::push_action => Action::Push(self.ident(ai.next().expect("grammar"))),
            Rule::remove_action => Action::Remove(self.ident(ai.next().expect("grammar"))),
            Rule::swap_action => {
                let a = self.ident(ai.next().expect("grammar"));
                Action::Swap(a, self.ident(ai.next().expect("grammar")))
            }
            Rule::set_action => {
                let target = self.ident(ai.next().expect("grammar"));
                let field = self.ident(ai.next().expect("grammar"));
                let value = self.expr(ai.next().expect("grammar"));
                Action::Set { target, field, value }
            }
            _ => {
                let object = self.ident(ai.next().expect("grammar"));
                let to = self.expr(ai.next().expect("grammar"));
                let over = ai.next().map(|x| self.expr(x));
                Action::Move { object, to, over }
            }
        };
        Timed { time, action, span }
    }

    fn predicate(&self, p: Pair<Rule>) -> Predicate {
        let rule = p.as_rule();
        let mut it = p.into_inner().filter(not_punct);
        match rule {
            Rule::event_pred => {
                let call = self.call_or_name(it.next().expect("grammar"));
                let cmp = it.next().map(|op| {
                    let e = self.expr(it.next().expect("grammar"));
                    (cmp_op(op.as_str()), e)
                });
                Predicate::Event(call, cmp)
            }
            Rule::never_pred => Predicate::Never(self.ident(it.next().expect("grammar"))),
            Rule::stack_pred => Predicate::FinalStack(it.map(|x| self.ident(x)).collect()),
            Rule::cmp_pred => {
                let call = self.call_or_name(it.next().expect("grammar"));
                let op = cmp_op(it.next().expect("grammar").as_str());
                Predicate::Compare(call, op, self.expr(it.next().expect("grammar")))
            }
            _ => Predicate::Bare(self.call_or_name(it.next().expect("grammar"))),
        }
    }

    /// An expression's flat list — `-`s, operands, operators — with `*` and `/` binding
    /// tighter than `+` and `-`, each level left to right.
    fn operation(&self, p: Pair<Rule>, span: Span) -> Expr {
        let mut inner = p.into_inner().filter(not_punct);
        let (first, second) = (inner.next(), inner.next());
        // Most expressions are one operand with no `-`: that operand, without the lists.
        let first = match (first, &second) {
            (Some(atom), None) if atom.as_rule() != Rule::neg => return self.expr(atom),
            (first, _) => first,
        };
        let (mut operands, mut ops, mut negs) = (vec![], vec![], vec![]);
        for x in first.into_iter().chain(second).chain(inner) {
            match x.as_rule() {
                Rule::neg => negs.push(x),
                Rule::add_op | Rule::mul_op => ops.push(x),
                _ => operands.push((std::mem::take(&mut negs), x)),
            }
        }
        if operands.len() > MAX_OPERANDS {
            self.refuse(span, format!("expression with more than {MAX_OPERANDS} operands"));
            return zero(span);
        }
        let mut operands = operands.into_iter();
        let Some(first) = operands.next() else { return zero(span) };
        // Sums of products: `terms` holds the products so far, `sum_ops` the `+`/`-` between.
        let mut terms: Vec<(Expr, usize)> = vec![self.unary(first)];
        let mut sum_ops = vec![];
        for (op, operand) in ops.into_iter().zip(operands) {
            let rhs = self.unary(operand);
            if op.as_rule() == Rule::mul_op {
                let lhs = terms.pop().expect("a product to extend");
                let op = if op.as_str() == "*" { BinOp::Mul } else { BinOp::Div };
                terms.push(binary(op, lhs, rhs));
            } else {
                sum_ops.push(if op.as_str() == "+" { BinOp::Add } else { BinOp::Sub });
                terms.push(rhs);
            }
        }
        let mut terms = terms.into_iter();
        let mut sum = terms.next().expect("one product at least");
        for (op, rhs) in sum_ops.into_iter().zip(terms) {
            sum = binary(op, sum, rhs);
        }
        self.depth.set(sum.1);
        sum.0
    }

    /// An operand under its `-`s, and the depth of its tree.
    fn unary(&self, (negs, atom): (Vec<Pair<Rule>>, Pair<Rule>)) -> (Expr, usize) {
        if negs.len() > MAX_NEGS {
            let span = self.span(&negs[0]).join(self.span(&atom));
            self.refuse(span, format!("more than {MAX_NEGS} `-` in a row"));
            return (zero(span), 1);
        }
        // `-( x )` counts as deep as `-x` around `x`: its parentheses are not a level more.
        let paren = usize::from(atom.as_rule() == Rule::paren && !negs.is_empty());
        let mut e = self.expr(atom);
        let depth = self.depth.get() - paren + if negs.is_empty() { 0 } else { negs.len() + 1 };
        for n in negs.iter().rev() {
            // `-( x )` is the negation of `x`: its parentheses are the `-`'s, not a node.
            if let ExprKind::Paren(inner) = e.kind {
                e = *inner;
            }
            let s = self.span(n).join(e.span);
            e = Expr { kind: ExprKind::Neg(Box::new(e)), span: s };
        }
        (e, depth)
    }

    fn call_or_name(&self, p: Pair<Rule>) -> Call {
        if p.as_rule() == Rule::call {
            self.call(p)
        } else {
            let name = self.ident(p);
            Call { span: name.span, name, args: vec![], parens: false }
        }
    }

    fn call(&self, p: Pair<Rule>) -> Call {
        let span = self.span(&p);
        let mut it = p.into_inner().filter(not_punct);
        let name = self.ident(it.next().expect("grammar: call name"));
        let mut deepest = 0;
        let args = it
            .map(|a| {
                // `name: value` or `value`: the name, when there is one, comes first.
                let mut ai = a.into_inner().filter(not_punct);
                let first = ai.next().expect("grammar: arg value");
                let (name, value) = match ai.next() {
                    Some(value) => (Some(first), value),
                    None => (None, first),
                };
                let value = self.expr(value);
                deepest = deepest.max(self.depth.get());
                let name = name.map(|n| self.ident(n));
                Arg { name, value }
            })
            .collect();
        self.depth.set(deepest + 1);
        Call { name, args, parens: true, span }
    }

    /// An expression, refused (a `0` in its place) when its tree is deeper than
    /// [`MAX_TREE_DEPTH`]; [`Cx::depth`] holds the depth of the tree returned.
    fn expr(&self, p: Pair<Rule>) -> Expr {
        let e = self.node(p);
        if self.depth.get() > MAX_TREE_DEPTH {
            self.refuse(e.span, format!("expression nested more than {MAX_TREE_DEPTH} deep"));
            self.depth.set(1);
            return Expr { kind: ExprKind::Number { text: "0".into(), value: 0.0, unit: None }, span: e.span };
        }
        e
    }

    fn node(&self, p: Pair<Rule>) -> Expr {
        let span = self.span(&p);
        self.depth.set(1);
        match p.as_rule() {
            Rule::expr => self.operation(p, span),
            // `( expr )` keeps its parentheses for the formatter.
            Rule::paren => {
                let inner = self.expr(p.into_inner().find(not_punct).expect("grammar: parenthesised expression"));
                self.depth.set(self.depth.get() + 1);
                Expr { kind: ExprKind::Paren(Box::new(inner)), span }
            }
            Rule::quantity => {
                let mut it = p.into_inner().filter(not_punct);
                let num = it.next().expect("grammar: number");
                let text = num.as_str().to_string();
                let value = text.parse::<f64>().unwrap_or(f64::NAN);
                let unit = it.next().and_then(|u| Unit::parse(u.as_str()));
                Expr { kind: ExprKind::Number { text, value, unit }, span }
            }
            Rule::list => {
                let mut deepest = 0;
                let items = p
                    .into_inner()
                    .filter(not_punct)
                    .map(|x| {
                        let e = self.expr(x);
                        deepest = deepest.max(self.depth.get());
                        e
                    })
                    .collect();
                self.depth.set(deepest + 1);
                Expr { kind: ExprKind::List(items), span }
            }
            Rule::call => Expr { kind: ExprKind::Call(self.call(p)), span },
            Rule::string => Expr { kind: ExprKind::Str(p.as_str().trim_matches('"').to_string()), span },
            Rule::ident => Expr { kind: ExprKind::Name(self.name(&p)), span },
            r => unreachable!("grammar: unexpected expression rule {r:?}"),
        }
    }
}

/// What stands in for an expression that was refused.
fn zero(span: Span) -> Expr {
    Expr { kind: ExprKind::Number { text: "0".into(), value: 0.0, unit: None }, span }
}

/// `lhs OP rhs` over two subtrees and their depths.
fn binary(op: BinOp, (lhs, dl): (Expr, usize), (rhs, dr): (Expr, usize)) -> (Expr, usize) {
    let span = lhs.span.join(rhs.span);
    (Expr { kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)), span }, dl.max(dr) + 1)
}

/// Whether a pair carries a value: punctuation and the words of actions and expectations
/// are rules (so that an error can name them) that the tree does not keep.
fn not_punct(p: &Pair<Rule>) -> bool {
    !matches!(
        p.as_rule(),
        Rule::comma
            | Rule::rbracket
            | Rule::rparen
            | Rule::rbrace
            | Rule::kw_push
            | Rule::kw_remove
            | Rule::kw_swap
            | Rule::kw_set
            | Rule::kw_move
            | Rule::kw_to
            | Rule::kw_over
            | Rule::kw_event
            | Rule::kw_never
            | Rule::kw_violated
            | Rule::kw_final_stack
    )
}

fn cmp_op(s: &str) -> CmpOp {
    // The grammar's `cmp_op` matches exactly the vocabulary's symbols.
    CmpOp::from_word(s).unwrap_or(CmpOp::Approx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_keyword_list_is_the_grammars() {
        let grammar = include_str!("../../grammar/taskseq.pest");
        let rule = grammar.split("\nkeyword").nth(1).and_then(|r| r.split('}').next()).unwrap_or_default();
        let mut words: Vec<&str> = rule.split('"').skip(1).step_by(2).collect();
        let mut listed = KEYWORDS.to_vec();
        words.sort_unstable();
        listed.sort_unstable();
        assert_eq!(words, listed);
    }

    #[test]
    fn a_keyword_for_a_name_gets_the_whole_grammars_error() {
        for kw in KEYWORDS {
            let text = format!("let {kw} = 1\n");
            let e = parse_file(SourceId(0), &text).expect_err(kw);
            let strict = Grammar::parse(Rule::file, &text).map(|_| ()).map_err(|e| syntax_error(SourceId(0), &text, e));
            assert_eq!(Err(e), strict, "{kw}");
        }
        // Keywords may still begin a name, and name an argument.
        assert!(parse_file(SourceId(0), "let letter = f(at: 1, off: 2)\n").is_ok());
    }

    #[test]
    fn a_section_without_its_block_is_reported_at_the_section_and_only_a_declaration_is() {
        let message = |text: &str| parse_file(SourceId(0), text).expect_err(text).message;
        assert_eq!(message("fallback on\nrun { dt: 40 ms }\n"), "`fallback on` is not a form");
        assert_eq!(message("stack [a]\n  lookahead\n"), "`lookahead` needs a block");
        assert_eq!(message("lookahead // off, later\nrun { dt: 40 ms }\n"), "`lookahead` needs a block");
        // `remove` is an action in a scenario: its missing task is the grammar's error.
        assert_eq!(message("scenario {\n  at 2 s: remove\n}\n"), "unexpected `}`");
        // A block on the next line is still the section's block.
        assert!(parse_file(SourceId(0), "lookahead\n{ window: 5 }\n").is_ok());
        assert_eq!(message("fallback On\n"), "`fallback On` is not a form");
        assert_eq!(message("robot gantry\nrun { dt: 40 ms }\n"), "`robot gantry` needs a block");
        // A word of the language used as a value is not a section.
        assert_eq!(message("expect event fallback\nexpct converged\n"), "unexpected `expct`");
        assert_eq!(message("lookahead off\nexpct converged\n"), "unexpected `expct`");
    }
}
