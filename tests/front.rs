//! The language front end as a user meets it: clean scripts, exact spans, fmt, the CLI.

mod common;

use common::{strip_spans, taskseq};
use taskseq::diag::Code;
use taskseq::session::Session;

/// Every shipped `.task` file: `scripts/` (and its folders) and `stdlib/`.
fn script_files() -> Vec<String> {
    fn walk(dir: &std::path::Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "task") {
                out.push(p.to_string_lossy().to_string());
            }
        }
    }
    let mut out = vec![];
    for dir in ["scripts", "stdlib"] {
        walk(std::path::Path::new(dir), &mut out);
    }
    out.sort();
    out
}

#[test]
fn every_script_and_the_stdlib_check_clean() {
    let files = script_files();
    assert!(files.len() >= 5, "expected the experiments and the stdlib, found {files:?}");
    for f in files {
        let mut s = Session::new();
        // A scene family or an ablation imports its experiment from the folder above
        // (README, "Scene families", "The paper's choices side by side").
        if f.starts_with("scripts/families/") || f.starts_with("scripts/ablation/") {
            s.allow_import("scripts");
        }
        s.load_path(&f).unwrap();
        // A library of tasks for any robot (`std.features`) is checked as the gantry imports it.
        let text = std::fs::read_to_string(&f).unwrap();
        if f.starts_with("stdlib/") && !text.lines().any(|l| l.starts_with("robot ") || l.starts_with("import ")) {
            let name = std::path::Path::new(&f).file_stem().unwrap().to_string_lossy().to_string();
            s = Session::new();
            s.load_text(&format!("{f}.as_imported.task"), &format!("import std.gantry\nimport std.{name}\n"));
        }
        let d = s.check_all();
        let shown = taskseq::diag::render_all(&s.map, &d, Default::default());
        assert!(d.0.is_empty(), "{f} does not check clean:\n{shown}");
    }
}

#[test]
fn five_mistakes_give_five_diagnostics_at_the_right_spans() {
    let mut s = Session::new();
    s.load_path("tests/golden/check/five_mistakes.task").unwrap();
    let d = s.check_all();
    let got: Vec<(Code, &str)> = d.0.iter().map(|x| (x.code, s.map.snippet(x.span))).collect();
    assert_eq!(
        got,
        vec![
            (Code::NotPositive, "-0.3"),
            (Code::OutOfRange, "0.7"),
            (Code::UnknownTask, "eZZ"),
            (Code::ProtectNotInStack, "eP"),
            (Code::WrongUnit, "40 m"),
        ]
    );
}

#[test]
fn did_you_mean_names_the_declared_task() {
    let mut s = Session::new();
    s.load_text("t.task", "import std.moments\nstack [eG, eAlpa, eR, eZ]\n");
    let d = s.check_all();
    let e = d.0.iter().find(|x| x.code == Code::UnknownTask).expect("unknown task reported");
    assert_eq!(e.help.as_deref(), Some("did you mean `eAlpha`?"));
}

fn format_text(text: &str) -> Result<String, String> {
    let mut s = Session::new();
    s.load_text("f.task", text);
    s.format().map_err(|d| d.message)
}

#[test]
fn fmt_is_a_fixed_point_that_keeps_meaning_and_comments() {
    let mut files = script_files();
    for e in std::fs::read_dir("tests/golden/check").unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "task") {
            files.push(p.to_string_lossy().to_string());
        }
    }
    let mut formatted = 0;
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let Ok(once) = format_text(&text) else {
            continue;
        };
        let twice = format_text(&once).unwrap_or_else(|e| panic!("{f}: formatted text does not parse: {e}\n{once}"));
        assert_eq!(once, twice, "{f}: fmt is not a fixed point");
        let a = taskseq::syntax::parse_file(Default::default(), &text).unwrap();
        let b = taskseq::syntax::parse_file(Default::default(), &once).unwrap();
        assert_eq!(strip_spans(&format!("{a:?}")), strip_spans(&format!("{b:?}")), "{f}: fmt changed the meaning");
        for line in text.split(['\n', '\r']) {
            if let Some(i) = line.find("//") {
                let c = line[i..].trim_end();
                assert!(once.contains(c), "{f}: fmt lost the comment {c:?}");
            }
        }
        formatted += 1;
    }
    assert!(formatted >= 40, "only {formatted} files formatted");
}

