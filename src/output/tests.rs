//! The rules of the one writer, each against a hostile target made in a temporary folder.

use super::*;
use std::os::unix::fs::PermissionsExt;

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    v.sort();
    v
}

fn mkfifo(p: &Path) {
    assert!(std::process::Command::new("mkfifo").arg(p).status().expect("mkfifo runs").success());
}

const FLAG: ForceHint = ForceHint::Flag;

#[test]
fn an_input_is_never_written_under_any_name_or_link() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("x.task");
    std::fs::write(&script, "stack []\n").unwrap();
    let link = dir.path().join("hard.task");
    std::fs::hard_link(&script, &link).unwrap();
    let out = Output::new(std::slice::from_ref(&script));
    for target in [script.clone(), link, dir.path().join("./x.task")] {
        let e = out.write(&target, Kind::SavedScript, true, FLAG, b"gone").unwrap_err();
        assert!(e.to_string().contains("an input of this session"), "{e}");
    }
    assert_eq!(std::fs::read_to_string(&script).unwrap(), "stack []\n");
}

#[test]
fn a_symlink_a_fifo_and_a_folder_are_refused_and_left_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "keep me").unwrap();
    let link = dir.path().join("t.jsonl");
    std::os::unix::fs::symlink(&victim, &link).unwrap();
    let fifo = dir.path().join("f.jsonl");
    mkfifo(&fifo);
    let out = Output::default();
    for (target, why) in [(&link, "a symlink"), (&fifo, "a FIFO"), (&dir.path().to_path_buf(), "")] {
        let e = out.write(target, Kind::Trace, true, FLAG, b"rows").unwrap_err();
        assert!(e.to_string().contains(why), "{e}");
    }
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    assert_eq!(names(dir.path()), ["f.jsonl", "t.jsonl", "victim.txt"], "no temporary file is left");
}

#[test]
fn a_file_taskseq_did_not_write_is_replaced_only_when_forced_with_its_mode() {
    let dir = tempfile::tempdir().unwrap();
    let notes = dir.path().join("notes.task");
    std::fs::write(&notes, "my own notes\n").unwrap();
    std::fs::set_permissions(&notes, std::fs::Permissions::from_mode(0o640)).unwrap();
    let out = Output::default();
    let e = out.write(&notes, Kind::SavedScript, false, ForceHint::Bang("save"), b"x").unwrap_err();
    assert!(e.render().contains(":save! PATH"), "{}", e.render());
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "my own notes\n");
    out.write(&notes, Kind::SavedScript, true, FLAG, b"saved\n").unwrap();
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "saved\n");
    assert_eq!(std::fs::metadata(&notes).unwrap().permissions().mode() & 0o777, 0o640);
}

#[test]
fn an_earlier_output_and_a_file_this_session_made_are_replaced_without_asking() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.jsonl");
    std::fs::write(&t, "{\"schema\":2,\"script\":\"x.task\"}\n").unwrap();
    let out = Output::default();
    out.write(&t, Kind::Trace, false, FLAG, b"it,t,q1\n").unwrap();
    let saved = dir.path().join("s.task");
    out.write(&saved, Kind::SavedScript, false, FLAG, b"stack []\n").unwrap();
    out.write(&saved, Kind::SavedScript, false, FLAG, b"stack [a]\n").unwrap();
    assert_eq!(std::fs::read_to_string(&saved).unwrap(), "stack [a]\n");
    // Another session did not make it, and it does not look like a saved script.
    let e = Output::default().write(&saved, Kind::SavedScript, false, FLAG, b"x").unwrap_err();
    assert!(e.to_string().contains("taskseq did not write it"), "{e}");
}

#[test]
fn an_abandoned_write_leaves_neither_a_file_nor_a_temporary_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = Output::default();
    let mut p = out.file(&dir.path().join("t.jsonl"), Kind::Trace, false, FLAG).unwrap();
    p.write_all(b"half a row").unwrap();
    drop(p);
    assert!(names(dir.path()).is_empty());
}

