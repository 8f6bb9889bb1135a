//! The REPL as a user meets it: `:save` round-trips through `taskseq run`, completion and
//! hints, the history file's place, and 10,000 seeded random lines without a crash.

mod common;

use std::path::Path;
use taskseq::diag::RenderOptions;
use taskseq::repl::complete::{Words, complete, complete_input, hint, open_brackets};
use taskseq::repl::{Repl, terminal};

fn lines_with<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    text.lines().filter(|l| l.starts_with(prefix)).collect()
}

/// Edits experiment A mid-run (a setting typed at the prompt, edits at it 20 and 70), runs
/// it to the end and saves it into another folder; `taskseq run` of the saved script, from
/// yet another folder and with no `--allow-import`, ends with the same outcome, the same
/// final stack and the same expects. (Was: the saved file imported the script by a
/// `../../..` path that `run` refuses, E0404.)
#[test]
fn save_into_another_folder_replays_with_run_from_anywhere() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let saved = elsewhere.join("edited.task");
    let input = format!(
        // The transition's μ is typed before the first step: a setting holds from the start of
        // the saved script, so typed later the replay may differ before it (the file says so).
        ":set transition.mu 5\n:step 20\n:swap eZ eR\n:set eZ.gain 0.5\n:step 50\n:set occ.threshold 0.45\n:down eAlpha\n:run\n:save {}\n",
        saved.display()
    );
    let args = vec!["repl".to_string(), "scripts/experiment_a.task".to_string()];
    let (code, repl_out, _) = common::taskseq_stdin(&args, &input);
    assert_eq!(code, 0, "the session failed:\n{repl_out}");
    let anywhere = tempfile::tempdir().unwrap();
    let (run_code, run_out, err) = bin_in(anywhere.path(), &["run", &saved.to_string_lossy()], "").unwrap();
    assert_eq!(run_code, 0, "the saved script does not replay:\n{err}\n{run_out}");
    for prefix in ["outcome:", "final stack:", "pass ", "FAIL "] {
        assert_eq!(lines_with(&repl_out, prefix), lines_with(&run_out, prefix), "`{prefix}` lines differ");
    }
    assert!(!lines_with(&run_out, "outcome:").is_empty(), "no outcome in:\n{run_out}");
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(text.starts_with(taskseq::output::SAVED_MARK), "{text}");
    assert!(text.contains("at 0.8 s: swap eZ eR"), "the swap is not in the saved scenario:\n{text}");
    assert!(text.contains("at 0.8 s: set eZ.gain = 0.5"), "the gain is not in the saved scenario:\n{text}");
    // 70 × 40 ms is 2.8000000000000003 in floating point: written as a person writes it.
    assert!(text.contains("at 2.8 s: set occ.threshold = 0.45"), "the time is not as written:\n{text}");
    assert!(text.contains("mu: 5"), "the typed setting is not folded in:\n{text}");
    assert!(!text.contains("import \""), "the saved script imports a file:\n{text}");
}

/// Declarations typed at the prompt and a settings change are saved too, and `run` of the
/// saved file, from another folder, ends on the same stack.
/// `:stack` says which rung of the ladder the run is on once it has climbed (C without its
/// look-ahead stalls; at 30 % of its budget the HQP under layers 2–4 takes over), and
/// nothing before.
#[test]
fn the_stack_shows_the_rung_of_the_ladder_after_a_climb() {
    let args = vec!["repl".to_string(), "scripts/experiment_c.task".to_string()];
    let (code, out, err) = common::taskseq_stdin(&args, "lookahead off\n:step 1000\n:stack\n:step 250\n:stack\n");
    assert_eq!(code, 0, "{out}{err}");
    let ladder = lines_with(&out, "  ladder:");
    assert_eq!(ladder.len(), 1, "one `:stack` after the climb shows the ladder:\n{out}");
    assert!(ladder[0].contains("the hierarchy of QPs under layers 2–4 since it 1211"), "{}", ladder[0]);
    let climb = out.lines().position(|l| l.contains("fallback")).expect("the climb is in the timeline");
    let shown = out.lines().position(|l| l.starts_with("  ladder:")).unwrap();
    assert!(shown > climb, "the ladder line comes after the climb");
}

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
        ":set transition.mu 30",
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
    assert!(text.contains("transition {\n  mu: 30\n}"), "the two settings are not folded into one:\n{text}");
    assert_eq!(text.matches("transition {").count(), 1, "{text}");
    let (_, out, err) = bin_in(dir.path(), &["run", "typed.task"], "").unwrap();
    let stack = r.runner().unwrap().stack().names().join(", ");
    assert!(out.contains(&format!("final stack: [{stack}]")), "run of the saved script:\n{out}\n{err}");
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

/// Seeded random lines (3,000 in CI, where they cost 20 s of a debug build; set
/// `TASKSEQ_REPL_LINES=100000` for a long run): none crashes, every error is explained.
#[test]
fn random_lines_never_crash_and_every_error_is_explained() {
    let lines: usize = std::env::var("TASKSEQ_REPL_LINES").ok().and_then(|n| n.parse().ok()).unwrap_or(3_000);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_string_lossy().to_string();
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(":load scripts/generic_stack_change.task").ok);
    let (mut failed, mut succeeded) = (0, 0);
    for i in 0..lines {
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
    assert!(failed > lines / 10 && succeeded > lines / 10, "{succeeded} succeeded, {failed} failed: the mix is off");
}

// ---- the files the REPL writes (hostile targets, each in a temporary folder)

/// A library the script imports, and the script (generic_stack_change with its constant
/// taken from the library).
const LIB: &str = "// the gain of every task\nlet lambda = 1\n";

fn script_importing(lib: &str) -> String {
    let text = std::fs::read_to_string("scripts/generic_stack_change.task").unwrap();
    text.replace("let lambda = 1\n", &format!("import \"{lib}\"\n"))
}

