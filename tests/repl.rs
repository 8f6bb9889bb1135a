//! The REPL as a user meets it: `:save` round-trips through `taskseq run`, completion and
//! hints, the history file's place, and 10,000 seeded random lines without a crash.

mod common;

use taskseq::diag::RenderOptions;
use taskseq::repl::complete::{Words, complete, complete_input, hint, open_brackets};
use taskseq::repl::{Repl, terminal};

fn lines_with<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    text.lines().filter(|l| l.starts_with(prefix)).collect()
}

/// Edits experiment A mid-run, runs it to the end, saves it; `taskseq run` of the saved
/// script ends with the same outcome, the same final stack and the same expects.
#[test]
fn save_then_run_gives_the_same_stack_and_outcome() {
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("edited.task");
    let input = format!(
        ":step 20\n:swap eZ eR\n:set eZ.gain 0.5\n:step 30\n:set occ.threshold 0.45\n:down eAlpha\n:run\n:save {}\n",
        saved.display()
    );
    let args = vec!["repl".to_string(), "scripts/experiment_a.task".to_string()];
    let (code, repl_out, _) = common::taskseq_stdin(&args, &input);
    assert_eq!(code, 0, "the session failed:\n{repl_out}");
    let (_, run_out, err) = common::taskseq(&["run", &saved.to_string_lossy(), "--allow-import", &scripts_dir()]);
    assert!(err.is_empty() || !err.contains("error"), "the saved script does not check:\n{err}");
    for prefix in ["outcome:", "final stack:", "pass ", "FAIL "] {
        assert_eq!(lines_with(&repl_out, prefix), lines_with(&run_out, prefix), "`{prefix}` lines differ");
    }
    assert!(!lines_with(&run_out, "outcome:").is_empty(), "no outcome in:\n{run_out}");
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(text.contains("at 0.8 s: swap eZ eR"), "the swap is not in the saved scenario:\n{text}");
    assert!(text.contains("at 0.8 s: set eZ.gain = 0.5"), "the gain is not in the saved scenario:\n{text}");
}

/// Declarations typed at the prompt and a settings change are saved too.
#[test]
fn typed_declarations_and_settings_are_saved() {
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("typed.task");
    let mut r = Repl::new(RenderOptions::default());
    for line in [
        ":load scripts/generic_stack_change.task",
        "task j2 = joint(j: 2, target: 0.1) gain 1 tol 1e-4",
        ":step 10",
        ":push j2",
        ":set transition.mu 20",
        ":run",
    ] {
        let reply = r.exec(line);
        assert!(reply.ok, "{line}: {}", reply.text);
    }
    let end = r.exec(":run");
    assert!(!end.ok, "a second :run after the end must be refused");
    let reply = r.exec(&format!(":save {}", saved.display()));
    assert!(reply.ok, "{}", reply.text);
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(text.contains("task j2 = joint(j: 2, target: 0.1)"), "{text}");
    assert!(text.contains("transition { mu: 20 }"), "{text}");
    let (_, out, _) = common::taskseq(&["run", &saved.to_string_lossy(), "--allow-import", &scripts_dir()]);
    let stack = r.runner().unwrap().stack().names().join(", ");
    assert!(out.contains(&format!("final stack: [{stack}]")), "run of the saved script:\n{out}");
}

#[test]
fn an_error_leaves_the_session_unchanged() {
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(":load scripts/experiment_a.task").ok);
    assert!(r.exec(":step 7").ok);
    let before = r.exec(":stack").text;
    for bad in [":push eZ", ":swap eZ nope", "task eG = area()", ":set run.dt -1", ":set eZ.gain 0", ":load nope"] {
        let reply = r.exec(bad);
        assert!(!reply.ok, "{bad} should fail");
        assert_eq!(r.exec(":stack").text, before, "{bad} changed the session");
    }
    // …and `:undo` goes back over what succeeded.
    assert!(r.exec(":swap eZ eR").ok);
    assert_ne!(r.exec(":stack").text, before);
    assert!(r.exec(":undo").ok);
    assert_eq!(r.exec(":stack").text, before);
}

