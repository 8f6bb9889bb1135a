//! Import resolution: `std.NAME` from the embedded stdlib, quoted paths relative to the
//! file, read only inside the [`Sandbox`] and within its [`Limits`]. The URDF file a
//! `robot urdf("arm.urdf")` names is read the same way, and parsed here.

pub use super::sandbox::{Limits, Refusal, Sandbox};
use crate::diag::{Code, Diagnostic, Diagnostics, did_you_mean, escape};
use crate::robot::Urdf;
use crate::source::{SourceId, SourceMap, Span};
use crate::stdlib;
use crate::syntax::ast::{ExprKind, File, Import, ImportPath, Item};
use crate::syntax::parse_file;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The URDF models the scripts name, each by the span of its path's string in the script.
#[derive(Clone, Debug, Default)]
pub struct Models(pub Vec<(Span, Arc<Urdf>)>, pub Vec<Span>);

impl Models {
    /// Whether the loader tried the path at `at` (and reported why it has no model).
    pub fn tried(&self, at: Span) -> bool {
        self.1.contains(&at)
    }

    pub fn get(&self, at: Span) -> Option<&Arc<Urdf>> {
        self.0.iter().find(|(s, _)| *s == at).map(|(_, u)| u)
    }
}

/// What a load gives: the files, imports first and the root last, and the robot models.
#[derive(Clone, Debug, Default)]
pub struct Loaded {
    pub files: Vec<File>,
    pub models: Models,
}

/// Where files come from (the filesystem, or memory in tests and the REPL).
pub trait Loader {
    /// The script a user names: any readable file, read up to the limits.
    fn read_root(&self, path: &Path, limits: &Limits) -> std::io::Result<String>;
    /// An import whose name is inside the sandbox: refused when it resolves outside it, is
    /// not a regular file, or is over the limits (`budget`: bytes left of the total).
    fn read_import(&self, path: &Path, sandbox: &Sandbox, budget: u64) -> Result<String, Refusal>;
}

pub struct FsLoader;

impl Loader for FsLoader {
    /// Opened without blocking (a FIFO named as the script is refused, never waited on), then
    /// checked from the open handle like an import: a regular file, within the limits.
    fn read_root(&self, path: &Path, limits: &Limits) -> std::io::Result<String> {
        let mut open = std::fs::OpenOptions::new();
        open.read(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            open.custom_flags(libc::O_NONBLOCK);
        }
        let file = open.open(path)?;
        let meta = file.metadata()?;
        if meta.is_dir() {
            return Err(std::io::Error::other("it is a folder"));
        }
        let refused = |r: Refusal| match r {
            Refusal::Io(e) => e,
            r => std::io::Error::other(r.to_string()),
        };
        super::sandbox::check_meta(&meta, limits.file_bytes, limits.total_bytes).map_err(refused)?;
        super::sandbox::read_to_limit(file, limits.file_bytes, limits.total_bytes).map_err(refused)
    }

    /// Resolved and opened in one step beneath its allowed folder ([`Sandbox::open`]), then
    /// checked and read from the opened file: nothing swapped in meanwhile is read.
    fn read_import(&self, path: &Path, sandbox: &Sandbox, budget: u64) -> Result<String, Refusal> {
        let file = sandbox.open(path)?;
        let limit = sandbox.limits.file_bytes;
        super::sandbox::check_meta(&file.metadata().map_err(Refusal::Io)?, limit, budget)?;
        super::sandbox::read_to_limit(file, limit, budget)
    }
}

/// Parses `root` and everything it imports. Files come back imports-first, root last,
/// each once; syntax errors, refused or missing files and cycles are reported, never followed.
pub fn load(map: &mut SourceMap, loader: &dyn Loader, sandbox: &Sandbox, root: SourceId) -> (Loaded, Diagnostics) {
    load_cached(map, loader, sandbox, root, &mut Parsed::default())
}

/// The parse of each source already parsed (with the lints of its durations), by id: a
/// source never changes once in the map, so a file imported again (the REPL re-checks the
/// whole script at each input) is not parsed again. A load takes the files it returns out
/// of the cache (no copy); [`Parsed::restore`] puts them back for the next load.
#[derive(Clone, Default)]
pub struct Parsed {
    files: std::collections::HashMap<SourceId, Parse>,
}