/// A folder with `x.task`, which imports `lib.task` beside it.
fn project() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("lib.task"), LIB).unwrap();
    std::fs::write(d.path().join("x.task"), script_importing("lib.task")).unwrap();
    d
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// No temporary file is left beside the targets.
fn no_partial_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.ends_with(".partial"), "a temporary file is left: {name}");
    }
}

/// `:save` and `:trace` never write over the loaded script or one of its imports, by any
/// name (a `./` spelling, a hard link), with or without `!`. (Was: `:save x.task` replaced
/// the script by a file importing itself; `:trace x.task` overwrote it with rows.)
#[test]
fn save_and_trace_never_write_over_the_script_or_its_imports() {
    let d = project();
    std::fs::hard_link(d.path().join("x.task"), d.path().join("hard.task")).unwrap();
    let script = read(d.path(), "x.task");
    let input = ":step 5\n:save x.task\n:save! x.task\n:save ./x.task\n:save! hard.task\n:save lib.task\n\
                 :trace x.task\n:trace! lib.task\n:step 2\n:quit\n";
    let (code, out, _) = bin_in(d.path(), &["repl", "x.task"], input).unwrap();
    assert_eq!(code, 1, "refusals make the piped session fail:\n{out}");
    assert_eq!(out.matches("it is an input of this session").count(), 7, "seven refusals:\n{out}");
    assert_eq!(read(d.path(), "x.task"), script, "the script was written over");
    assert_eq!(read(d.path(), "lib.task"), LIB, "the import was written over");
    no_partial_files(d.path());
}

/// `:save` and `:trace` never write through a symlink (even with `!`), never open a FIFO
/// (no hang), never write over a folder. (Was: the symlink's target was replaced; a FIFO
/// hung forever.)
#[test]
fn save_and_trace_refuse_symlinks_fifos_and_folders_without_hanging() {
    let d = project();
    let p = d.path();
    std::fs::write(p.join("victim.txt"), "precious").unwrap();
    std::os::unix::fs::symlink(p.join("victim.txt"), p.join("link.task")).unwrap();
    let made = std::process::Command::new("mkfifo").arg(p.join("pipe.task")).status().unwrap();
    assert!(made.success(), "mkfifo");
    std::fs::create_dir(p.join("folder.task")).unwrap();
    let input = ":step 1\n:save link.task\n:save! link.task\n:trace! link.task\n:save pipe.task\n:save! pipe.task\n\
                 :trace! pipe.task\n:save! folder.task\n:trace! folder.task\n:quit\n";
    let Some((_, out, _)) = bin_in(p, &["repl", "x.task"], input) else {
        panic!("the REPL hung on a FIFO");
    };
    assert_eq!(out.matches("it is a symlink").count(), 3, "{out}");
    assert_eq!(out.matches("it is a FIFO").count(), 3, "{out}");
    assert_eq!(out.matches("it is a folder").count(), 2, "{out}");
    assert_eq!(read(p, "victim.txt"), "precious", "written through the symlink");
    assert!(std::fs::symlink_metadata(p.join("link.task")).unwrap().file_type().is_symlink());
    no_partial_files(p);
}

/// An existing file taskseq did not write is replaced only by `:save!` / `:trace!`; a file
/// taskseq wrote (in this session, or saved by an earlier one) is replaced by a plain
/// `:save` / `:trace`. (Was: any file was replaced without a word.)
#[test]
fn a_file_taskseq_did_not_write_needs_the_bang() {
    let d = project();
    let p = d.path();
    std::fs::write(p.join("notes.task"), "my notes").unwrap();
    std::fs::write(p.join("data.csv"), "my,data").unwrap();
    let input = ":step 3\n:save notes.task\n:trace data.csv\n:save mine.task\n:step 2\n:save mine.task\n:quit\n";
    let (code, out, _) = bin_in(p, &["repl", "x.task"], input).unwrap();
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("it exists and taskseq did not write it"), "{out}");
    assert!(out.contains("`:save! PATH` replaces it"), "{out}");
    assert!(out.contains("`:trace! PATH` replaces it"), "{out}");
    assert_eq!(read(p, "notes.task"), "my notes");
    assert_eq!(read(p, "data.csv"), "my,data");
    assert!(read(p, "mine.task").contains("at it 5 "), "the second :save of this session replaced the first");
    // A later session recognises its own saved script; `!` replaces the user's files.
    let input = ":step 1\n:save mine.task\n:save! notes.task\n:trace! data.csv\n:step 4\n:quit\n";
    let (code, out, _) = bin_in(p, &["repl", "x.task"], input).unwrap();
    assert_eq!(code, 0, "{out}");
    assert!(read(p, "mine.task").contains("at it 1 "), "{out}");
    assert!(read(p, "notes.task").starts_with(taskseq::output::SAVED_MARK));
    assert!(read(p, "data.csv").starts_with("it,t,"), "{}", read(p, "data.csv"));
    no_partial_files(p);
}

/// A trace is written whole when it is closed: nothing is at its path before (a failed
/// session leaves no half file), every row after.
#[test]
fn a_trace_appears_whole_when_it_is_closed() {
    let d = project();
    let path = d.path().join("t.jsonl");
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", d.path().join("x.task").display())).ok);
    let reply = r.exec(&format!(":trace {}", path.display()));
    assert!(reply.ok, "{}", reply.text);
    assert!(r.exec(":step 7").ok);
    assert!(!path.exists(), "the trace is at its path before it is closed");
    let reply = r.exec(":trace off");
    assert!(reply.ok && reply.text.contains("closed"), "{}", reply.text);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("{\"schema\":"), "{text}");
    assert_eq!(text.lines().count(), 1 + 7 + 1, "the header, seven rows and why it ends there:\n{text}");
    assert!(text.lines().last().unwrap_or("").starts_with("{\"incomplete\":true"), "{text}");
    no_partial_files(d.path());
}

// ---- one sandbox, as for `taskseq run`

