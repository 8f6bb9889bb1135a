//! Constants that stand alone: a file of `let`s whose names and whose values' names are new
//! to a checked program changes nothing of its check but what the constants themselves
//! say — so the REPL can add 2,000 typed `let`s without checking the script 2,000 times.
//!
//! The argument, pass by pass of [`super::build`]: the new names clash with no constant and
//! no declaration (they are not in [`Context::names`]); their values name nothing of the
//! program, so they are evaluated alone exactly as among the others (evaluation is
//! context-free but for the count of values made, kept here against `MAX_VALUES`); nothing
//! of the program can name them (a name it used and did not declare was an error, and the
//! program had none), so every other pass, the plan and every other diagnostic stay.

use super::builtins;
use super::eval::{Env, bare_names};
use super::sizes::MAX_VALUES;
use crate::syntax::ast::{File, Item};
use std::collections::{BTreeMap, HashSet};

/// What a checked program declares, as far as new constants can meet it.
#[derive(Clone, Debug, Default)]
pub struct Context {
    /// Every constant, declaration and variant-held constant of every file, and every name
    /// any of them uses.
    names: HashSet<String>,
    /// The values the check made (at least).
    values: usize,
}

impl Context {
    /// The context of a program that checked without errors: its files and the values its
    /// check made.
    pub fn of(files: &[File], values: usize) -> Context {
        let mut names = HashSet::new();
        let add = |items: &[Item], names: &mut HashSet<String>| {
            for i in items {
                match i {
                    Item::Let(l) => {
                        names.insert(l.name.name.clone());
                    }
                    Item::Decl(d) => {
                        names.insert(d.name.name.clone());
                    }
                    _ => {}
                }
            }
        };
        for f in files {
            add(&f.items, &mut names);
            for i in &f.items {
                if let Item::Variant(v) = i {
                    add(&v.items, &mut names);
                }
                super::lints::names_in_item(i, &mut |n| {
                    if !names.contains(n) {
                        names.insert(n.to_string());
                    }
                });
            }
        }
        Context { names, values }
    }

    /// Whether `file` only declares constants that stand alone beside this program (then
    /// they join the context): the whole program checked with them would give the same
    /// plan and no diagnostic but the ones it gave. `false` says nothing: check it whole.
    pub fn add_alone(&mut self, file: &File) -> bool {
        let mut lets = BTreeMap::new();
        for i in &file.items {
            let Item::Let(l) = i else { return false };
            let name = &l.name.name;
            if self.names.contains(name) || lets.contains_key(name) || builtins::is_word(name) {
                return false;
            }
            let mut meets = false;
            bare_names(&l.value, &mut |n, _| meets |= self.names.contains(n));
            if meets {
                return false;
            }
            lets.insert(name.clone(), (&l.value, l.span));
        }
        if lets.is_empty() {
            return false;
        }
        let mut env = Env::new(&lets);
        env.check_names(builtins::is_word);
        env.eval_all();
        let values = self.values.saturating_add(env.made());
        if !env.diags.is_empty() || values > MAX_VALUES {
            return false;
        }
        self.values = values;
        self.names.extend(lets.into_keys());
        true
    }
}
