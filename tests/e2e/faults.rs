//! The fault suite: each fault injected into the real processes of a run, and what must hold
//! afterwards (`docs/reliability.md` keeps the table of fault × expected × measured).

use crate::common::*;
use std::os::unix::fs::PermissionsExt;
use std::time::{Duration, Instant};

/// Wait until the run's four processes are up and the drive is active.
fn wait_running(d: &str, out: &std::path::Path) {
    let t = Instant::now();
    while (processes_with(d).len() < 4 || !out.join("driver.log").exists())
        && t.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(800));
}

/// A 4 s run (`--no-rt`) in which `victim` is SIGKILLed `after_ms` once the drive is active;
/// returns the run's temporary folder (keep it alive), run folder, domain and output.
fn killed_in_a_run(
    tag: &str,
    victim: &str,
    after_ms: u64,
) -> (
    tempfile::TempDir,
    std::path::PathBuf,
    String,
    std::process::Output,
) {
    killed_in_a_run_with(tag, victim, after_ms, None)
}

/// [`killed_in_a_run`] with the scenario `toml` (written to the run's temporary folder).
fn killed_in_a_run_with(
    tag: &str,
    victim: &str,
    after_ms: u64,
    toml: Option<&str>,
) -> (
    tempfile::TempDir,
    std::path::PathBuf,
    String,
    std::process::Output,
) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain(tag);
    let cfg = dir.path().join("scenario.toml");
    let mut args = vec!["--duration", "4", "--no-rt"];
    if let Some(t) = toml {
        std::fs::write(&cfg, t).unwrap();
        args.extend(["--config", cfg.to_str().unwrap()]);
    }
    let run = spawn_run(&args, &d, &out);
    wait_running(&d, &out);
    std::thread::sleep(Duration::from_millis(after_ms));
    signal(child_pid(&d, victim), libc::SIGKILL);
    let o = run.wait_with_output().unwrap();
    (dir, out, d, o)
}

