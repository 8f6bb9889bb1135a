//! `sweep { … }`: what a sweep varies (start joints, the start camera pose, an object's
//! position, a `let`), over which values, and how it is sampled — names, units and
//! ranges checked like the rest of the language.

use super::eval::Env;
use super::sizes::{self, MAX_SAMPLES};
use super::value::{Dim, Val, ValKind};
use crate::diag::{Code, Diagnostic, Diagnostics, did_you_mean};
use crate::source::Span;
use crate::syntax::ast::{Item, SweepField, SweepValue};

/// What one axis of a sweep moves.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepTarget {
    /// A start joint (0-based), absolute.
    Joint(usize),
    /// An offset of the start camera pose along (or about) its own axes: x y z rx ry rz.
    Camera(usize),
    /// A coordinate (0 = x, 1 = y, 2 = z) of an object's centre, in the base frame.
    Object { name: String, coord: usize },
    /// A `let` constant.
    Let(String),
}

/// The values of one axis, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepValues {
    /// Uniform over `[lo, hi]` (`lo .. hi`).
    Range(f64, f64),
    /// Exactly these values (`[a, b, c]`).
    List(Vec<f64>),
    /// Uniform over the script's value ± d (`within(d)`).
    Within(f64),
    /// Normal around the script's value (or `mean`) with deviation σ (`normal(σ)`).
    Normal { mean: Option<f64>, sigma: f64 },
}

pub use crate::vocab::Sampling;
use crate::vocab::Word;

#[derive(Clone, Debug, PartialEq)]
pub struct SweepAxis {
    /// As written: `q4`, `camera.x`, `pillar.y`, `lambda`.
    pub name: String,
    pub target: SweepTarget,
    pub values: SweepValues,
    /// The dimension of the values (for printing).
    pub dim: Dim,
    /// The script's value of a swept `let` (what `within` and `normal` centre on).
    pub base: Option<f64>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SweepDecl {
    pub axes: Vec<SweepAxis>,
    pub samples: usize,
    pub sampling: Sampling,
    pub seed: u64,
    /// Variants `taskseq sweep` runs beside the base script when none is given.
    pub variants: Vec<String>,
    pub span: Span,
}

/// What the sweep checker needs to know of the program.
pub struct Scope<'a> {
    pub gantry: bool,
    pub dof: Option<usize>,
    pub joint_dims: Option<&'a [Dim]>,
    pub objects: &'a [String],
    pub lets: Vec<&'a str>,
    pub variants: &'a [String],
}

const SETTINGS: [&str; 4] = ["samples", "sampling", "seed", "variants"];
const AXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// The sweep of the base script (a variant may not declare one), with `extra` fields from
/// the command line (`--vary`) replacing or adding to the script's.
pub fn sweep(
    layers: &[&[Item]],
    in_variant: bool,
    extra: &[SweepField],
    scope: &Scope,
    env: &mut Env,
    diags: &mut Diagnostics,
) -> Option<SweepDecl> {
    // A file's sweep replaces the one of a file it imports (a scene family sweeps an
    // experiment its own way, as a later settings block overrides an earlier one); two in
    // one file are an error.
    let mut found: Option<(Vec<SweepField>, Span)> = None;
    let mut found_in = 0;
    for (li, layer) in layers.iter().enumerate() {
        for item in *layer {
            let Item::Sweep(s) = item else { continue };
            if in_variant && li == layers.len() - 1 {
                diags.push(
                    Diagnostic::new(Code::NotInVariant, s.span, "a variant cannot declare a sweep")
                        .label("not allowed in a variant")
                        .help("declare the sweep once in the script; `taskseq sweep --variant V` runs it on a variant"),
                );
            } else if let Some((_, prev)) = found.as_ref().filter(|_| found_in == li) {
                diags.push(
                    Diagnostic::new(Code::DuplicateSection, s.span, "`sweep` given twice")
                        .note(*prev, "first given here")
                        .help("write every swept quantity in one `sweep { … }`"),
                );
            } else {
                found = Some((s.fields.clone(), s.span));
                found_in = li;
            }
        }
    }
    if found.is_none() && extra.is_empty() {
        return None;
    }
    let (mut fields, span) = found.unwrap_or_else(|| (vec![], extra[0].span));
    for f in extra {
        fields.retain(|g| g.name.name != f.name.name);
        fields.push(f.clone());
    }
    let mut c = Checker { scope, env, diags, seen: vec![] };
    let mut decl =
        SweepDecl { axes: vec![], samples: 100, sampling: Sampling::Halton, seed: 1, variants: vec![], span };
    for f in &fields {
        if c.seen.contains(&f.name.name) {
            c.diags.push(
                Diagnostic::new(
                    Code::RepeatedArgument,
                    f.name.span,
                    format!("`{}` given twice in the sweep", f.name.name),
                )
                .help("each quantity varies once"),
            );
            continue;
        }
        c.seen.push(f.name.name.clone());
        if SETTINGS.contains(&f.name.name.as_str()) {
            c.setting(f, &mut decl);
        } else if let Some(axis) = c.axis(f) {
            decl.axes.push(axis);
        }
    }
    if decl.sampling == Sampling::Grid {
        grid_size(&decl, &fields, c.diags);
    }
    let attempted = fields.iter().any(|f| !SETTINGS.contains(&f.name.name.as_str()));
    if decl.axes.is_empty() && !attempted {
        c.diags.push(
            Diagnostic::new(Code::MissingArgument, span, "the sweep varies nothing")
                .help("name what varies, e.g. `q4: 150 deg .. 356 deg` or `pillar.x: within(2 cm)`"),
        );
        return None;
    }
    (!decl.axes.is_empty()).then_some(decl)
}

