//! What the recorder spends on one tick's messages (a sensor sample, its command with its
//! latency, the controller's telemetry and the ground truth: four messages, encoded, chunked
//! and compressed as `run.mcap` is), recorded as ROS 2 CDR (today's channels) and as JSON
//! (the channels of a recording made before CDR, and the live view's encoding). The figures
//! are in docs/performance.md. Run: `cargo bench --profile tests -p flexhil-runfolder`.
use criterion::{criterion_group, criterion_main, Criterion};
use flexhil_runfolder::recording::channels::{self, RecordedCommand};
use flexhil_runfolder::recording::{Channel, Recording};
use flexhil_wire::channels::ChannelKind;
use flexhil_wire::{GroundTruthSample, SensorSample, TelemetrySample, TorqueCommandSample};
use std::hint::black_box;

const KINDS: [ChannelKind; 4] = [
    ChannelKind::Sensor,
    ChannelKind::Command,
    ChannelKind::Telemetry,
    ChannelKind::Truth,
];

/// A recording in `dir` with the four channels, CDR or JSON.
fn open(dir: &std::path::Path, cdr: bool) -> (Recording, Vec<Channel>) {
    let mut rec = Recording::create(&dir.join(format!("bench-{cdr}.mcap"))).unwrap();
    let chs = KINDS
        .iter()
        .map(|k| {
            if cdr {
                channels::open(&mut rec, *k).unwrap()
            } else {
                let row = k.row();
                let schema = channels::schema_of(*k).unwrap();
                rec.channel_with_schema(row.topic, row.type_name, &schema)
                    .unwrap()
            }
        })
        .collect();
    (rec, chs)
}

/// One tick of a run, its numbers moving as a run's do (a constant would compress away).
fn tick(rec: &mut Recording, chs: &[Channel], i: u64) {
    let x = (i as f64 * 1e-3).sin();
    let s = SensorSample {
        seq: i,
        t_mono_ns: i * 100_000,
        theta_rad: [x, 0.5 * x],
        dtheta_rad_per_s: [x.cos(), -x],
        ..SensorSample::default()
    };
    let c = RecordedCommand {
        command: TorqueCommandSample {
            seq: i,
            answers_seq: i,
            t_send_ns: i * 100_000 + 7_000,
            tau_n_m: [3.0 * x, -x],
            ..TorqueCommandSample::default()
        },
        sensor_to_command_ns: Some(7_000 + i % 97),
    };
    let t = TelemetrySample {
        seq: i,
        e_rad: [x * 1e-3, -x * 1e-3],
        learning_rate: [x; 6],
        ..TelemetrySample::default()
    };
    let g = GroundTruthSample {
        seq: i,
        theta_rad: [x, 0.5 * x],
        q_m: [x * 1e-3; 4],
        tip_xy_m: [x, 1.0 - x],
        ..GroundTruthSample::default()
    };
    let at = i * 100_000;
    rec.write(chs[0], at, &s).unwrap();
    rec.write(chs[1], at, &c).unwrap();
    rec.write(chs[2], at, &t).unwrap();
    rec.write(chs[3], at, &g).unwrap();
}

/// The bytes of one sensor sample and one recorded command, as CDR and as JSON (uncompressed).
fn sizes() {
    let s = SensorSample {
        theta_rad: [0.123456789, -1.5e-3],
        t_mono_ns: 1_234_567_890_123,
        ..SensorSample::default()
    };
    let c = RecordedCommand {
        command: TorqueCommandSample {
            tau_n_m: [2.5e-3 + 1.0 / 3.0, -0.577215664],
            ..TorqueCommandSample::default()
        },
        sensor_to_command_ns: Some(31_337),
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    flexhil_runfolder::recording::cdr::to_cdr(&s, &mut a).unwrap();
    flexhil_runfolder::recording::to_json(&s, &mut b).unwrap();
    println!(
        "sensor sample: {} bytes CDR, {} bytes JSON",
        a.len(),
        b.len()
    );
    flexhil_runfolder::recording::cdr::to_cdr(&c, &mut a).unwrap();
    b.clear();
    flexhil_runfolder::recording::to_json(&c, &mut b).unwrap();
    println!(
        "recorded command: {} bytes CDR, {} bytes JSON",
        a.len(),
        b.len()
    );
}

fn bench(c: &mut Criterion) {
    sizes();
    let dir = std::env::temp_dir().join(format!("flexhil-bench-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, cdr) in [("record_tick_cdr", true), ("record_tick_json", false)] {
        let (mut rec, chs) = open(&dir, cdr);
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                tick(&mut rec, &chs, black_box(i));
                i += 1;
            })
        });
        rec.finish().unwrap();
        let bytes = std::fs::metadata(dir.join(format!("bench-{cdr}.mcap")))
            .unwrap()
            .len();
        println!(
            "{name}: {i} ticks, {:.1} bytes per tick on disk",
            bytes as f64 / i as f64
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // the encoding alone, the sensor sample (what the writer adds is the rest)
    let s = SensorSample {
        theta_rad: [0.1, 0.2],
        ..SensorSample::default()
    };
    let mut buf = Vec::with_capacity(1024);
    c.bench_function("encode_sensor_cdr", |b| {
        b.iter(|| flexhil_runfolder::recording::cdr::to_cdr(black_box(&s), &mut buf).unwrap())
    });
    c.bench_function("encode_sensor_json", |b| {
        b.iter(|| {
            buf.clear();
            flexhil_runfolder::recording::to_json(black_box(&s), &mut buf).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
