//! `taskseq plot`: every figure of experiments A, B and C is drawn, is well-formed SVG with
//! one series per task or joint and labelled axes; a trace file draws the same bytes as its
//! script; an old trace is refused clearly; the README's figures under docs/ are current.

mod common;

use common::taskseq;
use std::path::Path;
use taskseq::plot::{self, Figure, Trace};
use taskseq::runtime::RunOptions;
use taskseq::session::Session;

const FIGURES: [&str; 7] = ["activation", "errors", "joints", "costs", "criteria", "camera", "image"];
/// Where the README's figures live, and the command that writes them.
const DOCS: &str = "docs/experiment_c";
const DOCS_COMMAND: &str = "cargo run --release -- plot scripts/experiment_c.task --out docs/experiment_c";

fn trace(script: &str) -> Trace {
    let mut s = Session::new();
    s.load_path(script).unwrap();
    let run =
        s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap_or_else(|d| panic!("{:?}", d.0));
    plot::trace_of(script, &run).expect("the trace parses back")
}

/// Every `<text>` of an SVG, and the number of polylines of width 2 with more than 10 points
/// (the data series; legend samples have two points).
fn inspect(svg: &str) -> (Vec<String>, usize) {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not well-formed XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let texts = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    let series = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke-width") == Some("2"))
        .filter(|n| n.attribute("points").is_some_and(|p| p.split_whitespace().count() > 10))
        .count();
    (texts, series)
}

fn has(texts: &[String], want: &str, figure: &str) {
    assert!(texts.iter().any(|t| t.contains(want)), "{figure}: no text `{want}` in {texts:?}");
}

fn check_figures(script: &str) {
    let trace = trace(script);
    let figs = plot::figures(&trace).unwrap();
    let names: Vec<&str> = figs.iter().map(|f| f.name).collect();
    assert_eq!(names, FIGURES, "{script}");
    let tasks: Vec<&str> = trace.header.tasks.iter().map(|t| t.name.as_str()).collect();
    for f in &figs {
        let what = format!("{script} {}", f.name);
        let (texts, series) = inspect(&f.svg);
        match f.name {
            "activation" => {
                has(&texts, "time (s)", &what);
                tasks.iter().for_each(|t| has(&texts, t, &what));
                has(&texts, "(1) ", &what);
            }
            "errors" => {
                has(&texts, "time (s)", &what);
                has(&texts, "error norm", &what);
                tasks.iter().for_each(|t| has(&texts, t, &what));
                // The look-ahead's curve counts when one run of it is longer than a legend
                // sample (`inspect` counts polylines of more than 10 points).
                let longest = trace.rows.split(|r| r.lookahead.is_none()).map(<[_]>::len).max().unwrap_or(0);
                let looks = usize::from(longest > 10);
                assert!(series >= tasks.len() + looks, "{what}: {series} series");
                has(&texts, "remove", &what);
            }
            "joints" => {
                has(&texts, "(q − q_min) / (q_max − q_min)", &what);
                (1..=6).for_each(|j| has(&texts, &format!("q{j} ∈"), &what));
                if trace.header.rho.is_some() {
                    has(&texts, "activation bands", &what);
                }
                assert_eq!(series, 6, "{what}: one series per joint");
            }
            "costs" => {
                for c in &trace.header.constraints {
                    has(&texts, &format!("V of {}", c.name), &what);
                    has(&texts, &format!("threshold {}", c.threshold), &what);
                }
                has(&texts, "cost V", &what);
                assert_eq!(series, trace.header.constraints.len(), "{what}: one series per constraint");
            }
            "criteria" => {
                has(&texts, "C1′ (no unit)", &what);
                has(&texts, "C2 (no unit)", &what);
                tasks.iter().for_each(|t| has(&texts, t, &what));
            }
            "camera" => ["X (m)", "Y (m)", "Z (m)", "desired"].iter().for_each(|t| has(&texts, t, &what)),
            "image" => {
                ["u (px)", "v (px)", "desired dots"].iter().for_each(|t| has(&texts, t, &what));
                (1..=4).for_each(|d| has(&texts, &format!("dot {d}"), &what));
                assert_eq!(series, 4, "{what}: one series per dot");
                trace.header.objects.iter().for_each(|o| has(&texts, o, &what));
            }
            other => panic!("unexpected figure {other}"),
        }
    }
    readable(script, &trace, &figs);
    let html = plot::index_html(&trace, &figs);
    assert!(html.contains(&format!("<title>{script}, the base script: {}", trace.outcome_text())), "{html}");
    assert!(FIGURES.iter().all(|f| html.contains(&format!("<img src=\"{f}.svg\""))));
    assert_eq!(html.matches("<tr><td class=\"n\">").count(), trace.events().count(), "one table row per event");
}