/// A grid has every combination of its axes' points: each list's values, and at least two
/// points of each continuous axis. Refused when that is over [`MAX_SAMPLES`] already.
fn grid_size(decl: &SweepDecl, fields: &[SweepField], diags: &mut Diagnostics) {
    let least = decl.axes.iter().fold(1u64, |n, a| {
        let points = match &a.values {
            SweepValues::List(xs) => xs.len() as u64,
            _ => 2,
        };
        n.saturating_mul(points)
    });
    if least > MAX_SAMPLES as u64 {
        let at = fields.iter().find(|f| f.name.name == "sampling").map_or(decl.span, |f| f.span);
        let msg = format!("a grid of these axes has at least {least} samples, over the limit of {MAX_SAMPLES}");
        diags.push(
            Diagnostic::new(Code::OutOfRange, at, msg)
                .label("every combination of the axes' points")
                .help("sweep fewer axes or shorter lists, or draw `sampling: halton` points"),
        );
    }
}

struct Checker<'a, 'b, 'c> {
    scope: &'a Scope<'a>,
    env: &'b mut Env<'c>,
    diags: &'b mut Diagnostics,
    seen: Vec<String>,
}

impl Checker<'_, '_, '_> {
    fn eval(&mut self, e: &crate::syntax::ast::Expr) -> Option<Val> {
        let v = self.env.eval(e);
        self.diags.0.append(&mut self.env.diags);
        v
    }

    fn setting(&mut self, f: &SweepField, decl: &mut SweepDecl) {
        let SweepValue::Expr(e) = &f.value else {
            self.diags.push(
                Diagnostic::new(Code::WrongType, f.span, format!("`{}` takes one value, not a range", f.name.name))
                    .help("e.g. `samples: 200`"),
            );
            return;
        };
        let Some(v) = self.eval(e) else { return };
        match f.name.name.as_str() {
            "samples" | "seed" => {
                let n = match v.kind {
                    ValKind::Num(n, d) if d.is_none() && n.fract() == 0.0 && (0.0..1e12).contains(&n) => n as u64,
                    _ => {
                        self.diags.push(
                            Diagnostic::new(Code::WrongType, v.span, format!("`{}` is a whole number", f.name.name))
                                .label(format!("{} here", v.kind_word()))
                                .help(format!("e.g. `{}: 200`", f.name.name)),
                        );
                        return;
                    }
                };
                if f.name.name == "seed" {
                    decl.seed = n;
                } else if n > MAX_SAMPLES as u64 {
                    let help =
                        format!("a sweep draws at most {MAX_SAMPLES} samples: draw fewer, or sweeps of other seeds");
                    self.diags.push(sizes::over("`samples`", n as f64, MAX_SAMPLES as f64, v.span, help));
                } else if n == 0 {
                    self.diags.push(
                        Diagnostic::new(Code::NotPositive, v.span, "a sweep needs at least one sample")
                            .help("e.g. `samples: 200`"),
                    );
                } else {
                    decl.samples = n as usize;
                }
            }
            "sampling" => match v.name().and_then(Sampling::from_word) {
                Some(s) => decl.sampling = s,
                None => {
                    let hint = v.name().and_then(|o| did_you_mean(o, Sampling::WORDS.iter().copied()));
                    self.diags.push(
                        Diagnostic::new(Code::UnknownKind, v.span, "unknown sampling")
                            .label(format!("not {}", Sampling::alternatives()))
                            .help(hint.map_or(
                                "sampling is `grid`, `halton` (low-discrepancy, the default) or `uniform`".into(),
                                |h| format!("did you mean `{h}`?"),
                            )),
                    );
                }
            },
            _ => {
                let names: Option<Vec<String>> =
                    v.elements().and_then(|xs| xs.iter().map(|x| x.name().map(String::from)).collect());
                let Some(names) = names else {
                    self.diags.push(
                        Diagnostic::new(Code::WrongType, v.span, "`variants` is a list of variant names")
                            .help("e.g. `variants: [no_lookahead, classical]`"),
                    );
                    return;
                };
                for n in &names {
                    if !self.scope.variants.contains(n) {
                        let hint = did_you_mean(n, self.scope.variants.iter().map(String::as_str));
                        self.diags.push(
                            Diagnostic::new(Code::UnknownVariant, v.span, format!("no variant `{n}` in this script"))
                                .help(hint.map_or("declare it with `variant NAME { … }`".into(), |h| {
                                    format!("did you mean `{h}`?")
                                })),
                        );
                    }
                }
                decl.variants = names;
            }
        }
    }

    /// Resolves what a name moves and the dimension its values must have.
    fn target(&mut self, f: &SweepField) -> Option<(SweepTarget, Option<Dim>, Option<f64>)> {
        let name = &f.name.name;
        let at = f.name.span;
        if let Some((head, coord)) = name.split_once('.') {
            let Some(c) = AXES.iter().position(|a| *a == coord) else {
                self.diags.push(
                    Diagnostic::new(Code::UnknownArgument, at, format!("`{coord}` is not a coordinate"))
                        .help("a position is swept by `.x`, `.y` or `.z`; the camera also by `.rx`, `.ry`, `.rz`"),
                );
                return None;
            };
            if head == "camera" {
                if !self.scope.gantry {
                    self.diags.push(
                        Diagnostic::new(Code::Unavailable, at, "`camera` is not available on this robot")
                            .label("needs the gantry world")
                            .help("sweep start joints (`q1`, …) on a generic robot"),
                    );
                    return None;
                }
                let dim = if c < 3 { Dim::LENGTH } else { Dim::ANGLE };
                return Some((SweepTarget::Camera(c), Some(dim), None));
            }
            if c >= 3 {
                self.diags.push(
                    Diagnostic::new(Code::UnknownArgument, at, format!("an object has no `{coord}`"))
                        .help("sweep an object's position by `.x`, `.y` or `.z`"),
                );
                return None;
            }
            if !self.scope.objects.iter().any(|o| o == head) {
                let hint = did_you_mean(head, self.scope.objects.iter().map(String::as_str).chain(["camera"]));
                self.diags.push(
                    Diagnostic::new(Code::UnknownObject, at, format!("unknown object `{head}`"))
                        .label("not declared")
                        .help(
                            hint.map_or("declare it with `object NAME = …`".into(), |h| {
                                format!("did you mean `{h}`?")
                            }),
                        ),
                );
                return None;
            }
            return Some((SweepTarget::Object { name: head.to_string(), coord: c }, Some(Dim::LENGTH), None));
        }
        if let Some(j) = name.strip_prefix('q').and_then(|d| d.parse::<usize>().ok()) {
            let dof = self.scope.dof.unwrap_or(0);
            if j == 0 || j > dof {
                self.diags.push(
                    Diagnostic::new(Code::OutOfRange, at, format!("the robot has no joint {j}"))
                        .label(format!("joints are q1 … q{dof}"))
                        .help(format!("sweep one of q1 … q{dof}")),
                );
                return None;
            }
            let dim = self.scope.joint_dims.map(|d| d[j - 1]);
            return Some((SweepTarget::Joint(j - 1), dim, None));
        }
        if self.scope.lets.contains(&name.as_str()) {
            let e = crate::syntax::ast::Expr { kind: crate::syntax::ast::ExprKind::Name(name.clone()), span: at };
            let (base, dim) = match self.eval(&e)?.kind {
                ValKind::Num(n, d) => (n, d),
                _ => {
                    self.diags.push(
                        Diagnostic::new(Code::WrongType, at, format!("constant `{name}` is not a number"))
                            .help("a sweep varies numbers"),
                    );
                    return None;
                }
            };
            return Some((SweepTarget::Let(name.clone()), Some(dim), Some(base)));
        }
        let dof = self.scope.dof.unwrap_or(0);
        let joints = (1..=dof).map(|j| format!("q{j}")).collect::<Vec<_>>();
        let all = joints.iter().map(String::as_str).chain(self.scope.lets.iter().copied()).chain(SETTINGS);
        let hint = did_you_mean(name, all);
        self.diags.push(
            Diagnostic::new(Code::UnknownName, at, format!("a sweep cannot vary `{name}`"))
                .label("not a joint, a constant, `camera.…` or `OBJECT.…`")
                .help(
                    hint.map_or(
                        "sweep start joints (`q4`), the start camera (`camera.x`), an object (`pillar.y`) or a `let`"
                            .into(),
                        |h| format!("did you mean `{h}`?"),
                    ),
                ),
        );
        None
    }

    fn axis(&mut self, f: &SweepField) -> Option<SweepAxis> {
        let (target, want, base) = self.target(f)?;
        let values = self.values(f, want)?;
        let dim = want.unwrap_or(Dim::NONE);
        Some(SweepAxis { name: f.name.name.clone(), target, values, dim, base, span: f.span })
    }

    /// A number of the axis' dimension (any length, angle or plain number on a generic joint).
    fn number(&mut self, v: &Val, want: Option<Dim>) -> Option<f64> {
        let ValKind::Num(n, d) = v.kind else {
            self.diags.push(
                Diagnostic::new(Code::WrongType, v.span, "expected a number")
                    .label(format!("{} here", v.kind_word()))
                    .help("e.g. `150 deg .. 356 deg`, `[1 cm, 2 cm]`, `within(2 cm)` or `normal(1 deg)`"),
            );
            return None;
        };
        let ok = match want {
            Some(w) => d == w || (d.is_none() && !w.is_none()),
            None => [Dim::NONE, Dim::LENGTH, Dim::ANGLE].contains(&d),
        };
        if !ok {
            let w = want.unwrap_or(Dim::NONE);
            self.diags.push(
                Diagnostic::new(Code::WrongUnit, v.span, format!("expected {}, found {}", w.describe(), d.describe()))
                    .label("wrong unit")
                    .help(format!("write it in {}", w.units_hint())),
            );
            return None;
        }
        if !n.is_finite() {
            self.diags.push(Diagnostic::new(Code::BadArithmetic, v.span, "this value is not finite"));
            return None;
        }
        Some(n)
    }

    fn values(&mut self, f: &SweepField, want: Option<Dim>) -> Option<SweepValues> {
        match &f.value {
            SweepValue::Range(lo, hi) => {
                let (lo_v, hi_v) = (self.eval(lo)?, self.eval(hi)?);
                let (a, b) = (self.number(&lo_v, want)?, self.number(&hi_v, want)?);
                if a >= b {
                    self.diags.push(
                        Diagnostic::new(Code::OutOfRange, lo.span.join(hi.span), "the range is empty")
                            .label("the start is not below the end")
                            .help("write `LOW .. HIGH` with LOW < HIGH"),
                    );
                    return None;
                }
                Some(SweepValues::Range(a, b))
            }
            SweepValue::Expr(e) => {
                let v = self.eval(e)?;
                match &v.kind {
                    ValKind::List(items) if !items.is_empty() => {
                        let xs: Option<Vec<f64>> = items.iter().map(|x| self.number(x, want)).collect();
                        Some(SweepValues::List(xs?))
                    }
                    ValKind::Call(c) if c.name == "within" || c.name == "normal" => self.spread(c, &v, want),
                    _ => {
                        self.diags.push(
                            Diagnostic::new(Code::WrongType, v.span, format!("`{}` needs values", f.name.name))
                                .label(format!("{} here", v.kind_word()))
                                .help("a range `LOW .. HIGH`, a list `[a, b]`, `within(d)` or `normal(σ)`"),
                        );
                        None
                    }
                }
            }
        }
    }

    /// `within(d)`, `normal(σ)`, `normal(σ, mean: m)`.
    fn spread(&mut self, c: &super::value::CallVal, v: &Val, want: Option<Dim>) -> Option<SweepValues> {
        let mut width = None;
        let mut mean = None;
        for (name, a) in &c.args {
            match name.as_ref().map(|(n, _)| n.as_str()) {
                None | Some("d") | Some("sigma") if width.is_none() => width = Some(self.number(a, want)?),
                Some("mean") if c.name == "normal" => mean = Some(self.number(a, want)?),
                _ => {
                    self.diags.push(
                        Diagnostic::new(
                            Code::UnknownArgument,
                            a.span,
                            format!("`{}` does not take this argument", c.name),
                        )
                        .help(if c.name == "within" {
                            "within(d)"
                        } else {
                            "normal(sigma, mean: m)"
                        }),
                    );
                    return None;
                }
            }
        }
        let Some(w) = width else {
            self.diags.push(
                Diagnostic::new(Code::MissingArgument, v.span, format!("`{}` needs its width", c.name))
                    .help(if c.name == "within" { "e.g. within(2 cm)" } else { "e.g. normal(1 deg)" }),
            );
            return None;
        };
        if w <= 0.0 {
            self.diags
                .push(Diagnostic::new(Code::NotPositive, v.span, "the width must be > 0").help("e.g. within(2 cm)"));
            return None;
        }
        Some(if c.name == "within" { SweepValues::Within(w) } else { SweepValues::Normal { mean, sigma: w } })
    }
}