#[test]
fn an_empty_path_and_a_missing_folder_are_refused() {
    let out = Output::default();
    assert!(out.write(Path::new(""), Kind::Trace, false, FLAG, b"x").unwrap_err().to_string().contains("empty"));
    let dir = tempfile::tempdir().unwrap();
    let e = out.write(&dir.path().join("no/t.jsonl"), Kind::Trace, false, FLAG, b"x").unwrap_err();
    assert!(e.to_string().contains("no folder"), "{e}");
    assert!(out.folder(Path::new(""), &[], false, FLAG).is_err());
}

#[test]
fn a_symlink_planted_in_an_output_folder_is_replaced_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("outside.txt");
    std::fs::write(&outside, "keep me").unwrap();
    let sweep = dir.path().join("sweep");
    std::fs::create_dir(&sweep).unwrap();
    std::os::unix::fs::symlink(&outside, sweep.join("summary.json")).unwrap();
    let out = Output::default();
    // taskseq did not plant it: without --force the folder is refused.
    assert!(out.folder(&sweep, &["summary.json"], false, FLAG).is_err());
    let mut f = out.folder(&sweep, &["summary.json"], true, FLAG).unwrap();
    f.file("summary.json", b"{}\n").unwrap();
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep me");
    assert_eq!(std::fs::read_to_string(sweep.join("summary.json")).unwrap(), "{}\n");
    assert!(!std::fs::symlink_metadata(sweep.join("summary.json")).unwrap().file_type().is_symlink());
    assert!(f.file("../escaped", b"x").is_err(), "a name is never a path");
    assert!(!dir.path().join("escaped").exists());
}

#[test]
fn a_folder_of_the_users_files_or_a_symlink_to_one_is_refused_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "x").unwrap();
    let out = Output::default();
    let e = out.folder(&mine, &[], false, FLAG).err().expect("refused");
    assert!(e.render().contains("--force"), "{}", e.render());
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&mine, &link).unwrap();
    assert!(out.folder(&link, &[], true, FLAG).is_err(), "a symlinked folder is refused even forced");
    assert!(out.folder(&mine, &[], true, FLAG).is_ok());
    assert!(out.folder(&dir.path().join("new/deep"), &[], false, FLAG).is_ok(), "a missing folder is made");
}

#[test]
fn rewrite_keeps_mode_and_hard_links_and_writes_through_a_symlink() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.task");
    std::fs::write(&f, "old\n").unwrap();
    std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600)).unwrap();
    let hard = dir.path().join("hard.task");
    std::fs::hard_link(&f, &hard).unwrap();
    let out = Output::default();
    assert!(out.rewrite(&f, b"new\n").unwrap());
    assert_eq!(std::fs::read_to_string(&hard).unwrap(), "new\n", "the hard link sees the new text");
    assert_eq!(std::fs::metadata(&f).unwrap().permissions().mode() & 0o777, 0o600);
    std::fs::remove_file(&hard).unwrap();
    let link = dir.path().join("link.task");
    std::os::unix::fs::symlink(&f, &link).unwrap();
    assert!(out.rewrite(&link, b"newer\n").unwrap());
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "newer\n");
    assert!(!out.rewrite(&f, b"newer\n").unwrap(), "unchanged text writes nothing");
    assert_eq!(names(dir.path()), ["link.task", "x.task"]);
}

#[test]
fn a_file_made_here_and_changed_since_or_a_new_file_on_its_inode_needs_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = Output::default();
    let saved = dir.path().join("s.task");
    out.write(&saved, Kind::SavedScript, false, FLAG, b"stack []\n").unwrap();
    // The user replaces it with their own text (the freed inode may well be reused).
    std::fs::remove_file(&saved).unwrap();
    std::fs::write(&saved, "my own script, longer than the saved one\n").unwrap();
    let e = out.write(&saved, Kind::SavedScript, false, FLAG, b"x").unwrap_err();
    assert!(e.to_string().contains("taskseq did not write it"), "{e}");
    assert_eq!(std::fs::read_to_string(&saved).unwrap(), "my own script, longer than the saved one\n");
}

