//! Single-step solve time (figures in docs/performance.md): scenarios (a) and (d) at N = 100 and
//! N = 200, all candidates, initialisation included.
//!
//! `cargo bench -p twobot-plan --bench plan`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use twobot_plan::{PlanOptions, Scenario, plan};

fn bench(c: &mut Criterion) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/plan");
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    for name in ["a", "d"] {
        let s = Scenario::from_toml(
            &std::fs::read_to_string(format!("{root}/{name}.toml")).expect("fixture"),
        )
        .expect("valid");
        for n in [100, 200] {
            let o = PlanOptions {
                intervals: n,
                ..PlanOptions::default()
            };
            g.bench_function(format!("{name}_N{n}"), |b| {
                b.iter(|| black_box(plan(&s, &o).expect("plan")))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
