//! Reads the checker's bound arguments. Every default was filled in by the checker from the
//! built-in table, so a value missing here is an internal error, never a silent default.

use crate::check::value::{Args, Bound, Fields};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::source::Span;
use std::cell::RefCell;

/// The values compile asked for and did not find.
#[derive(Default)]
pub struct Missing(RefCell<Vec<(String, Span)>>);

impl Missing {
    pub fn of<'a>(&'a self, owner: &'a str, args: &'a Args, span: Span) -> Read<'a> {
        Read { owner, args, span, missing: self }
    }

    pub fn into_diags(self, diags: &mut Diagnostics) {
        for (what, span) in self.0.into_inner() {
            diags.push(
                Diagnostic::new(Code::MissingArgument, span, format!("internal error: `{what}` was not checked"))
                    .help("please report this script: the checker should have filled this value in"),
            );
        }
    }
}

/// The arguments of one built-in or settings block.
pub struct Read<'a> {
    owner: &'a str,
    args: &'a Args,
    span: Span,
    missing: &'a Missing,
}

impl<'a> Read<'a> {
    fn miss<T>(&self, k: &str, none: T) -> T {
        self.missing.0.borrow_mut().push((format!("{}.{k}", self.owner), self.span));
        none
    }

    pub fn num(&self, k: &str) -> f64 {
        self.args.num(k).unwrap_or_else(|| self.miss(k, 0.0))
    }

    /// A whole number (a count, an index from 1 made 0-based by the caller).
    pub fn count(&self, k: &str) -> usize {
        self.num(k) as usize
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

    pub fn word(&self, k: &str) -> &'a str {
        self.args.word(k).unwrap_or_else(|| self.miss(k, ""))
    }

    pub fn words(&self, k: &str) -> Vec<&'a str> {
        self.args.words(k).unwrap_or_else(|| self.miss(k, vec![]))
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
}
