//! Imports read only the script's folder tree and `--allow-import` folders, within their
//! limits; every hostile file is made here, in a temporary folder.

mod common;

use common::taskseq;
use std::path::Path;
use taskseq::diag::{Code, RenderOptions};
use taskseq::session::Session;

/// A whole script (it checks clean), with a line that must never be shown when refused.
const SECRET: &str = "import std.gantry\nimport std.moments\nstack [eG, eAlpha, eR, eZ] // TOP-SECRET-TEXT\n";

fn write(p: &Path, text: &str) {
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

/// `root/main.task` with `text`, and `secret.task` beside `root/` (outside it).
fn layout(text: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("secret.task"), SECRET);
    let main = dir.path().join("root/main.task");
    write(&main, text);
    (dir, main.to_string_lossy().to_string())
}

/// The codes `check` reports for a script, and everything it would print.
fn check(path: &str, allow: &[&Path]) -> (Vec<Code>, String) {
    let mut s = Session::new();
    for a in allow {
        s.allow_import(*a);
    }
    s.load_path(path).unwrap();
    let d = s.check_all();
    let shown = taskseq::diag::render_all(&s.map, &d, RenderOptions { color: false, width: 100 });
    (d.0.iter().map(|x| x.code).collect(), shown)
}

#[test]
fn an_absolute_import_is_refused_and_its_text_never_shown() {
    let dir = tempfile::tempdir().unwrap();
    let secret = dir.path().join("secret.task");
    write(&secret, "not a script: TOP-SECRET-TEXT");
    let main = dir.path().join("main.task");
    write(&main, &format!("import \"{}\"\n", secret.display()));
    let (codes, shown) = check(&main.to_string_lossy(), &[]);
    assert_eq!(codes, vec![Code::ImportAbsolute]);
    assert!(shown.contains(&secret.display().to_string()), "the diagnostic names the path:\n{shown}");
    assert!(!shown.contains("TOP-SECRET"), "a refused file's text is shown:\n{shown}");
}

