//! Builds a [`Program`] from parsed files: merge, resolve, type-check, fill defaults — one
//! function per pass, in the order [`build_with`] runs them.

use super::builtins::{self, Category};
use super::conform::{Args, Conform, Names, Scope};
use super::eval::Env;
use super::loader::{Loaded, Models};
use super::program::*;
use super::value::{Dim, Val, ValKind};
use crate::diag::{Checked, Code, Diagnostic, Diagnostics, did_you_mean, escape};
use crate::robot::chain::Named;
use crate::robot::{Chain, JointMotion};
use crate::source::Span;
use crate::syntax::ast::*;
use crate::vocab::{IntoEnumIterator, RobotKind, Section, Word};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Builds the program for `variant` (`None`: the base script). `overrides` replace `let`s.
pub fn build(
    loaded: &Loaded,
    variant: Option<&str>,
    overrides: &[(String, Expr)],
) -> Result<Checked<Program>, Diagnostics> {
    build_with(loaded, variant, overrides, &[])
}

/// [`build`], with sweep fields from the command line (`--vary`) over the script's sweep.
pub fn build_with(
    loaded: &Loaded,
    variant: Option<&str>,
    overrides: &[(String, Expr)],
    vary: &[SweepField],
) -> Result<Checked<Program>, Diagnostics> {
    let files = loaded.files.as_slice();
    let mut diags = Diagnostics::default();
    let root = files.last().map(|f| f.source).unwrap_or_default();
    let root_span = Span::new(root, 0, 0);
    let variants = variants(files, &mut diags);
    let Some(chosen) = choose(&variants, variant, root_span, &mut diags) else {
        return Err(diags);
    };
    // Layers: each file in import order, then the variant.
    let mut layers: Vec<&[Item]> = files.iter().map(|f| f.items.as_slice()).collect();
    if let Some(v) = chosen {
        layers.push(&v.items);
    }
    let (lets, let_spans) = constants(&layers, chosen.is_some(), overrides, &mut diags);
    let decls = declarations(&layers, &let_spans, &mut diags);
    let declared: std::collections::HashSet<&str> = decls.iter().map(|d| d.name.name.as_str()).collect();
    let mut env = Env::new(&lets);
    env.check_names(|n| declared.contains(n) || builtins::is_word(n));
    env.eval_all();
    let merged = merge_sections(&layers, &mut env, root_span, &mut diags);
    let robot = robot_model(&merged[&Section::Robot], &loaded.models, root_span, &mut diags);

    let of = |k: DeclKind| Names::new(decls.iter().filter(|d| d.kind == k).map(|d| d.name.name.clone()).collect());
    let (task_names, constraint_names, object_names) =
        (of(DeclKind::Task), of(DeclKind::Constraint), of(DeclKind::Object));
    let mut cf = Conform {
        scope: Scope {
            tasks: &task_names,
            constraints: &constraint_names,
            objects: &object_names,
            lets: lets.keys().map(String::as_str).collect(),
            joint_dims: robot.joint_dims.clone(),
            dof: robot.dof,
            vision: robot.model.map(RobotKind::vision),
            chain: robot.model.map(|m| m == RobotKind::Urdf),
        },
        diags: vec![],
    };
    let (tasks, constraints, objects) = bind_declarations(&decls, &mut cf, &mut env);
    let (mut robot_decl, sections) = bind_sections(&merged, robot.model, &mut cf);
    robot_decl.chain = robot.chain.clone();
    camera_link(&sections, robot.chain.as_deref(), &mut diags);
    diags.0.append(&mut env.diags);
    diags.0.append(&mut cf.diags);

    let mut program = Program {
        robot: robot_decl,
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
        values: 0,
    };
    let root_items = files.last().map(|f| f.items.as_slice()).unwrap_or_default();
    super::rules::stack_and_protect(&mut program, &layers, &task_names, root_items, &mut diags);
    super::rules::scenario(&mut program, &layers, &mut env, &mut cf, &mut diags);
    super::rules::expects(&mut program, &layers, chosen.is_some(), &mut env, &mut cf, &mut diags);
    let scope = super::sweep::Scope {
        gantry: robot.model == Some(RobotKind::Gantry),
        dof: robot.dof,
        joint_dims: robot.joint_dims.as_deref(),
        objects: object_names.as_slice(),
        lets: lets.keys().map(String::as_str).collect(),
        variants: &program.variants,
    };
    program.sweep = super::sweep::sweep(&layers, chosen.is_some(), vary, &scope, &mut env, &mut diags);
    program.values = env.made();
    diags.0.append(&mut env.diags);
    diags.0.append(&mut cf.diags);
    super::sizes::iterations(&program, &mut diags);
    let clean = !diags.has_errors();
    super::lints::lints(&program, files, clean, &mut diags);
    diags.normalize();
    if diags.has_errors() { Err(diags) } else { Ok(Checked::new(program, diags)) }
}

