//! Golden tests: every `tests/golden/<stage>/NAME.task` beside its expected output.
//!
//! `check/NAME.task` → `NAME.stderr` (the diagnostics of `taskseq check`, no colour, 100
//! columns). `UPDATE_GOLDEN=1 cargo test --test golden` rewrites the expected files.

mod common;

use common::{check_output, golden_dir, run_golden};
use taskseq::diag::Code;

#[test]
fn check_corpus() {
    let outputs = run_golden("check", "stderr", check_output);
    // Every diagnostic code has a case that shows it.
    let all: String = outputs.concat();
    let missing: Vec<&str> = Code::ALL
        .iter()
        .map(|c| c.as_str())
        .filter(|c| !all.contains(&format!("[{c}]")))
        .collect();
    assert!(
        missing.is_empty(),
        "codes without a golden case: {missing:?}"
    );
    assert!(
        outputs.len() >= 30,
        "only {} golden check cases",
        outputs.len()
    );
}

#[test]
fn golden_cases_are_named_for_their_code() {
    for entry in std::fs::read_dir(golden_dir("check")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if path.extension().is_some_and(|e| e == "stderr") && name.starts_with(['E', 'W']) {
            let code = &name[..5];
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(
                text.contains(&format!("[{code}]")),
                "{name}.stderr does not show {code}"
            );
        }
    }
}
