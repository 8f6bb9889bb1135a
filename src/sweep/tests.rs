//! Unit tests of the sweep's parts: the layout of runs, rows that contradict themselves,
//! the CSV quoting, the fingerprint's words.

use super::manifest::{Layout, Manifest, Setup, SourceHash, differs};
use super::{Row, SweepRun, output, rows};

fn manifest() -> Manifest {
    Manifest {
        script: "s.task".into(),
        axes: vec![("q1".into(), "rad".into())],
        variants: vec!["base".into(), "classical".into()],
        samples: 10,
        sampling: "halton".into(),
        seed: 1,
        draw: vec![super::manifest::AxisDraw { values: super::manifest::AxisValues::Range([-1.0, 1.0]), base: 0.0 }],
        budgets: vec![300, 300],
        shard: None,
        resolution: None,
        qp_check: None,
        setup: Setup {
            taskseq: "0.1.0".into(),
            sources: vec![SourceHash { name: "s.task".into(), sha256: "ab".repeat(32) }],
            sets: vec![],
            vary: vec![],
            fingerprint: String::new(),
        },
        incomplete: None,
    }
    .seal()
}

fn row(outcome: &str, ok: bool) -> Row {
    Row {
        variant: "base".into(),
        sample: 3,
        values: vec![0.5],
        outcome: outcome.into(),
        reason: None,
        violated: vec![],
        iterations: 40,
        ok,
        qp_corrected: None,
        climbs: 0,
    }
}

#[test]
fn every_run_of_a_shard_has_one_place_and_back() {
    for shard in [None, Some((1, 3)), Some((3, 3)), Some((2, 4))] {
        let l = Layout { variants: 2, samples: 10, shard };
        let (r, n) = shard.map_or((0, 1), |(i, n)| (i - 1, n));
        let mine: Vec<usize> = (0..10).filter(|s| s % n == r).collect();
        assert_eq!(l.runs(), 2 * mine.len(), "{shard:?}");
        for j in 0..l.runs() {
            let (v, s) = l.job(j);
            assert_eq!(s, mine[j % mine.len()]);
            assert_eq!(l.index(v, s), Some(j));
        }
        assert_eq!(l.index(0, 10), None, "past the samples");
        assert_eq!(l.index(2, 0), None, "no third variant");
    }
    assert_eq!(Layout { variants: 1, samples: 10, shard: Some((2, 3)) }.index(0, 3), None, "shard 1's sample");
}

#[test]
fn a_row_that_contradicts_itself_is_refused() {
    let m = manifest();
    assert_eq!(rows::check(&row("converged", true), &m), Ok(()));
    let failed_ok = Row { reason: Some("joint_limit".into()), ..row("failed", true) };
    assert!(rows::check(&failed_ok, &m).unwrap_err().contains("`ok: true` contradicts its outcome `failed`"));
    let violated_ok = Row { violated: vec!["wall".into()], ..row("converged", true) };
    assert!(rows::check(&violated_ok, &m).unwrap_err().contains("with violations"));
    assert!(rows::check(&row("failed", false), &m).unwrap_err().contains("without a reason"));
    assert!(rows::check(&row("interrupted", false), &m).unwrap_err().contains("unknown outcome"));
    let far = Row { sample: 10, ..row("converged", true) };
    assert!(rows::check(&far, &m).unwrap_err().contains("samples 0 to 9"));
    let other = Row { variant: "nope".into(), ..row("converged", true) };
    assert!(rows::check(&other, &m).unwrap_err().contains("no variant `nope`"));
    let invalid_run = Row { reason: Some("at the start".into()), ..row("invalid", false) };
    assert!(rows::check(&invalid_run, &m).unwrap_err().contains("`invalid`"), "an invalid sample has no iterations");
    let two = Row { values: vec![0.5, 1.0], ..row("converged", true) };
    assert!(rows::check(&two, &m).unwrap_err().contains("2 values for 1 axes"));
}

#[test]
fn a_reason_with_a_comma_stays_one_csv_field() {
    let reason = "the sample does not check: a, b and \"c\"";
    let r = Row { reason: Some(reason.into()), iterations: 0, ..row("invalid", false) };
    let text = output::csv(&SweepRun { manifest: manifest(), rows: vec![r] });
    let mut read = csv::Reader::from_reader(text.as_bytes());
    let header = read.headers().unwrap().clone();
    assert_eq!(
        header.iter().collect::<Vec<_>>(),
        ["variant", "sample", "q1 [rad]", "outcome", "reason", "violated", "iterations", "ok", "climbs"]
    );
    let rec = read.records().next().unwrap().unwrap();
    assert_eq!(rec.len(), header.len());
    assert_eq!(&rec[4], reason);
    assert!(text.ends_with("false,0\n") && !text.contains('\r'), "{text:?}");
}

#[test]
fn two_setups_differ_in_words_that_say_where() {
    let a = manifest();
    let mut b = a.clone();
    b.setup.sets = vec!["k=2".into()];
    let b = b.seal();
    let why = differs(&b, &a, "`p2`", "`p1`").unwrap();
    assert_eq!(why, "the overrides: --set 'k=2' in `p2`, none in `p1`");
    let mut c = a.clone();
    c.setup.sources[0].sha256 = "cd".repeat(32);
    let c = c.seal();
    assert!(differs(&c, &a, "`p2`", "`p1`").unwrap().starts_with("the script's text (`s.task`)"));
    assert_eq!(differs(&a, &a, "`p1`", "`p1`"), None);
    let mut edited = a.clone();
    edited.seed = 2;
    assert!(differs(&edited, &edited, "`p1`", "`p1`").unwrap().contains("was edited"));
    // The shard and the marker are not part of the setup.
    let shard = super::Manifest { shard: Some((2, 3)), ..a.clone() };
    assert_eq!(differs(&shard, &a, "`p2`", "`p1`"), None);
}
