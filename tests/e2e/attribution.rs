//! Why each late tick was late, through the real binaries: a controller stopped for 40 ms
//! (SIGSTOP) misses every deadline of the stall, and `flexhil run`'s summary and `flexhil
//! report` put those misses on the stage that used the budget — the sample waiting for the
//! controller — not on the driver or the machine.

use crate::common::*;
use std::time::{Duration, Instant};

/// The controller process of domain `d`.
fn controller_pid(d: &str) -> i32 {
    let t = Instant::now();
    loop {
        let found = processes_with(d).into_iter().find(|p| {
            std::fs::read(format!("/proc/{p}/cmdline")).is_ok_and(|c| {
                c.starts_with(b"/") && String::from_utf8_lossy(&c).contains("controller\0")
            })
        });
        if let Some(p) = found {
            return p as i32;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "no controller of {d}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The count before `what` on the summary's `misses by stage:` line (0 when not named).
fn misses_put_on(summary: &str, what: &str) -> u64 {
    let line = summary
        .lines()
        .find(|l| l.starts_with("misses by stage: "))
        .unwrap_or_else(|| panic!("no breakdown in\n{summary}"));
    line.trim_start_matches("misses by stage: ")
        .split(", ")
        .find_map(|part| {
            part.strip_suffix(what).or_else(|| {
                part.split_once(" (")
                    .and_then(|(p, _)| p.strip_suffix(what))
            })
        })
        .map_or(0, |n| n.trim().parse().unwrap())
}

#[test]
fn a_stopped_controller_is_named_as_the_stage_that_used_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("attr");
    let run = spawn_run(&["--duration", "4"], &d, &out);
    let pid = controller_pid(&d);
    std::thread::sleep(Duration::from_millis(2000));
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(40));
    signal(pid, libc::SIGCONT);
    let o = run.wait_with_output().unwrap();
    assert_completed(&o);
    let summary = String::from_utf8_lossy(&o.stdout);
    // 40 ticks had no answer; the machine's own stalls may add some of their own, and a
    // loaded machine's stall inside the stop takes some of them (both processes' stamps then
    // show it): most are still the controller's
    let on_controller = misses_put_on(&summary, "sample to controller");
    let stalled = misses_put_on(&summary, "the machine stalled");
    assert!(
        on_controller >= 20 && on_controller + stalled >= 30,
        "{summary}"
    );
    assert!(summary.contains("machine limit"), "{summary}");
    // the recording's channel of misses: one message per miss, on the stage the summary
    // names, each at its tick on the timeline
    let mcap = out.join("run.mcap");
    let topic = flexhil_runfolder::attribution::channel::TOPIC;
    let misses = flexhil_runfolder::recording::messages(&mcap, topic).unwrap();
    let on = |what: &str| {
        misses
            .iter()
            .filter(|m| m["kind"] == "miss" && m["cause"] == what)
            .count() as u64
    };
    assert_eq!(on("sample to controller"), on_controller, "{misses:?}");
    assert_eq!(on("the machine stalled"), stalled, "{misses:?}");
    let sensor_times = flexhil_runfolder::recording::log_times(&mcap, "flexhil/sensor").unwrap();
    let miss_times = flexhil_runfolder::recording::log_times(&mcap, topic).unwrap();
    let (first, last) = (sensor_times[0], *sensor_times.last().unwrap());
    assert!(
        miss_times.iter().all(|t| (first..=last).contains(t)),
        "each miss at its own tick on the run's timeline"
    );

    let rep = dir.path().join("report");
    let r = flexhil(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.contains("### Why the late ticks were late"), "{md}");
    assert!(md.contains("| sample to controller | "), "{md}");
    assert!(
        md.contains("(superseded)"),
        "the stalled samples were never answered: {md}"
    );
    for f in ["timing-worst-ticks.png", "timing-worst-ticks.svg"] {
        assert!(rep.join(f).is_file(), "{f}");
    }
}