/// `a/x.task` imports `../lib.task`: `run` refuses it (E0404, outside the script's folder),
/// and so does the REPL, started in the folder above; with `--allow-import` both read it.
/// (Was: the REPL rooted imports at the working folder, loaded what `run` refuses, and
/// ignored `--allow-import`.)
#[test]
fn imports_are_rooted_at_the_scripts_folder_as_for_run() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::create_dir(p.join("a")).unwrap();
    std::fs::write(p.join("lib.task"), LIB).unwrap();
    std::fs::write(p.join("a/x.task"), script_importing("../lib.task")).unwrap();
    let (run_code, _, run_err) = bin_in(p, &["run", "a/x.task"], "").unwrap();
    assert_eq!(run_code, 1, "run reads it:\n{run_err}");
    assert!(run_err.contains("E0404"), "{run_err}");
    let (code, out, _) = bin_in(p, &["repl", "a/x.task"], ":step 1\n").unwrap();
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("E0404"), "the REPL reads what run refuses:\n{out}");
    assert!(out.contains("an import was refused"), "{out}");
    assert!(out.contains("nothing to run"), "{out}");
    let allow = p.to_string_lossy().to_string();
    let (run_code, _, run_err) = bin_in(p, &["run", "a/x.task", "--allow-import", &allow], "").unwrap();
    assert_eq!(run_code, 0, "{run_err}");
    let (code, out, _) = bin_in(p, &["repl", "a/x.task", "--allow-import", &allow], ":step 1\n").unwrap();
    assert_eq!(code, 0, "--allow-import is not honoured:\n{out}");
    assert!(out.contains("it 1  t 0.01 s"), "{out}");
}

/// `:load` of a script whose import the sandbox refuses says it was refused, and the
/// session is left as it was; a script outside the working folder, which `run` reads, loads.
/// (Was: "loaded".)
#[test]
fn load_of_a_refused_script_says_it_was_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::create_dir(p.join("a")).unwrap();
    std::fs::write(p.join("lib.task"), LIB).unwrap();
    std::fs::write(p.join("a/x.task"), script_importing("../lib.task")).unwrap();
    std::fs::write(p.join("a/fine.task"), std::fs::read_to_string("scripts/generic_stack_change.task").unwrap())
        .unwrap();
    let mut r = Repl::new(RenderOptions::default());
    let reply = r.exec(&format!(":load {}", p.join("a/x.task").display()));
    assert!(!reply.ok, "{}", reply.text);
    assert!(reply.text.contains("refused"), "{}", reply.text);
    assert!(!reply.text.contains("loaded"), "{}", reply.text);
    assert!(r.runner().is_none());
    let reply = r.exec(&format!(":load {}", p.join("a/fine.task").display()));
    assert!(reply.ok && reply.text.starts_with("loaded"), "{}", reply.text);
    assert!(r.exec(":step 3").ok);
    for refused in ["/dev/null", "/"] {
        let reply = r.exec(&format!(":load {refused}"));
        assert!(!reply.ok && reply.text.contains("refused"), "{refused}: {}", reply.text);
    }
    assert_eq!(r.runner().unwrap().state().it, 3, "a refused :load changed the session");
}

/// What is typed at the prompt is read in the script's folder too: an import typed there
/// names a file beside the script, and `:save` elsewhere rewrites its path.
#[test]
fn a_typed_import_is_read_beside_the_script() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::create_dir(p.join("a")).unwrap();
    std::fs::write(p.join("a/x.task"), std::fs::read_to_string("scripts/generic_stack_change.task").unwrap()).unwrap();
    std::fs::write(p.join("a/extra.task"), "task j3 = joint(j: 3, target: 0.1) gain 1 tol 1e-4\n").unwrap();
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", p.join("a/x.task").display())).ok);
    let reply = r.exec("import \"extra.task\"");
    assert!(reply.ok, "{}", reply.text);
    assert!(r.exec(":push j3").ok);
    let reply = r.exec(&format!(":save {}", p.join("saved.task").display()));
    assert!(reply.ok, "{}", reply.text);
    let text = read(p, "saved.task");
    assert!(text.contains("import \"a/extra.task\""), "{text}");
    let (code, out, err) = bin_in(p, &["run", "saved.task"], "").unwrap();
    assert!(out.contains("push            j3"), "{code}\n{out}\n{err}");
    // Saved where `run` could not read the import: refused, with where to save instead.
    let other = tempfile::tempdir().unwrap();
    let reply = r.exec(&format!(":save {}", other.path().join("s.task").display()));
    assert!(!reply.ok && reply.text.contains("cannot save a self-contained script"), "{}", reply.text);
}

/// The script's own imports are rewritten for the saved file's folder: beside the script
/// and in a folder above it the saved script runs from anywhere; below it, where `run`
/// could not read the import, `:save` refuses and writes nothing. (Was: the import path was
/// written with a stray quote, or by a `../` path `run` refuses.)
#[test]
fn save_rewrites_the_scripts_imports_for_its_folder() {
    let root = tempfile::tempdir().unwrap();
    let p = root.path().join("p");
    std::fs::create_dir_all(p.join("sub")).unwrap();
    std::fs::write(p.join("lib.task"), LIB).unwrap();
    std::fs::write(p.join("x.task"), script_importing("lib.task")).unwrap();
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", p.join("x.task").display())).ok);
    for line in [":step 150", ":swap a j1", ":run"] {
        let reply = r.exec(line);
        assert!(reply.ok, "{line}: {}", reply.text);
    }
    let stack = format!("final stack: [{}]", r.runner().unwrap().stack().names().join(", "));
    let anywhere = tempfile::tempdir().unwrap();
    for (saved, import) in
        [(p.join("beside.task"), "import \"lib.task\""), (root.path().join("above.task"), "import \"p/lib.task\"")]
    {
        let reply = r.exec(&format!(":save {}", saved.display()));
        assert!(reply.ok, "{}", reply.text);
        let text = std::fs::read_to_string(&saved).unwrap();
        assert!(text.contains(&format!("{import}\n")), "{text}");
        let (_, out, err) = bin_in(anywhere.path(), &["run", &saved.to_string_lossy()], "").unwrap();
        assert!(out.contains(&stack), "{}:\n{out}\n{err}", saved.display());
    }
    let below = p.join("sub/below.task");
    let reply = r.exec(&format!(":save {}", below.display()));
    assert!(!reply.ok && reply.text.contains("cannot save a self-contained script"), "{}", reply.text);
    assert!(!below.exists());
}