/// Pass 1: every variant, declared in any file, each name once.
fn variants<'f>(files: &'f [File], diags: &mut Diagnostics) -> Vec<&'f Variant> {
    let mut variants: Vec<&Variant> = vec![];
    for i in files.iter().flat_map(|f| f.items.iter()) {
        if let Item::Variant(v) = i {
            match variants.iter().find(|p| p.name.name == v.name.name) {
                Some(prev) => diags.push(dup(&v.name, prev.name.span, "variant")),
                None => variants.push(v),
            }
        }
    }
    variants
}

/// Pass 2: the variant asked for (`Some(None)`: the base script), and what it may not hold;
/// `None` when there is no such variant.
fn choose<'f>(
    variants: &[&'f Variant],
    variant: Option<&str>,
    root_span: Span,
    diags: &mut Diagnostics,
) -> Option<Option<&'f Variant>> {
    let Some(name) = variant else { return Some(None) };
    let Some(v) = variants.iter().find(|v| v.name.name == name) else {
        let all: Vec<&str> = variants.iter().map(|v| v.name.name.as_str()).collect();
        let hint =
            did_you_mean(name, all.iter().copied()).map(|c| format!("did you mean `{c}`?")).unwrap_or_else(|| {
                if all.is_empty() {
                    "this script declares no variant".into()
                } else {
                    format!("variants: {}", all.join(", "))
                }
            });
        let m = format!("no variant `{}` in this script", escape(name));
        diags.push(Diagnostic::new(Code::UnknownVariant, root_span, m).help(hint));
        return None;
    };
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
    Some(Some(v))
}

/// Each constant's expression, borrowed from the files or the overrides (no copy).
type Lets<'f> = BTreeMap<String, (&'f Expr, Span)>;

/// Pass 3: the `let` constants (a variant's replace the script's), then `--set`.
fn constants<'f>(
    layers: &[&'f [Item]],
    has_variant: bool,
    overrides: &'f [(String, Expr)],
    diags: &mut Diagnostics,
) -> (Lets<'f>, BTreeMap<String, Span>) {
    let mut lets: Lets = BTreeMap::new();
    let mut spans: BTreeMap<String, Span> = BTreeMap::new();
    for (li, layer) in layers.iter().enumerate() {
        let is_variant = has_variant && li == layers.len() - 1;
        for i in *layer {
            let Item::Let(l) = i else { continue };
            match spans.get(&l.name.name) {
                Some(prev) if !is_variant => diags.push(dup(&l.name, *prev, "constant")),
                _ => {
                    spans.insert(l.name.name.clone(), l.name.span);
                    lets.insert(l.name.name.clone(), (&l.value, l.span));
                }
            }
        }
    }
    for (name, expr) in overrides {
        match lets.get_mut(name) {
            Some(slot) => slot.0 = expr,
            None => {
                let hint = did_you_mean(name, lets.keys().map(String::as_str))
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| "--set overrides a `let` constant of the script".into());
                let m = format!("--set names no constant `{}`", escape(name));
                diags.push(Diagnostic::new(Code::BadOverride, expr.span, m).help(hint));
            }
        }
    }
    (lets, spans)
}

/// Pass 4: the declarations of every layer, each name once and none a constant's.
fn declarations<'f>(layers: &[&'f [Item]], lets: &BTreeMap<String, Span>, diags: &mut Diagnostics) -> Vec<&'f Decl> {
    let mut names: BTreeMap<&str, Span> = BTreeMap::new();
    let mut decls: Vec<&Decl> = vec![];
    for i in layers.iter().flat_map(|l| l.iter()) {
        let Item::Decl(d) = i else { continue };
        if let Some(prev) = names.get(d.name.name.as_str()) {
            diags.push(dup(&d.name, *prev, d.kind.word()));
        } else if let Some(l) = lets.get(&d.name.name) {
            diags.push(dup(&d.name, *l, "constant"));
        } else {
            names.insert(&d.name.name, d.name.span);
            decls.push(d);
        }
    }
    decls
}

/// One settings block, merged over the layers: later layers override earlier fields.
struct Merged {
    off: bool,
    model: Option<Ident>,
    fields: BTreeMap<String, (Option<(String, Span)>, Val)>,
    span: Span,
    written: bool,
}

