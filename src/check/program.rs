//! The checked program: every name resolved, every value typed, defaults filled in.

use super::builtins::Builtin;
use super::value::{Args, Val};
use crate::source::Span;
use crate::vocab::{RobotKind, Section};
use std::collections::BTreeMap;

#[derive(Clone, Debug)]
pub struct Program {
    pub robot: RobotDecl,
    /// Every settings section but `robot`, present with defaults even when not written.
    pub sections: BTreeMap<Section, SectionDecl>,
    pub tasks: Vec<Declared>,
    pub constraints: Vec<Declared>,
    pub objects: Vec<Declared>,
    pub stack: Vec<(String, Span)>,
    pub protect: Vec<(String, Span)>,
    pub scenario: Vec<TimedDecl>,
    pub expects: Vec<ExpectDecl>,
    /// The variant this program was built for.
    pub variant: Option<String>,
    /// Every variant the script declares.
    pub variants: Vec<String>,
    /// Span of the root file's start, for run-level messages.
    pub root_span: Span,
    /// What `taskseq sweep` varies, when the script (or `--vary`) says.
    pub sweep: Option<super::sweep::SweepDecl>,
    /// The values the check made, against [`super::sizes::MAX_VALUES`].
    pub values: usize,
}

#[derive(Clone, Debug)]
pub struct RobotDecl {
    pub model: RobotKind,
    pub fields: Args,
    pub span: Span,
    /// A URDF robot's chain, read by the checker.
    pub chain: Option<std::sync::Arc<crate::robot::Chain>>,
}

#[derive(Clone, Debug)]
pub struct SectionDecl {
    pub off: bool,
    pub fields: Args,
    pub span: Span,
}

/// A task, constraint or object: its built-in kind and bound arguments.
#[derive(Clone, Debug)]
pub struct Declared {
    pub name: String,
    pub name_span: Span,
    pub kind: &'static Builtin,
    pub args: Args,
    /// `gain`/`tol` or `weight`/`threshold`, defaults filled in.
    pub modifiers: Args,
    pub span: Span,
}

impl Declared {
    pub fn modifier(&self, name: &str) -> f64 {
        self.modifiers.get(name).and_then(Val::num).unwrap_or(0.0)
    }
}

#[derive(Clone, Debug)]
pub struct TimedDecl {
    pub time: f64,
    pub action: ActionDecl,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ActionDecl {
    Push(String),
    Remove(String),
    Swap(String, String),
    /// `set eZ.gain = 0.8`: target, field, SI value.
    Set(String, String, f64),
    /// `move blocker to [x, y, z] over 2 s`.
    Move(String, [f64; 3], f64),
}

#[derive(Clone, Debug)]
pub struct ExpectDecl {
    pub negated: bool,
    pub pred: PredDecl,
    /// The expectation as written (canonical form), for reports.
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum PredDecl {
    /// An outcome, an event or a measure: the built-in (which lowers itself), its bound
    /// arguments, and the comparison of a count or a measure (`>= 2`, `~= -300 deg`, SI).
    Call {
        builtin: &'static Builtin,
        args: Args,
        cmp: Option<(CmpOp, f64)>,
    },
    Never(String),
    FinalStack(Vec<String>),
}

pub use crate::vocab::CmpOp;

impl Program {
    pub fn section(&self, name: Section) -> &SectionDecl {
        // Every section is inserted by the builder; fall back to an empty one for safety.
        static EMPTY: std::sync::OnceLock<SectionDecl> = std::sync::OnceLock::new();
        self.sections.get(&name).unwrap_or_else(|| {
            EMPTY.get_or_init(|| SectionDecl { off: false, fields: Args::new(), span: Span::default() })
        })
    }

    pub fn task(&self, name: &str) -> Option<&Declared> {
        self.tasks.iter().find(|t| t.name == name)
    }

    pub fn dof(&self) -> usize {
        match self.robot.model {
            RobotKind::Gantry => 6,
            RobotKind::Urdf => self.robot.chain.as_ref().map_or(0, |c| c.dof()),
            RobotKind::Generic => {
                let dof = self.robot.fields.get("dof").and_then(Val::num).unwrap_or(0.0);
                // The checker refused any other; a program is only built from a clean check.
                if (0.0..=super::sizes::MAX_DOF as f64).contains(&dof) { dof as usize } else { 0 }
            }
        }
    }

    /// Rows of a task's error vector.
    pub fn rows(&self, t: &Declared) -> usize {
        use super::builtins::Rows;
        match t.kind.rows {
            Rows::Fixed(n) => n,
            Rows::Dof => self.dof(),
            Rows::MatrixRows => t.args.get("A").and_then(|a| a.elements()).map(|r| r.len()).unwrap_or(0),
            Rows::None => 0,
        }
    }
}
