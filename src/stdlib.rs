//! The standard library, written in the language and embedded in the binary.

/// `(NAME, text)` for every `stdlib/NAME.task`, reached with `import std.NAME`.
pub const FILES: &[(&str, &str)] =
    &[("gantry", include_str!("../stdlib/gantry.task")), ("moments", include_str!("../stdlib/moments.task"))];

pub fn get(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