/// One source's parse: its file (`None` while a load holds it) and lints, or its error.
type Parse = Result<(Option<File>, Vec<Diagnostic>), Diagnostic>;

impl Parsed {
    /// Records the parse of `id`, built without the parser (a file of imports only).
    pub fn insert(&mut self, id: SourceId, file: File) {
        self.files.insert(id, Ok((Some(file), vec![])));
    }

    /// Gives back the files a load returned: they stay parsed for the next one.
    pub fn restore(&mut self, files: Vec<File>) {
        for f in files {
            if let Some(Ok((slot, _))) = self.files.get_mut(&f.source) {
                *slot = Some(f);
            }
        }
    }

    /// The parse of `id` (its text is `text`): taken from the cache, or parsed now.
    pub fn take(&mut self, id: SourceId, text: &str) -> Result<(File, Vec<Diagnostic>), Diagnostic> {
        let parse = |text: &str| {
            parse_file(id, text).map(|f| {
                let lints: Vec<Diagnostic> = super::durations::lint(&f).into_iter().collect();
                (f, lints)
            })
        };
        match self.files.get_mut(&id) {
            Some(Ok((slot, lints))) => match slot.take() {
                Some(f) => Ok((f, lints.clone())),
                // Held by a load that did not give it back: parsed again.
                None => parse(text),
            },
            Some(Err(d)) => Err(d.clone()),
            None => {
                let p = parse(text);
                // The cache keeps the lints and the error, not a copy of the tree.
                let kept = match &p {
                    Ok((_, lints)) => Ok((None, lints.clone())),
                    Err(d) => Err(d.clone()),
                };
                self.files.insert(id, kept);
                p
            }
        }
    }
}

/// [`load`], parsing only the sources `cache` has not parsed yet.
pub fn load_cached(
    map: &mut SourceMap,
    loader: &dyn Loader,
    sandbox: &Sandbox,
    root: SourceId,
    cache: &mut Parsed,
) -> (Loaded, Diagnostics) {
    let read = map.get(root).map_or(0, |f| f.text.len() as u64);
    let mut st = State {
        loader,
        sandbox,
        cache,
        files: vec![],
        diags: Diagnostics::default(),
        stack: vec![],
        done: std::collections::HashSet::new(),
        read,
        imported: 0,
        over_count: false,
        models: Models::default(),
    };
    st.visit(map, root);
    (Loaded { files: st.files, models: st.models }, st.diags)
}

struct State<'a> {
    loader: &'a dyn Loader,
    sandbox: &'a Sandbox,
    cache: &'a mut Parsed,
    files: Vec<File>,
    diags: Diagnostics,
    /// The chain from the root to the file being visited (its length is bounded by
    /// `limits.depth`, so the recursion is too).
    stack: Vec<SourceId>,
    done: std::collections::HashSet<SourceId>,
    /// Bytes read so far, the root included.
    read: u64,
    imported: usize,
    over_count: bool,
    models: Models,
}

