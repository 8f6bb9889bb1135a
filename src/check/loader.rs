//! Import resolution: `std.NAME` from the embedded stdlib, quoted paths relative to the file.

use crate::diag::{Code, Diagnostic, Diagnostics, did_you_mean};
use crate::source::{SourceId, SourceMap};
use crate::stdlib;
use crate::syntax::ast::{File, ImportPath, Item};
use crate::syntax::parse_file;
use std::path::{Path, PathBuf};

/// Where imported files come from (the filesystem, or memory in tests and the REPL).
pub trait Loader {
    fn read(&self, path: &Path) -> std::io::Result<String>;
}

pub struct FsLoader;

impl Loader for FsLoader {
    fn read(&self, path: &Path) -> std::io::Result<String> {
        std::fs::read_to_string(path)
    }
}

/// Parses `root` and everything it imports. Files come back imports-first, root last,
/// each once; syntax errors, missing files and cycles are reported, never followed.
pub fn load(map: &mut SourceMap, loader: &dyn Loader, root: SourceId) -> (Vec<File>, Diagnostics) {
    let mut st = State { files: vec![], diags: Diagnostics::default(), stack: vec![], done: vec![] };
    st.visit(map, loader, root);
    (st.files, st.diags)
}

struct State {
    files: Vec<File>,
    diags: Diagnostics,
    stack: Vec<SourceId>,
    done: Vec<SourceId>,
}

impl State {
    fn visit(&mut self, map: &mut SourceMap, loader: &dyn Loader, id: SourceId) {
        self.stack.push(id);
        let text = map.get(id).map(|f| f.text.clone()).unwrap_or_default();
        let file = match parse_file(id, &text) {
            Ok(f) => f,
            Err(d) => {
                self.diags.push(d);
                self.stack.pop();
                self.done.push(id);
                return;
            }
        };
        let imports: Vec<_> = file
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Import(imp) => Some(imp.clone()),
                _ => None,
            })
            .collect();
        for imp in imports {
            let (name, text) = match &imp.path {
                ImportPath::Std(n) => match stdlib::get(n) {
                    Some(t) => (format!("std/{n}.task"), Ok(t.to_string())),
                    None => {
                        let hint = did_you_mean(n, stdlib::FILES.iter().map(|(n, _)| *n))
                            .map(|c| format!("did you mean `std.{c}`?"))
                            .unwrap_or_else(|| {
                                let all: Vec<String> = stdlib::FILES.iter().map(|(n, _)| format!("std.{n}")).collect();
                                format!("the standard library has {}", all.join(", "))
                            });
                        self.diags.push(
                            Diagnostic::new(
                                Code::ImportNotFound,
                                imp.path_span,
                                format!("no standard module `std.{n}`"),
                            )
                            .label("not in the standard library")
                            .help(hint),
                        );
                        continue;
                    }
                },
                ImportPath::Relative(p) => {
                    let base = map.get(id).map(|f| f.name.clone()).unwrap_or_default();
                    let path = relative_to(&base, p);
                    let shown = path.to_string_lossy().to_string();
                    match map.find(&shown) {
                        Some(_) => (shown, Ok(String::new())),
                        None => {
                            let r = loader.read(&path);
                            (shown, r)
                        }
                    }
                }
            };
            let target = match map.find(&name) {
                Some(existing) => existing,
                None => match text {
                    Ok(t) => map.add(name.clone(), t),
                    Err(e) => {
                        self.diags.push(
                            Diagnostic::new(Code::ImportNotFound, imp.path_span, format!("cannot read `{name}`: {e}"))
                                .label("imported here")
                                .help("paths are relative to the folder of the importing file"),
                        );
                        continue;
                    }
                },
            };
            if let Some(pos) = self.stack.iter().position(|s| *s == target) {
                let chain: Vec<String> = self.stack[pos..]
                    .iter()
                    .chain([&target])
                    .map(|s| map.get(*s).map(|f| f.name.clone()).unwrap_or_default())
                    .collect();
                self.diags.push(
                    Diagnostic::new(Code::ImportCycle, imp.span, format!("import cycle: {}", chain.join(" → ")))
                        .label("closes the cycle")
                        .help("move what both files need into a third file that imports neither"),
                );
                continue;
            }
            if !self.done.contains(&target) {
                self.visit(map, loader, target);
            }
        }
        self.stack.pop();
        self.done.push(id);
        self.files.push(file);
    }
}

fn relative_to(importer: &str, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() || importer.starts_with("std/") {
        return p.to_path_buf();
    }
    let dir = Path::new(importer).parent().unwrap_or(Path::new(""));
    let joined = dir.join(p);
    // Normalise `a/./b` and `a/x/../b` so one file has one name.
    let mut out = PathBuf::new();
    for c in joined.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out
}
