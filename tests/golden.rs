//! Golden tests: every `tests/golden/<stage>/NAME.task` beside its expected output.
//!
//! `check/NAME.task` → `NAME.stderr` (the diagnostics of `taskseq check`, no colour, 100
//! columns). `plan/NAME.task` → `NAME.plan` (the strategy, world, start and run settings
//! compile makes). `UPDATE_GOLDEN=1 cargo test --test golden` rewrites the expected files.

mod common;

use common::{check_output, golden_dir, plan_output, run_golden};
use taskseq::diag::Code;

#[test]
fn check_corpus() {
    let outputs = run_golden("check", "stderr", check_output);
    // Every diagnostic code a script can cause has a case that shows it (an internal error
    // is taskseq's fault: the compile tests reach it by hand).
    let all: String = outputs.concat();
    let missing: Vec<&str> = Code::ALL
        .iter()
        .filter(|c| **c != Code::Internal)
        .map(|c| c.as_str())
        .filter(|c| !all.contains(&format!("[{c}]")))
        .collect();
    assert!(missing.is_empty(), "codes without a golden case: {missing:?}");
    assert!(outputs.len() >= 30, "only {} golden check cases", outputs.len());
}

#[test]
fn golden_cases_are_named_for_their_code() {
    // While `check_corpus` rewrites the expected files, there is nothing stable to read.
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        return;
    }
    for entry in std::fs::read_dir(golden_dir("check")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if path.extension().is_some_and(|e| e == "stderr") && name.starts_with(['E', 'W']) {
            let code = &name[..5];
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.contains(&format!("[{code}]")), "{name}.stderr does not show {code}");
        }
    }
}

/// What compile makes of built-in arguments (`plan/NAME.task` → `NAME.plan`): positional
/// and named forms of a call bind the same way, defaults come from the built-in table.
#[test]
fn plan_corpus() {
    let outputs = run_golden("plan", "plan", plan_output);
    assert!(outputs.len() >= 4, "only {} golden plan cases", outputs.len());
}

/// The event log of every script (and every variant), beside `tests/golden/run/NAME.events`.
/// Each run must also meet its own `expect`s.
#[test]
fn run_corpus() {
    let update = std::env::var_os("UPDATE_GOLDEN").is_some();
    let mut files: Vec<std::path::PathBuf> = vec![];
    for dir in ["scripts", "tests/golden/fail", "tests/golden/forms"] {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "task") {
                files.push(p);
            }
        }
    }
    files.sort();
    let mut failures = vec![];
    for f in &files {
        let path = f.to_string_lossy().to_string();
        let (text, failed) = common::run_output(&path);
        failures.extend(failed);
        let stem = f.file_stem().unwrap().to_string_lossy().to_string();
        let expected = golden_dir("run").join(format!("{stem}.events"));
        let got = format!("{}\n{text}", common::HEADER);
        if update {
            std::fs::create_dir_all(golden_dir("run")).unwrap();
            std::fs::write(&expected, &got).unwrap();
        } else {
            match std::fs::read_to_string(&expected) {
                Ok(want) if want == got => {}
                Ok(want) => failures.push(format!("{path}: event log differs\n--- expected\n{want}\n--- got\n{got}")),
                Err(_) => failures.push(format!("{path}: no {}", expected.display())),
            }
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

/// Every runtime failure has a stable code, and a golden run shows it with the script place.
#[test]
fn every_runtime_failure_code_has_a_golden_run() {
    let mut all = String::new();
    for e in std::fs::read_dir(golden_dir("run")).unwrap() {
        all.push_str(&std::fs::read_to_string(e.unwrap().path()).unwrap());
    }
    for f in <taskseq::runtime::Failure as taskseq::vocab::IntoEnumIterator>::iter() {
        let shown = format!("outcome: failed[{}] ({}): ", f.code(), f.name());
        let at = all.find(&shown).unwrap_or_else(|| panic!("no golden run fails with {}", f.code()));
        let line = all[at..].lines().nth(1).unwrap_or("");
        assert!(line.trim_start().starts_with("--> "), "{} points at no script line: {line}", f.code());
    }
}

/// The REPL transcripts: `tests/golden/repl/NAME.in` piped into `taskseq repl --echo
/// [FILE]` (FILE from a `//! file:` line), beside `NAME.out`.
#[test]
fn repl_transcripts() {
    let update = std::env::var_os("UPDATE_GOLDEN").is_some();
    let mut cases: Vec<std::path::PathBuf> = std::fs::read_dir(golden_dir("repl"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "in"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 2, "expected at least two transcripts, found {cases:?}");
    let mut failures = vec![];
    for case in &cases {
        let input = std::fs::read_to_string(case).unwrap();
        let mut args = vec!["repl".to_string(), "--echo".to_string()];
        args.extend(common::directive(&input, "file"));
        let got = format!("{}\n{}", common::REPL_HEADER, common::taskseq_stdin(&args, &input).1);
        let expected = case.with_extension("out");
        if update {
            std::fs::write(&expected, &got).unwrap();
            continue;
        }
        match std::fs::read_to_string(&expected) {
            Ok(want) if want == got => {}
            Ok(want) => failures.push(format!("{}: differs\n--- expected\n{want}\n--- got\n{got}", case.display())),
            Err(_) => failures.push(format!("{}: no {}", case.display(), expected.display())),
        }
    }
    assert!(failures.is_empty(), "{} transcript mismatches:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn the_experiment_a_transcript_edits_the_stack_and_converges() {
    let out = std::fs::read_to_string(golden_dir("repl").join("experiment_a_edit.out")).unwrap();
    assert!(out.contains("user: swapped with eR"), "no user swap in the transcript");
    assert!(out.contains("user: gain = 0.5"), "no user gain change in the transcript");
    assert!(out.contains("outcome: converged"), "the edited run does not converge");
    assert!(out.contains("7 passed, 0 failed"), "an expect of experiment A fails after the edits");
}

#[test]
fn the_errors_transcript_shows_every_kind_of_error() {
    let out = std::fs::read_to_string(golden_dir("repl").join("errors.out")).unwrap();
    for k in taskseq::repl::Kind::ALL {
        assert!(out.contains(&format!("error[{}]", k.name())), "errors.out shows no `{}` error", k.name());
    }
    // Every REPL error says what to do (a help line, or the checker's diagnostics).
    let mut lines = out.lines().peekable();
    while let Some(l) = lines.next() {
        if l.starts_with("error[") && !l.starts_with("error[E") {
            let next = lines.peek().copied().unwrap_or("");
            assert!(next.starts_with("  help: ") || next.starts_with("error[E"), "unexplained: {l} / {next}");
        }
    }
}
