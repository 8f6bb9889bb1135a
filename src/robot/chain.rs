//! The kinematic chain from a base link to a tip link: fixed joints folded into the next
//! moving joint's origin, forward kinematics `bMt(q)` and the Jacobian `bJt(q)` (6 × n).

use super::urdf::{JointKind, Urdf};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use nalgebra::{DMatrix, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointMotion {
    Revolute,
    Prismatic,
}

/// A moving joint of the chain.
#[derive(Clone, Debug)]
pub struct ChainJoint {
    pub name: String,
    /// The URDF type: revolute, continuous or prismatic.
    pub kind: JointKind,
    pub motion: JointMotion,
    /// The joint frame in the previous moving joint's frame (the base for the first), the
    /// fixed joints between them folded in.
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    /// Position limits (±∞ for a continuous joint) and the velocity limit (∞ for none).
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
}

/// A link on the chain: the frame `offset` after the first `after` moving joints, and its
/// collision shapes from the URDF.
#[derive(Clone, Debug)]
pub struct ChainLink {
    pub name: String,
    pub after: usize,
    pub offset: Isometry3<f64>,
    pub collisions: Vec<super::urdf::Collision>,
}

#[derive(Clone, Debug)]
pub struct Chain {
    pub robot: String,
    pub base: String,
    pub tip: String,
    pub joints: Vec<ChainJoint>,
    /// Every link from the base to the tip, base first.
    pub links: Vec<ChainLink>,
}

/// Where the base and tip were named (the script's arguments, or the command line).
#[derive(Clone, Copy, Debug, Default)]
pub struct Named {
    pub base: Option<Span>,
    pub tip: Option<Span>,
    /// Named on the command line (`--base`, `--tip`): the help says so.
    pub cli: bool,
}

impl Named {
    fn how(&self, which: &str) -> String {
        if self.cli { format!("`--{which} LINK`") } else { format!("`{which}: \"…\"`") }
    }
}

impl Chain {
    /// The chain from `base` (default: the root) to `tip` (default: the only leaf below the
    /// base). Errors name the links there are.
    pub fn new(u: &Urdf, base: Option<&str>, tip: Option<&str>, at: Named) -> Result<Chain, Diagnostic> {
        let span = |s: Option<Span>| s.unwrap_or(u.span);
        let find = |name: &str, s: Option<Span>, role: &str| {
            u.link(name).ok_or_else(|| {
                let hint = crate::diag::did_you_mean(name, u.links.iter().map(|l| l.name.as_str()))
                    .map(|c| format!("did you mean `{c}`?"))
                    .unwrap_or_else(|| format!("links: {}", names(u, 0..u.links.len())));
                Diagnostic::new(
                    Code::UrdfUnknownLink,
                    span(s),
                    format!("no link `{name}` in `{}` for the {role}", u.name),
                )
                .label("not a link of the model")
                .help(hint)
            })
        };
        let base = match base {
            Some(b) => find(b, at.base, "base")?,
            None => root(u, &at)?,
        };
        let tip = match tip {
            Some(t) => find(t, at.tip, "tip")?,
            None => only_leaf(u, base, span(at.tip), &at)?,
        };
        // From the tip up to the base.
        let mut path = vec![];
        let mut link = tip;
        while link != base {
            let Some(j) = u.parent[link] else {
                return Err(Diagnostic::new(
                    Code::UrdfChain,
                    span(at.tip),
                    format!("link `{}` is not below `{}`", u.links[tip].name, u.links[base].name),
                )
                .label("not below the base")
                .help(format!(
                    "links below `{}`: {}",
                    u.links[base].name,
                    names(u, below(u, base).into_iter())
                )));
            };
            path.push(j);
            link = u.joints[j].parent;
        }
        path.reverse();
        let mut chain = Chain {
            robot: u.name.clone(),
            base: u.links[base].name.clone(),
            tip: u.links[tip].name.clone(),
            joints: vec![],
            links: vec![ChainLink {
                name: u.links[base].name.clone(),
                after: 0,
                offset: Isometry3::identity(),
                collisions: u.links[base].collisions.clone(),
            }],
        };
        // The frame since the last moving joint.
        let mut offset = Isometry3::identity();
        for &j in &path {
            let joint = &u.joints[j];
            let motion = match joint.kind {
                JointKind::Fixed => None,
                JointKind::Revolute | JointKind::Continuous => Some(JointMotion::Revolute),
                JointKind::Prismatic => Some(JointMotion::Prismatic),
                JointKind::Floating | JointKind::Planar => {
                    return Err(unsupported(joint, format!("a {} joint has more than one DOF", joint.kind.word())));
                }
            };
            if motion.is_some() && joint.mimic.is_some() {
                return Err(unsupported(joint, "a mimic joint moves with another joint".into()));
            }
            match motion {
                None => offset *= joint.origin,
                Some(motion) => {
                    let limit = joint.limit.unwrap_or(super::urdf::Limit {
                        lower: f64::NEG_INFINITY,
                        upper: f64::INFINITY,
                        velocity: f64::INFINITY,
                    });
                    chain.joints.push(ChainJoint {
                        name: joint.name.clone(),
                        kind: joint.kind,
                        motion,
                        origin: offset * joint.origin,
                        axis: joint.axis,
                        lower: limit.lower,
                        upper: limit.upper,
                        // 0 is what many files write for "not given": no limit, as the
                        // runtime's saturation reads it.
                        velocity: if limit.velocity > 0.0 { limit.velocity } else { f64::INFINITY },
                    });
                    offset = Isometry3::identity();
                }
            }
            let child = &u.links[joint.child];
            chain.links.push(ChainLink {
                name: child.name.clone(),
                after: chain.joints.len(),
                offset,
                collisions: child.collisions.clone(),
            });
        }
        Ok(chain)
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The motion of joint `i` at value `qi`: a rotation about, or a translation along, its axis.
    fn motion(&self, i: usize, qi: f64) -> Isometry3<f64> {
        let j = &self.joints[i];
        match j.motion {
            JointMotion::Revolute => {
                Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&j.axis, qi))
            }
            JointMotion::Prismatic => {
                Isometry3::from_parts(Translation3::from(j.axis.into_inner() * qi), UnitQuaternion::identity())
            }
        }
    }

    /// Each moving joint's frame in the base frame, after its motion: `bMj(q)`, j = 1..n.
    fn joint_frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut t = Isometry3::identity();
        let mut frames = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.iter().enumerate() {
            t = t * j.origin * self.motion(i, q[i]);
            frames.push(t);
        }
        frames
    }

    /// The frame of chain link `l` in the base frame.
    pub fn frame(&self, q: &[f64], l: usize) -> Isometry3<f64> {
        let link = &self.links[l];
        let mut t = Isometry3::identity();
        for (i, j) in self.joints.iter().take(link.after).enumerate() {
            t = t * j.origin * self.motion(i, q[i]);
        }
        t * link.offset
    }

    /// Every chain link's frame in the base frame, in one pass over the joints (the same
    /// products, in the same order, as [`Chain::frame`] for each).
    pub fn frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let joints = self.joint_frames(q);
        self.links
            .iter()
            .map(|l| if l.after == 0 { Isometry3::identity() * l.offset } else { joints[l.after - 1] * l.offset })
            .collect()
    }

    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The tip frame in the base frame, `bMt(q)`.
    pub fn pose(&self, q: &[f64]) -> Isometry3<f64> {
        self.frame(q, self.links.len() - 1)
    }

    /// The Jacobian of chain link `l` in the base frame: rows 0–2 the linear velocity of the
    /// link's origin, rows 3–5 its angular velocity; one column per joint.       (6, n)
    pub fn link_jacobian(&self, q: &[f64], l: usize) -> DMatrix<f64> {
        let frames = self.joint_frames(q);
        let link = &self.links[l];
        let p = self.frame(q, l).translation.vector;
        let mut jac = DMatrix::zeros(6, self.joints.len());
        for (i, j) in self.joints.iter().enumerate().take(link.after) {
            let f = &frames[i];
            let z = f.rotation * j.axis.into_inner(); //                     the axis in the base frame
            match j.motion {
                JointMotion::Revolute => {
                    let v = z.cross(&(p - f.translation.vector));
                    jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
                    jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
                }
                JointMotion::Prismatic => jac.fixed_view_mut::<3, 1>(0, i).copy_from(&z),
            }
        }
        jac
    }

    /// The tip's Jacobian `bJt(q)`.                                               (6, n)
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        self.link_jacobian(q, self.links.len() - 1)
    }
}

