//! The sweep target: the 41-point sweep q2(τ) ∈ [0, 1] of manipulator3 at N = 100 on every
//! core, timed as a whole; before the timing, every point's T is compared once with a
//! standalone pipeline run of the same problem (to 1e-10 wherever that one is certified) and
//! the largest difference printed.

use criterion::{criterion_group, criterion_main, Criterion};
use rigid_tmin::pipeline::{Pipeline, Start};
use rigid_tmin::sweep::{Axis, Sweep, SweepSettings, Verdict};
use std::hint::black_box;

fn seed_sweep() -> Sweep {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/manipulator3.toml");
    let text = std::fs::read_to_string(path).expect("the seed file");
    let axes = vec![Axis::parse("final.q2=0:1:41").expect("valid axis")];
    let settings = SweepSettings::new(100, Default::default());
    Sweep::new(path, &text, axes, settings).expect("valid sweep")
}

fn bench_sweep(c: &mut Criterion) {
    let sweep = seed_sweep();
    let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let result = sweep.run_all(jobs, &|_| {});
    let mut largest = 0.0f64;
    let mut compared = 0;
    for p in &result.points {
        let problem = sweep.problem_at(&p.values).expect("valid point");
        let pipeline = Pipeline::new(&problem, sweep.settings.pipeline.clone()).expect("settings");
        let alone = pipeline.solve(&Start::intervals(100), &mut ());
        if let (Some(e), Verdict::Certified) = (alone.extremal(), p.verdict) {
            let d = (e.final_time - p.final_time.expect("certified T")).abs();
            assert!(d <= 1e-10, "q2 = {}: {d:e}", p.values[0]);
            largest = largest.max(d);
            compared += 1;
        }
    }
    println!(
        "sweep: {} of {} certified, {} changes; T against standalone runs on {compared} points: largest difference {largest:.1e}",
        result.summary.certified,
        result.summary.points,
        result.summary.changes
    );
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    group.bench_function(
        format!("manipulator3 final.q2=0:1:41, N = 100, {jobs} threads"),
        |b| b.iter(|| black_box(sweep.run_all(jobs, &|_| {}))),
    );
    group.finish();
}

criterion_group!(benches, bench_sweep);
criterion_main!(benches);