#[test]
fn completion_offers_commands_names_and_builtins() {
    let w = Words { tasks: vec!["eG".into(), "eZ".into()], constraints: vec!["occ".into()], objects: vec![] };
    assert_eq!(complete(":pu", 3, &w), (0, vec![":push".to_string()]));
    assert_eq!(complete(":push e", 7, &w), (6, vec!["eG".to_string(), "eZ".to_string()]));
    assert_eq!(complete(":show o", 7, &w).1, vec!["occ".to_string()]);
    assert_eq!(complete(":set eZ.g", 9, &w).1, vec!["eZ.gain".to_string()]);
    assert!(complete(":until pu", 9, &w).1.contains(&"pushback".to_string()));
    assert_eq!(complete("task eP = cent", 14, &w).1, vec!["centroid".to_string()]);
    assert!(complete("trans", 5, &w).1.contains(&"transition".to_string()));
    assert!(complete("const", 5, &w).1.contains(&"constraint".to_string()));
}

#[test]
fn hints_show_the_rest_of_a_command_and_its_arguments() {
    assert_eq!(hint(":sw", 3).as_deref(), Some("ap A B"));
    assert_eq!(hint(":swap ", 6).as_deref(), Some("A B"));
    assert_eq!(hint(":s", 2), None, "several commands start with s");
    assert_eq!(hint("task", 4), None);
}

#[test]
fn an_input_goes_on_while_a_bracket_is_open() {
    assert!(!complete_input("robot generic {"));
    assert!(!complete_input("task a = linear(A: [[1, 1],"));
    assert!(complete_input("task a = linear(A: [[1, 1]], b: [0])"));
    assert!(complete_input(":stack"));
    assert_eq!(open_brackets("let s = \"{\" // ( ["), 0);
    assert_eq!(open_brackets("/* { */ ["), 1);
}

#[test]
fn the_history_file_follows_the_environment() {
    // The variable is read, never written, by this test; other tests do not set it.
    let p = terminal::history_path();
    match std::env::var_os(terminal::HISTORY_VAR) {
        Some(v) => assert_eq!(p, Some(v.into())),
        None => assert!(p.is_none_or(|p| p.ends_with("taskseq/history"))),
    }
}

#[test]
fn piped_input_prints_plain_text_and_reports_failure() {
    let mut r = Repl::new(RenderOptions::default());
    let mut out = vec![];
    let input = ":load scripts/generic_stack_change.task\nrobot generic {\n  start: [0.1, 0, 0, 0]\n}\n:stak\n";
    let ok = terminal::piped(&mut r, input.as_bytes(), &mut out, false).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(!ok, "an unknown command must make the piped session fail");
    assert!(text.contains("declared robot settings"), "the three-line block was not one input:\n{text}");
    assert!(text.contains("did you mean `:stack`?"), "{text}");
    assert!(!text.contains('\x1b'), "colour in piped output:\n{text}");
}

/// A small seeded generator (xorshift64*), so that a failure can be replayed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<'a>(&mut self, v: &[&'a str]) -> &'a str {
        v[self.below(v.len())]
    }
}

