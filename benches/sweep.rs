//! Benchmark: a sweep of experiment C, 1,000 samples × 3 variants (base, no_lookahead,
//! classical), in process on every core — the target is ≤ 10 s on 2 cores.

use criterion::{Criterion, criterion_group, criterion_main};
use taskseq::session::Session;
use taskseq::sweep::{self, SweepOptions};

fn sweep_c(c: &mut Criterion) {
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(30));
    g.bench_function("experiment C, 1000 samples x 3 variants", |b| {
        b.iter(|| {
            let mut s = Session::new();
            s.load_path("scripts/experiment_c.task").expect("experiment_c.task");
            let opts = SweepOptions { samples: Some(1000), ..Default::default() };
            let run = sweep::run(&mut s, "scripts/experiment_c.task", &opts).expect("sweep");
            assert_eq!(run.rows.len(), 3000);
            run
        })
    });
    g.finish();
}

criterion_group!(benches, sweep_c);
criterion_main!(benches);
