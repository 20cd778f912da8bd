//! The drive's lifecycle through the real binaries: samples while inactive at the initial
//! pose, activation on on-time commands (the run's t = 0), and bumpless recovery after
//! controller stalls of 20 ms and 200 ms (SIGSTOP/SIGCONT), measured from the MCAP.

use crate::common::*;
use serde_json::Value;
use std::time::{Duration, Instant};

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"))
}

/// The controller process of domain `d`.
fn controller_pid(d: &str) -> i32 {
    let t = Instant::now();
    loop {
        let pids: Vec<u32> = processes_with(d)
            .into_iter()
            .filter(|p| {
                std::fs::read(format!("/proc/{p}/cmdline"))
                    .map(|c| {
                        c.starts_with(b"/") && String::from_utf8_lossy(&c).contains("controller\0")
                    })
                    .unwrap_or(false)
            })
            .collect();
        if let Some(p) = pids.first() {
            return *p as i32;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "no controller of {d}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stall(pid: i32, ms: u64) {
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(ms));
    signal(pid, libc::SIGCONT);
}

#[test]
fn the_drive_activates_at_the_initial_pose_and_recovers_from_stalls_without_overshoot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("life");
    let run = spawn_run(&["--duration", "6"], &d, &out);
    let pid = controller_pid(&d);
    std::thread::sleep(Duration::from_millis(2000));
    stall(pid, 20);
    std::thread::sleep(Duration::from_millis(1500));
    stall(pid, 200);
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    // the 200 ms stall engages the safe action: a fault of the run, said at the top (exit 3)
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    assert!(stdout.contains("safe-action engagements"), "{stdout}");

    let mcap = out.join("run.mcap");
    let sensor = flexhil_runfolder::recording::messages(&mcap, "flexhil/sensor").unwrap();
    let truth = flexhil_runfolder::recording::messages(&mcap, "flexhil/truth").unwrap();
    let events = flexhil_runfolder::recording::messages(&mcap, "flexhil/events").unwrap();
    assert_eq!(sensor.len(), truth.len());

    // inactive first: initial pose held, nothing applied, t = 0
    let first_active = sensor
        .iter()
        .position(|s| u(s, "drive_state") == 2)
        .expect("the drive activated");
    assert!(
        first_active >= 20,
        "activation after 20 on-time commands: {first_active}"
    );
    for (s, t) in sensor[..first_active].iter().zip(&truth) {
        assert_eq!(u(s, "drive_state"), 1, "{s}");
        assert_eq!(u(s, "command"), 0, "{s}");
        assert_eq!(f(s, "t_s"), 0.0);
        assert_eq!(
            t["theta_rad"], truth[0]["theta_rad"],
            "the brakes hold the arm"
        );
    }
    assert_eq!(
        u(&sensor[first_active], "command"),
        1,
        "the activating command is applied"
    );
    let t1 = f(&sensor[first_active], "t_s");
    assert!(
        t1 > 0.0 && t1 < 0.01,
        "t = 0 is the activation: first active sample at {t1} s"
    );
    assert!(
        events.iter().any(|e| u(e, "kind") == 10),
        "an Activated event"
    );
    // the 200 ms stall is a safe action: its events carry what the contract's table says
    // (`DeadlineMiss` 1, `SafeAction` 0)
    let value_of = |kind: u64| -> Vec<f64> {
        events
            .iter()
            .filter(|e| u(e, "kind") == kind)
            .map(|e| f(e, "value"))
            .collect()
    };
    let (misses, safe) = (value_of(3), value_of(4));
    assert!(
        !misses.is_empty() && misses.iter().all(|&v| v == 1.0),
        "{misses:?}"
    );
    assert!(
        !safe.is_empty() && safe.iter().all(|&v| v == 0.0),
        "{safe:?}"
    );

    // the contact force at the first active tick against the offline simulator's
    let csv = dir.path().join("sim.csv");
    let sim = flexhil(&[
        "sim",
        "--duration",
        "0.01",
        "--config",
        out.join("config.toml").to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(sim.status.success());
    let mut rd = csv::Reader::from_path(&csv).unwrap();
    let col = rd
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "contact_force")
        .unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let sim_f: f64 = rows[1][col].parse().unwrap();
    let hil_f = f(&truth[first_active], "contact_force_n");
    eprintln!("first active tick: f_n HIL {hil_f:.4} N, offline {sim_f:.4} N");
    assert!(
        (hil_f - sim_f).abs() < 0.5,
        "HIL {hil_f} vs offline {sim_f}"
    );

    // episodes of commands not applied, and the force over the 1 s after each
    let mut episodes = Vec::new(); // (first index not applied, first index applied again)
    let mut start = None;
    for (i, s) in sensor.iter().enumerate().skip(first_active) {
        match (u(s, "command") == 1, start) {
            (false, None) => start = Some(i),
            (true, Some(a)) => {
                episodes.push((a, i));
                start = None;
            }
            _ => {}
        }
    }
    let long: Vec<_> = episodes.iter().filter(|(a, b)| b - a >= 15).collect();
    eprintln!("episodes (start, end): {episodes:?}");
    assert!(long.len() >= 2, "both stalls seen: {episodes:?}");
    assert!(
        long.iter().any(|(a, b)| b - a >= 150),
        "the 200 ms stall: {episodes:?}"
    );
    let f_d = 10.0;
    for &(a, b) in &episodes {
        let end = (b + 1000).min(truth.len());
        let peak = truth[b..end]
            .iter()
            .map(|t| f(t, "contact_force_n"))
            .fold(f64::NEG_INFINITY, f64::max);
        eprintln!(
            "episode {a}..{b} ({} ticks): peak f_n after recovery {peak:.4} N",
            b - a
        );
        assert!(peak <= f_d + 1.0, "overshoot after {a}..{b}: {peak} N");
        // held, then the safe action, flagged in the status bits
        for s in &sensor[a..b] {
            let (c, st) = (u(s, "command"), u(s, "status"));
            assert!(
                (c == 2 && st & (1 << 5) != 0) || (c == 3 && st & (1 << 4) != 0),
                "{s}"
            );
        }
    }
    assert!(shm_files(&d).is_empty());
    assert!(processes_with(&d).is_empty());
}