impl State<'_> {
    fn visit(&mut self, map: &mut SourceMap, id: SourceId) {
        self.stack.push(id);
        let text = map.get(id).map_or("", |f| f.text.as_str());
        let file = match self.cache.take(id, text) {
            Ok((f, lints)) => {
                self.diags.0.extend(lints);
                f
            }
            Err(d) => {
                self.diags.push(d);
                self.stack.pop();
                self.done.insert(id);
                return;
            }
        };
        let imports: Vec<Import> = file
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Import(imp) => Some(imp.clone()),
                _ => None,
            })
            .collect();
        for imp in imports {
            let Some(target) = self.resolve(map, id, &imp) else { continue };
            if let Some(pos) = self.stack.iter().position(|s| *s == target) {
                let chain: Vec<String> = self.stack[pos..]
                    .iter()
                    .chain([&target])
                    .map(|s| map.get(*s).map(|f| escape(&f.name).into_owned()).unwrap_or_default())
                    .collect();
                self.diags.push(
                    Diagnostic::new(Code::ImportCycle, imp.span, format!("import cycle: {}", chain.join(" → ")))
                        .label("closes the cycle")
                        .help("move what both files need into a third file that imports neither"),
                );
                continue;
            }
            if !self.done.contains(&target) {
                self.visit(map, target);
            }
        }
        for (path, at) in urdf_paths(&file.items) {
            self.urdf(map, id, &path, at);
        }
        self.stack.pop();
        self.done.insert(id);
        self.files.push(file);
    }

    /// Reads and parses the URDF a robot block names (`std/NAME.urdf`: built in), beneath
    /// the sandbox like an import; a file read once is parsed once.
    fn urdf(&mut self, map: &mut SourceMap, importer: SourceId, p: &str, at: Span) {
        self.models.1.push(at);
        let (shown, text) = match stdlib::urdf(p) {
            Some(t) => (p.to_string(), t.to_string()),
            None => {
                let base = map.get(importer).map(|f| f.name.clone()).unwrap_or_default();
                let Some(path) = self.allowed_path(&base, p, at) else { return };
                let shown = path.to_string_lossy().to_string();
                match self.models.0.iter().find(|(_, u)| map.get(u.span.file).is_some_and(|f| f.name == shown)) {
                    Some((_, u)) => {
                        let u = u.clone();
                        self.models.0.push((at, u));
                        return;
                    }
                    None => match self.read(&path, &shown, at) {
                        Some(t) => (shown, t),
                        None => return,
                    },
                }
            }
        };
        let id = map.add(shown, text);
        let text = map.get(id).map(|f| f.text.clone()).unwrap_or_default();
        match crate::robot::urdf::parse(id, &text) {
            Ok(u) => self.models.0.push((at, Arc::new(u))),
            Err(d) => self.diags.push(d.note(at, "the robot model named here")),
        }
    }

    /// The loaded file an import names, reading it when it is new; `None` (and a
    /// diagnostic) when it cannot or may not be read.
    fn resolve(&mut self, map: &mut SourceMap, importer: SourceId, imp: &Import) -> Option<SourceId> {
        let (name, text) = match &imp.path {
            ImportPath::Std(n) => match stdlib::get(n) {
                Some(t) => (format!("std/{n}.task"), t.to_string()),
                None => {
                    self.diags.push(unknown_std(n, imp.path_span));
                    return None;
                }
            },
            ImportPath::Relative(p) => {
                let base = map.get(importer).map(|f| f.name.clone()).unwrap_or_default();
                let path = self.allowed_path(&base, p, imp.path_span)?;
                let shown = path.to_string_lossy().to_string();
                if let Some(existing) = map.find(&shown) {
                    return Some(existing);
                }
                let text = self.read(&path, &shown, imp.path_span)?;
                (shown, text)
            }
        };
        Some(map.find(&name).unwrap_or_else(|| map.add(name, text)))
    }

    /// The import's path joined to its importer's folder, when its name stays inside the
    /// allowed folders. Paths in messages are escaped (an import's text may hold anything).
    fn allowed_path(&mut self, importer: &str, p: &str, at: Span) -> Option<PathBuf> {
        let help = "imports read the root script's folder tree; add a library folder with --allow-import DIR";
        if Path::new(p).is_absolute() || importer.starts_with("std/") {
            let d = Diagnostic::new(Code::ImportAbsolute, at, format!("import of `{}` by an absolute path", escape(p)))
                .label("absolute path")
                .help("write the path relative to the importing file; ".to_string() + help);
            self.diags.push(d);
            return None;
        }
        let dir = Path::new(importer).parent().unwrap_or(Path::new(""));
        let path = super::sandbox::normalise(&dir.join(p));
        if !self.sandbox.contains_lexically(&path) {
            let names = path.to_string_lossy();
            let msg = format!("import of `{}` leaves the allowed folders (it names `{}`)", escape(p), escape(&names));
            self.diags
                .push(Diagnostic::new(Code::ImportEscapes, at, msg).label("outside the allowed folders").help(help));
            return None;
        }
        Some(path)
    }

    /// Reads a new import within the limits of number, depth and size.
    fn read(&mut self, path: &Path, shown: &str, at: Span) -> Option<String> {
        let limits = self.sandbox.limits;
        if self.stack.len() > limits.depth {
            let msg = format!("import of `{}` is more than {} files deep", escape(shown), limits.depth);
            let d = Diagnostic::new(Code::ImportLimit, at, msg)
                .label("too deep")
                .help("flatten the chain: import the files from one place");
            self.diags.push(d);
            return None;
        }
        if self.imported >= limits.imports {
            if !std::mem::replace(&mut self.over_count, true) {
                let msg = format!(
                    "more than {} imported files (`{}` and the rest are not read)",
                    limits.imports,
                    escape(shown)
                );
                let d = Diagnostic::new(Code::ImportLimit, at, msg)
                    .label("one import too many")
                    .help("merge small files into fewer ones");
                self.diags.push(d);
            }
            return None;
        }
        let budget = limits.total_bytes.saturating_sub(self.read);
        match self.loader.read_import(path, self.sandbox, budget) {
            Ok(text) => {
                self.read += text.len() as u64;
                self.imported += 1;
                Some(text)
            }
            Err(r) => {
                self.diags.push(refused(shown, &r, at));
                None
            }
        }
    }
}

