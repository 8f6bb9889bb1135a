//! The one session API behind the CLI, the tests and the REPL: load, check, compile, run.

use crate::check::{self, FsLoader, Limits, Loader, Program, Sandbox};
use crate::compile::Plan;
use crate::diag::{Checked, Code, Diagnostic, Diagnostics};
use crate::runtime::{RunOptions, Runner, TraceSink};
use crate::source::{SourceId, SourceMap, Span};
use crate::syntax::{self, ast::File};
use std::sync::Arc;

pub mod items;

/// A finished run with its plan and the verdict of every `expect`.
pub struct Run {
    pub plan: Arc<Plan>,
    pub result: crate::runtime::RunResult,
    pub expects: Vec<crate::runtime::expect::ExpectResult>,
    pub warnings: Diagnostics,
}

impl Run {
    pub fn passed(&self) -> bool {
        self.expects.iter().all(|e| e.pass)
    }
}

/// The file on disk a source was read from, resolved (`None`: the standard library, a
/// `--set` text, a name that is no file).
fn resolve(map: &SourceMap, id: SourceId) -> Option<std::path::PathBuf> {
    let f = map.get(id)?;
    if f.name.starts_with("std/") || f.name.starts_with("--") {
        return None;
    }
    std::fs::canonicalize(&f.name).ok()
}

/// A compiled plan, ready to run, and the warnings of its check.
pub type Planned = Checked<Arc<Plan>>;

/// What a command asks of a script on top of its text: the variant, `--set`, `--vary`, and
/// the settings a command line or a sweep sample overrides. [`Session::plan_for`] applies
/// every one of them in one place, so the plan it returns is *the plan in force*: the run,
/// its report and its trace header all read the same budget, check and resolution.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Request {
    pub variant: Option<String>,
    /// `--set NAME=VALUE`, in order.
    pub sets: Vec<(String, String)>,
    /// `--vary 'NAME: VALUES'` (a sweep's fields from the command line).
    pub vary: Vec<String>,
    /// `--steps N`: the iteration budget (at least 1).
    pub steps: Option<usize>,
    /// `--qp-check MODE`.
    pub qp_check: Option<crate::compile::QpMode>,
    /// `--resolution METHOD`.
    pub resolution: Option<crate::compile::Resolution>,
    /// Joint positions to start from (a sweep's sample), instead of the script's.
    pub start: Option<Vec<f64>>,
}

impl Request {
    /// The base script or a variant, with `--set` overrides.
    pub fn new(variant: Option<&str>, sets: &[(String, String)]) -> Request {
        Request { variant: variant.map(str::to_string), sets: sets.to_vec(), ..Request::default() }
    }

    /// Applies the settings of the request to a compiled plan.
    fn apply(&self, plan: Arc<Plan>) -> Result<Arc<Plan>, Diagnostics> {
        if let Some(n) = self.steps.filter(|&n| n > crate::check::MAX_STEPS) {
            let m = format!("--steps {n}: over the limit of {} iterations", crate::check::MAX_STEPS);
            let d = Diagnostic::new(Code::BadOverride, Span::default(), m)
                .help("a longer run cannot be traced or plotted whole; split it, or lower dt's count");
            return Err(Diagnostics(vec![d]));
        }
        if self.steps == Some(0) {
            let d =
                Diagnostic::new(Code::BadOverride, Span::default(), "--steps 0: a run of no iteration proves nothing")
                    .help("give a budget of at least 1 iteration, e.g. --steps 500");
            return Err(Diagnostics(vec![d]));
        }
        let opts = RunOptions { qp_check: self.qp_check, resolution: self.resolution, ..RunOptions::default() };
        let mut plan = crate::runtime::with_overrides(plan, &opts);
        if let Some(n) = self.steps {
            Arc::make_mut(&mut plan).run.max_steps = n;
        }
        if let Some(q) = &self.start {
            if q.len() != plan.start.len() {
                let m = format!("a start of {} joint positions for a robot of {}", q.len(), plan.start.len());
                return Err(Diagnostics(vec![Diagnostic::new(Code::BadOverride, Span::default(), m)]));
            }
            Arc::make_mut(&mut plan).start = q.clone();
        }
        Ok(plan)
    }
}

