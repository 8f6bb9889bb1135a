//! Parse, check, fmt and run never panic: seeded mutations of every script, random token
//! soup, and pathological sizes. Every reported span lies inside its input; every output of
//! a run (report, JSON, traces) holds only finite numbers.

mod common;

use common::rng::Rng;
use taskseq::session::Session;

const TOKENS: &[&str] = &[
    "task",
    "constraint",
    "object",
    "stack",
    "protect",
    "scenario",
    "expect",
    "variant",
    "import",
    "let",
    "at",
    "off",
    "run",
    "robot",
    "scene",
    "lookahead",
    "remove",
    "push",
    "swap",
    "set",
    "move",
    "to",
    "over",
    "event",
    "never",
    "violated",
    "final_stack",
    "not",
    "no",
    "gain",
    "tol",
    "weight",
    "threshold",
    "std.gantry",
    "std.moments",
    "std.nope",
    "\"x.task\"",
    "eG",
    "eZ",
    "eR",
    "eAlpha",
    "centroid()",
    "joint_limits(rho: 0.1)",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "=",
    ".",
    "+",
    "-",
    "*",
    "/",
    "<",
    ">=",
    "~=",
    "0",
    "1e308",
    "1e999",
    "-0",
    "0.5",
    "40 ms",
    "3 cm",
    "10 deg",
    "2 px",
    "\n",
    " ",
    "//",
    "/*",
    "*/",
    "\"",
    "é",
    "∞",
    "\u{0}",
    "\t",
    "dt:",
    "max_steps:",
    "1 / 0",
];

/// Parse + check; when the input checks clean, also a short run: returns whether it ran.
fn check_spans(text: &str) -> bool {
    let mut s = Session::new();
    s.load_text("fuzz.task", text);
    let diags = s.check_all();
    for d in &diags.0 {
        let f = s.map.get(d.span.file).expect("diagnostic points at a loaded file");
        let (a, b) = (d.span.start as usize, d.span.end as usize);
        assert!(a <= b && b <= f.text.len(), "span {a}..{b} outside {} bytes for input {text:?}", f.text.len());
        assert!(f.text.is_char_boundary(a) && f.text.is_char_boundary(b), "span not on a char boundary: {text:?}");
        for n in &d.notes {
            let nf = s.map.get(n.span.file).expect("note in a loaded file");
            assert!(n.span.end as usize <= nf.text.len());
        }
    }
    // `fmt`: the canonical text is a fixed point.
    if let Ok(once) = s.format() {
        let mut again = Session::new();
        again.load_text("fuzz.task", &once);
        assert_eq!(again.format().ok().as_deref(), Some(once.as_str()), "fmt is not a fixed point for {text:?}");
    }
    if diags.has_errors() {
        return false;
    }
    let opts = taskseq::runtime::RunOptions { trace: true, max_steps: Some(15), ..Default::default() };
    if let Ok(run) = s.run(None, &[], &opts) {
        outputs_are_finite(&s, &run, text);
    }
    true
}

/// `run`: the text report, the JSON summary and both trace formats, as the CLI writes
/// them; none may hold a non-finite number (the JSON ones fail loudly if one would).
fn outputs_are_finite(s: &Session, run: &taskseq::session::Run, input: &str) {
    let report = taskseq::report::text(&s.map, &run.plan, &run.result, &run.expects);
    let bad = report.split(|c: char| c.is_whitespace() || ",()[]=".contains(c)).find(|w| {
        let w = w.trim_start_matches(['-', '+']);
        w.eq_ignore_ascii_case("inf") || w.eq_ignore_ascii_case("nan")
    });
    assert!(bad.is_none(), "the report shows {bad:?} for {input:?}:\n{report}");
    if let Err(e) = taskseq::report::json(&s.map, &run.plan, &run.result, &run.expects) {
        panic!("the JSON summary of {input:?}: {e}");
    }
    let mut csv = vec![];
    let header = taskseq::report::trace::header(&run.plan, "input.task");
    if let Err(e) = taskseq::report::trace::jsonl(&header, &run.result)
        .and_then(|_| taskseq::report::trace::write_csv(&run.result.trace, &mut csv))
    {
        panic!("the trace of {input:?}: {e}");
    }
}

fn corpus() -> Vec<String> {
    let mut out = vec![];
    for dir in ["scripts", "stdlib", "tests/golden/check"] {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "task") {
                out.push(std::fs::read_to_string(p).unwrap());
            }
        }
    }
    out.sort();
    out
}

