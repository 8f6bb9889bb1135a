//! The largest sizes a script or the command line may ask for, in one place. Each is
//! checked where the number is read, before anything of that size is allocated, with a
//! diagnostic naming the limit (the CLI checks `--samples` and `--steps` against the same).

use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::vocab::Section;

/// Joints of a generic robot (`robot generic { dof: … }`).
pub const MAX_DOF: usize = 1000;
/// Samples of one sweep (`sweep { samples: … }`, `sweep --samples`, a grid's combinations).
pub const MAX_SAMPLES: usize = 10_000_000;
/// Iterations of one run (`run { max_steps: … }`, `run --steps`).
pub const MAX_STEPS: usize = 10_000_000;
/// Values (numbers, names, lists, calls) the constants and declarations of one check may
/// make in all: a `let` is copied where it is used, so `[a, a, a]` of a nested `a` could
/// otherwise grow exponentially. A full `MAX_DOF` × `MAX_DOF` matrix fits.
pub const MAX_VALUES: usize = 1 << 20;
/// Nested evaluation (a `let` naming a `let` naming …, inside brackets): kept well inside
/// the stack of a thread.
pub const MAX_EVAL_DEPTH: usize = 500;
/// Seeds are whole numbers up to 2^53, each exactly a number of the language.
pub const MAX_SEED: f64 = 9_007_199_254_740_992.0;

/// A number that is a size or a count, over its limit (`what` names it as the script does,
/// `help` says what to write instead).
pub fn over(what: &str, x: f64, max: f64, span: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::new(Code::OutOfRange, span, format!("{what} is {x}, over the limit of {max}"))
        .label(format!("at most {max}"))
        .help(help)
}

/// The longest control period, s (`run { dt }`): with [`MAX_STEPS`] iterations, every time
/// of a run stays finite and prints as a number a person reads.
pub const MAX_DT: f64 = 60.0;

/// The help of an over-limit count, by the setting's name.
pub fn help(owner: &str, name: &str, max: f64) -> String {
    match (owner, name) {
        (_, "dof") => format!("a generic robot has at most {max} joints: give the number of joints it has"),
        ("run", "max_steps") => format!("a run has at most {max} iterations: lower `max_steps` or lengthen `dt`"),
        _ => format!("give `{name}` a value of at most {max}"),
    }
}

/// Durations the runtime counts in iterations (`duration / dt`): at most [`MAX_STEPS`].
pub fn iterations(p: &super::Program, diags: &mut crate::diag::Diagnostics) {
    use super::value::{Fields, ValKind};
    let Some(dt) = p.section(Section::Run).fields.num("dt").filter(|dt| *dt > 0.0) else { return };
    let strategy = p.section(Section::Lookahead).fields.get("strategy");
    let Some(ValKind::Bound(b)) = strategy.map(|s| &s.kind) else { return };
    let Some(d) = b.args.get("duration") else { return };
    let Some(seconds) = d.num() else { return };
    let steps = seconds / dt;
    if steps > MAX_STEPS as f64 {
        let n = crate::diag::number;
        let what = format!(
            "`duration` / `dt` ({} s / {} s) is {} iterations, over the limit",
            n(seconds),
            n(dt),
            n(steps.round())
        );
        diags.push(
            Diagnostic::new(Code::OutOfRange, d.span, format!("{what} of {MAX_STEPS}"))
                .label("too long for any run")
                .help(format!("a run has at most {MAX_STEPS} iterations: shorten the displacement")),
        );
    }
}