#[test]
fn a_second_run_on_a_live_domain_is_refused_at_once_and_the_first_is_unharmed() {
    let dir = tempfile::tempdir().unwrap();
    let (out_a, out_b) = (dir.path().join("a"), dir.path().join("b"));
    let d = domain("busy");
    let a = spawn_run(&["--duration", "4", "--no-rt"], &d, &out_a);
    wait_running(&d, &out_a);
    // what a run creates is its owner's alone
    for f in flexhil_wire::domain::files(&d) {
        let mode = std::fs::metadata(&f).unwrap().permissions().mode();
        assert_eq!(
            mode & 0o077,
            0,
            "{} is mode {:o}",
            f.display(),
            mode & 0o777
        );
    }
    let t = Instant::now();
    let b = run_in(&["--duration", "2", "--no-rt"], &d, &out_b);
    let err = String::from_utf8_lossy(&b.stderr);
    assert_eq!(b.status.code(), Some(2), "{err}");
    assert!(
        t.elapsed() < Duration::from_secs(3),
        "refused only after {:?}",
        t.elapsed()
    );
    assert!(err.contains(&format!("domain {d} is in use by")), "{err}");
    for who in ["controller", "recorder", "plant-emulator"] {
        assert!(err.contains(who), "{who} not named: {err}");
    }
    assert!(!out_b.exists(), "the refused run created its folder");
    // the first run did not notice
    let o = a.wait_with_output().unwrap();
    assert_completed(&o);
    let rec = report(&out_a, "recorder.json");
    assert_eq!(rec["total_gaps"], 0, "{rec}");
    let plant = report(&out_a, "timing-driver.json");
    assert_eq!(
        counter(&plant, "samples_published"),
        rec["streams"][0]["received"].as_u64().unwrap()
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_killed_recorder_costs_the_loop_nothing_and_its_recording_is_recovered() {
    let (dir, out, d, o) = killed_in_a_run("recdie", "recorder", 700);
    let stdout = String::from_utf8_lossy(&o.stdout);
    // the loop ran to the end; the lost recording is a fault of the run: exit 3
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    assert!(
        stdout.contains("recorder ended before it was asked to stop"),
        "{stdout}"
    );
    assert!(stdout.contains("samples lost by the recorder"), "{stdout}");
    assert!(stdout.contains("the recording was cut short"), "{stdout}");
    let plant = report(&out, "timing-driver.json");
    let ticks = counter(&plant, "samples_published");
    assert!(ticks > 3000, "the drive stopped early: {ticks} ticks");
    // generous: misses come from the VM's stalls, not from the dead recorder
    assert!(
        u(&plant, "deadline_misses") * 10 < ticks,
        "{} misses in {ticks} ticks",
        u(&plant, "deadline_misses")
    );
    // every flushed chunk survives, in a file every MCAP reader opens
    let fixed = out.join("run.recovered.mcap");
    let counts = flexhil_runfolder::recording::count_messages(&fixed).unwrap();
    let sensor = counts["flexhil/sensor"];
    assert!(
        sensor > 500 && sensor < ticks,
        "{sensor} of {ticks} recovered"
    );
    if let Some(py) = python() {
        let script = format!(
            "from mcap.reader import make_reader\n\
             r = make_reader(open({:?}, 'rb'))\n\
             print(sum(1 for _ in r.iter_messages(topics=['flexhil/sensor'])))",
            fixed.display()
        );
        let p = std::process::Command::new(py)
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
        assert_eq!(
            String::from_utf8_lossy(&p.stdout).trim(),
            sensor.to_string()
        );
    }
    // and `flexhil recover` says the same of the original
    let again = dir.path().join("again.mcap");
    let r = flexhil(&[
        "recover",
        out.join("run.mcap").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{text}");
    assert!(text.contains("cut short"), "{text}");
    assert_eq!(
        flexhil_runfolder::recording::count_messages(&again).unwrap()["flexhil/sensor"],
        sensor
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_killed_controller_engages_the_safe_action_within_the_hold_and_the_run_says_so() {
    let (_dir, out, d, o) = killed_in_a_run("ctldie", "controller", 0);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("result: a process failed (exit code 1)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("controller ended before it was asked to stop"),
        "{stdout}"
    );
    assert!(stdout.contains("safe-action engagements"), "{stdout}");
    // from the recording: the last applied command, then held ticks, then the safe action,
    // flagged in the status bits, within hold_ticks (5) of the last command
    let sensor =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/sensor").unwrap();
    let safe_bit = 1u64 << 4; // status::SAFE_ACTION
    let last_applied = sensor
        .iter()
        .rposition(|s| u(s, "command") == 1)
        .expect("commands were applied");
    let first_safe = sensor[last_applied..]
        .iter()
        .position(|s| u(s, "command") == 3 && u(s, "status") & safe_bit != 0)
        .expect("the safe action engaged and was flagged");
    let dt_ms = (u(&sensor[last_applied + first_safe], "t_mono_ns")
        - u(&sensor[last_applied], "t_mono_ns")) as f64
        * 1e-6;
    assert!(
        first_safe <= 7 && dt_ms <= 12.0,
        "safe action {first_safe} ticks, {dt_ms:.1} ms after the last command"
    );
    assert!(sensor[last_applied + first_safe..]
        .iter()
        .all(|s| u(s, "status") & safe_bit != 0));
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_killed_plant_fires_the_watchdog_and_the_run_names_the_dead_process() {
    let (_dir, out, d, o) = killed_in_a_run("plantdie", "plant-emulator", 0);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("driver (plant-emulator) ended before it was asked to stop"),
        "{stdout}"
    );
    assert!(stdout.contains("controller watchdog firings"), "{stdout}");
    let ctl = report(&out, "timing-controller.json");
    assert!(counter(&ctl, "watchdog_fired") >= 1, "{ctl}");
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_killed_plant_fires_a_spinning_controllers_watchdog_too() {
    // the polling controller keeps its watchdog on the clock, not on the wait set
    let (_dir, out, d, o) = killed_in_a_run_with(
        "plantdiespin",
        "plant-emulator",
        0,
        Some("[hil.controller_wait]\nmode = \"spin\"\n"),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("driver (plant-emulator) ended before it was asked to stop"),
        "{stdout}"
    );
    let ctl = report(&out, "timing-controller.json");
    assert!(counter(&ctl, "watchdog_fired") >= 1, "{ctl}");
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
    assert!(processes_with(&d).is_empty());
}

#[test]
fn a_killed_launcher_leaves_no_process_and_no_file_and_the_domain_is_reusable() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("lnchdie");
    let mut run = spawn_run(&["--duration", "30", "--no-rt"], &d, &out);
    wait_running(&d, &out);
    signal(run.id() as i32, libc::SIGKILL);
    let _ = run.wait();
    let t = Instant::now();
    while !(processes_with(&d).is_empty() && shm_files(&d).is_empty()) {
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "left: {:?} {:?}",
            processes_with(&d),
            shm_files(&d)
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let again = dir.path().join("again");
    let o = run_in(&["--duration", "1", "--no-rt"], &d, &again);
    assert_completed(&o);
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_run_folder_that_holds_a_run_is_not_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("config.toml"), "# an earlier run\n").unwrap();
    let d = domain("reuse");
    let o = flexhil_run(&[
        "--duration",
        "1",
        "--domain",
        &d,
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("holds an earlier run"), "{err}");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("config.toml")).unwrap(),
        "# an earlier run\n"
    );
    assert!(shm_files(&d).is_empty());
}

#[test]
fn a_standalone_driver_leaves_nothing_behind() {
    let d = domain("alone");
    let o = std::process::Command::new(bin("plant-emulator"))
        .args([
            "--domain",
            &d,
            "--duration",
            "0.3",
            "--no-rt",
            "--standalone",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_killed_controller_is_restarted_from_its_checkpoint_and_the_drive_takes_it_back() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("restart.toml");
    let text = std::fs::read_to_string(root().join("config/default.toml"))
        .unwrap()
        .replace("\ncontroller = false", "\ncontroller = true")
        .replace("checkpoint_ms = 1000", "checkpoint_ms = 200");
    std::fs::write(&cfg, text).unwrap();
    let out = dir.path().join("run");
    let d = domain("restart");
    let run = spawn_run(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--duration",
            "5",
            "--no-rt",
        ],
        &d,
        &out,
    );
    wait_running(&d, &out);
    std::thread::sleep(Duration::from_millis(700));
    assert!(
        out.join("weights.checkpoint.json").exists(),
        "no checkpoint yet"
    );
    signal(child_pid(&d, "controller"), libc::SIGKILL);
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    // recovered, and said: the outage is a fault of the run
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.contains("was restarted from its weights checkpoint"))
        .unwrap_or_else(|| panic!("no restart in {stdout}"));
    let back_ms: f64 = line
        .split("back in closed loop ")
        .nth(1)
        .and_then(|r| r.split(" ms").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    // the target is 100 ms (docs/reliability.md has the figures); generous under test load
    assert!(back_ms < 1000.0, "{line}");
    assert!(
        !stdout.contains("commands from a second controller"),
        "{stdout}"
    );
    let t = report(&out, "timing-driver.json");
    assert_eq!(counter(&t, "controller_takeovers"), 1, "{t}");
    // closed loop again at the end: the last samples carry applied commands
    let sensor =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/sensor").unwrap();
    let tail = &sensor[sensor.len() - 200..];
    let applied = tail.iter().filter(|s| u(s, "command") == 1).count();
    assert!(applied > 150, "{applied} of the last 200 applied");
    // one clock: the death is said in the run's t, the samples' own: the silence it left is
    // the first run of 30 active samples whose command was not applied (a restart takes
    // longer; a stall of the machine rarely does), which the launcher sees within its 50 ms
    // poll (generous: a loaded machine)
    let died: f64 = line
        .split("died at t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("the death in the run's t: {line}"));
    let active: Vec<&serde_json::Value> =
        sensor.iter().filter(|s| u(s, "drive_state") == 2).collect();
    let silent = active
        .windows(30)
        .find(|w| w.iter().all(|s| u(s, "command") != 1))
        .map(|w| w[0]["t_s"].as_f64().unwrap())
        .unwrap_or_else(|| panic!("no silence of the controller in the samples"));
    assert!(
        (silent - 0.01..silent + 0.5).contains(&died),
        "died at t = {died} s, the first unapplied sample at t = {silent} s: {line}"
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_driver_that_exits_at_once_is_named_with_its_exit_status_and_last_log_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let script = dir.path().join("bad-driver.sh");
    std::fs::write(
        &script,
        "#!/bin/sh\necho 'bad-driver: no bus found' >&2\nexit 7\n",
    )
    .unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let d = domain("noready");
    let o = run_in(
        &[
            "--duration",
            "2",
            "--no-rt",
            "--driver",
            script.to_str().unwrap(),
        ],
        &d,
        &out,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    // named by what it is: the driver and its program
    assert!(
        err.contains(&format!(
            "driver ({}) did not report ready (it exited first, exit status: 7)",
            script.display()
        )),
        "{err}"
    );
    assert!(err.contains("bad-driver: no bus found"), "{err}");
    assert!(processes_with(&d).is_empty());
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));

    // one that says nothing: the message says its log is empty, not an empty "last line"
    let quiet = dir.path().join("quiet-driver.sh");
    std::fs::write(&quiet, "#!/bin/sh\nexit 7\n").unwrap();
    std::fs::set_permissions(&quiet, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.path().join("run2");
    let o = run_in(
        &[
            "--duration",
            "2",
            "--no-rt",
            "--driver",
            quiet.to_str().unwrap(),
        ],
        &d,
        &out,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "(its log {} is empty: it wrote nothing)",
            out.join("driver.log").display()
        )),
        "{err}"
    );
    assert!(!err.contains("last line of"), "{err}");
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_refused_real_time_setting_reaches_the_terminal() {
    // root keeps SCHED_FIFO unless CAP_SYS_NICE is dropped from the bounding set
    let setpriv = std::path::Path::new("/usr/bin/setpriv");
    // SAFETY: geteuid has no preconditions.
    if !setpriv.exists() || unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIPPED: needs root and setpriv (util-linux) to have SCHED_FIFO refused");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rtref");
    let o = std::process::Command::new(setpriv)
        .args(["--bounding-set", "-sys_nice", "--inh-caps", "-sys_nice"])
        .arg(bin("flexhil"))
        .args(["run", "--duration", "1", "--domain", &d, "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(matches!(o.status.code(), Some(0 | 3)), "{stdout}\n{stderr}");
    for who in ["driver", "controller"] {
        let line = format!("warning: {who}: SCHED_FIFO priority");
        assert!(stderr.contains(&line), "at start: {stderr}");
        assert!(stdout.contains(&line), "in the summary: {stdout}");
    }
    // as the README and docs/reliability.md say: after a line naming the run and its folder
    // (the launch line goes to the terminal's stderr), the summary starts with `result:`
    let lines: Vec<&str> = stdout.lines().collect();
    // not the launch line again: where the files are, and the next step
    assert!(
        lines[0].starts_with(&format!("run {d} ended: its files are in "))
            && lines[0].contains("flexhil report"),
        "{stdout}"
    );
    assert!(
        !stdout.contains(&format!("run {d}: ")),
        "the launch line is stderr's: {stdout}"
    );
    assert!(lines[1].starts_with("result: "), "{stdout}");
    // and the run's record says it too: an `RtRefused` event with the errno (EPERM) from the
    // driver and the controller, before their `Ready`
    let events =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/events").unwrap();
    let u = |e: &serde_json::Value, k: &str| e[k].as_u64().unwrap();
    for source in [1, 2] {
        let at = |kind: u64| {
            events
                .iter()
                .position(|e| u(e, "source") == source && u(e, "kind") == kind)
        };
        let refused = at(8).unwrap_or_else(|| panic!("no RtRefused from source {source}"));
        assert_eq!(u(&events[refused], "code"), libc::EPERM as u64);
        assert!(at(1).is_some_and(|ready| refused < ready), "before Ready");
    }
    assert!(shm_files(&d).is_empty());
}