/// The shipped scripts and the standard library are in `taskseq fmt`'s canonical form, so
/// the formatter and the examples agree (`fmt --write` would change nothing).
#[test]
fn every_shipped_script_is_a_fixed_point_of_fmt() {
    let files = script_files();
    assert!(files.iter().any(|f| f.starts_with("stdlib")) && files.len() >= 13, "found only {files:?}");
    let mut off = vec![];
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let once = format_text(&text).unwrap_or_else(|e| panic!("{f} does not parse: {e}"));
        if once != text {
            let line = text.lines().zip(once.lines()).position(|(a, b)| a != b).unwrap_or(0) + 1;
            off.push(format!("{f}:{line}"));
        }
    }
    assert!(off.is_empty(), "not in fmt's canonical form (`taskseq fmt --write` them): {off:?}");
}

/// Trailing comments of consecutive lines start in one column, two spaces past the longest
/// code; a blank line between items or comments is kept (one); a block written over
/// several lines stays so.
#[test]
fn fmt_aligns_trailing_comments_keeps_blank_lines_and_multi_line_blocks() {
    let messy = "// head\n\n\n// about a\nlet a = 1 // one\nlet long_name = 2      // two\n// between\nlet c = 3    // alone\n\nscene {\n  start: joints(0, 0)\n}\nrun {dt: 40 ms}\n";
    let out = format_text(messy).unwrap();
    assert_eq!(
        out,
        "// head\n\n// about a\nlet a = 1          // one\nlet long_name = 2  // two\n// between\nlet c = 3  // alone\n\nscene {\n  start: joints(0, 0)\n}\nrun { dt: 40 ms }\n"
    );
    assert_eq!(format_text(&out).unwrap(), out, "not a fixed point");
}

#[test]
fn fmt_lays_out_blocks_canonically() {
    let messy = "import std.moments\nrun{dt:40 ms,max_steps:10}\nstack[eG,eZ,eAlpha,eR]\nscenario{at 1 s:set eZ.gain=0.8 // faster\n}\n";
    let out = format_text(messy).unwrap();
    assert_eq!(
        out,
        "import std.moments\nrun { dt: 40 ms, max_steps: 10 }\nstack [eG, eZ, eAlpha, eR]\nscenario {\n  at 1 s: set eZ.gain = 0.8  // faster\n}\n"
    );
}

#[test]
fn check_exit_codes() {
    assert_eq!(taskseq(&["check", "scripts/experiment_a.task"]).0, 0);
    let (code, _, err) = taskseq(&["check", "--color", "never", "tests/golden/check/five_mistakes.task"]);
    assert_eq!(code, 1);
    assert!(err.contains("error[E0102]: unknown task `eZZ`"), "{err}");
    assert!(err.contains("5 errors"), "{err}");
    assert_eq!(taskseq(&["check", "no/such/file.task"]).0, 2);
    assert_eq!(taskseq(&["check"]).0, 2);
    // Warnings alone do not fail a check.
    assert_eq!(taskseq(&["check", "tests/golden/check/W0003_task_unused.task"]).0, 0);
}

