//! Processes the launcher did not start joining a live run's domain — a second controller, an
//! observer recorder, the operator's `flexhil fault reset`, the outsider test double
//! answering every sample — one after another, twenty times (`flexhil bench join`): the loop
//! goes on through every join. Generous bounds (the CI machine has 2 cores and is noisy, and
//! stalls for milliseconds now and then with nothing joining); the figures are in
//! docs/performance.md, the mechanism is held by crates/rt/tests/lock.rs.

use crate::common::*;
use flexhil_report::jitter::join::{bench, JoinOptions};

/// The scenario's hold (`hil.deadline.hold_ticks` 3 at 1 ms): a gap past it is a safe action.
const HOLD_US: f64 = 3000.0;

#[test]
fn twenty_joins_cost_the_loop_no_more_than_the_machines_own_stalls() {
    let dir = tempfile::tempdir().unwrap();
    let rogue = format!(
        "{} --commands 0,0 --seconds 0.2",
        example("rogue").display()
    );
    let o = JoinOptions {
        joins: 20,
        every_s: 1.5,
        config: None,
        no_rt: false,
        out: dir.path().to_path_buf(),
        bin_dir: bin("flexhil").parent().unwrap().to_path_buf(),
        domain: Some(domain("join")),
        extra: vec![rogue],
    };
    let b = bench(&o).unwrap_or_else(|e| panic!("the join bench: {e}"));
    let table = format!("{b}\n{}", b.detail());
    assert_eq!(b.rows.len(), 20, "every join measured:\n{table}");
    for kind in 0..4 {
        assert_eq!(
            b.rows.iter().filter(|r| r.join.joiner == kind).count(),
            5,
            "each joiner five times:\n{table}"
        );
    }
    // before the fix a join cost the driver ~1 ms on its real-time thread, 10 ms under load;
    // the machine alone stalls past the hold now and then (up to 20 ms seen in a quiet
    // window beside a loaded build): the joins' windows are judged against the quiet ones
    let over = |quiet: bool| {
        b.rows
            .iter()
            .filter(|r| if quiet { r.quiet } else { r.joined }.driver_gap_us > HOLD_US)
            .count()
    };
    assert!(
        over(false) <= over(true) + 2,
        "{} joins stalled the driver past the hold, {} quiet windows:\n{table}",
        over(false),
        over(true)
    );
    // in the same terms: a join that cost the loop shows in most of the twenty windows, one
    // stall of the machine (11 ms once, on the CI machine beside the other tests) in one
    let safe = |quiet: bool| {
        b.rows
            .iter()
            .filter(|r| if quiet { r.quiet } else { r.joined }.safe > 0)
            .count()
    };
    assert!(
        safe(false) <= safe(true) + 2,
        "{} join windows held a safe action ({} samples), {} quiet windows:\n{table}",
        safe(false),
        b.safe_in_joins(),
        safe(true)
    );
    assert!(
        b.median_gap_us() < HOLD_US,
        "the joins' median gap:\n{table}"
    );
    assert!(
        shm_files(&domain("join")).is_empty(),
        "the domain is left clean"
    );
}

#[test]
fn an_observer_that_outlives_the_run_leaves_only_what_the_note_says() {
    let d = domain("joinobs");
    let dir = tempfile::tempdir().unwrap();
    let run = spawn_run(&["--duration", "2"], &d, &dir.path().join("run"));
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let mut observer = std::process::Command::new(example("rogue"))
        .args(["--domain", &d, "--observe", "--seconds", "4"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("the observer starts");
    let o = run.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let note = text
        .lines()
        .find(|l| l.starts_with("note:") && l.contains("keeps it open"))
        .unwrap_or_else(|| panic!("no note of the observer's files:\n{text}"));
    assert!(
        note.contains("all but iceoryx2's node counter (…global_mgmt) go when it leaves"),
        "{note}"
    );
    assert!(observer.wait().unwrap().success());
    let left = shm_files(&d);
    assert!(
        left.len() == 1 && left[0].ends_with(".global_mgmt"),
        "once the observer left, only its node counter, as the note said: {left:?}"
    );
    let clean = flexhil(&["clean", "--domain", &d]);
    assert!(clean.status.success(), "{clean:?}");
    assert!(shm_files(&d).is_empty(), "flexhil clean removes it");
}