/// Pass 5: every settings block, merged over the layers (each present, written or not).
fn merge_sections(
    layers: &[&[Item]],
    env: &mut Env,
    root_span: Span,
    diags: &mut Diagnostics,
) -> BTreeMap<Section, Merged> {
    let empty = || Merged { off: false, model: None, fields: BTreeMap::new(), span: root_span, written: false };
    let mut merged: BTreeMap<Section, Merged> = Section::iter().map(|s| (s, empty())).collect();
    for layer in layers {
        let mut seen_here: BTreeMap<Section, Span> = BTreeMap::new();
        for i in *layer {
            let Item::Section(s) = i else { continue };
            let Some(key) = Section::from_word(&s.keyword.name) else {
                diags.push(unknown_section(&s.keyword));
                continue;
            };
            if let Some(prev) = seen_here.get(&key) {
                diags.push(
                    Diagnostic::new(Code::DuplicateSection, s.keyword.span, format!("`{key}` given twice in one file"))
                        .label("second block")
                        .note(*prev, "first block")
                        .help("merge the two blocks into one"),
                );
                continue;
            }
            seen_here.insert(key, s.keyword.span);
            let m = merged.get_mut(&key).expect("every section is pre-inserted");
            m.written = true;
            m.span = s.span;
            if !merge_model(key, s, m, diags) {
                continue;
            }
            if let Some(args) = &s.model_args {
                let fields = model_fields(s, args, diags);
                merge_fields(&fields, m, env, diags);
            }
            match &s.body {
                SectionBody::Off(_) if key.switchable() => m.off = true,
                SectionBody::Off(sp) => {
                    let switchable: Vec<&str> = Section::iter().filter(|s| s.switchable()).map(Section::word).collect();
                    diags.push(
                        Diagnostic::new(Code::WrongType, *sp, format!("`{key}` cannot be switched off"))
                            .label("not switchable")
                            .help(format!("only {} can be `off`", switchable.join(", "))),
                    );
                }
                SectionBody::Fields(fields) => {
                    m.off = false;
                    merge_fields(fields, m, env, diags);
                }
            }
        }
    }
    diags.0.append(&mut env.diags);
    merged
}

/// The model name of a block (`robot gantry { … }`); false when the block must be skipped.
fn merge_model(key: Section, s: &crate::syntax::ast::Section, m: &mut Merged, diags: &mut Diagnostics) -> bool {
    let Some(model) = &s.model else { return true };
    if key != Section::Robot {
        diags.push(
            Diagnostic::new(Code::UnknownArgument, model.span, format!("`{key}` takes no model name"))
                .label("unexpected name")
                .help(format!("write `{key} {{ ... }}`")),
        );
        return true;
    }
    match &m.model {
        Some(prev) if prev.name != model.name => {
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
            false
        }
        Some(_) => true,
        None => {
            m.model = Some(model.clone());
            true
        }
    }
}

/// `robot urdf("arm.urdf", tip: "tool0")`: the model's arguments as its block's fields,
/// positional ones in the order of the model's settings.
fn model_fields(s: &crate::syntax::ast::Section, args: &[Arg], diags: &mut Diagnostics) -> Vec<Field> {
    let model = s.model.as_ref().and_then(|m| RobotKind::from_word(&m.name));
    let params: Vec<&str> = builtins::settings(Section::Robot, model).map(|p| p.param.name).collect();
    let mut fields = vec![];
    let mut next = 0;
    for a in args {
        let key = match &a.name {
            Some(n) => n.clone(),
            None => {
                // Only the first setting (the URDF's `file`) is taken by position.
                let Some(name) = params.first().filter(|_| next == 0) else {
                    let model = s.model.as_ref().map_or("robot", |m| m.name.as_str());
                    let named: Vec<String> = params.iter().skip(1).map(|p| format!("`{p}: …`")).collect();
                    diags.push(
                        Diagnostic::new(
                            Code::TooManyArguments,
                            a.value.span,
                            format!("`{model}` takes one positional argument"),
                        )
                        .label("one too many")
                        .help(format!("name the others: {}", named.join(", "))),
                    );
                    continue;
                };
                next += 1;
                Ident { name: name.to_string(), span: a.value.span }
            }
        };
        // The loader reads the file a string written here names; anything else (a constant,
        // an expression) stands as a string the loader did not read, and the robot pass says
        // so once (`urdf_chain`), with no "missing field" after it.
        let value = match &a.value.kind {
            ExprKind::Str(_) => a.value.clone(),
            _ if key.name == "file" => Expr { kind: ExprKind::Str(String::new()), span: a.value.span },
            _ => a.value.clone(),
        };
        fields.push(Field { key, value });
    }
    fields
}

