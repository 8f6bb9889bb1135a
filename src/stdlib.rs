//! The standard library, written in the language and embedded in the binary.

/// `(NAME, text)` for every `stdlib/NAME.task`, reached with `import std.NAME`.
pub const FILES: &[(&str, &str)] = &[
    ("gantry", include_str!("../stdlib/gantry.task")),
    ("features", include_str!("../stdlib/features.task")),
    ("moments", include_str!("../stdlib/moments.task")),
];

pub fn get(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// `(NAME, text)` for every `stdlib/NAME.urdf`, reached with `robot urdf("std/NAME.urdf")`.
pub const URDF: &[(&str, &str)] = &[("gantry", include_str!("../stdlib/gantry.urdf"))];

/// The embedded URDF a path names: `std/NAME.urdf`.
pub fn urdf(path: &str) -> Option<&'static str> {
    let name = path.strip_prefix("std/")?.strip_suffix(".urdf")?;
    URDF.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
