//! `taskseq plot` on hostile or huge inputs, each in a temporary folder: a long trace is
//! thinned to a few thousand points per series (every event kept), a file over the byte
//! limit or a line over the line limit is refused before it is read whole, only `.jsonl`
//! traces and `.task` scripts plot, and a trace's variant never names a folder outside
//! `plots/`.

mod common;

use common::taskseq;
use std::path::{Path, PathBuf};
use taskseq::plot::{self, TraceError};
use taskseq::runtime::RunOptions;
use taskseq::session::Session;

fn trace_text(script: &str) -> String {
    let mut s = Session::new();
    s.load_path(script).unwrap();
    let run = s.run(None, &[], &RunOptions { trace: true, ..Default::default() }).unwrap();
    let header = taskseq::report::trace::header(&run.plan, script);
    taskseq::report::trace::jsonl(&header, &run.result).expect("finite numbers")
}

/// A trace of `n` rows shaped like `script`'s: its rows over and over, `it` and `t`
/// counting on, the events of the first pass only, its end line last.
fn long_trace(script: &str, n: usize) -> (String, usize) {
    let text = trace_text(script);
    let lines: Vec<&str> = text.lines().collect();
    let (header, rows, end) = (lines[0], &lines[1..lines.len() - 1], lines[lines.len() - 1]);
    let dt = serde_json::from_str::<serde_json::Value>(header).unwrap()["dt"].as_f64().unwrap();
    // Each row without its `it` and `t` and the opening brace, with its events and without.
    let rests: Vec<(String, String)> = rows
        .iter()
        .map(|r| {
            let mut v: serde_json::Value = serde_json::from_str(r).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("it");
            o.remove("t");
            let with = serde_json::to_string(&v).unwrap()[1..].to_string();
            v["events"] = serde_json::json!([]);
            (with, serde_json::to_string(&v).unwrap()[1..].to_string())
        })
        .collect();
    let events = rows
        .iter()
        .map(|r| serde_json::from_str::<serde_json::Value>(r).unwrap()["events"].as_array().unwrap().len())
        .sum();
    let mut out = String::with_capacity(n * rows[0].len() + header.len() + end.len());
    out.push_str(header);
    out.push('\n');
    for i in 0..n {
        let (with, quiet) = &rests[i % rests.len()];
        let rest = if i < rests.len() { with } else { quiet };
        out.push_str(&format!("{{\"it\":{i},\"t\":{},{rest}\n", i as f64 * dt));
    }
    out.push_str(end);
    out.push('\n');
    (out, events)
}

/// The most points of any polyline of an SVG.
fn longest_polyline(svg: &str) -> usize {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not well-formed XML: {e}"));
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .filter_map(|n| n.attribute("points").map(|p| p.split_whitespace().count()))
        .max()
        .unwrap_or(0)
}

#[test]
fn a_long_trace_is_thinned_to_a_few_thousand_points_per_series_and_keeps_every_event() {
    let tmp = tempfile::tempdir().unwrap();
    let n = 100_000;
    let (text, events) = long_trace("scripts/experiment_c.task", n);
    let big = tmp.path().join("long.jsonl");
    std::fs::write(&big, &text).unwrap();
    drop(text);
    let out = tmp.path().join("out");
    let (code, _, err) = taskseq(&["plot", &big.to_string_lossy(), "--out", &out.to_string_lossy()]);
    assert_eq!(code, 0, "{err}");
    for f in ["activation", "errors", "joints", "costs", "criteria", "camera", "image"] {
        let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        let points = longest_polyline(&svg);
        assert!(points <= 10_000, "{f}.svg: a series of {points} points");
        assert!(svg.len() < 1 << 20, "{f}.svg: {} bytes", svg.len());
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains(&format!("of the trace's {n} rows")), "the page says the trace was thinned");
    assert_eq!(html.matches("<tr><td class=\"n\">").count(), events, "every event in the table");
}

#[test]
fn a_short_trace_is_drawn_whole() {
    let trace = plot::parse(&trace_text("scripts/experiment_c.task")).unwrap();
    assert_eq!(trace.rows.len(), trace.thinning.read);
    assert!(trace.rows.iter().enumerate().all(|(i, r)| r.it == i), "every row, in order");
}

/// A reader that fails when read: what must not be read is not.
struct Unread;

impl std::io::Read for Unread {
    fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
        Err(std::io::Error::other("read"))
    }
}

