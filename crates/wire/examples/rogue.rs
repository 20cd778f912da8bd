//! A test double: a process the launcher did not start, speaking the run's services.
//!
//! `rogue --domain D [--commands T1,T2] [--sensor plausible|nan|huge] [--parameter CODE=VALUE]
//! [--observe] [--seconds S] [--poll-us N]`
//!
//! - `--commands T1,T2`: answer every sensor sample of the domain with this torque, polling
//!   every `--poll-us` (default 20 µs): faster than the controller's wake-up, so that it would
//!   win every race a first-come binding can lose;
//! - `--sensor KIND`: publish a copy of every real sensor sample (same `seq`), altered
//!   (`plausible`: 0.05 rad and 5 N off; `nan`; `huge`: 1e200), and ring the doorbell;
//! - `--parameter CODE=VALUE`: publish a live parameter change (`flexhil_wire::parameter`'s
//!   code) every 10 ms, as if it were the run's live view;
//! - `--observe`: only subscribe (a passive observer), and stay until killed or `--seconds`.
//!
//! It stops on SIGTERM/SIGINT (default action) or after `--seconds` (default 60).

use flexhil_wire::ports;
use flexhil_wire::{service, ParameterSample, SensorSample, TorqueCommandSample, WIRE_VERSION};
use std::time::{Duration, Instant};

struct Args {
    domain: String,
    commands: Option<[f64; 2]>,
    sensor: Option<String>,
    parameter: Option<(u32, f64)>,
    seconds: f64,
    poll_us: u64,
}

fn args() -> Args {
    let mut a = Args {
        domain: String::new(),
        commands: None,
        sensor: None,
        parameter: None,
        seconds: 60.0,
        poll_us: 20,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || it.next().unwrap_or_else(|| panic!("{k} needs a value"));
        match k.as_str() {
            "--domain" => a.domain = v(),
            "--commands" => {
                let t: Vec<f64> = v().split(',').map(|x| x.parse().unwrap()).collect();
                a.commands = Some([t[0], t[1]]);
            }
            "--sensor" => a.sensor = Some(v()),
            "--parameter" => {
                let v = v();
                let (c, x) = v.split_once('=').expect("CODE=VALUE");
                a.parameter = Some((c.parse().unwrap(), x.parse().unwrap()));
            }
            "--observe" => {}
            "--seconds" => a.seconds = v().parse().unwrap(),
            "--poll-us" => a.poll_us = v().parse().unwrap(),
            other => panic!("unknown argument {other}"),
        }
    }
    a
}

fn altered(s: &SensorSample, kind: &str) -> SensorSample {
    let mut f = *s;
    match kind {
        "plausible" => {
            f.theta_rad[0] += 0.05;
            f.tip_force_axial_n += 5.0;
        }
        "nan" => {
            f.theta_rad = [f64::NAN; 2];
            f.dtheta_rad_per_s = [f64::NAN; 2];
            f.tip_deflection_m = f64::NAN;
            f.tip_force_axial_n = f64::NAN;
        }
        _ => {
            f.theta_rad = [1e200; 2];
            f.dtheta_rad_per_s = [1e200; 2];
            f.tip_deflection_m = 1e200;
            f.tip_force_axial_n = 1e200;
        }
    }
    f
}

fn main() {
    let a = args();
    let node = ports::node(&a.domain, "rogue").expect("a node in the domain");
    let sensor = ports::subscriber::<SensorSample>(&node, service::SENSOR, 16).unwrap();
    let command = a
        .commands
        .map(|_| ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap());
    let fake = a
        .sensor
        .as_ref()
        .map(|_| ports::publisher::<SensorSample>(&node, service::SENSOR).unwrap());
    let doorbell = a
        .sensor
        .as_ref()
        .map(|_| ports::notifier(&node, service::SENSOR_READY).unwrap());
    let own = fake.as_ref().map(|p| p.id().value());
    let changer = a
        .parameter
        .map(|_| ports::publisher::<ParameterSample>(&node, service::PARAMETERS).unwrap());
    let (mut changes, mut last_change) = (0u64, Instant::now());
    let end = Instant::now() + Duration::from_secs_f64(a.seconds);
    let (mut answered, mut faked, mut seq) = (0u64, 0u64, 0u64);
    // copies of new samples only (other rogues' copies carry the same seq)
    let mut copied: Option<u64> = None;
    while Instant::now() < end {
        if let (Some(p), Some((code, value))) = (&changer, a.parameter) {
            if last_change.elapsed() >= Duration::from_millis(10) {
                let c = ParameterSample {
                    version: WIRE_VERSION,
                    parameter: code,
                    seq: changes,
                    t_mono_ns: flexhil_rt::now_ns(),
                    value,
                };
                if ports::send(p, c).is_ok() {
                    changes += 1;
                }
                last_change = Instant::now();
            }
        }
        while let Ok(Some(s)) = sensor.receive() {
            if Some(s.origin().value()) == own {
                continue;
            }
            if let (Some(p), Some(tau)) = (&command, a.commands) {
                let c = TorqueCommandSample {
                    version: WIRE_VERSION,
                    status: 0,
                    seq,
                    answers_seq: s.seq,
                    t_recv_ns: s.t_mono_ns,
                    t_send_ns: flexhil_rt::now_ns(),
                    tau_n_m: tau,
                };
                seq += 1;
                if ports::send(p, c).is_ok() {
                    answered += 1;
                }
            }
            if let (Some(p), Some(kind)) = (&fake, &a.sensor) {
                if copied.is_some_and(|c| s.seq <= c) {
                    continue;
                }
                copied = Some(s.seq);
                if ports::send(p, altered(&s, kind)).is_ok() {
                    faked += 1;
                }
                if let Some(n) = &doorbell {
                    let _ = n.notify();
                }
            }
        }
        std::thread::sleep(Duration::from_micros(a.poll_us));
    }
    eprintln!("rogue: {answered} commands, {faked} fake samples, {changes} parameter changes");
}
