//! Single-step solve time, global initialisation included (figures in docs/performance.md):
//!
//! - `grid/{a,b,c,d}_N{50,100,200,1000}`: scaling with the number of intervals on the thesis'
//!   scenarios (a) (no obstacle), (b) (ellipse), (c) (box) and (d) (ellipse and box);
//! - `obstacles/k{1,5,20}`: scaling with the number of obstacles at N = 200 — the first k
//!   obstacles of `fixtures/plan/twenty.toml`;
//! - `baseline/…`: the same solves with the first-order method (`second_order: false`,
//!   sequential linear programming in a trust region), the baseline measured in the same run.
//!
//! `cargo bench -p twobot-plan --bench plan`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use twobot_plan::{PlanOptions, Scenario, plan};

fn fixture(name: &str) -> Scenario {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/plan");
    Scenario::from_toml(&std::fs::read_to_string(format!("{root}/{name}.toml")).expect("fixture"))
        .expect("valid")
}

fn options(n: usize, second_order: bool) -> PlanOptions {
    PlanOptions {
        intervals: n,
        second_order,
        ..PlanOptions::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("grid");
    g.sample_size(10);
    for name in ["a", "b", "c", "d"] {
        let s = fixture(name);
        for n in [50, 100, 200, 1000] {
            let o = options(n, true);
            g.bench_function(format!("{name}_N{n}"), |b| {
                b.iter(|| black_box(plan(&s, &o).expect("plan")))
            });
        }
    }
    g.finish();

    let mut g = c.benchmark_group("obstacles");
    g.sample_size(10);
    let all = fixture("twenty");
    for k in [1, 5, 20] {
        let mut s = all.clone();
        // The first k obstacles in file order: ellipses first, then rectangles, as a mix.
        let ne = s.ellipses.len().min(k - k / 3);
        s.ellipses.truncate(ne);
        s.rectangles.truncate(k - ne);
        let o = options(200, true);
        g.bench_function(format!("k{k}"), |b| {
            b.iter(|| black_box(plan(&s, &o).expect("plan")))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("baseline");
    g.sample_size(10);
    for name in ["a", "d"] {
        let s = fixture(name);
        for n in [100, 200] {
            let o = options(n, false);
            g.bench_function(format!("first_order_{name}_N{n}"), |b| {
                b.iter(|| black_box(plan(&s, &o).expect("plan")))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
