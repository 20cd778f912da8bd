//! The summary and the exit code of made-up outcomes.

use crate::*;
use flexhil_rt::timing::TimingReport;
use flexhil_rt::Outcome as _;
use flexhil_runfolder::recorder_report::RecorderReport;
use flexhil_wire::service;
use std::path::PathBuf;

fn outcome(timing: Vec<TimingReport>) -> RunOutcome {
    RunOutcome {
        domain: "d".into(),
        out: PathBuf::from("/tmp/x"),
        children: Vec::new(),
        timing,
        recorder: None,
        figures: None,
        leftover_files: Vec::new(),
        interrupted: false,
        stop_signal: 0,
        restarts: Vec::new(),
        period_s: 1e-3,
        events: EventCounts::default(),
        parameter_lines: Vec::new(),
        warnings: Vec::new(),
        recording: None,
        recovered: None,
        recorded: false,
        outsiders: Vec::new(),
        operators: Vec::new(),
        observers: Vec::new(),
        identity: Default::default(),
        left_with: Vec::new(),
        recovery_failed: None,
        missing_reports: Vec::new(),
        disk_full: false,
        driver_told_faults: false,
        realtime: Vec::new(),
        shadow: None,
        live_url: None,
    }
}

#[test]
fn failed_sends_and_receives_are_faults_of_the_run_and_said() {
    assert_eq!(outcome(Vec::new()).exit_code(), 0);
    let mut c = TimingReport::new("controller", &[]);
    c.counters = vec![("send_failures".into(), 4), ("receive_failures".into(), 2)];
    let mut d = TimingReport::new("plant-emulator", &[]);
    d.counters = flexhil_rt::timing::DriverCounters::VERDICT
        .iter()
        .map(|n| (n.to_string(), u64::from(*n == "send_failures")))
        .collect();
    let o = outcome(vec![d, c]);
    let f = o.faults();
    assert_eq!((f.send_failures, f.receive_failures), (5, 2));
    assert_eq!(o.exit_code(), 3);
    let text = o.to_string();
    assert!(text.contains("  - 5 iceoryx2 sends failed"), "{text}");
    assert!(text.contains("  - 2 iceoryx2 receives failed"), "{text}");
}

#[test]
fn a_drive_fault_points_to_driver_log_only_when_the_driver_wrote_of_it() {
    let mut o = outcome(Vec::new());
    o.events.drive_faults = 1;
    let text = o.to_string();
    assert!(
        text.contains("1 drive faults (torque off; driver.log says nothing of them"),
        "{text}"
    );
    assert!(!text.contains("in driver.log"), "{text}");
    o.driver_told_faults = true;
    let text = o.to_string();
    assert!(
        text.contains("1 drive faults (torque off; the driver's account is in driver.log)"),
        "{text}"
    );
}

#[test]
fn a_run_without_ground_truth_says_it_has_no_figures_rather_than_zeros() {
    let mut o = outcome(Vec::new());
    o.recorder = Some(RecorderReport {
        streams: vec![flexhil_runfolder::recorder_report::StreamCount {
            topic: service::TRUTH.into(),
            ..Default::default()
        }],
        ..Default::default()
    });
    let text = o.to_string();
    assert!(
        text.contains("figures of merit: none (the driver published no ground truth"),
        "{text}"
    );
    assert!(!text.contains("max |e1|"), "{text}");
}

#[test]
fn files_kept_by_an_observer_are_no_failure_but_a_leak_is() {
    let mut o = outcome(Vec::new());
    o.leftover_files = vec![PathBuf::from("/dev/shm/flexhil_d_x")];
    assert_eq!(o.exit_code(), 1, "a leak");
    o.left_with = vec![flexhil_wire::domain::LiveNode {
        pid: 42,
        name: "watcher".into(),
        executable: "python3".into(),
    }];
    assert_eq!(o.exit_code(), 0);
    assert!(o.to_string().contains("stay while pid 42 (python3"), "{o}");
    assert!(o.to_string().contains("they go when it leaves"), "{o}");
}

#[test]
fn an_observers_note_says_the_node_counter_outlives_it() {
    let mut o = outcome(Vec::new());
    o.leftover_files = vec![
        PathBuf::from("/dev/shm/flexhil_d_0123_node.0_10_0.global_mgmt"),
        PathBuf::from("/dev/shm/flexhil_d_4567_89.dynamic"),
    ];
    o.left_with = vec![flexhil_wire::domain::LiveNode {
        pid: 42,
        name: "rogue".into(),
        executable: "rogue".into(),
    }];
    let text = o.to_string();
    assert!(
        text.contains(
            "note: 2 files of domain d stay while pid 42 (rogue, node \"rogue\") keeps it open; \
             all but iceoryx2's node counter (…global_mgmt) go when it leaves; `flexhil clean \
             --domain d` removes that one after"
        ),
        "{text}"
    );
    assert!(!text.contains("they go when"), "{text}");
}

#[test]
fn shared_memory_left_behind_is_said_in_words_with_where_and_how_to_clean() {
    let mut o = outcome(Vec::new());
    o.leftover_files = vec![
        PathBuf::from("/dev/shm/iox2_d_a.dynamic"),
        PathBuf::from("/dev/shm/iox2_d_b.data"),
        PathBuf::from("/tmp/iceoryx2/d/c.service"),
    ];
    let text = o.to_string();
    assert!(
        text.contains(
            "warning: 3 shared-memory files of domain d were left after the run \
             (in /dev/shm: iox2_d_a.dynamic, iox2_d_b.data; in /tmp/iceoryx2/d: c.service); \
             remove them with `flexhil clean --domain d`"
        ),
        "{text}"
    );
    assert!(!text.contains("[\""), "no Debug print: {text}");
}

#[test]
fn the_fault_lines_are_what_the_summary_lists_under_faults() {
    let mut o = outcome(Vec::new());
    assert!(o.fault_lines().is_empty());
    assert!(!o.to_string().contains("faults:"));
    o.events.safe_actions = 2;
    o.missing_reports = vec!["recorder.json"];
    let lines = o.fault_lines();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(
        lines[0].starts_with("2 safe-action engagements"),
        "{lines:?}"
    );
    assert_eq!(
        lines[1],
        "reports missing or incomplete: recorder.json (see the processes' logs)"
    );
    let listed: String = lines.iter().map(|l| format!("  - {l}\n")).collect();
    assert!(o.to_string().contains(&format!("faults:\n{listed}")), "{o}");
}

#[test]
fn a_drivers_report_with_a_misnamed_counter_is_a_fault_never_a_zero() {
    let mut d = TimingReport::new("my-drive", &[]);
    d.counters = flexhil_rt::timing::DriverCounters::VERDICT
        .iter()
        .map(|n| match *n {
            "safe_action_engagements" => ("safe_actions".to_string(), 7),
            n => (n.to_string(), 0),
        })
        .collect();
    let o = outcome(vec![d]);
    assert_eq!(o.exit_code(), 3);
    let text = o.to_string();
    assert!(
        text.contains("unknown counters safe_actions")
            && text.contains("missing counters safe_action_engagements"),
        "{text}"
    );
}