#[test]
fn dot_dot_out_of_the_folder_is_refused_unless_allowed() {
    let (dir, main) = layout("import \"../secret.task\"\n");
    let (codes, shown) = check(&main, &[]);
    assert_eq!(codes, vec![Code::ImportEscapes]);
    assert!(shown.contains("../secret.task") && !shown.contains("TOP-SECRET"), "{shown}");
    // `--allow-import DIR` makes the folder a library: then it is read.
    let (codes, _) = check(&main, &[dir.path()]);
    assert_eq!(codes, vec![], "the allowed import is read");
    let (code, _, err) = taskseq(&["check", "--color", "never", &main]);
    assert_eq!(code, 1, "{err}");
    let lib = dir.path().to_string_lossy().to_string();
    let (code, _, err) = taskseq(&["check", "--allow-import", &lib, &main]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_symlink_out_of_the_folder_is_refused() {
    let (dir, main) = layout("import \"link.task\"\n");
    std::os::unix::fs::symlink(dir.path().join("secret.task"), dir.path().join("root/link.task")).unwrap();
    let (codes, shown) = check(&main, &[]);
    assert_eq!(codes, vec![Code::ImportOutside]);
    assert!(shown.contains("link.task") && !shown.contains("TOP-SECRET"), "{shown}");
    // A symlink that stays inside the folder is fine.
    std::fs::rename(dir.path().join("secret.task"), dir.path().join("root/real.task")).unwrap();
    std::fs::remove_file(dir.path().join("root/link.task")).unwrap();
    std::os::unix::fs::symlink("real.task", dir.path().join("root/link.task")).unwrap();
    assert_eq!(check(&main, &[]).0, vec![]);
}

#[test]
fn a_fifo_or_a_folder_is_refused_without_blocking() {
    let (dir, main) = layout("import \"pipe.task\"\nimport \"sub\"\n");
    let fifo = dir.path().join("root/pipe.task");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(made.success());
    std::fs::create_dir(dir.path().join("root/sub")).unwrap();
    let (codes, shown) = check(&main, &[]);
    assert_eq!(codes, vec![Code::ImportNotFile, Code::ImportNotFile], "{shown}");
    assert!(shown.contains("a FIFO") && shown.contains("a folder"), "{shown}");
}

#[test]
fn sizes_are_checked_before_reading() {
    // One file over 1 MiB.
    let (dir, main) = layout("import \"big.task\"\n");
    write(&dir.path().join("root/big.task"), &"// padding\n".repeat(200_000));
    let (codes, shown) = check(&main, &[]);
    assert_eq!(codes, vec![Code::ImportTooLarge], "{shown}");
    // Nine files just under 1 MiB: over 8 MiB in all, the ninth is refused.
    let imports: String = (0..9).map(|i| format!("import \"part{i}.task\"\n")).collect();
    write(Path::new(&main), &imports);
    let part = "// padding\n".repeat(95_000);
    for i in 0..9 {
        write(&dir.path().join(format!("root/part{i}.task")), &part);
    }
    let (codes, shown) = check(&main, &[]);
    assert_eq!(codes, vec![Code::ImportTooLarge], "{shown}");
    assert!(shown.contains("part8.task"), "{shown}");
}

#[test]
fn five_thousand_imports_stop_at_256() {
    let (dir, main) = layout("");
    let mut imports = String::new();
    for i in 0..5_000 {
        write(&dir.path().join(format!("root/m{i}.task")), "");
        imports.push_str(&format!("import \"m{i}.task\"\n"));
    }
    write(Path::new(&main), &imports);
    let mut s = Session::new();
    s.load_path(&main).unwrap();
    let d = s.check_all();
    let codes: Vec<Code> = d.0.iter().map(|x| x.code).collect();
    assert_eq!(codes, vec![Code::ImportLimit], "one diagnostic for the lot");
    assert_eq!(s.map.len(), 1 + 256, "the root and 256 imports are read, no more");
}

#[test]
fn a_chain_thirty_thousand_deep_stops_at_64_without_a_false_syntax_error() {
    let (dir, main) = layout("import \"c0.task\"\n");
    for i in 0..30_000 {
        write(&dir.path().join(format!("root/c{i}.task")), &format!("import \"c{}.task\"\n", i + 1));
    }
    let mut s = Session::new();
    s.load_path(&main).unwrap();
    let d = s.check_all();
    let codes: Vec<Code> = d.0.iter().map(|x| x.code).collect();
    assert_eq!(codes, vec![Code::ImportLimit]);
    assert!(d.0[0].message.contains("more than 64 files deep"), "{}", d.0[0].message);
    assert_eq!(s.map.len(), 1 + 64);
}

#[test]
fn a_root_script_that_never_ends_is_cut_at_the_limit() {
    // The root may be anything the user names (a pipe, `<(…)`), but is read within 1 MiB.
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.task");
    write(&big, &"// padding\n".repeat(200_000));
    let (code, _, err) = taskseq(&["check", &big.to_string_lossy()]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read") && err.contains("bytes"), "{err}");
}

/// Every source text a session read.
fn texts(s: &Session) -> Vec<String> {
    (0..s.map.len() as u32).filter_map(|i| s.map.get(taskseq::source::SourceId(i))).map(|f| f.text.clone()).collect()
}

/// A folder of the sandbox is swapped for a symlink to a folder outside it and back, 10,000
/// times, while the import through it is loaded again and again. On the old code (resolve,
/// check, then open by path) the open could follow the symlink swapped in after the check:
/// it read the outside file in each of 5 runs of this test (9 to 101 times in 26,000 to
/// 31,000 loads); opened beneath the folder's handle, never (5 runs, 180,000 loads).
#[test]
fn an_import_raced_by_a_symlink_swap_never_reads_outside() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("root");
    write(&dir.path().join("outside/m.task"), SECRET);
    write(&root.join("lib/m.task"), "// the library\n");
    write(&root.join("main.task"), "import \"lib/m.task\"\n");
    std::os::unix::fs::symlink(dir.path().join("outside"), root.join("lib.link")).unwrap();
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let swapper = {
        let (root, done) = (root.clone(), done.clone());
        std::thread::spawn(move || {
            let (lib, parked, link) = (root.join("lib"), root.join("lib.dir"), root.join("lib.link"));
            for _ in 0..10_000 {
                // lib: the folder → the symlink → the folder (each rename is atomic).
                let _ = std::fs::rename(&lib, &parked);
                let _ = std::fs::rename(&link, &lib);
                let _ = std::fs::rename(&lib, &link);
                let _ = std::fs::rename(&parked, &lib);
            }
            done.store(true, std::sync::atomic::Ordering::SeqCst);
        })
    };
    // The loader a session uses, through the sandbox a session makes for this script; and,
    // now and then, a whole session.
    let main = root.join("main.task").to_string_lossy().to_string();
    let mut sandbox = taskseq::check::Sandbox::new(Default::default());
    sandbox.allow(&root);
    let import = root.join("lib/m.task");
    let (mut loads, mut inside, mut leaks) = (0, 0, 0);
    while !done.load(std::sync::atomic::Ordering::SeqCst) && loads < 200_000 {
        let read = if loads % 100 == 0 {
            let mut s = Session::new();
            s.load_path(&main).unwrap();
            texts(&s)
        } else {
            taskseq::check::Loader::read_import(&taskseq::check::FsLoader, &import, &sandbox, 1 << 20)
                .into_iter()
                .collect()
        };
        leaks += read.iter().filter(|t| t.contains("TOP-SECRET")).count();
        inside += read.iter().filter(|t| t.contains("the library")).count();
        loads += 1;
    }
    swapper.join().unwrap();
    eprintln!("{loads} loads: {inside} read the library, {leaks} read the outside file");
    assert_eq!(leaks, 0, "an import read a file outside the sandbox in {leaks} of {loads} loads");
}

/// `p` relative to the current folder (`../../tmp/…`), whatever the current folder is.
fn relative(p: &Path) -> std::path::PathBuf {
    let here = std::env::current_dir().unwrap().canonicalize().unwrap();
    let p = p.canonicalize().unwrap();
    let common = here.components().zip(p.components()).take_while(|(a, b)| a == b).count();
    let mut out = std::path::PathBuf::new();
    for _ in here.components().skip(common) {
        out.push("..");
    }
    out.extend(p.components().skip(common));
    out
}

/// On the old code `--allow-import DIR` matched only when DIR was written like the script's
/// path (both relative or both absolute).
#[test]
fn allow_import_works_however_the_folder_and_the_script_are_written() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("lib/m.task"), "import std.gantry\nimport std.moments\n");
    let main = dir.path().join("proj/main.task");
    write(&main, "import \"../lib/m.task\"\nstack [eG, eAlpha, eR, eZ]\n");
    let (abs_dir, rel_dir) = (dir.path().canonicalize().unwrap(), relative(dir.path()));
    let scripts = [main.canonicalize().unwrap(), relative(&main)];
    let allows = [
        rel_dir.join("lib"),
        Path::new(".").join(&rel_dir).join("lib"),
        std::path::PathBuf::from(format!("{}/lib/", rel_dir.display())),
        abs_dir.join("lib"),
        std::path::PathBuf::from(format!("{}/lib/", abs_dir.display())),
        abs_dir.join("proj/../lib"),
    ];
    for script in &scripts {
        for allow in &allows {
            let mut s = Session::new();
            s.allow_import(allow.clone());
            s.load_path(&script.to_string_lossy()).unwrap();
            let codes: Vec<Code> = s.check_all().0.iter().map(|d| d.code).collect();
            assert_eq!(codes, vec![], "script {} with --allow-import {}", script.display(), allow.display());
        }
        // Not allowed: refused by its name.
        let mut s = Session::new();
        s.allow_import(abs_dir.join("proj/sub"));
        s.load_path(&script.to_string_lossy()).unwrap();
        let codes: Vec<Code> = s.check_all().0.iter().map(|d| d.code).collect();
        assert_eq!(codes, vec![Code::ImportEscapes], "script {}", script.display());
    }
}