#[test]
fn a_trace_over_the_byte_limit_is_refused_before_it_is_read() {
    let limit = plot::read::MAX_BYTES;
    assert_eq!(plot::read(Unread, Some(limit + 1)).unwrap_err(), TraceError::TooLarge { limit });
    let tmp = tempfile::tempdir().unwrap();
    let huge = tmp.path().join("huge.jsonl");
    // Sparse: no disk is used.
    std::fs::File::create(&huge).unwrap().set_len(limit + 1).unwrap();
    let (code, _, err) =
        taskseq(&["plot", &huge.to_string_lossy(), "--out", &tmp.path().join("out").to_string_lossy()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("larger than 2 GiB") && err.contains("--steps N"), "{err}");
    assert!(!tmp.path().join("out").exists());
}

#[test]
fn a_line_over_the_line_limit_is_refused_without_reading_on() {
    let endless = std::io::repeat(b'x');
    assert_eq!(
        plot::read(endless, None).unwrap_err(),
        TraceError::LineTooLong { line: 1, limit: plot::read::MAX_LINE }
    );
    let text = trace_text("scripts/generic_limits.task");
    let header = text.lines().next().unwrap();
    let long = format!("{header}\n{}\n", " ".repeat(plot::read::MAX_LINE as usize + 1));
    let err = plot::read(long.as_bytes(), None).unwrap_err();
    assert_eq!(err, TraceError::LineTooLong { line: 2, limit: plot::read::MAX_LINE });
    assert!(err.to_string().contains("1 MiB"), "{err}");
    // The bounded reader reads what `parse` reads.
    let (a, b) = (plot::read(text.as_bytes(), None).unwrap(), plot::parse(&text).unwrap());
    assert_eq!((a.rows.len(), a.end.iterations), (b.rows.len(), b.end.iterations));
}

/// Runs `taskseq` in `dir`.
fn taskseq_in(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_taskseq")).args(args).current_dir(dir).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).to_string())
}

/// Every path under `dir`, relative to it, sorted.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p.clone());
            }
            out.push(p.strip_prefix(dir).unwrap().to_path_buf());
        }
    }
    out.sort();
    out
}

#[test]
fn only_jsonl_traces_and_task_scripts_plot() {
    let tmp = tempfile::tempdir().unwrap();
    let script = std::fs::canonicalize("scripts/generic_limits.task").unwrap();
    let (code, err) = taskseq_in(tmp.path(), &["run", &script.to_string_lossy(), "--trace", "t.csv"]);
    assert_eq!(code, 0, "{err}");
    std::fs::write(tmp.path().join("notes.txt"), "robot generic {}\n").unwrap();
    std::fs::copy(&script, tmp.path().join("script")).unwrap();
    for input in ["t.csv", "notes.txt", "script", "t.CSV"] {
        let (code, err) = taskseq_in(tmp.path(), &["plot", input]);
        assert_eq!(code, 2, "{input}: {err}");
        assert!(err.contains(&format!("cannot plot `{input}`")), "{input}: {err}");
        assert!(err.contains(".jsonl") && err.contains("--trace") && err.contains(".task"), "{input}: {err}");
    }
    assert!(!tmp.path().join("plots").exists(), "nothing drawn");
}

#[test]
fn a_variant_that_looks_like_a_path_never_leaves_plots() {
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path().join("a/b/work");
    std::fs::create_dir_all(&work).unwrap();
    let text = trace_text("scripts/generic_limits.task");
    let (header, rest) = text.split_once('\n').unwrap();
    let mut h: serde_json::Value = serde_json::from_str(header).unwrap();
    h["variant"] = serde_json::json!("x/../../../ESCAPED");
    std::fs::write(work.join("t.jsonl"), format!("{h}\n{rest}")).unwrap();
    let (code, err) = taskseq_in(&work, &["plot", "t.jsonl"]);
    assert_eq!(code, 0, "{err}");
    let outside: Vec<PathBuf> = tree(tmp.path()).into_iter().filter(|p| !p.starts_with("a/b/work/plots")).collect();
    let want: Vec<PathBuf> = ["a", "a/b", "a/b/work", "a/b/work/t.jsonl"].map(PathBuf::from).into();
    assert_eq!(outside, want, "nothing written outside plots/");
    let folders: Vec<PathBuf> = std::fs::read_dir(work.join("plots")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(folders, [work.join("plots/generic_limits-x_.._.._.._ESCAPED")], "one folder, a plain name");
    assert!(folders[0].join("index.html").is_file());
}