/// Everything loaded for one script: its sources and their parsed files.
pub struct Session {
    pub map: SourceMap,
    loader: Box<dyn Loader>,
    /// Library folders imports may read besides the root script's folder tree.
    allowed: Vec<std::path::PathBuf>,
    limits: Limits,
    root: Option<SourceId>,
    loaded: check::Loaded,
    load_diags: Diagnostics,
    /// Every source parsed so far: a load parses only the sources new since the last one.
    parsed: check::loader::Parsed,
    /// The resolved path of each source of the map up to its length, for
    /// [`Session::input_paths`] (`None`: not a file on disk).
    resolved: Vec<Option<std::path::PathBuf>>,
    /// What the last plan's program declares, for typed constants that stand alone.
    context: Option<check::alone::Context>,
}

impl Default for Session {
    fn default() -> Self {
        Session::new()
    }
}

impl Session {
    pub fn new() -> Session {
        Session::with_loader(Box::new(FsLoader))
    }

    pub fn with_loader(loader: Box<dyn Loader>) -> Session {
        Session {
            map: SourceMap::new(),
            loader,
            allowed: vec![],
            limits: Limits::default(),
            root: None,
            loaded: check::Loaded::default(),
            load_diags: Diagnostics::default(),
            parsed: check::loader::Parsed::default(),
            resolved: vec![],
            context: None,
        }
    }

    /// Lets imports read `dir` and below (`--allow-import DIR`), for the next load.
    /// The library folders imports may read besides the script's own.
    pub fn allowed_imports(&self) -> &[std::path::PathBuf] {
        &self.allowed
    }

    pub fn allow_import(&mut self, dir: impl Into<std::path::PathBuf>) {
        self.allowed.push(dir.into());
    }

    /// Changes the size and count limits of the next load (tests).
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Reads a script from disk. An unreadable file is an I/O error, not a diagnostic.
    pub fn load_path(&mut self, path: &str) -> std::io::Result<()> {
        let text = self.loader.read_root(std::path::Path::new(path), &self.limits)?;
        self.load_text(path, &text);
        Ok(())
    }

    /// Loads a script from text, as if it were the file `name`: its imports may read the
    /// folder of `name` and below, and the allowed library folders.
    pub fn load_text(&mut self, name: &str, text: &str) {
        let id = self.map.add(name, text);
        self.load_id(name, id);
    }

    /// Loads a root that only imports `paths` (relative, in order; none may hold a quote, a
    /// backslash or a line break), as [`Session::load_text`] loads its text
    /// `import "PATH"` line by line, but without parsing it: the REPL's root, rebuilt at every
    /// input, grows with every declaration typed.
    pub fn load_imports(&mut self, name: &str, paths: &[String]) {
        let mut text = String::new();
        let mut items = vec![];
        for p in paths {
            let start = text.len();
            text.push_str(&format!("import \"{p}\"\n"));
            let end = text.len() - 1;
            items.push(syntax::ast::Item::Import(syntax::ast::Import {
                path: syntax::ast::ImportPath::Relative(p.clone()),
                path_span: Span::new(SourceId(self.map.len() as u32), start + 7, end),
                span: Span::new(SourceId(self.map.len() as u32), start, end),
            }));
        }
        // A path with a `/` ends its span where the parser's rule for a comment-free token
        // does not: such a root is parsed (the REPL's never is, its paths are file names).
        if paths.iter().any(|p| p.contains('/')) {
            return self.load_text(name, &text);
        }
        let id = self.map.add(name, text);
        self.parsed.insert(id, File { source: id, items });
        self.load_id(name, id);
    }

    fn load_id(&mut self, name: &str, id: SourceId) {
        let mut sandbox = Sandbox::new(self.limits);
        sandbox.allow(std::path::Path::new(name).parent().unwrap_or(std::path::Path::new("")));
        for d in &self.allowed {
            sandbox.allow(d);
        }
        self.parsed.restore(std::mem::take(&mut self.loaded.files));
        let (loaded, diags) =
            check::loader::load_cached(&mut self.map, self.loader.as_ref(), &sandbox, id, &mut self.parsed);

        self.root = Some(id);
        self.loaded = loaded;
        self.load_diags = diags;
        // Resolved once, when read: the REPL asks for the inputs at every input.
        let known = self.resolved.len();
        self.resolved.extend((known..self.map.len()).map(|i| resolve(&self.map, SourceId(i as u32))));
    }

    /// The name the root script was loaded under (its path, for a file).
    pub fn root_name(&self) -> String {
        self.root.and_then(|r| self.map.get(r)).map(|f| f.name.clone()).unwrap_or_default()
    }

