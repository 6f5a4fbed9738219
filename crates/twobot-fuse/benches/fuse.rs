//! Criterion benchmarks of twobot-fuse (docs/performance.md, "Fusion"):
//! * `smoother/1000x3`: 1000 steps of a 3-robot leapfrog (4000 range-bearing rows, mover range
//!   on, 1000 odometry increments; σ_d 2 %, σ_α 0.5°), solve and every pose's marginal —
//!   the graph `xtask/scripts/gtsam_fuse.py --time 1000 3` times in GTSAM;
//! * `filter/N`: the fixed-lag filter (lag 5) over N steps of the same team, for the cost per
//!   step as N grows.

use criterion::{Criterion, criterion_group, criterion_main};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use twobot_fuse::{FilterOptions, SolveOptions, StepLog, Team, TeamSensors};

fn log(steps: usize) -> StepLog {
    let team = Team::straight_leapfrog(3, steps, 6.0, 6.0);
    let sensors = TeamSensors {
        sigma_d: 0.02,
        sigma_alpha: 0.5f64.to_radians(),
        mover_range: true,
        odometry_per_sqrt_m: Some([0.02, 0.02, 0.004]),
    };
    let clean = StepLog::from_team(&team, &sensors, false).expect("team");
    clean.perturbed(&mut Xoshiro256PlusPlus::seed_from_u64(1))
}

fn smoother(c: &mut Criterion) {
    let l = log(1000);
    let graph = l.graph().expect("graph");
    let mut g = c.benchmark_group("smoother");
    g.sample_size(20);
    g.bench_function("1000x3", |b| {
        b.iter(|| {
            let s = twobot_fuse::solve(&graph, &SolveOptions::default()).expect("solve");
            let sum: f64 = (0..graph.len())
                .map(|p| s.marginals.covariance(p)[(0, 0)])
                .sum();
            std::hint::black_box(sum)
        });
    });
    g.finish();
}

fn filter(c: &mut Criterion) {
    let mut g = c.benchmark_group("filter");
    g.sample_size(10);
    for n in [100, 1000, 10_000] {
        let l = log(n);
        g.bench_function(format!("{n}"), |b| {
            b.iter(|| {
                std::hint::black_box(l.filter(&FilterOptions::default()).expect("filter").0.len())
            });
        });
    }
    g.finish();
}

criterion_group!(benches, smoother, filter);
criterion_main!(benches);
