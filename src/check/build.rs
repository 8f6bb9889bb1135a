//! Builds a [`Program`] from parsed files: merge, resolve, type-check, fill defaults.

use super::builtins::{self, Category, SECTIONS, SWITCHABLE};
use super::conform::{Args, Conform, Names, Scope};
use super::eval::Env;
use super::program::*;
use super::value::{Dim, Val, ValKind};
use crate::diag::{Code, Diagnostic, Diagnostics, did_you_mean, escape};
use crate::source::Span;
use crate::syntax::ast::*;
use std::collections::BTreeMap;

/// Builds the program for `variant` (`None`: the base script). `overrides` replace `let`s.
pub fn build(files: &[File], variant: Option<&str>, overrides: &[(String, Expr)]) -> (Option<Program>, Diagnostics) {
    build_with(files, variant, overrides, &[])
}

/// [`build`], with sweep fields from the command line (`--vary`) over the script's sweep.
pub fn build_with(
    files: &[File],
    variant: Option<&str>,
    overrides: &[(String, Expr)],
    vary: &[SweepField],
) -> (Option<Program>, Diagnostics) {
    let mut diags = Diagnostics::default();
    let root = files.last().map(|f| f.source).unwrap_or_default();
    let root_span = Span::new(root, 0, 0);

    // Variants are declared in any file; the chosen one's items come last.
    let mut variants: Vec<&Variant> = vec![];
    for f in files {
        for i in &f.items {
            if let Item::Variant(v) = i {
                if let Some(prev) = variants.iter().find(|p| p.name.name == v.name.name) {
                    diags.push(dup(&v.name, prev.name.span, "variant"));
                } else {
                    variants.push(v);
                }
            }
        }
    }
    let chosen = match variant {
        None => None,
        Some(name) => match variants.iter().find(|v| v.name.name == name) {
            Some(v) => Some(*v),
            None => {
                let hint = did_you_mean(name, variants.iter().map(|v| v.name.name.as_str()))
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| {
                        let all: Vec<&str> = variants.iter().map(|v| v.name.name.as_str()).collect();
                        if all.is_empty() {
                            "this script declares no variant".into()
                        } else {
                            format!("variants: {}", all.join(", "))
                        }
                    });
                diags.push(
                    Diagnostic::new(
                        Code::UnknownVariant,
                        root_span,
                        format!("no variant `{}` in this script", escape(name)),
                    )
                    .help(hint),
                );
                return (None, diags);
            }
        },
    };
    if let Some(v) = chosen {
        for i in &v.items {
            let bad = match i {
                Item::Decl(d) => Some(d.kind.word()),
                Item::Import(_) => Some("import"),
                Item::Scenario(_) => Some("scenario"),
                Item::Variant(_) => Some("variant"),
                _ => None,
            };
            if let Some(what) = bad {
                diags.push(
                    Diagnostic::new(Code::NotInVariant, i.span(), format!("a variant cannot declare a {what}"))
                        .label("not allowed in a variant")
                        .help("a variant overrides settings, constants, the stack and expectations; declare this in the script"),
                );
            }
        }
    }
    // Layers: each file in import order, then the variant.
    let mut layers: Vec<&[Item]> = files.iter().map(|f| f.items.as_slice()).collect();
    if let Some(v) = chosen {
        layers.push(&v.items);
    }

    // ---- constants
    let mut lets: BTreeMap<String, (Expr, Span)> = BTreeMap::new();
    let mut let_spans: BTreeMap<String, Span> = BTreeMap::new();
    for (li, layer) in layers.iter().enumerate() {
        let is_variant = chosen.is_some() && li == layers.len() - 1;
        for i in *layer {
            if let Item::Let(l) = i {
                match let_spans.get(&l.name.name) {
                    Some(prev) if !is_variant => diags.push(dup(&l.name, *prev, "constant")),
                    _ => {
                        let_spans.insert(l.name.name.clone(), l.name.span);
                        lets.insert(l.name.name.clone(), (l.value.clone(), l.span));
                    }
                }
            }
        }
    }
    for (name, expr) in overrides {
        match lets.get_mut(name) {
            Some(slot) => slot.0 = expr.clone(),
            None => {
                let hint = did_you_mean(name, lets.keys().map(String::as_str))
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| "--set overrides a `let` constant of the script".into());
                diags.push(
                    Diagnostic::new(
                        Code::BadOverride,
                        expr.span,
                        format!("--set names no constant `{}`", escape(name)),
                    )
                    .help(hint),
                );
            }
        }
    }
    let declared: std::collections::HashSet<&str> = layers
        .iter()
        .flat_map(|l| l.iter())
        .filter_map(|i| match i {
            Item::Decl(d) => Some(d.name.name.as_str()),
            _ => None,
        })
        .collect();
    let mut env = Env::new(&lets);
    env.check_names(|n| declared.contains(n) || builtins::is_word(n));
    env.eval_all();
    diags.0.append(&mut env.diags);

    // ---- sections, merged: later layers override earlier fields
    struct Merged {
        off: bool,
        model: Option<Ident>,
        fields: BTreeMap<String, (Option<(String, Span)>, Val)>,
        span: Span,
        written: bool,
    }
    let mut merged: BTreeMap<&'static str, Merged> = SECTIONS
        .iter()
        .map(|s| (*s, Merged { off: false, model: None, fields: BTreeMap::new(), span: root_span, written: false }))
        .collect();
    for layer in &layers {
        let mut seen_here: BTreeMap<&str, Span> = BTreeMap::new();
        for i in *layer {
            let Item::Section(s) = i else { continue };
            let Some(key) = SECTIONS.iter().find(|k| **k == s.keyword.name) else {
                diags.push(unknown_section(&s.keyword));
                continue;
            };
            if let Some(prev) = seen_here.get(key) {
                diags.push(
                    Diagnostic::new(Code::DuplicateSection, s.keyword.span, format!("`{key}` given twice in one file"))
                        .label("second block")
                        .note(*prev, "first block")
                        .help("merge the two blocks into one"),
                );
                continue;
            }
            seen_here.insert(key, s.keyword.span);
            let m = merged.get_mut(key).expect("every section is pre-inserted");
            m.written = true;
            m.span = s.span;
            if let Some(model) = &s.model {
                if *key != "robot" {
                    diags.push(
                        Diagnostic::new(Code::UnknownArgument, model.span, format!("`{key}` takes no model name"))
                            .label("unexpected name")
                            .help(format!("write `{key} {{ ... }}`")),
                    );
                } else if let Some(prev) = &m.model {
                    if prev.name != model.name {
                        diags.push(
                            Diagnostic::new(
                                Code::DuplicateSection,
                                model.span,
                                format!("robot redeclared as `{}`, was `{}`", model.name, prev.name),
                            )
                            .label("another model")
                            .note(prev.span, "first declared here")
                            .help("a script drives one robot: drop one of the two, or its import"),
                        );
                        continue;
                    }
                } else {
                    m.model = Some(model.clone());
                }
            }
            match &s.body {
                SectionBody::Off(sp) => {
                    if SWITCHABLE.contains(key) {
                        m.off = true;
                    } else {
                        diags.push(
                            Diagnostic::new(Code::WrongType, *sp, format!("`{key}` cannot be switched off"))
                                .label("not switchable")
                                .help(format!("only {} can be `off`", SWITCHABLE.join(", "))),
                        );
                    }
                }
                SectionBody::Fields(fields) => {
                    m.off = false;
                    let mut here: BTreeMap<&str, Span> = BTreeMap::new();
                    for f in fields {
                        if let Some(prev) = here.get(f.key.name.as_str()) {
                            diags.push(
                                Diagnostic::new(
                                    Code::RepeatedArgument,
                                    f.key.span,
                                    format!("field `{}` given twice", f.key.name),
                                )
                                .label("again here")
                                .note(*prev, "first given here")
                                .help("keep one of them"),
                            );
                            continue;
                        }
                        here.insert(&f.key.name, f.key.span);
                        if let Some(v) = env.eval(&f.value) {
                            m.fields.insert(f.key.name.clone(), (Some((f.key.name.clone(), f.key.span)), v));
                        }
                    }
                }
            }
        }
    }
    diags.0.append(&mut env.diags);

    // ---- robot
    let robot_m = &merged["robot"];
    let model = match &robot_m.model {
        Some(m) if builtins::ROBOT_MODELS.contains(&m.name.as_str()) => Some(m.name.clone()),
        Some(m) => {
            let hint = did_you_mean(&m.name, builtins::ROBOT_MODELS.iter().copied())
                .map(|c| format!("did you mean `{c}`?"))
                .unwrap_or_else(|| format!("models: {}", builtins::ROBOT_MODELS.join(", ")));
            diags.push(
                Diagnostic::new(Code::UnknownKind, m.span, format!("unknown robot model `{}`", m.name))
                    .label("not a robot model")
                    .help(hint),
            );
            None
        }
        None => {
            let span = if robot_m.written { robot_m.span } else { root_span };
            diags.push(
                Diagnostic::new(Code::MissingArgument, span, "no robot declared")
                    .help("add `import std.gantry`, or declare `robot generic { dof: 3 }`"),
            );
            None
        }
    };
    let dof = match model.as_deref() {
        Some("gantry") => Some(6),
        Some(_) => robot_m
            .fields
            .get("dof")
            .and_then(|(_, v)| v.num())
            // Over the limit is reported when the field is bound; nothing is sized by it.
            .filter(|d| (1.0..=super::sizes::MAX_DOF as f64).contains(d) && d.fract() == 0.0)
            .map(|d| d as usize),
        None => None,
    };
    let joint_dims = match model.as_deref() {
        Some("gantry") => Some(vec![Dim::LENGTH, Dim::LENGTH, Dim::LENGTH, Dim::ANGLE, Dim::ANGLE, Dim::ANGLE]),
        _ => None,
    };

    // ---- declarations
    let mut names: BTreeMap<String, Span> = BTreeMap::new();
    let mut decls: Vec<&Decl> = vec![];
    for layer in &layers {
        for i in *layer {
            if let Item::Decl(d) = i {
                if let Some(prev) = names.get(&d.name.name) {
                    diags.push(dup(&d.name, *prev, d.kind.word()));
                    continue;
                }
                if let Some(l) = let_spans.get(&d.name.name) {
                    diags.push(dup(&d.name, *l, "constant"));
                    continue;
                }
                names.insert(d.name.name.clone(), d.name.span);
                decls.push(d);
            }
        }
    }
    let of = |k: DeclKind| Names::new(decls.iter().filter(|d| d.kind == k).map(|d| d.name.name.clone()).collect());
    let (task_names, constraint_names, object_names) =
        (of(DeclKind::Task), of(DeclKind::Constraint), of(DeclKind::Object));
    let mut cf = Conform {
        scope: Scope {
            tasks: &task_names,
            constraints: &constraint_names,
            objects: &object_names,
            lets: lets.keys().map(String::as_str).collect(),
            joint_dims: joint_dims.clone(),
            dof,
            vision: model.as_deref().map(|m| m == "gantry"),
        },
        diags: vec![],
    };
    let mut tasks = vec![];
    let mut constraints = vec![];
    let mut objects = vec![];
    for d in &decls {
        let cat = match d.kind {
            DeclKind::Task => Category::Feature,
            DeclKind::Constraint => Category::Constraint,
            DeclKind::Object => Category::Shape,
        };
        let Some(callv) = env.eval(&Expr { kind: ExprKind::Call(d.call.clone()), span: d.call.span }) else {
            continue;
        };
        let Some((kind, Val { kind: ValKind::Bound(bound), .. })) = cf.call(&callv, cat) else {
            continue;
        };
        let args = bound.args;
        let mods = modifiers(&mut cf, &mut env, d);
        let Some(modifiers) = mods else { continue };
        let item = Declared { name: d.name.name.clone(), name_span: d.name.span, kind, args, modifiers, span: d.span };
        match d.kind {
            DeclKind::Task => tasks.push(item),
            DeclKind::Constraint => constraints.push(item),
            DeclKind::Object => objects.push(item),
        }
    }

    // ---- sections against the settings table
    let mut robot = RobotDecl { model: model.clone().unwrap_or_default(), fields: Args::new(), span: robot_m.span };
    let mut sections = BTreeMap::new();
    for (key, m) in &merged {
        let table: Vec<_> = builtins::settings(key, model.as_deref().unwrap_or("")).map(|s| s.param).collect();
        if *key == "robot" && model.is_none() {
            continue;
        }
        if matches!(*key, "camera" | "scene") && model.as_deref() != Some("gantry") {
            if m.written && model.is_some() {
                cf.diags.push(
                    Diagnostic::new(Code::Unavailable, m.span, format!("`{key}` is not available on this robot"))
                        .label("needs the gantry world")
                        .help("cameras and scenes belong to the gantry: `import std.gantry`"),
                );
            }
            sections.insert(*key, SectionDecl { off: m.off, fields: Args::new(), span: m.span });
            continue;
        }
        let pairs: Vec<_> = m.fields.values().cloned().collect();
        let owner = if *key == "robot" { format!("robot {}", robot.model) } else { key.to_string() };
        let fields = cf.bind(&owner, &table, &pairs, m.span, "field").unwrap_or_default();
        if *key == "robot" {
            robot.fields = fields;
        } else {
            sections.insert(*key, SectionDecl { off: m.off, fields, span: m.span });
        }
    }
    diags.0.append(&mut env.diags);
    diags.0.append(&mut cf.diags);

    let mut program = Program {
        robot,
        sections,
        tasks,
        constraints,
        objects,
        stack: vec![],
        protect: vec![],
        scenario: vec![],
        expects: vec![],
        variant: chosen.map(|v| v.name.name.clone()),
        variants: variants.iter().map(|v| v.name.name.clone()).collect(),
        root_span,
        sweep: None,
    };
    let root_items = files.last().map(|f| f.items.as_slice()).unwrap_or_default();
    super::rules::stack_and_protect(&mut program, &layers, &task_names, root_items, &mut diags);
    super::rules::scenario(&mut program, &layers, &mut env, &mut cf, &mut diags);
    super::rules::expects(&mut program, &layers, chosen.is_some(), &mut env, &mut cf, &mut diags);
    let scope = super::sweep::Scope {
        gantry: model.as_deref() == Some("gantry"),
        dof,
        joint_dims: joint_dims.as_deref(),
        objects: object_names.as_slice(),
        lets: lets.keys().map(String::as_str).collect(),
        variants: &program.variants,
    };
    program.sweep = super::sweep::sweep(&layers, chosen.is_some(), vary, &scope, &mut env, &mut diags);
    diags.0.append(&mut env.diags);
    diags.0.append(&mut cf.diags);
    super::sizes::iterations(&program, &mut diags);
    let clean = !diags.has_errors();
    super::lints::lints(&program, files, clean, &mut diags);
    diags.normalize();
    let ok = !diags.has_errors();
    (ok.then_some(program), diags)
}