/// The history goes through the same writer: rustyline's format, never over the script or
/// a file that is not a history, never through a symlink; an earlier history is replaced.
#[test]
fn the_history_is_kept_under_the_same_rules() {
    let d = project();
    let p = d.path();
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", p.join("x.task").display())).ok);
    // The user's files are made first: the output module knows the files it wrote by
    // inode, and a file made after one it replaced may get that freed inode.
    std::fs::write(p.join("notes"), "mine").unwrap();
    std::os::unix::fs::symlink(p.join("notes"), p.join("link")).unwrap();
    let entries = vec![":step 3".to_string(), "task t = linear(\n  A: [[1, 0, 0, 0]], b: [0.1])".to_string()];
    let h = p.join("history");
    r.keep_history(&h, &entries).unwrap();
    assert_eq!(read(p, "history"), "#V2\n:step 3\ntask t = linear(\\n  A: [[1, 0, 0, 0]], b: [0.1])\n");
    r.keep_history(&h, &entries[..1]).unwrap();
    assert_eq!(read(p, "history"), "#V2\n:step 3\n", "an earlier history is replaced");
    for target in ["x.task", "lib.task", "notes", "link"] {
        let e = r.keep_history(&p.join(target), &entries).err().unwrap_or_else(|| panic!("{target} was written"));
        assert!(e.contains("TASKSEQ_HISTORY"), "{target}: {e}");
    }
    assert_eq!(read(p, "notes"), "mine");
    assert_eq!(read(p, "lib.task"), LIB);
}

// ---- Ctrl-C

/// A script whose run never ends by itself (a very slow task, a budget of 10⁷ iterations).
const ENDLESS: &str = "robot generic {\n  dof: 1\n  q_min: [-3]\n  q_max: [3]\n  start: [0]\n}\n\
                       task j = joint(j: 1, target: 0.5) gain 1e-6 tol 1e-12\nstack [j]\n\
                       run { dt: 10 ms, max_steps: 10000000 }\n";

