//! URDF text → links and joints, each with its span in the file. XML by `roxmltree`, which
//! gives every element its byte range: a diagnostic names the element and its line.
//!
//! Read: `<link name>` with its `<collision>` shapes, `<joint name type>` with `<parent
//! link>`, `<child link>`, `<origin xyz rpy>`, `<axis xyz>`, `<limit lower upper velocity>`
//! and `<mimic>`. Everything else (inertia, visuals, materials, transmissions, gazebo tags)
//! is skipped. A DTD is refused (roxmltree's default): no entity expansion.

use crate::diag::{Code, Diagnostic, escape};
use crate::source::{SourceId, Span};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use roxmltree::Node;
use std::collections::HashMap;

/// A parsed URDF file.
#[derive(Clone, Debug)]
pub struct Urdf {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// The `<robot>` element.
    pub span: Span,
    /// Per link, the joint whose child it is (none for a root).
    pub parent: Vec<Option<usize>>,
    /// Per link, the joints whose parent it is.
    pub children: Vec<Vec<usize>>,
}

#[derive(Clone, Debug)]
pub struct Link {
    pub name: String,
    pub collisions: Vec<Collision>,
    pub span: Span,
}

/// A collision shape of a link, placed in the link's frame.
#[derive(Clone, Debug)]
pub struct Collision {
    pub origin: Isometry3<f64>,
    pub geometry: Geometry,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// Full side lengths, as URDF writes them.
    Box {
        size: [f64; 3],
    },
    /// Along the z axis of its origin.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// Along z, `length` between the two centres.
    Capsule {
        radius: f64,
        length: f64,
    },
    Mesh {
        filename: String,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl JointKind {
    pub fn word(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
            JointKind::Floating => "floating",
            JointKind::Planar => "planar",
        }
    }
}

/// `<limit>`: position limits (absent for continuous joints) and the velocity limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
}

#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Indices into [`Urdf::links`].
    pub parent: usize,
    pub child: usize,
    /// The joint frame in the parent link's frame.
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub limit: Option<Limit>,
    /// `<mimic joint=…>`: the joint it copies.
    pub mimic: Option<String>,
    pub span: Span,
}

impl Urdf {
    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The joint whose child is `link` (none for a root).
    pub fn parent_joint(&self, link: usize) -> Option<&Joint> {
        self.parent.get(link).copied().flatten().map(|j| &self.joints[j])
    }
}

/// Parses a URDF file loaded as `file`.
pub fn parse(file: SourceId, text: &str) -> Result<Urdf, Diagnostic> {
    let doc = roxmltree::Document::parse(text).map_err(|e| xml_error(file, text, &e))?;
    let at = |n: Node| Span::new(file, n.range().start, tag_end(text, n.range()));
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(Diagnostic::new(
            Code::UrdfMissing,
            at(root),
            format!("the root element is `<{}>`, not `<robot>`", root.tag_name().name()),
        )
        .label("expected `<robot name=\"…\">`")
        .help("a URDF file holds one `<robot>` element with its links and joints"));
    }
    let p = Reader { file, text };
    let name = root.attribute("name").unwrap_or("").to_string();
    let mut links: Vec<Link> = vec![];
    // Names to indices: a long chain is read in linear time.
    let mut by_name: HashMap<String, usize> = HashMap::new();
    for n in root.children().filter(|n| n.has_tag_name("link")) {
        let name = p.required(n, "name")?;
        if let Some(&prev) = by_name.get(name) {
            return Err(Diagnostic::new(Code::UrdfTree, at(n), format!("link `{}` declared twice", escape(name)))
                .label("again here")
                .note(links[prev].span, "first declared here")
                .help("give each link its own name"));
        }
        let collisions: Result<Vec<_>, _> =
            n.children().filter(|c| c.has_tag_name("collision")).map(|c| p.collision(c)).collect();
        by_name.insert(name.to_string(), links.len());
        links.push(Link { name: name.to_string(), collisions: collisions?, span: at(n) });
    }
    let mut joints: Vec<Joint> = vec![];
    let mut joint_names: HashMap<String, usize> = HashMap::new();
    let mut parent: Vec<Option<usize>> = vec![None; links.len()];
    for n in root.children().filter(|n| n.has_tag_name("joint")) {
        let j = p.joint(n, &links, &by_name)?;
        if let Some(&prev) = joint_names.get(&j.name) {
            return Err(Diagnostic::new(Code::UrdfTree, j.span, format!("joint `{}` declared twice", escape(&j.name)))
                .label("again here")
                .note(joints[prev].span, "first declared here")
                .help("give each joint its own name"));
        }
        if let Some(prev) = parent[j.child].map(|k| &joints[k]) {
            let child = &links[j.child].name;
            return Err(Diagnostic::new(
                Code::UrdfTree,
                j.span,
                format!("link `{child}` has two parents: joints `{}` and `{}`", prev.name, j.name),
            )
            .label("second parent")
            .note(prev.span, "first parent")
            .help("a URDF is a tree: each link is the child of at most one joint"));
        }
        joint_names.insert(j.name.clone(), joints.len());
        parent[j.child] = Some(joints.len());
        joints.push(j);
    }
    let mut children = vec![vec![]; links.len()];
    for (k, j) in joints.iter().enumerate() {
        children[j.parent].push(k);
    }
    let urdf = Urdf { name, links, joints, span: at(root), parent, children };
    cycle(&urdf)?;
    Ok(urdf)
}