fn mutate(rng: &mut Rng, src: &str) -> String {
    let mut chars: Vec<char> = src.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let n = chars.len();
        let i = rng.below(n + 1);
        match rng.below(6) {
            0 if n > 0 => {
                let j = (i + 1 + rng.below(20)).min(n);
                chars.drain(i.min(j)..j);
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                chars.splice(i..i, t.chars());
            }
            2 if n > 0 => {
                let j = (i + rng.below(40)).min(n);
                let dup: Vec<char> = chars[i.min(j)..j].to_vec();
                let k = rng.below(n + 1);
                chars.splice(k..k, dup);
            }
            3 if n > 1 => {
                let j = rng.below(n);
                chars.swap(i.min(n - 1), j);
            }
            4 => {
                let c = char::from_u32(rng.below(0x2FFF) as u32).unwrap_or('?');
                chars.insert(i, c);
            }
            _ => {
                if i < n {
                    chars[i] = TOKENS[rng.below(TOKENS.len())].chars().next().unwrap_or(' ');
                }
            }
        }
    }
    chars.into_iter().collect()
}

/// How many inputs [`mutated_scripts_never_panic_and_spans_stay_inside`] tries:
/// `TASKSEQ_FUZZ_INPUTS` (default 10,000, for CI); at scale outside CI:
/// `TASKSEQ_FUZZ_INPUTS=100000 cargo test --release --test no_panic mutated`.
fn fuzz_inputs() -> usize {
    std::env::var("TASKSEQ_FUZZ_INPUTS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000)
}

/// Seeded mutations of the corpus (85 %) and token soup (15 %) through check, fmt and a
/// short run. A panic is caught and the test goes on, so that one run lists every input
/// that panics.
#[test]
fn mutated_scripts_never_panic_and_spans_stay_inside() {
    let corpus = corpus();
    let mut rng = Rng::new(0x0005_EED0_F7A5_C5E9);
    let total = fuzz_inputs();
    let mutated = total * 85 / 100;
    let (mut ran, mut panics) = (0, vec![]);
    for k in 0..total {
        let text = if k < mutated {
            mutate(&mut rng, &corpus[k % corpus.len()])
        } else {
            let n = rng.below(60);
            (0..n).map(|_| TOKENS[rng.below(TOKENS.len())]).collect::<Vec<_>>().join(" ")
        };
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check_spans(&text))) {
            Ok(r) => ran += usize::from(r),
            Err(_) => panics.push(text),
        }
    }
    eprintln!("no-panic inputs: {total}, of which {ran} checked clean and ran; {} panicked", panics.len());
    assert!(
        panics.is_empty(),
        "{} inputs panicked, the first ones: {:#?}",
        panics.len(),
        &panics[..panics.len().min(5)]
    );
    assert!(ran >= total / 50, "only {ran} mutated scripts were runnable");
}

#[test]
fn deep_nesting_and_huge_inputs_are_refused_with_an_error() {
    for text in [
        format!("let x = {}1{}", "(".repeat(100_000), ")".repeat(100_000)),
        format!("let x = {}", "[".repeat(5_000)),
        format!("variant v {{ {} }}", "variant w {".repeat(1_000)),
        format!("let x = {}1", "-".repeat(200_000)),
        format!("let x = 1{}", " + 1".repeat(300_000)),
    ] {
        let mut s = Session::new();
        s.load_text("deep.task", &text);
        let d = s.check_all();
        assert!(d.has_errors(), "no error for a pathological input of {} bytes", text.len());
    }
}

/// How many cases the proptest fuzz target runs: `TASKSEQ_FUZZ_CASES` (default 200, for
/// CI); a long run outside CI: `TASKSEQ_FUZZ_CASES=1000000 cargo test --release --test
/// no_panic fuzz`.
fn fuzz_cases() -> u32 {
    std::env::var("TASKSEQ_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(200)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: fuzz_cases(), ..Default::default() })]

    /// The fuzz target: a seeded run of mutations (1 to 8 rounds) of a corpus script, or
    /// token soup, through check, fmt and a short run with every output.
    #[test]
    fn fuzz(seed in proptest::prelude::any::<u64>(), pick in 0usize..1000, rounds in 1usize..8, soup in proptest::prelude::any::<bool>()) {
        let corpus = corpus();
        let mut rng = Rng::new(seed | 1);
        let text = if soup {
            let n = rng.below(80);
            (0..n).map(|_| TOKENS[rng.below(TOKENS.len())]).collect::<Vec<_>>().join(" ")
        } else {
            let mut t = corpus[pick % corpus.len()].clone();
            for _ in 0..rounds {
                t = mutate(&mut rng, &t);
            }
            t
        };
        check_spans(&text);
    }
}