/// A `<text>` of an SVG: where plotters put it, its size, anchor, rotation, colour, text.
#[derive(Debug)]
struct Label {
    x: f64,
    y: f64,
    size: f64,
    anchor: String,
    rotated: bool,
    fill: String,
    text: String,
}

fn labels(svg: &str) -> Vec<Label> {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| {
            let num = |a: &str| n.attribute(a).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
            Label {
                x: num("x"),
                y: num("y"),
                size: num("font-size"),
                anchor: n.attribute("text-anchor").unwrap_or("").to_string(),
                rotated: n.attribute("transform").is_some_and(|t| t.starts_with("rotate(270")),
                fill: n.attribute("fill").unwrap_or("").to_string(),
                text: n.text().unwrap_or("").trim().to_string(),
            }
        })
        .collect()
}

/// The SVG's width, px.
fn svg_width(svg: &str) -> f64 {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.root_element().attribute("width").and_then(|w| w.parse().ok()).unwrap()
}

/// What makes the figures readable, checked on what they draw: event labels never overlap
/// (one line of text is `font-size` px across when it reads upwards) and stay in the figure;
/// the joints' axis is [0, 1] with a little room; the look-ahead error has its own axis; the
/// criteria's removal labels never overlap (a character taken 0.6 em wide, more than a
/// sans-serif one) and every removal marks its removed candidate; the camera's views have
/// equal axes; the objects' outlines carry their times.
fn readable(script: &str, trace: &Trace, figs: &[Figure]) {
    for f in figs {
        let what = format!("{script} {}", f.name);
        let all = labels(&f.svg);
        let width = svg_width(&f.svg);
        if ["activation", "errors", "joints", "costs"].contains(&f.name) {
            // The event labels of each strip (costs has one per panel), by their row.
            let mut strips: std::collections::BTreeMap<i64, Vec<&Label>> = Default::default();
            for l in all.iter().filter(|l| l.rotated && l.anchor == "start" && l.text.starts_with('(')) {
                strips.entry(l.y.round() as i64).or_default().push(l);
            }
            assert!(!strips.is_empty(), "{what}: no event labels");
            for row in strips.values() {
                let mut xs: Vec<f64> = row.iter().map(|l| l.x).collect();
                xs.sort_by(f64::total_cmp);
                for pair in xs.windows(2) {
                    assert!(pair[1] - pair[0] >= row[0].size, "{what}: event labels at x {pair:?} overlap");
                }
                assert!(xs.iter().all(|&x| x >= 0.0 && x + row[0].size <= width), "{what}: a label leaves the figure");
            }
        }
        match f.name {
            "joints" => {
                let ticks: Vec<f64> = all
                    .iter()
                    .filter(|l| l.anchor == "end" && l.x < 80.0)
                    .filter_map(|l| l.text.parse().ok())
                    .collect();
                let (lo, hi) = ticks.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
                assert!((-0.05..=0.0).contains(&lo) && (1.0..=1.05).contains(&hi), "{what}: y ticks {ticks:?}");
            }
            "errors" if trace.rows.iter().any(|r| r.lookahead.is_some()) => {
                // The look-ahead's colour (`plot::style::LOOKAHEAD`) marks its axis.
                let look = "#54278F";
                has(&all.iter().map(|l| l.text.clone()).collect::<Vec<_>>(), "look-ahead error ‖e_art(q", &what);
                let right_ticks = all.iter().filter(|l| l.fill == look && l.text.parse::<f64>().is_ok()).count();
                assert!(right_ticks >= 3, "{what}: the look-ahead error has no axis of its own");
            }
            "criteria" => {
                let removals = trace
                    .events()
                    .filter(|e| e.kind == taskseq::vocab::EventKind::Remove && !e.criteria.is_empty())
                    .count();
                let under: Vec<&Label> =
                    all.iter().filter(|l| !l.rotated && l.anchor == "middle" && l.text.contains(" it ")).collect();
                assert_eq!(under.len(), 2 * removals, "{what}: one label per removal and panel");
                for (i, a) in under.iter().enumerate() {
                    for b in &under[i + 1..] {
                        let half = |l: &Label| 0.3 * l.size * l.text.chars().count() as f64;
                        let apart = (a.x - b.x).abs() >= half(a) + half(b) || (a.y - b.y).abs() >= a.size;
                        assert!(apart, "{what}: `{}` and `{}` overlap", a.text, b.text);
                    }
                }
                let marked = f.svg.matches("<polygon opacity=\"1\" fill=\"#000000\"").count();
                assert_eq!(marked, 2 * removals, "{what}: every removal marks its removed candidate in both panels");
            }
            "camera" => equal_axes(&all, &what),
            "image" if script.ends_with("experiment_a.task") => {
                let times = all.iter().filter(|l| l.text.starts_with("t = ") && l.text.ends_with(" s")).count();
                assert_eq!(times, 6, "{what}: the blocker's six outlines carry their times");
            }
            _ => {}
        }
    }
}