fn random_line(rng: &mut Rng, dir: &str) -> String {
    const CMDS: &[&str] = &[
        "stack", "push", "remove", "swap", "up", "down", "protect", "set", "step", "run", "until", "reset", "events",
        "show", "trace", "save", "load", "undo", "help", "stak", "", "::", "quit!",
    ];
    const NAMES: &[&str] = &["a", "j1", "j4", "j2", "limits", "nope", "", "a.gain", "j1.tol", "x.y.z", "é", "\"", "{"];
    const VALUES: &[&str] = &[
        "0.5",
        "2",
        "-1",
        "0",
        "abc",
        "1e308",
        "NaN",
        "inf",
        "1e-300",
        "3 cm",
        "off",
        "[1, 2]",
        "99999999999999999999",
    ];
    const DECLS: &[&str] = &[
        "task j2 = joint(j: 2, target: 0.1) gain 1",
        "task j3 = joint(j: 3, target: 9) gain 1e9",
        "task t = linear(A: [[1, 0, 0, 0]], b: [0.3])",
        "constraint c = joint_limits(rho: 0.2) weight 1 threshold 0.5",
        "let k = 1 / 0",
        "stack [a]",
        "transition { mu: 30 }",
        "remove off",
        "run { max_steps: 50 }",
        "expect converged",
        "task = (",
        "import \"/dev/zero\"",
        "import std.nothing",
        "variant v { expect failed }",
        "scenario { at 0.1 s: push j2 }",
    ];
    match rng.below(10) {
        // valid-looking commands with known or unknown names
        0..=4 => {
            let cmd = rng.pick(CMDS);
            let mut line = format!(":{cmd}");
            for _ in 0..rng.below(3) {
                let arg = match cmd {
                    "step" | "run" => rng.pick(&["1", "3", "0", "-2", "x", "10"]).to_string(),
                    "until" => rng.pick(&["remove", "push", "done", "swap", "nope"]).to_string(),
                    "set" => format!("{} {}", rng.pick(NAMES), rng.pick(VALUES)),
                    "save" | "trace" => format!("{dir}/{}", rng.pick(&["s.task", "t.csv", "t.jsonl", "no/such"])),
                    "load" => {
                        rng.pick(&["scripts/generic_stack_change.task", "/dev/zero", "/", "nope.task", ""]).to_string()
                    }
                    _ => rng.pick(NAMES).to_string(),
                };
                line.push(' ');
                line.push_str(&arg);
            }
            line
        }
        5..=6 => rng.pick(DECLS).to_string(),
        // broken: random characters
        7..=8 => {
            let alphabet: Vec<char> = ":{}[]() ,.=\"/*\\\t\u{7}\u{0}eé∑🙂abc123-+".chars().collect();
            (0..rng.below(40)).map(|_| alphabet[rng.below(alphabet.len())]).collect()
        }
        // hostile: very long or very deep
        _ => match rng.below(4) {
            0 => "[".repeat(5000),
            1 => format!("task {} = point(1)", "x".repeat(100_000)),
            2 => format!(":push {}", "a".repeat(50_000)),
            _ => format!("let z = {}1{}", "(".repeat(300), ")".repeat(300)),
        },
    }
}

#[test]
fn ten_thousand_random_lines_never_crash_and_every_error_is_explained() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_string_lossy().to_string();
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(":load scripts/generic_stack_change.task").ok);
    let (mut failed, mut succeeded) = (0, 0);
    for i in 0..10_000 {
        let line = random_line(&mut rng, &d);
        if i % 200 == 0 {
            // keep the journal short, so that replays stay cheap
            r.exec(":reset");
        }
        let reply = r.exec(&line);
        if reply.ok {
            succeeded += 1;
        } else {
            failed += 1;
            assert!(reply.text.starts_with("error["), "line {i} `{line:.80}`: unexplained failure:\n{}", reply.text);
            assert!(
                reply.text.contains("help: ") || reply.text.contains("error[E"),
                "line {i} `{line:.80}`: an error without help:\n{}",
                reply.text
            );
        }
        if reply.quit {
            r = Repl::new(RenderOptions::default());
            r.exec(":load scripts/generic_stack_change.task");
        }
    }
    assert!(failed > 1000 && succeeded > 1000, "{succeeded} succeeded, {failed} failed: the mix is off");
}

/// The saved script lives in a temporary folder and imports the repository's script: a
/// library folder the import sandbox must be told about.
fn scripts_dir() -> String {
    std::fs::canonicalize("scripts").expect("scripts/").to_string_lossy().to_string()
}