fn merge_fields(fields: &[Field], m: &mut Merged, env: &mut Env, diags: &mut Diagnostics) {
    let mut here: BTreeMap<&str, Span> = BTreeMap::new();
    for f in fields {
        if let Some(prev) = here.get(f.key.name.as_str()) {
            diags.push(
                Diagnostic::new(Code::RepeatedArgument, f.key.span, format!("field `{}` given twice", f.key.name))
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

/// The robot the script drives, as far as the checker can tell.
struct Robot {
    model: Option<RobotKind>,
    dof: Option<usize>,
    /// The dimension of each joint, when the model fixes it.
    joint_dims: Option<Vec<Dim>>,
    /// A URDF robot's chain.
    chain: Option<Arc<Chain>>,
}

/// A URDF robot's chain from its model, base and tip (the loader read and parsed the file).
fn urdf_chain(m: &Merged, models: &Models, diags: &mut Diagnostics) -> Option<Arc<Chain>> {
    let text = |key: &str| match m.fields.get(key).map(|(_, v)| v) {
        Some(Val { kind: ValKind::Str(s), span }) => Some((s.as_str(), *span)),
        _ => None,
    };
    let (_, file_at) = text("file")?;
    let Some(urdf) = models.get(file_at) else {
        if !models.tried(file_at) {
            diags.push(
                Diagnostic::new(Code::WrongType, file_at, "the URDF file must be named by a string written here")
                    .label("not a path in quotes")
                    .help("write the path itself, relative to the script: `robot urdf(\"arm.urdf\")`"),
            );
        }
        return None;
    };
    let (base, tip) = (text("base"), text("tip"));
    // A default base or tip the model does not settle is reported at the robot's file.
    let named =
        Named { base: Some(base.map_or(file_at, |b| b.1)), tip: Some(tip.map_or(file_at, |t| t.1)), cli: false };
    match Chain::new(urdf, base.map(|b| b.0), tip.map(|t| t.0), named) {
        Ok(c) if c.dof() > super::sizes::MAX_DOF => {
            diags.push(
                Diagnostic::new(
                    Code::OutOfRange,
                    file_at,
                    format!("the chain has {} joints, more than {}", c.dof(), super::sizes::MAX_DOF),
                )
                .label("too many joints")
                .help("choose a base and a tip closer together"),
            );
            None
        }
        Ok(c) => {
            meshes(&c, file_at, diags);
            Some(Arc::new(c))
        }
        Err(d) => {
            diags.push(d);
            None
        }
    }
}

/// `camera { on: "link" }`: a link of the chain.
fn camera_link(sections: &BTreeMap<Section, SectionDecl>, chain: Option<&Chain>, diags: &mut Diagnostics) {
    let (Some(chain), Some(camera)) = (chain, sections.get(&Section::Camera)) else { return };
    let Some(Val { kind: ValKind::Str(name), span }) = camera.fields.get("on") else { return };
    if chain.link(name).is_none() {
        let hint = super::fits::link_hint(chain, name);
        diags.push(
            Diagnostic::new(
                Code::UrdfUnknownLink,
                *span,
                format!("the camera is on `{name}`, not a link of the chain"),
            )
            .label("not on the chain")
            .help(hint),
        );
    }
}

/// W0008: the chain's links whose collision shape is a mesh (not loaded).
fn meshes(c: &Chain, at: Span, diags: &mut Diagnostics) {
    let links: Vec<String> = c
        .links
        .iter()
        .filter(|l| l.collisions.iter().any(|k| matches!(k.geometry, crate::robot::Geometry::Mesh { .. })))
        .map(|l| format!("`{}`", escape(&l.name)))
        .collect();
    if !links.is_empty() {
        diags.push(
            Diagnostic::new(
                Code::MeshNotChecked,
                at,
                format!(
                    "the collision meshes of {} are not loaded: contact with them is not checked",
                    links.join(", ")
                ),
            )
            .label("meshes in this model")
            .help("give those links a box, cylinder, sphere or capsule `<collision>` (beside or instead of the mesh)"),
        );
    }
}

/// Pass 6: the robot model, its DOF and its joints' dimensions.
fn robot_model(m: &Merged, models: &Models, root_span: Span, diags: &mut Diagnostics) -> Robot {
    let model = match &m.model {
        Some(id) => match RobotKind::from_word(&id.name) {
            Some(k) => Some(k),
            None => {
                let hint = did_you_mean(&id.name, RobotKind::WORDS.iter().copied())
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| format!("models: {}", RobotKind::listed()));
                diags.push(
                    Diagnostic::new(Code::UnknownKind, id.span, format!("unknown robot model `{}`", id.name))
                        .label("not a robot model")
                        .help(hint),
                );
                None
            }
        },
        None => {
            let span = if m.written { m.span } else { root_span };
            diags.push(
                Diagnostic::new(Code::MissingArgument, span, "no robot declared")
                    .help("add `import std.gantry`, or declare `robot generic { dof: 3 }`"),
            );
            None
        }
    };
    let chain = (model == Some(RobotKind::Urdf)).then(|| urdf_chain(m, models, diags)).flatten();
    let dof = match model {
        Some(RobotKind::Gantry) => Some(6),
        Some(RobotKind::Urdf) => chain.as_ref().map(|c| c.dof()),
        Some(RobotKind::Generic) => m
            .fields
            .get("dof")
            .and_then(|(_, v)| v.num())
            // Over the limit is reported when the field is bound; nothing is sized by it.
            .filter(|d| (1.0..=super::sizes::MAX_DOF as f64).contains(d) && d.fract() == 0.0)
            .map(|d| d as usize),
        None => None,
    };
    let joint_dims = match (model, &chain) {
        (Some(RobotKind::Gantry), _) => {
            Some(vec![Dim::LENGTH, Dim::LENGTH, Dim::LENGTH, Dim::ANGLE, Dim::ANGLE, Dim::ANGLE])
        }
        (_, Some(c)) => Some(
            c.joints
                .iter()
                .map(|j| if j.motion == JointMotion::Prismatic { Dim::LENGTH } else { Dim::ANGLE })
                .collect(),
        ),
        _ => None,
    };
    Robot { model, dof, joint_dims, chain }
}

/// Pass 7: each declaration bound to its built-in, modifiers with their defaults.
fn bind_declarations(
    decls: &[&Decl],
    cf: &mut Conform,
    env: &mut Env,
) -> (Vec<Declared>, Vec<Declared>, Vec<Declared>) {
    let (mut tasks, mut constraints, mut objects) = (vec![], vec![], vec![]);
    for d in decls {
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
        let Some(modifiers) = modifiers(cf, env, d) else { continue };
        let item = Declared {
            name: d.name.name.clone(),
            name_span: d.name.span,
            kind,
            args: bound.args,
            modifiers,
            span: d.span,
        };
        match d.kind {
            DeclKind::Task => tasks.push(item),
            DeclKind::Constraint => constraints.push(item),
            DeclKind::Object => objects.push(item),
        }
    }
    (tasks, constraints, objects)
}

/// Pass 8: every settings block against the settings table, defaults filled in.
fn bind_sections(
    merged: &BTreeMap<Section, Merged>,
    model: Option<RobotKind>,
    cf: &mut Conform,
) -> (RobotDecl, BTreeMap<Section, SectionDecl>) {
    let robot_m = &merged[&Section::Robot];
    // No program is compiled from a check with errors: an unknown model reads as generic.
    let kind = model.unwrap_or(RobotKind::Generic);
    let mut robot = RobotDecl { model: kind, fields: Args::new(), span: robot_m.span, chain: None };
    let mut sections = BTreeMap::new();
    for (&key, m) in merged {
        if key == Section::Robot && model.is_none() {
            continue;
        }
        // An arm from a URDF may carry no camera: its camera and scene are optional.
        let unwritten_on_arm = model == Some(RobotKind::Urdf) && !m.written;
        if key.needs_vision() && (!model.is_some_and(RobotKind::vision) || unwritten_on_arm) {
            if m.written && model.is_some() {
                cf.diags.push(
                    Diagnostic::new(Code::Unavailable, m.span, format!("`{key}` is not available on this robot"))
                        .label("needs the gantry world")
                        .help("cameras and scenes belong to the gantry: `import std.gantry`"),
                );
            }
            sections.insert(key, SectionDecl { off: m.off, fields: Args::new(), span: m.span });
            continue;
        }
        let table: Vec<_> = builtins::settings(key, model).map(|s| s.param).collect();
        let pairs: Vec<_> = m.fields.values().cloned().collect();
        let owner = if key == Section::Robot { format!("robot {kind}") } else { key.to_string() };
        let fields = cf.bind(&owner, &table, &pairs, m.span, "field").unwrap_or_default();
        if key == Section::Robot {
            robot.fields = fields;
        } else {
            sections.insert(key, SectionDecl { off: m.off, fields, span: m.span });
        }
    }
    (robot, sections)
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
        .or_else(|| did_you_mean(&keyword.name, Section::WORDS.iter().copied()).map(|c| format!("did you mean `{c}`?")))
        .unwrap_or_else(|| format!("settings blocks: {}", Section::listed()));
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
