//! One 1 ms plant step (RK4, default 2 modes) for each contact model.
//! Run: `cargo bench -p flexhil-plant`.
use criterion::{criterion_group, criterion_main, Criterion};
use flexhil_plant::contact::{ContactModel, ForceModel, Surface};
use flexhil_plant::sensors::SensorSpec;
use flexhil_plant::{AnyPlant, ArmParams, PlantSpec};
use std::hint::black_box;

fn spec(contact: ContactModel, force_model: ForceModel) -> PlantSpec {
    PlantSpec {
        arm: ArmParams::paper(),
        surface: Surface::paper(),
        contact,
        force_model,
        max_step_s: 1e-3,
        sensors: SensorSpec::default(),
        limits: flexhil_plant::ModelLimits::NONE,
    }
}

fn bench(c: &mut Criterion) {
    let compliant = ContactModel::Compliant {
        stiffness_n_per_m: 2e4,
        damping_n_s_per_m: 50.0,
    };
    for (name, contact, fm) in [
        ("rigid_paper", ContactModel::Rigid, ForceModel::Paper),
        ("rigid_physical", ContactModel::Rigid, ForceModel::Physical),
        ("compliant_physical", compliant, ForceModel::Physical),
        ("none", ContactModel::None, ForceModel::Physical),
    ] {
        let (mut p, _) = AnyPlant::new(&spec(contact, fm)).unwrap();
        p.place_on_surface(0.4, 0.1, 0.0).unwrap();
        let mut k = 0u64;
        c.bench_function(&format!("plant_step_1ms_{name}"), |b| {
            b.iter(|| {
                k += 1;
                let tau = [0.01 * ((k % 100) as f64 - 50.0) * 1e-2, 0.0];
                black_box(p.advance(1e-3, black_box(tau)))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
