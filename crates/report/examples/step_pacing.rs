//! Why is the controller step slower at 1 kHz than at 10 kHz? The default scenario's law,
//! fed a recorded closed-loop trajectory, each step timed alone (CLOCK_MONOTONIC around
//! `step`), paced at each rate in three ways:
//!
//! - `sleep`: an absolute sleep to each tick (the controller process's idle between samples);
//! - `spin`: busy-waiting to each tick (no idle: the CPU never sleeps, caches stay warm);
//! - `spin+evict`: busy-waiting, then 8 MiB written before each step (caches cold, no idle).
//!
//! `sleep` ≈ `spin+evict` ≫ `spin` says cold caches; `sleep` ≫ both says the idle itself
//! (C-states, the VM's vCPU descheduled, the frequency). Run as root for SCHED_FIFO 70 (the
//! controller's priority):
//!
//! ```sh
//! cargo run --profile tests -p flexhil-report --example step_pacing -- 4
//! ```

use flexhil_control::Controller as _;
use flexhil_core::signals::{CommandOutcome, DriveState, Measurement};

/// The closed-loop trajectory: the arm and the law at 1 ms, `n` measurements.
fn trajectory(s: &flexhil_scenario::config::Scenario, n: usize) -> Vec<Measurement> {
    let (mut arm, hold) = flexhil_scenario::arm::build_arm(s).expect("the default arm builds");
    let mut c = flexhil_assembly::controller(s, Some(arm.truth().theta_rad), hold);
    let dt = s.timing.control_period_s;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = arm.truth();
        let mut m = arm.measure_truth(&t);
        m.t_s = k as f64 * dt;
        m.drive_state = DriveState::Active;
        m.command = CommandOutcome::Applied;
        let cmd = c.step(&m);
        arm.step(dt, cmd.tau_n_m);
        out.push(m);
    }
    out
}

#[derive(Clone, Copy, PartialEq)]
enum Pace {
    Sleep,
    Spin,
    SpinEvict,
}

/// Each step's time, ns, at `period_ns` paced by `pace`.
fn paced(
    s: &flexhil_scenario::config::Scenario,
    ms: &[Measurement],
    period_ns: u64,
    pace: Pace,
) -> Vec<u64> {
    let (arm, hold) = flexhil_scenario::arm::build_arm(s).expect("the default arm builds");
    let mut c = flexhil_assembly::controller(s, Some(arm.truth().theta_rad), hold);
    let mut junk = vec![0u8; 8 << 20];
    let mut times = Vec::with_capacity(ms.len());
    let t0 = flexhil_rt::now_ns() + 10_000_000;
    for (k, m) in ms.iter().enumerate() {
        let due = t0 + k as u64 * period_ns;
        if pace == Pace::Sleep {
            flexhil_rt::sleep_until_ns(due);
        } else {
            while flexhil_rt::now_ns() < due {
                std::hint::spin_loop();
            }
        }
        if pace == Pace::SpinEvict {
            for b in junk.iter_mut().step_by(64) {
                *b = b.wrapping_add(1);
            }
        }
        let a = flexhil_rt::now_ns();
        let cmd = c.step(m);
        let b = flexhil_rt::now_ns();
        std::hint::black_box(cmd);
        times.push(b - a);
    }
    std::hint::black_box(&junk);
    times
}

fn pct(v: &mut [u64], p: f64) -> f64 {
    v.sort_unstable();
    v[((v.len() - 1) as f64 * p).round() as usize] as f64 * 1e-3
}

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(4.0);
    let _rt = flexhil_rt::apply(&flexhil_rt::RtOptions {
        fifo_priority: Some(70),
        mlockall: true,
        ..Default::default()
    });
    let s = flexhil_scenario::config::Scenario::default();
    println!(
        "| rate | pacing | steps | p50 (µs) | p99 (µs) | p99.9 (µs) |\n|---|---|---|---|---|---|"
    );
    for rate in [1000u64, 10_000] {
        let n = (seconds * rate as f64) as usize;
        let ms = trajectory(&s, n);
        for (pace, name) in [
            (Pace::Sleep, "sleep"),
            (Pace::Spin, "spin"),
            (Pace::SpinEvict, "spin+evict"),
        ] {
            let mut t = paced(&s, &ms, 1_000_000_000 / rate, pace);
            println!(
                "| {rate} Hz | {name} | {n} | {:.2} | {:.2} | {:.2} |",
                pct(&mut t, 0.5),
                pct(&mut t, 0.99),
                pct(&mut t, 0.999)
            );
        }
    }
}
