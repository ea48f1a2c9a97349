//! Symbolic layer benchmarks: deriving the Pontryagin system, and the compiled tape that
//! evaluates f, ∂f/∂x and ∂f/∂u at one collocation node (the inner loop of the direct stage).

use criterion::{criterion_group, criterion_main, Criterion};
use rigid_tmin::model::Model;
use rigid_tmin::pmp::PontryaginSystem;
use rigid_tmin::problem::Problem;
use std::hint::black_box;

fn manipulator() -> Problem {
    Problem::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/manipulator3.toml"
    ))
    .expect("manipulator3.toml loads")
}

fn bench_model_tape(c: &mut Criterion) {
    let problem = manipulator();
    let model = Model::new(&problem);
    let mut ws = model.workspace();
    let mut f = vec![0.0; model.n_states()];
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    let x = [1.3, 0.1, 0.2, -0.4, 1.1, 0.3];
    let u = [-1.0, 6.0, 0.5];
    c.bench_function("manipulator3 f + Jacobians at one node", |b| {
        b.iter(|| {
            model.evaluate(
                black_box(&x),
                black_box(&u),
                &mut ws,
                &mut f,
                &mut jx,
                &mut ju,
            );
            black_box(f[3] + jx[0] + ju[0])
        })
    });
}

fn bench_derivation(c: &mut Criterion) {
    let problem = manipulator();
    c.bench_function("manipulator3 load + model + Pontryagin derivation", |b| {
        b.iter(|| {
            let model = Model::new(black_box(&problem));
            let system = PontryaginSystem::derive(&problem, &model);
            black_box(system.context.len())
        })
    });
}

criterion_group!(benches, bench_model_tape, bench_derivation);
criterion_main!(benches);