/// A joint chain that comes back to a link it left is no tree. Each link has at most one
/// parent, so following parents from each link once (marking what is settled) is linear.
fn cycle(u: &Urdf) -> Result<(), Diagnostic> {
    // 0: not seen, 1: on the walk being followed, 2: settled (reaches a root).
    let mut state = vec![0u8; u.links.len()];
    for start in 0..u.links.len() {
        let mut walk = vec![];
        let mut link = start;
        while state[link] == 0 {
            state[link] = 1;
            walk.push(link);
            match u.parent_joint(link) {
                Some(j) => link = j.parent,
                None => break,
            }
        }
        if state[link] == 1 && u.parent_joint(link).is_some() && walk.contains(&link) {
            let j = u.parent_joint(link).map(|j| j.span).unwrap_or(u.span);
            return Err(Diagnostic::new(
                Code::UrdfTree,
                j,
                format!("the joints form a cycle through link `{}`", escape(&u.links[link].name)),
            )
            .label("closes the cycle")
            .help("a URDF is a tree: a link cannot be below itself"));
        }
        for l in walk {
            state[l] = 2;
        }
    }
    Ok(())
}

/// The end of an element's start tag (its first line), so that a label stays short.
fn tag_end(text: &str, r: std::ops::Range<usize>) -> usize {
    let s = &text[r.clone()];
    match s.find('>') {
        Some(i) => r.start + i + 1,
        None => r.end,
    }
}

fn xml_error(file: SourceId, text: &str, e: &roxmltree::Error) -> Diagnostic {
    let pos = e.pos();
    // roxmltree counts rows and columns from 1, columns in characters.
    let line_start: usize = text.split_inclusive('\n').take(pos.row.saturating_sub(1) as usize).map(str::len).sum();
    let offset = text[line_start.min(text.len())..]
        .char_indices()
        .nth(pos.col.saturating_sub(1) as usize)
        .map_or(text.len(), |(i, _)| line_start + i);
    let end = text[offset..].chars().next().map_or(offset, |c| offset + c.len_utf8());
    let help = match e {
        roxmltree::Error::DtdDetected => "a URDF needs no DTD: remove the `<!DOCTYPE …>` (entities are not expanded)",
        roxmltree::Error::UnexpectedCloseTag(..) | roxmltree::Error::UnexpectedEndOfStream => {
            "every `<tag>` needs its `</tag>`, or write it `<tag/>`"
        }
        _ => "check the XML around here (an editor with XML highlighting shows it)",
    };
    Diagnostic::new(Code::UrdfXml, Span::new(file, offset, end), format!("not well-formed XML: {e}"))
        .label("here")
        .help(help)
}

struct Reader<'t> {
    file: SourceId,
    text: &'t str,
}