#[test]
fn check_json_lists_code_position_and_help() {
    let (code, out, _) = taskseq(&["check", "--format", "json", "tests/golden/check/E0102_unknown_task.task"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let d = &v[0];
    assert_eq!(d["code"], "E0102");
    assert_eq!(d["severity"], "error");
    assert_eq!(d["file"], "tests/golden/check/E0102_unknown_task.task");
    assert_eq!(d["line"], 4);
    assert_eq!(d["column"], 20);
    assert_eq!(d["span"]["end"].as_u64().unwrap() - d["span"]["start"].as_u64().unwrap(), 3);
    assert_eq!(d["help"], "did you mean `eZ`?");
}

#[test]
fn fmt_write_rewrites_in_place() {
    let dir = std::env::temp_dir().join(format!("taskseq-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("a.task");
    std::fs::write(&f, "import std.moments\nstack[eG,eZ,eAlpha,eR] // order\n").unwrap();
    let p = f.to_string_lossy().to_string();
    assert_eq!(taskseq(&["fmt", "--write", &p]).0, 0);
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "import std.moments\nstack [eG, eZ, eAlpha, eR]  // order\n");
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "temporary file left behind");
    std::fs::write(&f, "stack [").unwrap();
    assert_eq!(taskseq(&["fmt", "--write", &p]).0, 1);
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "stack [", "a file that does not parse is left alone");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The README's language examples are real scripts: each `task` block checks clean and
/// its run meets its expects; and the README lists every diagnostic code.
#[test]
fn readme_examples_run_and_every_code_is_documented() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let mut blocks = 0;
    let mut rest = readme.as_str();
    while let Some(i) = rest.find("```task\n") {
        let body = &rest[i + 8..];
        let end = body.find("```").expect("closed block");
        let script = &body[..end];
        let mut s = Session::new();
        s.load_text("README.md", script);
        let d = s.check_all();
        assert!(d.0.is_empty(), "README example does not check clean:\n{script}\n{:?}", d.0);
        let run = s.run(None, &[], &Default::default()).expect("runs");
        assert!(run.passed(), "README example fails its expects: {:?}", run.expects);
        blocks += 1;
        rest = &body[end..];
    }
    assert!(blocks >= 1);
    for c in Code::ALL {
        assert!(readme.contains(&format!("| {} |", c.as_str())), "README does not document {}", c.as_str());
    }
}

/// A diagnostic far out on a very long line (miette cannot pad that far) is shown without
/// its snippet, never a panic.
#[test]
fn a_diagnostic_on_a_very_long_line_renders() {
    let mut s = Session::new();
    s.load_text("long.task", &format!("import std.moments\nstack [{}eZZ]\n", " ".repeat(70_000)));
    let d = s.check_all();
    let shown = taskseq::diag::render_all(&s.map, &d, Default::default());
    assert!(shown.contains("error[E0102]: unknown task `eZZ`"), "{shown}");
    assert!(shown.contains("--> long.task:2:"), "{shown}");
}

#[test]
fn check_reports_every_readable_file_and_one_line_per_unreadable_one() {
    let ok = "tests/golden/check/E0102_unknown_task.task";
    let other = "tests/golden/check/E0106_unknown_block.task";
    let (code, _, err) = taskseq(&["check", "--color", "never", ok, "no/such/file.task", other]);
    assert_eq!(code, 2, "an unreadable file is exit code 2");
    assert!(err.contains("error[E0102]") && err.contains("error[E0106]"), "{err}");
    let unreadable: Vec<&str> = err.lines().filter(|l| l.contains("no/such/file.task")).collect();
    assert_eq!(unreadable.len(), 1, "{err}");
    assert!(unreadable[0].starts_with("error: cannot read"), "{err}");

    let (code, out, _) = taskseq(&["check", "--format", "json", ok, "no/such/file.task", other]);
    assert_eq!(code, 2);
    let v: serde_json::Value = serde_json::from_str(&out).expect("a valid JSON array");
    let codes: Vec<&str> = v.as_array().unwrap().iter().map(|d| d["code"].as_str().unwrap()).collect();
    assert_eq!(codes, ["E0102", "E0106"]);
    let (_, out, _) = taskseq(&["check", "--format", "json", "no/such/file.task"]);
    assert_eq!(serde_json::from_str::<serde_json::Value>(&out).unwrap(), serde_json::json!([]));
}

#[test]
fn lf_crlf_and_cr_files_give_the_same_line_and_column_in_text_and_json() {
    for case in ["E0102_unknown_task", "E0102_crlf_line_endings", "E0102_cr_line_endings"] {
        let path = format!("tests/golden/check/{case}.task");
        let (_, out, _) = taskseq(&["check", "--format", "json", &path]);
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let (line, column) = (v[0]["line"].as_u64().unwrap(), v[0]["column"].as_u64().unwrap());
        let (_, _, err) = taskseq(&["check", "--color", "never", &path]);
        assert!(err.contains(&format!("{path}:{line}:{column}]")), "{case}: JSON says {line}:{column}\n{err}");
        let shown = err.lines().find(|l| l.starts_with(&format!("{line:>2} │"))).unwrap_or_default();
        assert!(shown.contains("stack ["), "{case}: line {line} is not the stack line:\n{err}");
    }
}

#[test]
fn steps_zero_is_refused_and_the_header_shows_the_budget_in_force() {
    let script = "scripts/generic_redundant.task";
    let (code, _, err) = taskseq(&["run", "--steps", "0", script]);
    assert_eq!(code, 2, "{err}");
    let (_, out, _) = taskseq(&["run", "--steps", "7", script]);
    assert!(out.lines().next().unwrap_or_default().contains("budget 7 iterations"), "{out}");
}

#[test]
fn a_long_identifier_checks_quickly_and_gets_no_far_fetched_suggestion() {
    // 200,000 characters declared, and a reference that differs in one: the did-you-mean
    // search is bounded, so this finishes (a quadratic search took minutes).
    let long = "t".repeat(200_000);
    let text = format!("robot generic {{ dof: 1 }}\ntask {long} = joint(j: 1, target: 0)\nstack [{long}x]\n");
    let mut s = Session::new();
    s.load_text("long.task", &text);
    let d = s.check_all();
    let e = d.0.iter().find(|x| x.code == Code::UnknownTask).expect("unknown task reported");
    assert_eq!(e.help.as_deref(), Some(format!("did you mean `{long}`?").as_str()));
}