/// The stop flag (Ctrl-C on a terminal) stops a long `:run` between two steps: the reply
/// says so, the run stands at the last completed iteration and goes on from there, and
/// `:undo` goes back to before the command.
#[test]
fn the_stop_flag_stops_a_long_run_and_keeps_the_state() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("endless.task"), ENDLESS).unwrap();
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", d.path().join("endless.task").display())).ok);
    assert!(r.exec(":step 3").ok);
    // The flag is set once the run has made progress (its trace has rows on disk).
    let trace = d.path().join("t.csv");
    assert!(r.exec(&format!(":trace {}", trace.display())).ok);
    let stop = r.stop_flag();
    let dir = d.path().to_path_buf();
    let setter = std::thread::spawn(move || {
        loop {
            let written = std::fs::read_dir(&dir).into_iter().flatten().flatten().any(|e| {
                e.file_name().to_string_lossy().ends_with(".partial") && e.metadata().is_ok_and(|m| m.len() > 0)
            });
            if written {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        stop.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    let reply = r.exec(":run");
    setter.join().unwrap();
    assert!(reply.ok && reply.interrupted, "{}", reply.text);
    assert!(reply.text.contains("interrupted (Ctrl-C)"), "{}", reply.text);
    let runner = r.runner().unwrap();
    let it = runner.state().it;
    assert!(runner.outcome().is_none(), "the run is over: {:?}", runner.outcome());
    assert!(it > 3 && it < 10_000_000, "it {it}");
    assert!(reply.text.contains(&format!("it {it}  t")), "the reply says where the run stands:\n{}", reply.text);
    let next = r.exec(":step 2");
    assert!(next.ok && !next.interrupted, "{}", next.text);
    assert_eq!(r.runner().unwrap().state().it, it + 2, "the run does not go on from where it stopped");
    assert!(r.exec(":undo").ok);
    assert!(r.exec(":undo").ok);
    assert_eq!(r.runner().unwrap().state().it, 3, ":undo does not go back to before the :run");
    // A flag set before a command stops it at once; the next command runs.
    r.stop_flag().store(true, std::sync::atomic::Ordering::SeqCst);
    let reply = r.exec(":step 5");
    assert!(reply.interrupted && r.runner().unwrap().state().it == 3, "{}", reply.text);
    assert!(r.exec(":step 5").ok);
    assert_eq!(r.runner().unwrap().state().it, 8);
}

/// Ctrl-C at the prompt: a second one at an empty prompt says how to leave.
#[test]
fn a_second_ctrl_c_at_an_empty_prompt_says_how_to_leave() {
    let mut c = terminal::CtrlC::default();
    assert_eq!(c.at_prompt(true), None, "the first Ctrl-C only cancels");
    assert_eq!(c.at_prompt(true), Some(terminal::QUIT_HINT));
    assert!(terminal::QUIT_HINT.contains(":quit") && terminal::QUIT_HINT.contains("Ctrl-D"));
    c.input();
    assert_eq!(c.at_prompt(false), None, "Ctrl-C on a line cancels it");
    assert_eq!(c.at_prompt(true), Some(terminal::QUIT_HINT), "then at the empty prompt: the hint");
    c.input();
    c.stopped_a_command();
    assert_eq!(c.at_prompt(true), Some(terminal::QUIT_HINT), "after a Ctrl-C that stopped a command");
}

// ---- the README's session

/// The golden transcript the README's REPL section quotes.
const README_GOLDEN: &str = "tests/golden/repl/save_elsewhere.txt";
const README_HEADER: &str =
    "// generated by `UPDATE_GOLDEN=1 cargo test --test repl readme`: the README's REPL section quotes the rest";
/// The filter the README applies to the run of the saved script.
const README_GREP: &str = "grep -E '(user|scenario): |^outcome|^final stack|passed,'";

/// The README's session: experiment A edited by hand, saved into another folder, and the
/// saved script run from yet another folder — its edits come back as scenario events at
/// the iterations they were made, and the run goes on to converge. The transcript is made
/// here (the session's folder shown as `/tmp/session`), kept in [`README_GOLDEN`], and the
/// README quotes it whole.
#[test]
fn readme_shows_a_session_saved_elsewhere_and_run_from_anywhere() {
    let session = tempfile::tempdir().unwrap();
    let anywhere = tempfile::tempdir().unwrap();
    let saved = session.path().join("edited.task");
    let lines = [":step 20", ":swap eZ eR", ":set eZ.gain 0.5", ":until remove", ":stack", ":show eZ", ":push eZ"];
    let input = format!("{}\n:save {}\n:quit\n", lines.join("\n"), saved.display());
    let here = std::env::current_dir().unwrap();
    let (code, repl_out, err) = bin_in(&here, &["repl", "--echo", "scripts/experiment_a.task"], &input).unwrap();
    assert_eq!(code, 0, "{repl_out}\n{err}");
    let (code, run_out, err) = bin_in(anywhere.path(), &["run", &saved.to_string_lossy()], "").unwrap();
    assert_eq!(code, 0, "the saved script does not run from another folder:\n{run_out}\n{err}");
    let grep = |l: &&str| {
        l.contains("user: ")
            || l.contains("scenario: ")
            || l.starts_with("outcome")
            || l.starts_with("final stack")
            || l.contains("passed,")
    };
    let mut t = String::from("$ taskseq repl scripts/experiment_a.task\n");
    for l in repl_out.lines() {
        match l.strip_prefix("> ") {
            Some(cmd) => t += &format!("taskseq> {cmd}\n"),
            None => t += &format!("{l}\n"),
        }
    }
    t += &format!("$ cd / && taskseq run {}/edited.task | {README_GREP}\n", session.path().display());
    for l in run_out.lines().filter(grep) {
        t += &format!("{l}\n");
    }
    let t = t.replace(&session.path().display().to_string(), "/tmp/session");
    for (line, replayed) in
        [("user: swapped with eR", "scenario: swapped with eR"), ("user: pushed", "scenario: pushed")]
    {
        let it = |text: &str, what: &str| text.lines().find(|l| l.contains(what)).map(|l| l[..8].to_string());
        assert_eq!(it(&t, line), it(&t, replayed), "`{line}` is not replayed at its iteration:\n{t}");
    }
    assert!(t.contains("outcome: converged"), "{t}");
    let golden = format!("{README_HEADER}\n{t}");
    let first = t.lines().next().unwrap_or_default();
    if common::readme::bless() {
        std::fs::write(README_GOLDEN, &golden).unwrap();
        common::readme::rewrite(first, &t);
    }
    let want = std::fs::read_to_string(README_GOLDEN).unwrap_or_default();
    assert_eq!(want, golden, "{README_GOLDEN} is not the session as it runs now (UPDATE_GOLDEN=1 rewrites it)");
    let readme = std::fs::read_to_string(common::readme::PATH).unwrap();
    let quoted = common::readme::samples(&readme).into_iter().find(|b| b.body.lines().next() == Some(first));
    assert_eq!(
        quoted.map(|b| common::readme::visible(&b.body)),
        Some(common::readme::visible(&t)),
        "the README does not quote the session as it runs now (UPDATE_GOLDEN=1 rewrites it)"
    );
}

/// Runs the binary in `dir` with `input` piped: exit code, stdout, stderr; `None` when it
/// has not ended after two minutes (it hangs: it is killed).
fn bin_in(dir: &Path, args: &[&str], input: &str) -> Option<(i32, String, String)> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_taskseq"))
        .args(args)
        .current_dir(dir)
        .env("TASKSEQ_HISTORY", dir.join(".history-unused"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("taskseq runs");
    child.stdin.take().expect("stdin").write_all(input.as_bytes()).expect("input written");
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(std::time::Duration::from_secs(120)) {
        Ok(out) => {
            let out = out.expect("taskseq ends");
            Some((
                out.status.code().unwrap_or(-1),
                String::from_utf8_lossy(&out.stdout).to_string(),
                String::from_utf8_lossy(&out.stderr).to_string(),
            ))
        }
        Err(_) => {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            None
        }
    }
}

// ---- a trace is of one run, in order; never over an input; replies escape typed text

/// A folder with `servo.task` and `other.task` (servo with joint limits).
fn servo_dir() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::copy("scripts/servo.task", d.path().join("servo.task")).unwrap();
    std::fs::copy("scripts/servo_jl.task", d.path().join("other.task")).unwrap();
    d
}

fn servo_session(d: &Path) -> Repl {
    let mut r = Repl::new(RenderOptions::default());
    let reply = r.exec(&format!(":load {}", d.join("servo.task").display()));
    assert!(reply.ok, "{}", reply.text);
    r
}

/// The lines of a JSON Lines trace, parsed.
fn trace_lines(path: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}"))).collect()
}

/// The `it` of every row.
fn rows_it(lines: &[serde_json::Value]) -> Vec<u64> {
    lines.iter().filter_map(|l| l.get("it").and_then(serde_json::Value::as_u64)).collect()
}

/// The last line says the trace was cut, and why.
fn assert_incomplete(lines: &[serde_json::Value], why: &str) {
    let last = lines.last().expect("a trace with lines");
    assert_eq!(last["incomplete"], true, "no incomplete line at the end: {last}");
    assert_eq!(last["reason"], "interrupted", "{last}");
    let message = last["message"].as_str().unwrap_or("");
    assert!(message.contains(why), "`{why}` not in the message: {last}");
}

/// `:trace`, `:step 3`, `:reset`, `:step 2`, `:undo`, `:step 1`, `:run`, `:trace off`: the
/// rows are those of the run the trace started in, 0, 1, 2, and the trace says the reset
/// ended it; an `:undo` back in time ends a trace too, one that stays at the iteration
/// does not. (Was: rows 0,1,2,0,1,0,1,2,… under one header.)
#[test]
fn a_trace_ends_when_reset_or_undo_takes_the_run_back() {
    let d = servo_dir();
    let p = d.path();
    let mut r = servo_session(p);
    let t3 = p.join("t3.jsonl");
    assert!(r.exec(&format!(":trace {}", t3.display())).ok);
    assert!(r.exec(":step 3").ok);
    let reply = r.exec(":reset");
    assert!(reply.ok && reply.text.contains("closed, incomplete"), "{}", reply.text);
    for line in [":step 2", ":undo", ":step 1", ":run"] {
        assert!(r.exec(line).ok, "{line}");
    }
    let reply = r.exec(":trace off");
    assert!(reply.text.contains("no trace was being written"), "{}", reply.text);
    let lines = trace_lines(&t3);
    assert!(lines[0].get("schema").is_some(), "no header: {}", lines[0]);
    assert_eq!(rows_it(&lines), vec![0, 1, 2]);
    assert_incomplete(&lines, "reset");

    // An undo back in time ends the trace; an undo at the same iteration keeps it.
    let mut r = servo_session(p);
    let t4 = p.join("t4.jsonl");
    assert!(r.exec(":step 2").ok);
    assert!(r.exec(&format!(":trace {}", t4.display())).ok);
    assert!(r.exec(":protect eZ").ok);
    let reply = r.exec(":undo");
    assert!(reply.ok && !reply.text.contains("closed"), "an undo at the same iteration: {}", reply.text);
    assert!(r.exec(":step 2").ok);
    let reply = r.exec(":undo");
    assert!(reply.ok && reply.text.contains("closed, incomplete"), "{}", reply.text);
    assert!(r.exec(":step 3").ok);
    drop(r);
    let lines = trace_lines(&t4);
    assert_eq!(rows_it(&lines), vec![2, 3]);
    assert_incomplete(&lines, "undo");
    no_partial_files(p);
}

/// A trace closed before the run's end — `:trace off`, `:quit`, `:load`, a session dropped
/// — ends with an `incomplete` line; `:load` ends it before a row of the other script is
/// written. A run that ended gets its `end` line and no `incomplete` one. (Was: `:load`
/// put rows of other.task under servo.task's header, and no trace closed mid-run said so.)
#[test]
fn a_trace_closed_mid_run_says_it_is_incomplete() {
    let d = servo_dir();
    let p = d.path();
    let cases: [(&str, &str, &str); 4] = [
        ("off", ":trace off", "`:trace off`"),
        ("quit", ":quit", "`:quit`"),
        ("load", ":load OTHER", "another script"),
        ("drop", "", "session ended"),
    ];
    for (name, close, why) in cases {
        let mut r = servo_session(p);
        let path = p.join(format!("{name}.jsonl"));
        assert!(r.exec(&format!(":trace {}", path.display())).ok);
        assert!(r.exec(":step 2").ok);
        if !close.is_empty() {
            let reply = r.exec(&close.replace("OTHER", &p.join("other.task").display().to_string()));
            assert!(reply.ok && reply.text.contains("closed, incomplete"), "{name}: {}", reply.text);
            assert!(r.exec(":step 2").ok || name == "quit");
        }
        drop(r);
        let lines = trace_lines(&path);
        assert_eq!(lines[0]["script"].as_str().map(|s| s.ends_with("servo.task")), Some(true), "{}", lines[0]);
        assert_eq!(rows_it(&lines), vec![0, 1], "{name}");
        assert_incomplete(&lines, why);
    }
    // The run ended: its own end line, nothing after it.
    let mut r = servo_session(p);
    let path = p.join("done.jsonl");
    assert!(r.exec(&format!(":trace {}", path.display())).ok);
    assert!(r.exec(":run").ok);
    let reply = r.exec(":trace off");
    assert!(reply.text.contains("closed") && !reply.text.contains("incomplete"), "{}", reply.text);
    let lines = trace_lines(&path);
    let last = lines.last().unwrap();
    assert_eq!(last["end"]["outcome"], "converged", "{last}");
    assert!(lines.iter().all(|l| l.get("incomplete").is_none()));
    // CSV: the same last line, as a comment.
    let mut r = servo_session(p);
    let csv = p.join("t.csv");
    assert!(r.exec(&format!(":trace {}", csv.display())).ok);
    assert!(r.exec(":step 2").ok);
    assert!(r.exec(":trace off").ok);
    let text = read(p, "t.csv");
    assert!(text.lines().last().unwrap_or("").starts_with("# incomplete (interrupted): "), "{text}");
    no_partial_files(p);
}

/// A trace being written to a file that a typed `import` or a `:load` then reads is
/// stopped and not written: the input is left as it was. (Was: `:trace! lib3.task`, then
/// `import "lib3.task"`, then `:trace off` wrote the rows over the import.)
#[test]
fn a_trace_never_writes_over_a_file_that_became_an_input() {
    let d = servo_dir();
    let p = d.path();
    let lib = "let zz = 0.3\n";
    std::fs::write(p.join("lib3.task"), lib).unwrap();
    let mut r = servo_session(p);
    assert!(r.exec(&format!(":trace! {}", p.join("lib3.task").display())).ok);
    assert!(r.exec(":step 2").ok);
    let reply = r.exec("import \"lib3.task\"");
    assert!(reply.ok, "{}", reply.text);
    assert!(reply.text.contains("was stopped and not written: its path is now an input"), "{}", reply.text);
    assert!(r.exec(":step 2").ok);
    let reply = r.exec(":trace off");
    assert!(reply.text.contains("no trace was being written"), "{}", reply.text);
    // And it stays protected: `:trace!` and `:save!` refuse it now.
    let reply = r.exec(&format!(":trace! {}", p.join("lib3.task").display()));
    assert!(!reply.ok && reply.text.contains("it is an input of this session"), "{}", reply.text);
    drop(r);
    assert_eq!(read(p, "lib3.task"), lib, "the import was written over");

    // `:load` of the file the trace is being written to.
    let mine = read(p, "other.task");
    let mut r = servo_session(p);
    assert!(r.exec(&format!(":trace! {}", p.join("other.task").display())).ok);
    assert!(r.exec(":step 2").ok);
    let reply = r.exec(&format!(":load {}", p.join("other.task").display()));
    assert!(reply.ok && reply.text.contains("was stopped and not written"), "{}", reply.text);
    assert!(r.exec(":step 2").ok);
    drop(r);
    assert_eq!(read(p, "other.task"), mine, "the loaded script was written over");
    no_partial_files(p);
}

/// Typed text with terminal escape codes is echoed escaped in every reply and error.
/// (Was: `:show ESC[31mX`, `:load ESC[31m.task` … printed the codes raw.)
#[test]
fn replies_never_echo_terminal_escape_codes() {
    let d = servo_dir();
    let p = d.path();
    let mut r = servo_session(p);
    let esc = "\x1b[31m";
    std::fs::copy(p.join("servo.task"), p.join(format!("{esc}.task"))).unwrap();
    let lines = [
        format!(":show {esc}X"),
        format!(":push {esc}X"),
        format!(":remove {esc}X"),
        format!(":swap {esc}X eZ"),
        ":\x1b[2Jfoo".to_string(),
        format!(":set {esc}.gain 3"),
        format!(":set eZ.{esc} 3"),
        format!(":set eZ.gain {esc}"),
        format!(":until {esc}"),
        format!(":until remove {esc}"),
        format!(":step {esc}"),
        format!(":help {esc}"),
        format!(":protect eZ {esc}"),
        format!(":load {}", p.join(format!("{esc}no.task")).display()),
        format!(":trace {}", p.join(format!("{esc}/t.jsonl")).display()),
        format!(":save {}", p.join(format!("{esc}/s.task")).display()),
        format!("let a{esc} = 1"),
        format!("let b = 1 // {esc}"),
        ":undo".to_string(),
        format!(":load {}", p.join(format!("{esc}.task")).display()),
    ];
    for line in &lines {
        let reply = r.exec(line);
        assert!(!reply.text.contains('\x1b'), "{line:?} echoed an escape code:\n{}", reply.text.escape_debug());
    }
}

/// `:save` / `:trace` to a FIFO or a folder say what is wrong with the target, not that
/// the folder must be writable; `:load` refuses a script over the limit `run` reads.
#[test]
fn file_refusals_give_their_own_help() {
    let d = servo_dir();
    let p = d.path();
    let made = std::process::Command::new("mkfifo").arg(p.join("pipe.jsonl")).status().unwrap();
    assert!(made.success(), "mkfifo");
    std::fs::create_dir(p.join("folder.jsonl")).unwrap();
    let mut r = servo_session(p);
    for line in [":trace! pipe.jsonl", ":save! pipe.jsonl", ":trace! folder.jsonl", ":save! folder.jsonl"] {
        let (cmd, name) = line.split_once(' ').unwrap();
        let reply = r.exec(&format!("{cmd} {}", p.join(name).display()));
        assert!(!reply.ok, "{line}: {}", reply.text);
        assert!(!reply.text.contains("the folder must exist and be writable"), "{line}: {}", reply.text);
    }
    // Over `run`'s limit for one script (1 MiB): refused, and the help says the same limit.
    let big = std::fs::File::create(p.join("big.task")).unwrap();
    big.set_len((1 << 20) + 1).unwrap();
    let reply = r.exec(&format!(":load {}", p.join("big.task").display()));
    assert!(!reply.ok && reply.text.contains("at most 1 MiB"), "{}", reply.text);
    assert!(!reply.text.contains("8 MiB"), "{}", reply.text);
}

/// `:remove T` is logged as the event its scenario action is named, `remove` (was `pop`),
/// in the REPL, in the saved script's run and in a trace; `expect event remove(T)` counts
/// it, and the removal has no `by` (no constraint did it).
#[test]
fn a_users_remove_is_the_event_remove_as_its_scenario_action() {
    let d = tempfile::tempdir().unwrap();
    let script = "robot generic { dof: 2, q_min: [-1, -1], q_max: [1, 1], start: [0.5, 0.5] }
task a = joint(j: 1, target: 0) gain 1 tol 1e-3
task b = joint(j: 2, target: 0) gain 1 tol 1e-3
stack [a, b]
run { dt: 40 ms, max_steps: 300 }
expect event remove(b) == 1
expect final_stack [a]
";
    std::fs::write(d.path().join("two.task"), script).unwrap();
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", d.path().join("two.task").display())).ok);
    let trace = d.path().join("t.jsonl");
    assert!(r.exec(&format!(":trace {}", trace.display())).ok);
    assert!(r.exec(":step 3").ok);
    let reply = r.exec(":remove b");
    assert!(reply.ok, "{}", reply.text);
    let line =
        reply.text.lines().find(|l| l.contains(" b ")).unwrap_or_else(|| panic!("no event line:\n{}", reply.text));
    assert_eq!(line.split_whitespace().nth(5), Some("remove"), "{line}");
    assert!(line.contains("user: removed from the stack") && !reply.text.contains("pop"), "{}", reply.text);
    let ran = r.exec(":run");
    assert!(ran.ok && ran.text.contains("2 passed, 0 failed"), "the expects do not count it:\n{}", ran.text);
    assert!(r.exec(":trace off").ok);
    let kinds: Vec<String> = trace_lines(&trace)
        .iter()
        .filter_map(|l| l.get("events"))
        .flat_map(|e| e.as_array().cloned().unwrap_or_default())
        .map(|e| format!("{} {} by={}", e["kind"], e["task"], e.get("by").is_some()))
        .collect();
    assert_eq!(kinds, vec!["\"remove\" \"b\" by=false"], "the trace's events");
    let saved = d.path().join("saved.task");
    assert!(r.exec(&format!(":save {}", saved.display())).ok);
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(text.contains("at 0.12 s: remove b"), "{text}");
    let (code, out, err) = bin_in(d.path(), &["run", "saved.task"], "").unwrap();
    assert_eq!(code, 0, "{err}{out}");
    let line = out.lines().find(|l| l.contains("scenario: removed")).unwrap_or_else(|| panic!("{out}"));
    assert_eq!(line.split_whitespace().nth(5), Some("remove"), "{line}");
}

// ---- the commit replaces only what was checked; `:save` never at the open trace's path

/// A file the user makes at the trace's path while the trace is open is left whole: the
/// trace lands beside it as `t.jsonl.taskseq-1`, and `:trace off` is an error naming both.
/// (Was: the close renamed the trace over the user's file without a word.)
#[test]
fn a_file_made_at_the_trace_path_mid_run_is_left_whole() {
    let d = project();
    let path = d.path().join("t.jsonl");
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", d.path().join("x.task").display())).ok);
    assert!(r.exec(&format!(":trace {}", path.display())).ok);
    assert!(r.exec(":step 3").ok);
    std::fs::write(&path, "the user's own notes\n").unwrap();
    let reply = r.exec(":trace off");
    assert!(!reply.ok, "{}", reply.text);
    let kept = d.path().join("t.jsonl.taskseq-1");
    assert!(reply.text.contains("t.jsonl` appeared since taskseq started writing it: left as it is"), "{}", reply.text);
    assert!(reply.text.contains(&kept.display().to_string()), "{}", reply.text);
    assert_eq!(read(d.path(), "t.jsonl"), "the user's own notes\n");
    let lines = trace_lines(&kept);
    assert_eq!(rows_it(&lines), [0, 1, 2], "the trace is kept whole beside it");
    no_partial_files(d.path());
}

/// `:save P` and another `:trace P` while a trace to P is open are refused, saying how:
/// the trace's close would replace what they wrote. (Was: "saved to P", then the close of
/// the trace replaced the saved script.)
#[test]
fn save_at_the_open_trace_path_is_refused() {
    let d = project();
    let mut r = Repl::new(RenderOptions::default());
    assert!(r.exec(&format!(":load {}", d.path().join("x.task").display())).ok);
    let path = d.path().join("t.jsonl");
    assert!(r.exec(&format!(":trace {}", path.display())).ok);
    assert!(r.exec(":step 2").ok);
    let other = d.path().join(".").join("t.jsonl");
    for cmd in [
        format!(":save {}", path.display()),
        format!(":save! {}", other.display()),
        format!(":trace {}", path.display()),
    ] {
        let reply = r.exec(&cmd);
        assert!(!reply.ok, "{cmd}: {}", reply.text);
        assert!(reply.text.contains("the trace being written goes there"), "{}", reply.text);
        assert!(reply.text.contains("`:trace off` first"), "{}", reply.text);
    }
    assert!(!path.exists(), "nothing was written at the trace's path");
    let reply = r.exec(":trace off");
    assert!(reply.ok, "{}", reply.text);
    assert_eq!(rows_it(&trace_lines(&path)), [0, 1], "the trace is whole, not a script");
    // Closed, the path is free for `:save` again.
    let reply = r.exec(&format!(":save {}", path.display()));
    assert!(reply.ok, "{}", reply.text);
    assert!(read(d.path(), "t.jsonl").starts_with(taskseq::output::SAVED_MARK));
    no_partial_files(d.path());
}

/// `taskseq --force repl`: `:save` and `:trace` replace a file taskseq did not write, as
/// `:save!` and `:trace!` do, as `--help` says. (Was: `--force` did nothing in the REPL.)
#[test]
fn repl_force_makes_save_and_trace_replace_user_files() {
    let d = project();
    let p = d.path();
    std::fs::write(p.join("notes.task"), "my notes").unwrap();
    std::fs::write(p.join("data.csv"), "my,data").unwrap();
    let input = ":step 1\n:save notes.task\n:trace data.csv\n:step 2\n:quit\n";
    let (code, out, _) = bin_in(p, &["repl", "x.task"], input).unwrap();
    assert_eq!(code, 1, "refused without --force:\n{out}");
    assert_eq!(read(p, "notes.task"), "my notes");
    let (code, out, _) = bin_in(p, &["--force", "repl", "x.task"], input).unwrap();
    assert_eq!(code, 0, "{out}");
    assert!(read(p, "notes.task").starts_with(taskseq::output::SAVED_MARK), "{out}");
    assert!(read(p, "data.csv").starts_with("it,t,"), "{out}");
    // Never over an input, even forced.
    let (code, out, _) = bin_in(p, &["--force", "repl", "x.task"], ":save lib.task\n:quit\n").unwrap();
    assert_eq!(code, 1, "{out}");
    assert_eq!(read(p, "lib.task"), LIB);
    no_partial_files(p);
}

/// `:set` of a gain to the value it has changes nothing: no transition starts, the run goes
/// on as if untouched, and the event says so.
#[test]
fn setting_a_gain_to_its_own_value_leaves_the_run_as_it_was() {
    let args = vec!["repl".to_string(), "scripts/experiment_a.task".to_string()];
    let (code, untouched, _) = common::taskseq_stdin(&args, ":run\n");
    assert_eq!(code, 0, "{untouched}");
    let (code, same, _) = common::taskseq_stdin(&args, ":step 20\n:set eZ.gain 0.4\n:run\n");
    assert_eq!(code, 0, "{same}");
    assert!(same.contains("user: gain = 0.4 (unchanged)"), "{same}");
    assert_eq!(lines_with(&untouched, "outcome:"), lines_with(&same, "outcome:"));
    let (_, changed, _) = common::taskseq_stdin(&args, ":step 20\n:set eZ.gain 0.5\n:run\n");
    assert_ne!(lines_with(&untouched, "outcome:"), lines_with(&changed, "outcome:"), "a new gain changes the run");
}
