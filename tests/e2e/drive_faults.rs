//! The runtime fault path end to end, through the real binaries: an encoder fault injected
//! into the emulated drive mid-run (`flexhil fault inject`) takes the torque off on the next
//! cycle, every sample from then on says fault with its code and `command` not applied, the
//! drive stays there by itself, `flexhil fault reset` makes it inactive and the controller's
//! on-time commands activate it again; the launcher names the fault and its code (exit 3).

use crate::common::*;
use std::time::Duration;

fn request(d: &str, args: &[&str]) -> String {
    let o = flexhil(&[&["fault", "--domain", d], args].concat());
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    text
}

#[test]
fn an_injected_encoder_fault_takes_the_torque_off_and_only_a_reset_and_a_new_activation_end_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("dfault");
    let emulator = format!("{} --test-faults", bin("plant-emulator").display());
    let run = spawn_run(
        &["--duration", "5", "--no-rt", "--driver", &emulator],
        &d,
        &out,
    );
    std::thread::sleep(Duration::from_millis(2000));
    let said = request(&d, &["inject", "encoder"]);
    assert!(said.contains("encoder fault (fault code 5)"), "{said}");
    // in fault for a while: it must not leave by itself
    std::thread::sleep(Duration::from_millis(700));
    let said = request(&d, &["reset"]);
    assert!(said.contains("left the fault"), "{said}");
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    eprintln!("{stdout}");
    assert_eq!(
        assert_completed(&o),
        3,
        "a drive fault is a fault of the run"
    );
    let line = stdout
        .lines()
        .find(|l| l.contains("drive fault at"))
        .unwrap_or_else(|| panic!("the fault is named: {stdout}"));
    assert!(
        line.contains("encoder fault (fault code 5)")
            && line.contains("reset at")
            && line.contains("active again at"),
        "{line}"
    );
    // `flexhil fault`, run by hand, is an operator: named, not a process that took the drive
    assert!(
        stdout.contains("operator: pid") && !stdout.contains("a process the run did not start"),
        "{stdout}"
    );

    let mcap = out.join("run.mcap");
    let sensor = flexhil_runfolder::recording::messages(&mcap, "flexhil/sensor").unwrap();
    let truth = flexhil_runfolder::recording::messages(&mcap, "flexhil/truth").unwrap();
    let events = flexhil_runfolder::recording::messages(&mcap, "flexhil/events").unwrap();
    let u = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap();
    let request_ns = events
        .iter()
        .find(|e| u(e, "kind") == 16)
        .map(|e| u(e, "t_mono_ns"))
        .expect("the InjectFault request is recorded");
    let first = sensor
        .iter()
        .position(|s| u(s, "drive_state") == 3)
        .expect("a fault sample");
    let f = &sensor[first];
    assert_eq!(u(f, "fault_code"), 5, "{f}");
    assert_eq!(u(f, "command"), 0, "the fault cycle applies nothing: {f}");
    assert_eq!(u(&sensor[first - 1], "drive_state"), 2, "active before");
    // the fault is on the cycle after the request, at the latest the one after that (the
    // request may arrive while a cycle is under way)
    let after = sensor[..first]
        .iter()
        .filter(|s| u(s, "t_mono_ns") > request_ns)
        .count();
    assert!(after <= 1, "{after} active samples after the request");
    eprintln!(
        "request → fault sample: {:.0} µs, {after} active samples between; seq {} (tick {})",
        (u(f, "t_mono_ns") as f64 - request_ns as f64) * 1e-3,
        u(f, "seq"),
        u(f, "tick")
    );
    // torque off within one tick: the interval ending at the fault sample had none
    let seq = u(f, "seq");
    let at = |q: u64| truth.iter().find(|t| u(t, "seq") == q).unwrap();
    assert_eq!(at(seq)["applied_torque_n_m"], serde_json::json!([0.0, 0.0]));
    // torque on before: the last interval before the fault that applied a command had torque
    // (the one just before may be a safe action's zero torque, if this shared machine
    // stalled the controller there)
    let applied = sensor[..first]
        .iter()
        .rev()
        .find(|s| u(s, "command") == 1)
        .expect("a command applied before the fault");
    let before = at(u(applied, "seq"))["applied_torque_n_m"].clone();
    assert_ne!(before, serde_json::json!([0.0, 0.0]), "torque on before");
    assert!(
        seq - u(applied, "seq") <= 50,
        "the drive applied commands up to the fault: last at seq {}, fault at {seq}",
        u(applied, "seq")
    );
    // every fault sample: command 0, the code; then inactive (code 0), then active again
    let faulted: Vec<_> = sensor[first..]
        .iter()
        .take_while(|s| u(s, "drive_state") == 3)
        .collect();
    eprintln!("{} fault samples", faulted.len());
    assert!(faulted.len() >= 300, "stayed in fault: {}", faulted.len());
    assert!(faulted
        .iter()
        .all(|s| u(s, "command") == 0 && u(s, "fault_code") == 5));
    assert!(faulted.iter().all(|s| {
        let t = at(u(s, "seq"));
        t["applied_torque_n_m"] == serde_json::json!([0.0, 0.0])
    }));
    let rest = &sensor[first + faulted.len()..];
    let inactive = rest.iter().take_while(|s| u(s, "drive_state") == 1).count();
    // a new activation: 20 on-time commands, the first answering the last fault sample (it
    // is taken on the reset cycle)
    assert!(
        inactive >= 19,
        "a new activation: {inactive} inactive samples"
    );
    assert!(rest[..inactive]
        .iter()
        .all(|s| u(s, "fault_code") == 0 && u(s, "command") == 0));
    let back = &rest[inactive];
    assert_eq!(
        (u(back, "drive_state"), u(back, "command")),
        (2, 1),
        "{back}"
    );
    assert!(events
        .iter()
        .any(|e| u(e, "kind") == 10 && u(e, "code") == 2));
    // "see driver.log": the driver's own account of the fault is there
    let log = std::fs::read_to_string(out.join("driver.log")).unwrap();
    let said = log
        .lines()
        .find(|l| l.contains("drive fault on sample"))
        .unwrap_or_else(|| panic!("driver.log:\n{log}"));
    eprintln!("driver.log: {said}");
    assert!(
        said.contains(&format!("drive fault on sample {seq} "))
            && said.contains("encoder fault (fault code 5)")
            && said.contains("reset on sample")
            && said.contains("active again on sample"),
        "{said}"
    );
    let t = report(&out, "timing-driver.json");
    assert_eq!(counter(&t, "drive_faults"), 1);
    assert_eq!(counter(&t, "fault_resets"), 1);
    assert_eq!(counter(&t, "activations"), 2);
    assert_eq!(counter(&t, "last_fault_code"), 5);
    assert!(shm_files(&d).is_empty());
}

#[test]
fn a_reset_without_a_fault_and_an_injection_without_test_faults_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("dnofault");
    let run = spawn_run(&["--duration", "5", "--no-rt"], &d, &out);
    std::thread::sleep(Duration::from_millis(1000));
    // each answered: refused, with the reason
    for (args, why) in [
        (&["reset"][..], "refused the request: not in fault"),
        (&["inject", "encoder"][..], "not started with --test-faults"),
    ] {
        let o = flexhil(&[&["fault", "--domain", &d], args].concat());
        assert_eq!(o.status.code(), Some(1), "{args:?}: refused");
        assert!(String::from_utf8_lossy(&o.stdout).contains(why), "{args:?}");
    }
    let o = flexhil(&["fault", "--domain", &d, "inject", "gremlins"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("allowed: overcurrent"));
    let o = run.wait_with_output().unwrap();
    assert_completed(&o);
    let sensor =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/sensor").unwrap();
    assert!(sensor.iter().all(|s| s["drive_state"] != 3));
}
