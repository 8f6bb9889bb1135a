//! `taskseq plot`: the paper's figures from a trace, as SVG (plotters' SVG backend, text as
//! SVG `<text>`, no font files), and an `index.html` that shows them with the event table.
//!
//! Every figure is a pure function of the parsed [`Trace`]; a script is run, its trace
//! written as JSON Lines and parsed back ([`collector`], [`trace_of`]), so the figures drawn
//! from a script and from its trace file are the same bytes. A trace is read bounded and a
//! long one thinned as it is read ([`read`], [`thin`]).

mod activation;
mod camera;
mod costs;
mod criteria;
pub mod data;
mod errors;
pub mod html;
mod image;
mod joints;
pub mod read;
mod style;
pub mod thin;

pub use data::{Trace, TraceError};
pub use read::{collector, parse, read};
use std::path::{Path, PathBuf};

/// One figure: its file stem, its title and the paper's figures it stands beside.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub name: &'static str,
    pub title: &'static str,
    pub paper: &'static str,
    pub svg: String,
}

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{0}")]
    Trace(#[from] TraceError),
    #[error("cannot draw the {figure} figure: {message}")]
    Draw { figure: &'static str, message: String },
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}

type Drawer = fn(&Trace, &[style::Mark]) -> Result<String, String>;

/// The figures, in the order of the report; the camera and image figures need a camera.
const FIGURES: [(&str, &str, &str, bool, Drawer); 7] = [
    ("activation", "Activation graph and events", "10, 16, 21", false, activation::draw),
    ("errors", "Task errors", "14, 20, 23", false, errors::draw),
    ("joints", "Joint trajectories normalised by their ranges", "13, 22", false, joints::draw),
    ("costs", "Constraint costs and thresholds", "15", false, costs::draw),
    ("criteria", "Removal criteria at each removal", "11, 19, 24", false, criteria::draw),
    ("camera", "Camera trajectory", "12, 18", true, camera::draw),
    ("image", "The camera image: dots and occluder", "9, 17", true, image::draw),
];

/// Every figure the trace has the data for.
pub fn figures(trace: &Trace) -> Result<Vec<Figure>, PlotError> {
    let marks = style::marks(trace);
    let has_camera = trace.header.camera.is_some() && trace.rows.iter().any(|r| r.camera.is_some());
    FIGURES
        .iter()
        .filter(|f| !f.3 || has_camera)
        .map(|&(name, title, paper, _, draw)| {
            let svg = draw(trace, &marks).map_err(|message| PlotError::Draw { figure: name, message })?;
            Ok(Figure { name, title, paper, svg })
        })
        .collect()
}

/// The report page: the title (script, variant, outcome), every figure, the event table.
pub fn index_html(trace: &Trace, figures: &[Figure]) -> String {
    html::index(trace, &style::marks(trace), figures)
}

/// The trace of a finished run, through its JSON Lines text (what `run --trace` writes).
pub fn trace_of(script: &str, run: &crate::session::Run) -> Result<Trace, TraceError> {
    let header = crate::report::trace::header(&run.plan, script);
    let text = crate::report::trace::jsonl(&header, &run.result)
        .map_err(|e| TraceError::Line { line: 0, message: e.to_string() })?;
    parse(&text)
}

/// The documented default folder: `plots/NAME` or `plots/NAME-VARIANT`, NAME the script's
/// file stem. The variant is a label from the trace, not a path: only its letters, digits,
/// `_`, `-` and `.` are kept, so no trace can name a folder outside `plots/`.
pub fn default_dir(trace: &Trace) -> PathBuf {
    let stem = Path::new(&trace.header.script).file_stem().map(|s| s.to_string_lossy().into_owned());
    let mut name = plain(&stem.unwrap_or_default());
    if name.is_empty() {
        name = "trace".into();
    }
    if let Some(v) = &trace.header.variant {
        name = format!("{name}-{}", plain(v));
    }
    Path::new("plots").join(name)
}

/// A label as one safe file-name component (`x/../../E` → `x_.._.._E`).
fn plain(label: &str) -> String {
    let s: String =
        label.chars().map(|c| if c.is_alphanumeric() || matches!(c, '_' | '-' | '.') { c } else { '_' }).collect();
    if s.chars().all(|c| c == '.') { s.replace('.', "_") } else { s }
}

/// Every file of the figures: `NAME.svg` for each figure, then `index.html`.
pub fn render(trace: &Trace) -> Result<Vec<(String, String)>, PlotError> {
    let figs = figures(trace)?;
    let mut files: Vec<(String, String)> = figs.iter().map(|f| (format!("{}.svg", f.name), f.svg.clone())).collect();
    files.push(("index.html".into(), index_html(trace, &figs)));
    Ok(files)
}

/// Draws every figure and writes them and `index.html` into the folder `dir` through `out`
/// (every file checked before any is written); returns the files written.
pub fn write(trace: &Trace, out: &crate::output::Output, dir: &Path, force: bool) -> Result<Vec<PathBuf>, PlotError> {
    let files = render(trace)?;
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    let mut folder = out.folder(dir, &names, force, crate::output::ForceHint::Flag)?;
    for (name, text) in &files {
        folder.file(name, text.as_bytes())?;
    }
    Ok(folder.finish()?)
}