    /// A new session of the script at `path` (a worker of a sweep keeps its own). A file
    /// that cannot be read gives a session whose plans fail with that error.
    pub fn reload(path: &str, allowed: &[std::path::PathBuf]) -> Session {
        let mut s = Session::new();
        for d in allowed {
            s.allow_import(d.clone());
        }
        if let Err(e) = s.load_path(path) {
            s.load_diags.push(Diagnostic::new(
                Code::ImportNotFound,
                Span::default(),
                format!("cannot read `{}`: {e}", crate::diag::escape(path)),
            ));
        }
        s
    }

    /// The files on disk this load read (the root and its imports), resolved: what a run's
    /// outputs must never overwrite.
    pub fn input_paths(&self) -> Vec<std::path::PathBuf> {
        let later = (self.resolved.len()..self.map.len()).map(|i| resolve(&self.map, SourceId(i as u32)));
        self.resolved.iter().cloned().chain(later).flatten().collect()
    }

    pub fn root(&self) -> Option<SourceId> {
        self.root
    }

    /// What the root file declares (imports, lets, declarations, sections …), when it parsed.
    pub fn root_items(&self) -> Option<Vec<items::Item>> {
        items::of_root(self)
    }

    /// After a typed input was loaded as the root ([`Session::load_text`]): whether it only
    /// declares constants that stand alone beside the program the last plan checked
    /// ([`check::alone`]); then they join that program, whose plan and diagnostics they leave
    /// as they were, and the whole script need not be checked again.
    pub fn lets_alone(&mut self) -> bool {
        let (Some(context), Some(file)) = (self.context.as_mut(), self.loaded.files.last()) else { return false };
        if self.loaded.files.len() != 1 || Some(file.source) != self.root || !self.load_diags.0.is_empty() {
            return false;
        }
        context.add_alone(file)
    }

    /// The parsed root file, when it parsed.
    pub fn root_file(&self) -> Option<&File> {
        self.loaded.files.last().filter(|f| Some(f.source) == self.root)
    }

    /// Checks the base script, or one variant, with `--set NAME=VALUE` overrides.
    pub fn program(
        &mut self,
        variant: Option<&str>,
        overrides: &[(String, String)],
    ) -> Result<Checked<Program>, Diagnostics> {
        self.program_with(variant, overrides, &[])
    }

    /// [`Session::program`], with sweep fields from the command line (`--vary NAME: VALUES`).
    pub fn program_with(
        &mut self,
        variant: Option<&str>,
        overrides: &[(String, String)],
        vary: &[String],
    ) -> Result<Checked<Program>, Diagnostics> {
        let mut diags = self.load_diags.clone();
        if diags.has_errors() {
            diags.normalize();
            return Err(diags);
        }
        let mut parsed = vec![];
        for (name, text) in overrides {
            let id = self.map.add(format!("--set {name}"), text.clone());
            match syntax::parse_expr(id, text) {
                Ok(e) => parsed.push((name.clone(), e)),
                Err(d) => diags.push(
                    Diagnostic::new(Code::BadOverride, d.span, format!("--set {name}: {}", d.message))
                        .label(d.label)
                        .help("write --set NAME=VALUE with a value of the language, e.g. --set lambda=0.8"),
                ),
            }
        }
        let mut fields = vec![];
        for text in vary {
            let id = self.map.add("--vary", text.clone());
            match syntax::parse_sweep_field(id, text) {
                Ok(f) => fields.push(f),
                Err(d) => diags.push(
                    Diagnostic::new(Code::BadOverride, d.span, format!("--vary: {}", d.message))
                        .label(d.label)
                        .help("write --vary 'NAME: VALUES', e.g. --vary 'q4: 150 deg .. 356 deg'"),
                ),
            }
        }
        if diags.has_errors() {
            return Err(diags);
        }
        // The load's warnings go with the check's, on either side.
        let with_load = |mut d: Diagnostics| {
            d.0.splice(0..0, diags.0.iter().cloned());
            d.normalize();
            d
        };
        match check::build_with(&self.loaded, variant, &parsed, &fields) {
            Ok(c) => Ok(Checked::new(c.value, with_load(c.warnings))),
            Err(d) => Err(with_load(d)),
        }
    }

