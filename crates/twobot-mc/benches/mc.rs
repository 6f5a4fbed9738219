//! Monte Carlo throughput on one core, against the floor of drawing the three normals per
//! sample-step with the same generator (figures in docs/performance.md).
//!
//! `cargo bench -p twobot-mc --bench mc`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use twobot_mc::{Advance, McConfig, MeasurementNoise, Methods, PathSpec, run};

const SAMPLES: usize = 100_000;

fn bench(c: &mut Criterion) {
    let path = PathSpec::thesis_straight(Advance::Parallel)
        .generate()
        .expect("path");
    let noise = MeasurementNoise::new(0.02, 0.5f64.to_radians()).expect("noise");
    let sample_steps = (SAMPLES * path.len()) as u64;
    let one_core = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");

    let mut g = c.benchmark_group("mc_one_core");
    g.sample_size(10);
    g.throughput(Throughput::Elements(sample_steps));

    g.bench_function("draw_3_normals_floor", |b| {
        b.iter(|| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
            let mut acc = 0.0f64;
            for _ in 0..sample_steps {
                let z1: f64 = StandardNormal.sample(&mut rng);
                let z2: f64 = StandardNormal.sample(&mut rng);
                let z3: f64 = StandardNormal.sample(&mut rng);
                acc += z1 + z2 + z3;
            }
            black_box(acc)
        });
    });
    for (name, methods) in [
        ("first_order", Methods::FIRST_ORDER),
        ("exact", Methods::EXACT),
        ("both", Methods::BOTH),
    ] {
        let cfg = McConfig {
            methods,
            ..McConfig::new(SAMPLES, 1)
        };
        g.bench_function(name, |b| {
            b.iter(|| one_core.install(|| black_box(run(&path, &noise, &cfg).expect("run"))));
        });
    }
    g.finish();

    // Both methods, all statistics, 10⁶ samples × 25 steps on all cores (target < 0.6 s on 2).
    let mut g = c.benchmark_group("mc_all_cores");
    g.sample_size(10);
    g.throughput(Throughput::Elements((1_000_000 * path.len()) as u64));
    let cfg = McConfig::new(1_000_000, 1);
    g.bench_function("both_1e6x25", |b| {
        b.iter(|| black_box(run(&path, &noise, &cfg).expect("run")));
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