/// The three views of the camera figure draw a metre as many px across as up.
fn equal_axes(all: &[Label], what: &str) {
    let ticks: Vec<(&Label, f64)> =
        all.iter().filter(|l| !l.rotated && l.size < 9.0).filter_map(|l| l.text.parse().ok().map(|v| (l, v))).collect();
    for panel in 0..3 {
        let inside = |l: &Label| l.x >= 400.0 * panel as f64 && l.x < 400.0 * (panel + 1) as f64;
        let scale = |axis: &[(&Label, f64)], pos: fn(&Label) -> f64| {
            let (a, b) = (axis.first().unwrap(), axis.last().unwrap());
            ((b.1 - a.1) / (pos(b.0) - pos(a.0))).abs()
        };
        let xs: Vec<(&Label, f64)> = ticks.iter().filter(|(l, _)| inside(l) && l.anchor == "middle").copied().collect();
        let ys: Vec<(&Label, f64)> = ticks.iter().filter(|(l, _)| inside(l) && l.anchor == "end").copied().collect();
        assert!(xs.len() >= 3 && ys.len() >= 3, "{what}: panel {panel} ticks {xs:?} {ys:?}");
        let (sx, sy) = (scale(&xs, |l| l.x), scale(&ys, |l| l.y));
        assert!((sx / sy - 1.0).abs() < 0.03, "{what}: panel {panel}: {sx} m/px across, {sy} m/px up");
    }
}

#[test]
fn experiment_a_draws_every_figure() {
    check_figures("scripts/experiment_a.task");
}

#[test]
fn experiment_b_draws_every_figure() {
    check_figures("scripts/experiment_b.task");
}

#[test]
fn experiment_c_draws_every_figure() {
    check_figures("scripts/experiment_c.task");
}