fn modifiers(cf: &mut Conform, env: &mut Env, d: &Decl) -> Option<Args> {
    let params = builtins::modifiers(d.kind);
    let mut pairs = vec![];
    for m in &d.modifiers {
        if !params.iter().any(|p| p.name == m.keyword.name) {
            let allowed: Vec<&str> = params.iter().map(|p| p.name).collect();
            let help = if allowed.is_empty() {
                format!("a {} takes no modifiers", d.kind.word())
            } else {
                format!("a {} takes {}", d.kind.word(), allowed.join(" and "))
            };
            cf.diags.push(
                Diagnostic::new(
                    Code::UnknownArgument,
                    m.keyword.span,
                    format!("`{}` does not apply to a {}", m.keyword.name, d.kind.word()),
                )
                .label("not for this declaration")
                .help(help),
            );
            continue;
        }
        let v = env.eval(&m.value)?;
        pairs.push((Some((m.keyword.name.clone(), m.keyword.span)), v));
    }
    cf.bind(&d.name.name, params, &pairs, d.name.span.join(d.call.span), "modifier")
}

/// `qp { … }`, `solvr { … }`: a block no stage would read.
fn unknown_section(keyword: &Ident) -> Diagnostic {
    let qp = (keyword.name == "qp").then(|| "the QP check is `qp_check { mode: monitor }` (or `enforce`)".to_string());
    let hint = qp
        .or_else(|| did_you_mean(&keyword.name, SECTIONS.iter().copied()).map(|c| format!("did you mean `{c}`?")))
        .unwrap_or_else(|| format!("settings blocks: {}", SECTIONS.join(", ")));
    Diagnostic::new(Code::UnknownKind, keyword.span, format!("unknown settings block `{}`", keyword.name))
        .label("not a settings block")
        .help(hint)
}

pub(super) fn dup(name: &Ident, prev: Span, what: &str) -> Diagnostic {
    Diagnostic::new(Code::DuplicateName, name.span, format!("`{}` is declared twice", name.name))
        .label(format!("{what} declared again"))
        .note(prev, "first declared here")
        .help("rename one of them")
}
