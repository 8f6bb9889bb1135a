//! How a built-in lowers itself: each row of the built-in table carries a [`Lower`], a
//! function from its bound arguments ([`Read`]) to the typed node it stands for
//! (`check::typed`). Names read through [`Read`] become indices into the program's lists.
//!
//! Every default was filled in by the checker from the table, so a value missing here is
//! an internal error (`Code::Internal`), never a silent default.

use super::program::Program;
use super::typed::{ConstraintKind, ExpectPred, Measure, Shape, Strategy, TaskKind};
use super::value::{Args, Bound, Fields};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::source::Span;
use crate::vocab::{EventKind, Word};
use std::cell::RefCell;

/// What a row of the built-in table lowers to, by category.
#[derive(Clone, Copy, Debug)]
pub enum Lower {
    /// A feature: the task it regulates.
    Task(fn(&Read) -> TaskKind),
    Constraint(fn(&Read) -> ConstraintKind),
    /// An object's shape and centre.
    Shape(fn(&Read) -> Shape),
    /// A target: its dots in the base frame.
    Target(fn(&Read) -> Vec<[f64; 3]>),
    /// A camera pose in the target frame: translation and x-y-z angles.
    Camera(fn(&Read) -> [f64; 6]),
    /// `joints(...)`: a vector of joint values, read as numbers where it is used.
    Joints,
    Strategy(fn(&Read) -> Strategy),
    /// An event an `expect event …` counts.
    Event(EventKind),
    /// An outcome `expect` tests.
    Outcome(fn(&Read) -> ExpectPred),
    /// A measure an `expect` compares.
    Measure(fn(&Read) -> Measure),
}

/// The values lowering asked for and did not find.
#[derive(Default)]
pub struct Missing(RefCell<Vec<(String, Span)>>);

impl Missing {
    pub fn of<'a>(&'a self, owner: &'a str, args: &'a Args, span: Span, program: &'a Program) -> Read<'a> {
        Read { owner, args, span, missing: self, program }
    }

    /// Every value that was missing, as an internal error.
    pub fn into_diags(self, diags: &mut Diagnostics) {
        for (what, span) in self.0.into_inner() {
            diags.push(
                Diagnostic::new(Code::Internal, span, format!("internal error: `{what}` was not checked"))
                    .help("please report this script: the checker should have filled this value in"),
            );
        }
    }
}

/// The bound arguments of one built-in or settings block, read typed.
pub struct Read<'a> {
    owner: &'a str,
    args: &'a Args,
    span: Span,
    missing: &'a Missing,
    program: &'a Program,
}

impl<'a> Read<'a> {
    /// Records an internal error about this owner (a lowering of the wrong kind).
    pub fn missing(&self, what: &str) {
        self.miss(what, ());
    }

    fn miss<T>(&self, k: &str, none: T) -> T {
        self.missing.0.borrow_mut().push((format!("{}.{k}", self.owner), self.span));
        none
    }

    /// The arguments of a nested call (a strategy's camera pose, a scene's target).
    pub fn nested(&self, b: &'a Bound) -> Read<'a> {
        Read { owner: b.builtin.name, args: &b.args, span: self.span, missing: self.missing, program: self.program }
    }

    pub fn num(&self, k: &str) -> f64 {
        self.args.num(k).unwrap_or_else(|| self.miss(k, 0.0))
    }

    /// A whole number (a count).
    pub fn count(&self, k: &str) -> usize {
        self.num(k) as usize
    }

    /// A 1-based number (a joint, a dot), made 0-based.
    pub fn index(&self, k: &str) -> usize {
        self.count(k).saturating_sub(1)
    }

    pub fn nums(&self, k: &str) -> Vec<f64> {
        self.args.nums(k).unwrap_or_else(|| self.miss(k, vec![]))
    }

    pub fn xyz(&self, k: &str) -> [f64; 3] {
        match self.nums(k)[..] {
            [x, y, z] => [x, y, z],
            _ => self.miss(k, [0.0; 3]),
        }
    }

    pub fn rows(&self, k: &str) -> Vec<Vec<f64>> {
        self.args.rows(k).unwrap_or_else(|| self.miss(k, vec![]))
    }

    /// A word of a vocabulary.
    pub fn choice<W: Word>(&self, k: &str) -> Option<W> {
        let w = self.args.word(k).and_then(W::from_word);
        if w.is_none() {
            self.miss(k, ());
        }
        w
    }

    /// A list of words of a vocabulary.
    pub fn choices<W: Word>(&self, k: &str) -> Vec<W> {
        let words = self.args.words(k).unwrap_or_else(|| self.miss(k, vec![]));
        words.iter().filter_map(|w| W::from_word(w).or_else(|| self.miss(k, None))).collect()
    }

    /// An optional word of a vocabulary: absent when not written.
    pub fn opt_choice<W: Word>(&self, k: &str) -> Option<W> {
        self.args.word(k)?;
        self.choice(k)
    }

    pub fn bound(&self, k: &str) -> Option<&'a Bound> {
        let b = self.args.bound(k);
        if b.is_none() {
            self.miss(k, ());
        }
        b
    }

    /// An optional argument: absent when not written.
    pub fn opt(&self, k: &str) -> Option<f64> {
        self.args.num(k)
    }

    pub fn opt_nums(&self, k: &str) -> Option<Vec<f64>> {
        self.args.nums(k)
    }

    pub fn opt_bound(&self, k: &str) -> Option<&'a Bound> {
        self.args.bound(k)
    }

    /// The run's seed (what a strategy's `seed` inherits).
    pub fn run_seed(&self) -> u64 {
        let run = self.program.section(crate::vocab::Section::Run);
        run.fields.num("seed").unwrap_or_else(|| self.miss("run.seed", 0.0)) as u64
    }

    fn index_in(&self, k: &str, list: &[super::program::Declared]) -> Option<usize> {
        let name = self.args.word(k)?;
        list.iter().position(|d| d.name == name)
    }

    fn named(&self, k: &str, list: &[super::program::Declared]) -> usize {
        self.index_in(k, list).unwrap_or_else(|| self.miss(k, 0))
    }

    /// A declared task, constraint or object, as its index.
    pub fn task(&self, k: &str) -> usize {
        self.named(k, &self.program.tasks)
    }

    pub fn constraint(&self, k: &str) -> usize {
        self.named(k, &self.program.constraints)
    }

    pub fn object(&self, k: &str) -> usize {
        self.named(k, &self.program.objects)
    }

    /// A link of the URDF chain, as its index (the checker's `fits` named it).
    pub fn link(&self, k: &str) -> usize {
        let chain = self.program.robot.chain.as_ref();
        match (self.args.get(k).map(|v| &v.kind), chain) {
            (Some(super::value::ValKind::Str(name)), Some(c)) => c.link(name).unwrap_or_else(|| self.miss(k, 0)),
            _ => self.miss(k, 0),
        }
    }

    /// An optional link (`None` when not written).
    pub fn opt_link(&self, k: &str) -> Option<usize> {
        self.args.get(k).map(|_| self.link(k))
    }

    /// An optional filter on a task or a constraint.
    pub fn opt_task(&self, k: &str) -> Option<usize> {
        self.args.word(k).map(|_| self.task(k))
    }

    pub fn opt_constraint(&self, k: &str) -> Option<usize> {
        self.args.word(k).map(|_| self.constraint(k))
    }
}
