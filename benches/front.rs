//! Benchmarks of the front end: parse and check a generated 10,000-line script (about
//! 350 KB), and render 3,300 warnings of one file.

use criterion::{Criterion, criterion_group, criterion_main};
use std::fmt::Write as _;
use std::hint::black_box;
use taskseq::diag::{self, RenderOptions};
use taskseq::session::Session;

/// A 10,000-line script on a 6-DOF generic robot: constants with units, joint tasks that
/// use them, a stack and a scenario over them, and expects.
fn big_script() -> String {
    let mut s =
        String::from("robot generic {\n  dof: 6\n  q_min: [-2, -2, -2, -2, -2, -2]\n  q_max: [2, 2, 2, 2, 2, 2]\n}\n");
    let n = 2_500;
    for i in 0..n {
        let _ = writeln!(s, "let c{i} = {} deg + {} deg", i % 40, i % 7);
        let _ = writeln!(s, "task t{i} = joint(j: {}, target: c{i}) gain 0.5", i % 6 + 1);
    }
    let names: Vec<String> = (0..n).map(|i| format!("t{i}")).collect();
    let _ = writeln!(s, "stack [{}]", names.join(", "));
    s.push_str("scenario {\n");
    for i in 0..n {
        let _ = writeln!(s, "  at {} ms: set t{i}.gain = 0.6", i);
    }
    s.push_str("}\n");
    for i in 0..n {
        let _ = writeln!(s, "expect error(t{i}) < 1e-3");
    }
    s.push_str("run { dt: 10 ms, max_steps: 100 }\n");
    s
}

/// 3,300 constants that nothing uses: one W0005 each.
fn warned_script() -> String {
    let mut s = String::from("robot generic { dof: 1 }\ntask a = joint(j: 1, target: 0)\nstack [a]\n");
    for i in 0..3_300 {
        let _ = writeln!(s, "let unused_constant_{i} = {i} cm  // never referred to");
    }
    s
}

fn front(c: &mut Criterion) {
    let big = big_script();
    assert!(big.lines().count() >= 10_000, "{} lines", big.lines().count());
    assert!((250_000..360_000).contains(&big.len()), "{} bytes", big.len());
    let mut once = Session::new();
    once.load_text("big.task", &big);
    assert!(!once.check_all().has_errors(), "the generated script must check without errors");
    c.bench_function("parse_check_10k_lines", |b| {
        b.iter(|| {
            let mut s = Session::new();
            s.load_text("big.task", black_box(&big));
            black_box(s.check_all())
        })
    });
    // The parser's share of the above.
    c.bench_function("parse_10k_lines", |b| {
        b.iter(|| black_box(taskseq::syntax::parse_file(Default::default(), black_box(&big)).is_ok()))
    });
    let warned = warned_script();
    let mut s = Session::new();
    s.load_text("warned.task", &warned);
    let d = s.check_all();
    assert_eq!(d.warnings(), 3_300, "{}", diag::summary(d.errors(), d.warnings()));
    c.bench_function("render_3300_warnings", |b| {
        b.iter(|| black_box(diag::render_all(&s.map, black_box(&d), RenderOptions::default())))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).warm_up_time(std::time::Duration::from_millis(500));
    targets = front
}
criterion_main!(benches);
