//! Ctrl-C (SIGINT to `flexhil run`) stops every process cleanly and leaves nothing behind.

use crate::common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn sigint_stops_the_set_and_leaves_no_process_and_no_shared_memory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("sig");
    let mut child = Command::new(bin("flexhil"))
        .args([
            "run",
            "--duration",
            "60",
            "--no-rt",
            "--domain",
            &d,
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // wait until the plant is ticking (its log exists and the children run)
    let t = Instant::now();
    while processes_with(&d).len() < 4 && t.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(1500));
    // the launcher and its three children
    assert_eq!(processes_with(&d).len(), 4, "{:?}", processes_with(&d));
    signal(child.id() as i32, libc::SIGINT);
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "flexhil run did not stop"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let o = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        matches!(status.code(), Some(0 | 3)),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("stopped early by Ctrl-C"), "{stdout}");
    assert!(
        processes_with(&d).is_empty(),
        "left: {:?}",
        processes_with(&d)
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
    // the children shut down cleanly and wrote their reports
    let plant = report(&out, "timing-driver.json");
    assert!(counter(&plant, "samples_published") > 500);
    assert_eq!(report(&out, "recorder.json")["total_gaps"], 0);
}
