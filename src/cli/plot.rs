//! `taskseq plot`: a trace or a script's run, drawn into a folder of figures.

use super::fail::{fail, read_error, refused};
use super::run::overrides;
use super::{Ctx, Out};
use crate::diag;
use crate::output::Output;
use crate::session::Session;
use std::process::ExitCode;

/// The trace to draw: read from a `.jsonl` file (bounded, thinned as it is read), or the
/// `.task` script run with its rows streamed into the same reader; anything else is refused.
fn plot_trace(
    ctx: &Ctx,
    input: &str,
    variant: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    out: &mut Out,
    inputs: &mut Vec<std::path::PathBuf>,
) -> Result<crate::plot::Trace, ExitCode> {
    let parsed = match std::path::Path::new(input).extension().and_then(|e| e.to_str()) {
        Some("jsonl") => {
            if variant.is_some() || !sets.is_empty() || steps.is_some() {
                return Err(fail(out, "--variant, --set and --steps apply to a script, not to a trace".into()));
            }
            // Only a regular file: a FIFO would block, a device would never end.
            let size = match std::fs::metadata(input) {
                Ok(m) if m.is_file() => m.len(),
                Ok(_) => return Err(fail(out, format!("cannot read `{input}`: it is not a regular file"))),
                Err(e) => return Err(read_error(out, input, &e)),
            };
            let file = std::fs::File::open(input).map_err(|e| read_error(out, input, &e))?;
            inputs.push(input.into());
            crate::plot::read(file, Some(size))
        }
        Some("task") => {
            let overrides = overrides(sets).map_err(|e| fail(out, e))?;
            let mut s = ctx.session();
            s.load_path(input).map_err(|e| read_error(out, input, &e))?;
            let req = crate::session::Request { steps, ..crate::session::Request::new(variant, &overrides) };
            let planned = s.plan_for(&req).map_err(|diags| refused(&s, &diags, ctx.opts, out))?;
            inputs.extend(s.input_paths());
            let header = crate::report::trace::header(&planned.value, input);
            crate::plot::collector(&header).and_then(|(sink, collected)| {
                Session::run_plan(planned, &crate::runtime::RunOptions::default(), Some(sink));
                collected.trace()
            })
        }
        _ => {
            return Err(fail(
                out,
                format!(
                    "cannot plot `{input}`: only a JSON Lines trace (`taskseq run FILE.task --trace T.jsonl`, \
                     then `taskseq plot T.jsonl`) or a script (`FILE.task`) plots"
                ),
            ));
        }
    };
    parsed.map_err(|e| {
        out.stderr(&format!("error: {}\n", diag::escape_lines(&format!("cannot read the trace `{input}`: {e}"))));
        ExitCode::from(1)
    })
}

pub(super) fn plot(
    ctx: &Ctx,
    input: &str,
    variant: Option<&str>,
    sets: &[String],
    steps: Option<usize>,
    dir: Option<&str>,
    out: &mut Out,
) -> ExitCode {
    let mut inputs = vec![];
    let trace = match plot_trace(ctx, input, variant, sets, steps, out, &mut inputs) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let dir = dir.map_or_else(|| crate::plot::default_dir(&trace), std::path::PathBuf::from);
    // The script, its imports or the trace read are never written over.
    let writer = Output::new(&inputs);
    match crate::plot::write(&trace, &writer, &dir, ctx.force) {
        Ok(files) => {
            let mut text = format!("{}\n", diag::escape(&crate::plot::html::title(&trace)));
            for f in files {
                text.push_str(&format!("wrote {}\n", crate::output::shown(&f)));
            }
            out.stdout(&text);
            ExitCode::SUCCESS
        }
        Err(crate::plot::PlotError::Output(e)) => fail(out, e.render()),
        Err(e) => fail(out, e.to_string()),
    }
}
