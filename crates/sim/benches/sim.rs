//! One offline tick of the default scenario (sensors, controller, plant).
//! Run: `cargo bench -p flexhil-sim`.
use criterion::{criterion_group, criterion_main, Criterion};
use flexhil_config::Scenario;
use flexhil_sim::Simulation;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut sim = Simulation::new(&Scenario::default()).unwrap();
    c.bench_function("sim_tick_default", |b| b.iter(|| black_box(sim.tick())));
}

criterion_group!(benches, bench);
criterion_main!(benches);