/// The path strings of `robot urdf("…")` blocks (in variants too), with their spans.
fn urdf_paths(items: &[Item]) -> Vec<(String, Span)> {
    let mut out = vec![];
    for i in items {
        match i {
            Item::Section(s) if s.keyword.name == "robot" && s.model.as_ref().is_some_and(|m| m.name == "urdf") => {
                let args = s.model_args.as_deref().unwrap_or_default();
                let file = args
                    .iter()
                    .find(|a| a.name.as_ref().is_some_and(|n| n.name == "file"))
                    .or_else(|| args.first().filter(|a| a.name.is_none()));
                if let Some(ExprKind::Str(p)) = file.map(|a| &a.value.kind) {
                    out.push((p.clone(), file.map(|a| a.value.span).unwrap_or_default()));
                }
            }
            Item::Variant(v) => out.extend(urdf_paths(&v.items)),
            _ => {}
        }
    }
    out
}

fn refused(shown: &str, r: &Refusal, at: Span) -> Diagnostic {
    let (code, label, help) = match r {
        Refusal::Io(e) if e.kind() == std::io::ErrorKind::InvalidData => {
            (Code::ImportNotFound, "read here", "the file is there but is not UTF-8 text: save it as UTF-8")
        }
        Refusal::Io(_) => {
            (Code::ImportNotFound, "imported here", "paths are relative to the folder of the importing file")
        }
        Refusal::Outside(_) => (
            Code::ImportOutside,
            "a symlink out of the allowed folders",
            "imports read the root script's folder tree; add a library folder with --allow-import DIR",
        ),
        Refusal::NotRegular(_) => (Code::ImportNotFile, "not a regular file", "import a `.task` file"),
        Refusal::TooLarge(..) | Refusal::TotalTooLarge(..) => {
            (Code::ImportTooLarge, "too large", "a file may have 1 MiB, a script and its imports 8 MiB in all")
        }
    };
    let msg = match r {
        Refusal::Io(e) => format!("cannot read `{}`: {e}", escape(shown)),
        r => format!("cannot import `{}`: {r}", escape(shown)),
    };
    Diagnostic::new(code, at, msg).label(label).help(help)
}

fn unknown_std(n: &str, at: Span) -> Diagnostic {
    let hint = did_you_mean(n, stdlib::FILES.iter().map(|(n, _)| *n))
        .map(|c| format!("did you mean `std.{c}`?"))
        .unwrap_or_else(|| {
            let all: Vec<String> = stdlib::FILES.iter().map(|(n, _)| format!("std.{n}")).collect();
            format!("the standard library has {}", all.join(", "))
        });
    Diagnostic::new(Code::ImportNotFound, at, format!("no standard module `std.{n}`"))
        .label("not in the standard library")
        .help(hint)
}