impl Reader<'_> {
    fn at(&self, n: Node) -> Span {
        Span::new(self.file, n.range().start, tag_end(self.text, n.range()))
    }

    fn required<'a>(&self, n: Node<'a, '_>, attr: &str) -> Result<&'a str, Diagnostic> {
        n.attribute(attr).ok_or_else(|| {
            let tag = n.tag_name().name();
            Diagnostic::new(Code::UrdfMissing, self.at(n), format!("`<{tag}>` without its `{attr}` attribute"))
                .label(format!("no `{attr}=\"…\"`"))
                .help(format!("write `<{tag} {attr}=\"…\" …>`"))
        })
    }

    /// Each of `tags` at most once inside `n`: a second one is refused, not silently ignored.
    fn once(&self, n: Node, tags: &[&str]) -> Result<(), Diagnostic> {
        for tag in tags {
            let mut seen = n.children().filter(|c| c.has_tag_name(*tag));
            if let (Some(first), Some(again)) = (seen.next(), seen.next()) {
                let what = n.attribute("name").map(|s| format!(" `{}`", escape(s))).unwrap_or_default();
                return Err(Diagnostic::new(
                    Code::UrdfRepeated,
                    self.at(again),
                    format!("`<{}>`{what} has two `<{tag}>`", n.tag_name().name()),
                )
                .label("again here")
                .note(self.at(first), "first here")
                .help(format!("keep one `<{tag}>`: a second one would be ignored")));
            }
        }
        Ok(())
    }

    fn child<'a, 'i>(&self, n: Node<'a, 'i>, tag: &str) -> Result<Node<'a, 'i>, Diagnostic> {
        n.children().find(|c| c.has_tag_name(tag)).ok_or_else(|| {
            let what = n.attribute("name").map(|s| format!(" `{s}`")).unwrap_or_default();
            Diagnostic::new(
                Code::UrdfMissing,
                self.at(n),
                format!("`<{}>`{what} has no `<{tag}>`", n.tag_name().name()),
            )
            .label(format!("needs a `<{tag} …/>` inside"))
            .help(format!("add `<{tag} …/>`"))
        })
    }

    /// An attribute of numbers separated by blanks, each finite.
    fn numbers<const N: usize>(&self, n: Node, attr: &str, default: [f64; N]) -> Result<[f64; N], Diagnostic> {
        let Some(s) = n.attribute(attr) else { return Ok(default) };
        let bad = |why: &str| {
            let tag = n.tag_name().name();
            Diagnostic::new(Code::UrdfNumber, self.at(n), format!("`<{tag} {attr}=\"{s}\">`: {why}"))
                .label("here")
                .help(format!("write {N} finite number{} separated by spaces", if N == 1 { "" } else { "s" }))
        };
        let parts: Vec<&str> = s.split_whitespace().collect();
        if parts.len() != N {
            return Err(bad(&format!(
                "{} number{} where {N} are needed",
                parts.len(),
                if parts.len() == 1 { "" } else { "s" }
            )));
        }
        let mut out = [0.0; N];
        for (o, p) in out.iter_mut().zip(&parts) {
            *o = p.parse::<f64>().map_err(|_| bad(&format!("`{p}` is not a number")))?;
            if !o.is_finite() {
                return Err(bad(&format!("`{p}` is not finite")));
            }
        }
        Ok(out)
    }

    fn number(&self, n: Node, attr: &str) -> Result<Option<f64>, Diagnostic> {
        match n.attribute(attr) {
            None => Ok(None),
            Some(_) => Ok(Some(self.numbers::<1>(n, attr, [0.0])?[0])),
        }
    }

    /// `<origin xyz rpy>`: the frame `Trans(xyz) · Rz(yaw) Ry(pitch) Rx(roll)`; absent, identity.
    fn origin(&self, parent: Node) -> Result<Isometry3<f64>, Diagnostic> {
        let Some(o) = parent.children().find(|c| c.has_tag_name("origin")) else { return Ok(Isometry3::identity()) };
        let [x, y, z] = self.numbers(o, "xyz", [0.0; 3])?;
        let [r, p, w] = self.numbers(o, "rpy", [0.0; 3])?;
        Ok(Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, p, w)))
    }

    fn collision(&self, c: Node) -> Result<Collision, Diagnostic> {
        self.once(c, &["origin", "geometry"])?;
        let origin = self.origin(c)?;
        let g = self.child(c, "geometry")?;
        let mut shapes = g.children().filter(|s| s.is_element());
        if let (Some(first), Some(again)) = (shapes.next(), shapes.next()) {
            return Err(Diagnostic::new(Code::UrdfRepeated, self.at(again), "`<geometry>` has two shapes")
                .label("again here")
                .note(self.at(first), "first here")
                .help("one shape per `<geometry>`: give the link a second `<collision>` for another"));
        }
        let Some(shape) = g.children().find(|s| s.is_element()) else {
            return Err(Diagnostic::new(Code::UrdfMissing, self.at(g), "`<geometry>` without a shape")
                .label("empty")
                .help("write `<box size=…/>`, `<cylinder …/>`, `<sphere …/>`, `<capsule …/>` or `<mesh …/>`"));
        };
        let num =
            |a: &str| -> Result<f64, Diagnostic> { self.number(shape, a)?.ok_or_else(|| self.missing_attr(shape, a)) };
        let geometry = match shape.tag_name().name() {
            "box" => Geometry::Box {
                size: self.numbers(shape, "size", [f64::NAN; 3]).and_then(|s| {
                    if s.iter().any(|v| v.is_nan()) { Err(self.missing_attr(shape, "size")) } else { Ok(s) }
                })?,
            },
            "cylinder" => Geometry::Cylinder { radius: num("radius")?, length: num("length")? },
            "capsule" => Geometry::Capsule { radius: num("radius")?, length: num("length")? },
            "sphere" => Geometry::Sphere { radius: num("radius")? },
            "mesh" => Geometry::Mesh { filename: self.required(shape, "filename")?.to_string() },
            other => {
                return Err(Diagnostic::new(
                    Code::UrdfUnsupported,
                    self.at(shape),
                    format!("unknown shape `<{other}>`"),
                )
                .label("not a URDF shape")
                .help("URDF shapes: box, cylinder, sphere, capsule, mesh"));
            }
        };
        let sizes: Vec<f64> = match &geometry {
            Geometry::Box { size } => size.to_vec(),
            Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => vec![*radius, *length],
            Geometry::Sphere { radius } => vec![*radius],
            Geometry::Mesh { .. } => vec![],
        };
        if sizes.iter().any(|s| *s < 0.0) {
            let tag = shape.tag_name().name();
            return Err(Diagnostic::new(Code::UrdfNumber, self.at(shape), format!("`<{tag}>` has a negative size"))
                .label("below zero")
                .help("sizes, radii and lengths are ≥ 0 (metres)"));
        }
        // −0 reads as 0 (the geometry library wants non-negative signs).
        let geometry = match geometry {
            Geometry::Box { size } => Geometry::Box { size: size.map(|s| s + 0.0) },
            Geometry::Cylinder { radius, length } => Geometry::Cylinder { radius: radius + 0.0, length: length + 0.0 },
            Geometry::Capsule { radius, length } => Geometry::Capsule { radius: radius + 0.0, length: length + 0.0 },
            Geometry::Sphere { radius } => Geometry::Sphere { radius: radius + 0.0 },
            g => g,
        };
        Ok(Collision { origin, geometry })
    }

    fn missing_attr(&self, n: Node, a: &str) -> Diagnostic {
        let tag = n.tag_name().name();
        Diagnostic::new(Code::UrdfMissing, self.at(n), format!("`<{tag}>` without its `{a}` attribute"))
            .label(format!("no `{a}=\"…\"`"))
            .help(format!("write `<{tag} {a}=\"…\" …/>`"))
    }

    fn joint(&self, n: Node, links: &[Link], by_name: &HashMap<String, usize>) -> Result<Joint, Diagnostic> {
        let name = self.required(n, "name")?.to_string();
        let ty = self.required(n, "type")?;
        self.once(n, &["origin", "parent", "child", "axis", "limit", "mimic"])?;
        let kind = match ty {
            "revolute" => JointKind::Revolute,
            "continuous" => JointKind::Continuous,
            "prismatic" => JointKind::Prismatic,
            "fixed" => JointKind::Fixed,
            "floating" => JointKind::Floating,
            "planar" => JointKind::Planar,
            other => {
                return Err(Diagnostic::new(
                    Code::UrdfUnsupported,
                    self.at(n),
                    format!("joint `{name}` has the unknown type `{other}`"),
                )
                .label("not a URDF joint type")
                .help("URDF joint types: revolute, continuous, prismatic, fixed, floating, planar"));
            }
        };
        let link_of = |tag: &str| -> Result<usize, Diagnostic> {
            let e = self.child(n, tag)?;
            let l = self.required(e, "link")?;
            by_name.get(l).copied().ok_or_else(|| {
                let hint = crate::diag::did_you_mean(l, links.iter().map(|k| k.name.as_str()))
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| "declare it with `<link name=\"…\"/>`".to_string());
                Diagnostic::new(
                    Code::UrdfUnknownLink,
                    self.at(e),
                    format!("joint `{name}` names the {tag} link `{l}`, which the file does not declare"),
                )
                .label("no such link")
                .help(hint)
            })
        };
        let (parent, child) = (link_of("parent")?, link_of("child")?);
        let origin = self.origin(n)?;
        let axis_v = match n.children().find(|c| c.has_tag_name("axis")) {
            Some(a) => Vector3::from(self.numbers(a, "xyz", [1.0, 0.0, 0.0])?),
            None => Vector3::x(),
        };
        let moves = matches!(kind, JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic);
        // Scaled by its largest component first: 1e200 or 1e-200 is a direction too.
        let big = axis_v.amax();
        let axis_v = if big > 0.0 { axis_v / big } else { axis_v };
        if moves && big == 0.0 {
            let a = n.children().find(|c| c.has_tag_name("axis")).unwrap_or(n);
            return Err(Diagnostic::new(Code::UrdfNumber, self.at(a), format!("joint `{name}` has a zero axis"))
                .label("no direction")
                .help("write the axis as a non-zero vector, e.g. `<axis xyz=\"0 0 1\"/>`"));
        }
        let axis = Unit::new_normalize(if moves { axis_v } else { Vector3::x() });
        let limit = self.limit(n, &name, kind)?;
        let mimic =
            n.children().find(|c| c.has_tag_name("mimic")).map(|m| m.attribute("joint").unwrap_or("").to_string());
        Ok(Joint { name, kind, parent, child, origin, axis, limit, mimic, span: self.at(n) })
    }

    /// `<limit>`: required for revolute and prismatic joints; a continuous joint may give a
    /// velocity limit only. A missing velocity means none.
    fn limit(&self, n: Node, name: &str, kind: JointKind) -> Result<Option<Limit>, Diagnostic> {
        let Some(l) = n.children().find(|c| c.has_tag_name("limit")) else {
            if matches!(kind, JointKind::Revolute | JointKind::Prismatic) {
                return Err(Diagnostic::new(
                    Code::UrdfMissing,
                    self.at(n),
                    format!("{} joint `{name}` has no `<limit>`", kind.word()),
                )
                .label("needs `<limit lower=… upper=… velocity=…/>`")
                .help(
                    "URDF requires the limits of revolute and prismatic joints; a joint without them is `continuous`",
                ));
            }
            return Ok(None);
        };
        let velocity = self.number(l, "velocity")?.unwrap_or(f64::INFINITY);
        let (lower, upper) = if kind == JointKind::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (self.number(l, "lower")?.unwrap_or(0.0), self.number(l, "upper")?.unwrap_or(0.0))
        };
        if lower > upper || velocity < 0.0 {
            let why = if velocity < 0.0 { "a negative velocity limit" } else { "lower above upper" };
            return Err(Diagnostic::new(Code::UrdfNumber, self.at(l), format!("joint `{name}`: {why}"))
                .label("here")
                .help("write lower ≤ upper and velocity ≥ 0"));
        }
        Ok(Some(Limit { lower, upper, velocity }))
    }
}
