//! One offline tick (sensors, controller, plant) of the default scenario, and of the same
//! scenario with the paper's PID baseline and with the trivial `pd-hold` controller: the
//! differences are what each law costs a tick (`flexhil bench` measures the same as a ratio).
//! Run: `cargo bench -p flexhil-sim`.
use criterion::{criterion_group, criterion_main, Criterion};
use flexhil_scenario::config::{ControllerKind, Scenario};
use flexhil_sim::Simulation;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for (name, kind) in [
        ("sim_tick_default", None),
        ("sim_tick_pid", Some(ControllerKind::Pid)),
        ("sim_tick_pd_hold", Some(ControllerKind::PdHold)),
    ] {
        let mut s = Scenario::default();
        if let Some(k) = kind {
            s.controller.kind = k;
        }
        let mut sim = Simulation::new(&s).unwrap();
        c.bench_function(name, |b| b.iter(|| black_box(sim.tick())));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
