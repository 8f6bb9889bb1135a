//! The sweep of a checked program, with names mapped to indices.

use crate::check::program::Program;
pub use crate::check::sweep::{Sampling, SweepValues};
use crate::check::value::Dim;
use crate::source::Span;

/// What one axis moves, by index.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepTargetPlan {
    /// A start joint (0-based), absolute.
    Joint(usize),
    /// An offset of the start camera pose along (or about) its own axes: x y z rx ry rz.
    Camera(usize),
    /// A coordinate of an object's centre (object index, 0 = x … 2 = z).
    Object(usize, usize),
    /// A `let` constant, by name (a sample re-checks the script with it).
    Let(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct SweepAxisPlan {
    pub name: String,
    pub target: SweepTargetPlan,
    pub values: SweepValues,
    pub dim: Dim,
    /// The script's value of a swept `let`.
    pub base: Option<f64>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SweepPlan {
    pub axes: Vec<SweepAxisPlan>,
    pub samples: usize,
    pub sampling: Sampling,
    pub seed: u64,
    pub variants: Vec<String>,
    pub span: Span,
}

pub fn sweep(p: &Program) -> Option<SweepPlan> {
    use crate::check::sweep::SweepTarget as T;
    let s = p.sweep.as_ref()?;
    let axes = s
        .axes
        .iter()
        .filter_map(|a| {
            let target = match &a.target {
                T::Joint(j) => SweepTargetPlan::Joint(*j),
                T::Camera(c) => SweepTargetPlan::Camera(*c),
                T::Object { name, coord } => {
                    SweepTargetPlan::Object(p.objects.iter().position(|o| &o.name == name)?, *coord)
                }
                T::Let(n) => SweepTargetPlan::Let(n.clone()),
            };
            Some(SweepAxisPlan {
                name: a.name.clone(),
                target,
                values: a.values.clone(),
                dim: a.dim,
                base: a.base,
                span: a.span,
            })
        })
        .collect();
    Some(SweepPlan {
        axes,
        samples: s.samples,
        sampling: s.sampling,
        seed: s.seed,
        variants: s.variants.clone(),
        span: s.span,
    })
}