/// The figures of a plot folder (not the marker that says taskseq wrote it).
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    assert!(dir.join(taskseq::output::MARKER).is_file(), "the folder is marked as taskseq's");
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.ends_with(taskseq::output::MARKER))
        .map(|p| (p.file_name().unwrap().to_string_lossy().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    out.sort();
    out
}

#[test]
fn a_trace_file_draws_the_same_bytes_as_its_script() {
    let tmp = tempfile::tempdir().unwrap();
    let jl = tmp.path().join("b.jsonl").to_string_lossy().to_string();
    let (from_trace, from_script) = (tmp.path().join("from-trace"), tmp.path().join("from-script"));
    let script = "scripts/experiment_b.task";
    assert_eq!(taskseq(&["run", script, "--variant", "classical", "--trace", &jl]).0, 0);
    let (code, out, err) = taskseq(&["plot", &jl, "--out", &from_trace.to_string_lossy()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("scripts/experiment_b.task, variant classical: failed ("), "{out}");
    let args = ["plot", script, "--variant", "classical", "--out", &from_script.to_string_lossy()];
    assert_eq!(taskseq(&args).0, 0);
    let (a, b) = (files(&from_trace), files(&from_script));
    assert_eq!(a.len(), 8, "7 figures and index.html");
    let names: Vec<&String> = a.iter().map(|f| &f.0).collect();
    assert_eq!(names, b.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs between the trace and the script");
    }
}

#[test]
fn an_old_trace_without_a_header_is_refused_clearly() {
    let tmp = tempfile::tempdir().unwrap();
    let old = tmp.path().join("old.jsonl");
    let row = r#"{"it":0,"t":0.0,"q":[0.0],"qd":[0.0],"stack":["a"],"tasks":[],"constraints":[],"events":[]}"#;
    std::fs::write(&old, format!("{row}\n")).unwrap();
    let (code, _, err) = taskseq(&["plot", &old.to_string_lossy(), "--out", &tmp.path().join("old").to_string_lossy()]);
    assert_eq!(code, 1);
    assert!(err.contains("no header line") && err.contains("taskseq run FILE --trace"), "{err}");
    assert_eq!(plot::parse(row).unwrap_err(), plot::TraceError::NoHeader);
    assert_eq!(plot::parse("").unwrap_err(), plot::TraceError::Empty);
    let cut = format!("{}\n", trace_text("scripts/generic_limits.task").lines().next().unwrap());
    assert_eq!(plot::parse(&cut).unwrap_err(), plot::TraceError::NoEnd);
}

fn trace_text(script: &str) -> String {
    let mut s = Session::new();
    s.load_path(script).unwrap();
    let run = s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap();
    let header = taskseq::report::trace::header(&run.plan, script);
    taskseq::report::trace::jsonl(&header, &run.result).expect("finite numbers")
}

#[test]
fn a_generic_robot_draws_the_figures_it_has_data_for_into_the_default_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let script = std::fs::canonicalize("scripts/generic_limits.task").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(["plot", &script.to_string_lossy()])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let written: Vec<String> = files(&dir.join("plots/generic_limits")).into_iter().map(|f| f.0).collect();
    assert_eq!(written, ["activation.svg", "costs.svg", "criteria.svg", "errors.svg", "index.html", "joints.svg"]);
}

/// The README's figures: what `DOCS_COMMAND` writes. `UPDATE_GOLDEN=1` rewrites them.
#[test]
fn the_readme_figures_of_experiment_c_are_up_to_date() {
    let trace = trace("scripts/experiment_c.task");
    let figs: Vec<Figure> = plot::figures(&trace).unwrap();
    let mut want: Vec<(String, String)> = figs.iter().map(|f| (format!("{}.svg", f.name), f.svg.clone())).collect();
    want.push(("index.html".into(), plot::index_html(&trace, &figs)));
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        plot::write(&trace, &taskseq::output::Output::default(), Path::new(DOCS), true).unwrap();
    }
    let stale: Vec<&str> = want
        .iter()
        .filter(|(name, text)| std::fs::read_to_string(Path::new(DOCS).join(name)).ok().as_ref() != Some(text))
        .map(|(name, _)| name.as_str())
        .collect();
    assert!(
        stale.is_empty(),
        "{DOCS}: {stale:?} out of date; run `{DOCS_COMMAND}` (or UPDATE_GOLDEN=1 cargo test --test plot)"
    );
    let readme = std::fs::read_to_string("README.md").unwrap();
    assert!(readme.contains(DOCS_COMMAND), "the README gives the command that draws {DOCS}");
    for f in ["activation", "joints", "image"] {
        assert!(readme.contains(&format!("({DOCS}/{f}.svg)")), "the README shows {f}.svg");
    }
}

/// A damaged trace is an error naming the line, or figures; never a panic.
#[test]
fn damaged_traces_give_a_line_numbered_error_or_figures_never_a_panic() {
    let text = trace_text("scripts/experiment_a.task");
    let lines: Vec<&str> = text.lines().collect();
    let mut broken = lines.clone();
    broken[5] = r#"{"it": 4, "t": "soon"}"#;
    match plot::parse(&broken.join("\n")) {
        Err(plot::TraceError::Line { line, .. }) => assert_eq!(line, 6),
        other => panic!("expected an error at line 6, got {:?}", other.map(|t| t.rows.len())),
    }
    let after_end = format!("{text}{}\n", lines[1]);
    assert!(matches!(plot::parse(&after_end), Err(plot::TraceError::Line { .. })));
    // A number no run writes, that no axis could scale to.
    let huge = text.replacen("\"norm\":", "\"norm\":1e308,\"was\":", 40);
    match plot::parse(&huge) {
        Err(plot::TraceError::Line { line, message }) => assert!(line == 2 && message.contains("beyond"), "{message}"),
        other => panic!("expected an error at line 2, got {:?}", other.map(|t| t.rows.len())),
    }
    let no_period = text.replacen("\"dt\":0.04", "\"dt\":0", 1);
    assert!(matches!(plot::parse(&no_period), Err(plot::TraceError::Line { line: 1, .. })));
    // Rows that do not match the header: drawn from what is there.
    let short = text.replace("\"q\":[", "\"q\":[0.1],\"was\":[").replace("\"image\":[", "\"image\":[],\"was\":[");
    let trace = plot::parse(&short).expect("still a trace");
    assert_eq!(plot::figures(&trace).unwrap().len(), 7);
}