/// On the old code an import path holding ESC sequences was echoed raw: printing the
/// diagnostic drove the terminal (here: clear the screen, red text, a bell).
#[test]
fn terminal_escapes_in_import_paths_are_shown_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let hostile = "\u{1b}[2J\u{1b}[31mred\u{7}\u{9b}1m.task";
    write(&dir.path().join(hostile), "task = \n");
    let main = dir.path().join("main.task");
    write(&main, &format!("import \"{hostile}\"\nimport \"gone\u{1b}]0;title\u{7}.task\"\n"));
    let mut s = Session::new();
    s.load_path(&main.to_string_lossy()).unwrap();
    let d = s.check_all();
    let codes: Vec<Code> = d.0.iter().map(|x| x.code).collect();
    assert_eq!(codes, vec![Code::ImportNotFound, Code::Syntax]);
    let shown = taskseq::diag::render_all(&s.map, &d, RenderOptions { color: false, width: 100 });
    let json: Vec<String> =
        d.0.iter().map(|x| serde_json::to_string(&taskseq::diag::to_json(&s.map, x)).unwrap()).collect();
    for text in [shown.clone(), json.join("\n")] {
        let raw: Vec<char> = text.chars().filter(|c| c.is_control() && !matches!(c, '\n')).collect();
        assert!(raw.is_empty(), "control characters {raw:?} in:\n{text}");
    }
    assert!(shown.contains("\\x1b[2J\\x1b[31mred\\x07\\u{9b}1m.task"), "the file's name, escaped:\n{shown}");
    assert!(shown.contains("gone\\x1b]0;title\\x07.task`"), "the import's path, escaped:\n{shown}");
}

/// A symlink out of the script's folder into an `--allow-import` folder is read: it is
/// opened beneath the library's handle, not followed from the script's folder.
#[test]
fn a_symlink_into_an_allowed_library_is_read() {
    let (dir, main) = layout("import \"link.task\"\n");
    write(&dir.path().join("lib/real.task"), SECRET);
    std::os::unix::fs::symlink(dir.path().join("lib/real.task"), dir.path().join("root/link.task")).unwrap();
    assert_eq!(check(&main, &[]).0, vec![Code::ImportOutside]);
    let lib = dir.path().join("lib");
    assert_eq!(check(&main, &[&lib]).0, vec![], "the library's file is read through the link");
}