    /// Checks the base script and every variant; all diagnostics, each once.
    pub fn check_all(&mut self) -> Diagnostics {
        let (variants, mut diags) = match self.program(None, &[]) {
            Ok(p) => (p.value.variants.clone(), p.warnings),
            Err(d) => (self.declared_variants(), d),
        };
        if !self.load_diags.has_errors() {
            for v in variants {
                diags.extend(check::build(&self.loaded, Some(&v), &[]).map_or_else(|d| d, |c| c.warnings));
            }
        }
        diags.normalize();
        diags
    }

    fn declared_variants(&self) -> Vec<String> {
        self.loaded
            .files
            .iter()
            .flat_map(|f| f.items.iter())
            .filter_map(|i| match i {
                crate::syntax::ast::Item::Variant(v) => Some(v.name.name.clone()),
                _ => None,
            })
            .collect()
    }

    /// Checks and compiles the base script or a variant, with `--set` overrides: the plan
    /// and the warnings, or every diagnostic.
    pub fn plan(&mut self, variant: Option<&str>, overrides: &[(String, String)]) -> Result<Planned, Diagnostics> {
        self.plan_with(variant, overrides, &[])
    }

    /// [`Session::plan`], with sweep fields from the command line.
    pub fn plan_with(
        &mut self,
        variant: Option<&str>,
        overrides: &[(String, String)],
        vary: &[String],
    ) -> Result<Planned, Diagnostics> {
        let program = self.program_with(variant, overrides, vary)?;
        let plan = crate::compile::compile(&program.value)?;
        self.context = Some(check::alone::Context::of(&self.loaded.files, program.value.values));
        Ok(Checked::new(Arc::new(plan), program.warnings))
    }

    /// The plan in force for `req`: checked, compiled, every override of the request applied.
    pub fn plan_for(&mut self, req: &Request) -> Result<Planned, Diagnostics> {
        let planned = self.plan_with(req.variant.as_deref(), &req.sets, &req.vary)?;
        Ok(Checked::new(req.apply(planned.value)?, planned.warnings))
    }

    /// A runner over a plan, to step by hand (the REPL) or run to the end.
    pub fn runner(planned: &Planned, opts: &RunOptions) -> Result<Runner, crate::runtime::Fault> {
        Runner::new(planned.value.clone(), opts)
    }

    /// Checks, compiles and runs (the base script or a variant).
    pub fn run(
        &mut self,
        variant: Option<&str>,
        overrides: &[(String, String)],
        opts: &RunOptions,
    ) -> Result<Run, Diagnostics> {
        Ok(Session::run_plan(self.plan(variant, overrides)?, opts, None))
    }

    /// Runs a compiled plan to the end, each trace row sent to `sink` as it is produced.
    pub fn run_plan(planned: Planned, opts: &RunOptions, sink: Option<Box<dyn TraceSink + Send>>) -> Run {
        let result = crate::runtime::run_with(planned.value.clone(), opts, sink);
        let expects = crate::runtime::expect::check(&planned.value, &result);
        Run { plan: planned.value, result, expects, warnings: planned.warnings }
    }

    /// The canonical formatting of the root file, or the syntax error that prevents it.
    pub fn format(&self) -> Result<String, Diagnostic> {
        let root = self.root.ok_or_else(|| {
            Diagnostic::new(Code::Internal, Span::default(), "internal error: nothing loaded to format")
        })?;
        let text = self.map.get(root).map(|f| f.text.clone()).unwrap_or_default();
        let file = syntax::parse_file(root, &text)?;
        Ok(syntax::pretty::format_file(&file, &text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root `load_imports` builds is the file the parser makes of its text.
    #[test]
    fn a_root_of_imports_is_built_as_the_parser_reads_it() {
        let mut s = Session::with_loader(Box::new(FsLoader));
        s.load_text("a.task", "let a = 1\n");
        for paths in [vec!["a.task", "<input 1>", "b c.task", "<edits 2>"], vec!["a.task", "sub/b c.task"]] {
            let paths: Vec<String> = paths.into_iter().map(String::from).collect();
            s.load_imports("<repl>", &paths);
            let root = s.root().unwrap();
            let text = s.map.get(root).unwrap().text.clone();
            let lines: String = paths.iter().map(|p| format!("import \"{p}\"\n")).collect();
            assert_eq!(text, lines);
            let parsed = syntax::parse_file(root, &text).unwrap();
            assert_eq!(s.root_file(), Some(&parsed));
        }
    }
}