fn unsupported(j: &super::urdf::Joint, why: String) -> Diagnostic {
    Diagnostic::new(Code::UrdfUnsupported, j.span, format!("joint `{}` cannot be driven: {why}", j.name))
        .label("on the chain")
        .help("taskseq drives revolute, continuous and prismatic joints each by its own velocity; choose a tip above it, or make it `fixed`")
}

fn names(u: &Urdf, links: impl Iterator<Item = usize>) -> String {
    let v: Vec<String> = links.map(|l| format!("`{}`", u.links[l].name)).collect();
    if v.is_empty() { "none".into() } else { v.join(", ") }
}

/// The links below `l` (not `l` itself), in file order.
fn below(u: &Urdf, l: usize) -> Vec<usize> {
    let mut out = vec![];
    let mut todo = vec![l];
    while let Some(k) = todo.pop() {
        for &j in &u.children[k] {
            out.push(u.joints[j].child);
            todo.push(u.joints[j].child);
        }
    }
    out.sort_unstable();
    out
}

fn root(u: &Urdf, at: &Named) -> Result<usize, Diagnostic> {
    let roots: Vec<usize> = (0..u.links.len()).filter(|&l| u.parent_joint(l).is_none()).collect();
    match roots.as_slice() {
        [r] => Ok(*r),
        [] => Err(Diagnostic::new(Code::UrdfTree, u.span, format!("`{}` has no links", u.name))
            .label("empty robot")
            .help("declare the links with `<link name=\"…\"/>`")),
        _ => Err(Diagnostic::new(
            Code::UrdfTree,
            u.span,
            format!("`{}` has {} root links: {}", u.name, roots.len(), names(u, roots.iter().copied())),
        )
        .label("not one tree")
        .help(format!("join them with a joint, or name the base: {}", at.how("base")))),
    }
}

fn only_leaf(u: &Urdf, base: usize, at: Span, named: &Named) -> Result<usize, Diagnostic> {
    let leaves: Vec<usize> = below(u, base).into_iter().filter(|&l| u.children[l].is_empty()).collect();
    match leaves.as_slice() {
        [l] => Ok(*l),
        [] => Err(Diagnostic::new(Code::UrdfChain, at, format!("no link below `{}`", u.links[base].name))
            .label("nothing to drive")
            .help("name a base with links below it")),
        _ => Err(Diagnostic::new(
            Code::UrdfChain,
            at,
            format!(
                "`{}` has {} leaves below `{}`: {}",
                u.name,
                leaves.len(),
                u.links[base].name,
                names(u, leaves.iter().copied())
            ),
        )
        .label("which tip?")
        .help(format!("name the tip: {}", named.how("tip")))),
    }
}