#[test]
fn the_ledger_lets_a_rerun_replace_only_what_taskseq_wrote_as_it_wrote_it() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("res");
    let out = Output::default();
    let mut f = out.folder(&res, &["a.svg", "index.html"], false, FLAG).unwrap();
    f.file("a.svg", b"<svg/>").unwrap();
    f.file("index.html", b"<html/>").unwrap();
    f.finish().unwrap();
    // A rerun (another session) replaces them.
    let again = Output::default();
    let mut f = again.folder(&res, &["a.svg", "index.html"], false, FLAG).unwrap();
    f.file("a.svg", b"<svg>2</svg>").unwrap();
    f.finish().unwrap();
    // A file the user changed, or added, is not replaced without --force.
    std::fs::write(res.join("index.html"), "<h1>my notes</h1>").unwrap();
    let e = Output::default().folder(&res, &["index.html"], false, FLAG).err().expect("refused");
    assert!(e.to_string().contains("`index.html`"), "{e}");
    std::fs::write(res.join("notes.txt"), "mine").unwrap();
    assert!(Output::default().folder(&res, &["a.svg"], false, FLAG).is_err());
    assert_eq!(std::fs::read_to_string(res.join("index.html")).unwrap(), "<h1>my notes</h1>");
}

#[test]
fn a_refused_folder_output_leaves_no_folder_it_made() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("x.task");
    std::fs::write(&script, "stack []\n").unwrap();
    let out = Output::new(std::slice::from_ref(&script));
    let deep = dir.path().join("nm/a/b");
    let f = out.folder(&deep, &["x.svg"], false, FLAG).unwrap();
    drop(f);
    assert_eq!(names(dir.path()), ["x.task"], "nm/, nm/a/ and nm/a/b/ are removed again");
}

#[test]
fn the_folder_sync_succeeds_on_a_normal_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = handle::open_dir(dir.path()).unwrap();
    handle::sync_dir(&d).expect("a folder that can be synced is synced");
}

#[test]
fn a_file_that_appears_at_the_path_before_the_commit_is_left_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.jsonl");
    let out = Output::default();
    let mut p = out.file(&path, Kind::Trace, false, FLAG).unwrap();
    p.write_all(b"{\"schema\":1}\n").unwrap();
    std::fs::write(&path, "the user's file").unwrap();
    let e = p.commit().unwrap_err();
    let kept = dir.path().join("run.jsonl.taskseq-1");
    assert!(matches!(&e, OutputError::Kept { why: "appeared", .. }), "{e}");
    let shown_both = e.to_string();
    assert!(shown_both.contains(&shown(&path)) && shown_both.contains(&shown(&kept)), "{shown_both}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "the user's file");
    assert_eq!(std::fs::read_to_string(&kept).unwrap(), "{\"schema\":1}\n");
    // A second one goes to the next free name.
    let p = out.file(&dir.path().join("other.jsonl"), Kind::Trace, false, FLAG).unwrap();
    std::fs::write(dir.path().join("other.jsonl.taskseq-1"), "taken").unwrap();
    std::fs::write(dir.path().join("other.jsonl"), "mine").unwrap();
    let e = p.commit().unwrap_err();
    assert!(e.to_string().contains("other.jsonl.taskseq-2"), "{e}");
    assert_eq!(
        names(dir.path()),
        ["other.jsonl", "other.jsonl.taskseq-1", "other.jsonl.taskseq-2", "run.jsonl", "run.jsonl.taskseq-1"]
    );
}

#[test]
fn a_replaceable_file_that_changes_before_the_commit_is_left_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.jsonl");
    let out = Output::default();
    out.write(&path, Kind::Trace, false, FLAG, b"{\"schema\":1}\nold\n").unwrap();
    // A file of this session: the next trace may replace it, as it was.
    let mut p = out.file(&path, Kind::Trace, false, FLAG).unwrap();
    p.write_all(b"{\"schema\":1}\nnew\n").unwrap();
    std::fs::write(&path, "edited by the user since").unwrap();
    let e = p.commit().unwrap_err();
    assert!(matches!(&e, OutputError::Kept { why: "changed", .. }), "{e}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "edited by the user since");
    assert_eq!(std::fs::read_to_string(dir.path().join("run.jsonl.taskseq-1")).unwrap(), "{\"schema\":1}\nnew\n");
    // Unchanged, it is replaced.
    out.write(&path, Kind::Trace, true, FLAG, b"{\"schema\":1}\nfirst\n").unwrap();
    let mut p = out.file(&path, Kind::Trace, false, FLAG).unwrap();
    p.write_all(b"{\"schema\":1}\nsecond\n").unwrap();
    p.commit().unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "{\"schema\":1}\nsecond\n");
}
