//! Processes the launcher did not start, in a run's domain: a commander that answers every
//! sensor sample faster than the controller (at start-up, during a stalled controller, in the
//! restart race), a second sensor publisher with fakes, a passive observer. Only the run's own
//! processes drive the arm, the controller hears only the run's driver, every outsider that
//! publishes is named in the summary with its pid, and an observer changes nothing.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The rogue test double (`crates/wire/examples/rogue.rs`) in domain `d`.
fn rogue(d: &str, args: &[&str]) -> Child {
    Command::new(example("rogue"))
        .args(["--domain", d])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the rogue starts")
}

fn stop(c: Child) -> String {
    signal(c.id() as i32, libc::SIGTERM);
    let o = c.wait_with_output().unwrap();
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The default scenario with the safe action holding the last torque (a stall then keeps
/// pressing, so the force may be asserted throughout) and `extra` replacements.
fn scenario(dir: &Path, extra: &[(&str, &str)]) -> PathBuf {
    let hold_last = (
        "safe_action = \"zero-torque\"",
        "safe_action = \"hold-last\"",
    );
    default_scenario_with(dir, &[&[hold_last], extra].concat())
}

/// The contact force of the ground truth from `from_s` on (the run's t), min and max, N.
fn force_band(out: &Path, from_s: f64) -> (f64, f64, usize) {
    let truth =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/truth").unwrap();
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    truth
        .iter()
        .filter(|t| f(t, "t_s") >= from_s)
        .map(|t| f(t, "contact_force_n"))
        .fold((f64::INFINITY, f64::NEG_INFINITY, 0), |(lo, hi, n), x| {
            (lo.min(x), hi.max(x), n + 1)
        })
}

/// A 200 ms stall of the controller (SIGSTOP, then SIGCONT): the drive's take-over window.
fn stall(controller: i32) {
    signal(controller, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(200));
    signal(controller, libc::SIGCONT);
}

/// The arm pressed at f_d = 10 N within 0.5 N from t = 0.02 s on, over more than 1000 ticks.
fn assert_pressed_throughout(out: &Path) {
    let (lo, hi, n) = force_band(out, 0.02);
    eprintln!("f_n over {n} ticks from t = 0.02 s: [{lo:.4}, {hi:.4}] N");
    assert!(n > 1000, "{n} ticks");
    assert!(
        (lo - 10.0).abs() < 0.5 && (hi - 10.0).abs() < 0.5,
        "f_n left 10 ± 0.5 N: [{lo}, {hi}] N"
    );
}

/// What every rogue run must show: the arm pressed at f_d = 10 N within 0.5 N all along, the
/// rogue named with its pid among the faults (exit 3), no process failed, nothing left.
fn assert_contained(o: &std::process::Output, out: &Path, d: &str, rogue_pid: u32) -> String {
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(assert_completed(o), 3, "{stdout}");
    assert!(
        stdout.contains(&format!("pid {rogue_pid} ")),
        "the rogue (pid {rogue_pid}) is not named:\n{stdout}"
    );
    assert!(
        stdout.contains("a process the run did not start published on flexhil/command"),
        "{stdout}"
    );
    assert_pressed_throughout(out);
    let t = report(out, "timing-driver.json");
    let outside = counter(&t, "commands_outside_run");
    eprintln!("commands from outside the run ignored: {outside}");
    assert!(outside > 100, "{t}");
    assert_eq!(counter(&t, "commands_refused"), 0);
    // the rogue was still attached when the run ended: its files stayed, and the summary said
    // by whom; once it is gone (killed: a dead node) `clean` removes everything
    assert!(
        stdout.contains(&format!("stay while pid {rogue_pid} ")),
        "{stdout}"
    );
    flexhil_wire::domain::clean(d).unwrap();
    assert!(shm_files(d).is_empty(), "left: {:?}", shm_files(d));
    stdout
}

#[test]
fn a_rogue_commander_racing_the_controller_at_start_up_never_drives_the_arm() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgstart");
    let cfg = scenario(dir.path(), &[]);
    let run = spawn_run(
        &["--config", cfg.to_str().unwrap(), "--duration", "3"],
        &d,
        &out,
    );
    // join as soon as the launcher holds the domain: before the driver, the clock, starts
    let t = Instant::now();
    while flexhil_wire::domain::live_nodes(&d)
        .map(|n| n.is_empty())
        .unwrap_or(true)
    {
        assert!(t.elapsed() < Duration::from_secs(20), "no run in {d}");
        std::thread::sleep(Duration::from_millis(2));
    }
    let r = rogue(&d, &["--commands", "5,-5", "--poll-us", "10"]);
    let pid = r.id();
    let o = run.wait_with_output().unwrap();
    eprintln!("{}", stop(r));
    let stdout = assert_contained(&o, &out, &d, pid);
    eprintln!("{stdout}");
}

#[test]
fn a_rogue_commander_cannot_take_over_a_stalled_controller() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgstall");
    let cfg = scenario(dir.path(), &[]);
    let run = spawn_run(
        &["--config", cfg.to_str().unwrap(), "--duration", "4"],
        &d,
        &out,
    );
    let controller = child_pid(&d, "controller");
    child_pid(&d, "plant-emulator");
    std::thread::sleep(Duration::from_millis(1200));
    let r = rogue(&d, &["--commands", "5,-5", "--poll-us", "10"]);
    let pid = r.id();
    std::thread::sleep(Duration::from_millis(500));
    stall(controller);
    let o = run.wait_with_output().unwrap();
    eprintln!("{}", stop(r));
    let stdout = assert_contained(&o, &out, &d, pid);
    assert!(stdout.contains("safe-action engagements"), "{stdout}");
    let t = report(&out, "timing-driver.json");
    assert_eq!(counter(&t, "controller_takeovers"), 0, "{t}");
}

#[test]
fn a_rogue_commander_loses_the_restart_race_to_the_restarted_controller() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgrestart");
    let cfg = scenario(
        dir.path(),
        &[
            ("\ncontroller = false", "\ncontroller = true"),
            ("checkpoint_ms = 1000", "checkpoint_ms = 200"),
        ],
    );
    let run = spawn_run(
        &["--config", cfg.to_str().unwrap(), "--duration", "4"],
        &d,
        &out,
    );
    let controller = child_pid(&d, "controller");
    child_pid(&d, "plant-emulator");
    std::thread::sleep(Duration::from_millis(1200));
    let r = rogue(&d, &["--commands", "5,-5", "--poll-us", "10"]);
    let pid = r.id();
    std::thread::sleep(Duration::from_millis(500));
    signal(controller, libc::SIGKILL);
    let o = run.wait_with_output().unwrap();
    eprintln!("{}", stop(r));
    let stdout = assert_contained(&o, &out, &d, pid);
    assert!(stdout.contains("was restarted"), "{stdout}");
    let t = report(&out, "timing-driver.json");
    assert_eq!(counter(&t, "controller_takeovers"), 1, "{t}");
}

#[test]
fn the_controller_answers_only_the_runs_driver_not_a_second_sensor_publisher() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgsensor");
    let cfg = scenario(dir.path(), &[]);
    let run = spawn_run(
        &["--config", cfg.to_str().unwrap(), "--duration", "3"],
        &d,
        &out,
    );
    child_pid(&d, "plant-emulator");
    std::thread::sleep(Duration::from_millis(600));
    // three more publishers of flexhil/sensor (the service allows four): copies of every real
    // sample, plausible but wrong, NaN, and 1e200, each with a ring of the doorbell
    let rogues: Vec<Child> = ["plausible", "nan", "huge"]
        .iter()
        .map(|k| rogue(&d, &["--sensor", k]))
        .collect();
    let pids: Vec<u32> = rogues.iter().map(|r| r.id()).collect();
    let o = run.wait_with_output().unwrap();
    for r in rogues {
        eprintln!("{}", stop(r));
    }
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    for p in &pids {
        assert!(
            stdout.contains(&format!(
                "a process the run did not start published on flexhil/sensor, flexhil/sensor/ready: pid {p} "
            )),
            "pid {p} not named:\n{stdout}"
        );
    }
    let c = report(&out, "timing-controller.json");
    let outside = counter(&c, "samples_outside_run");
    let steps = c["ticks"].as_u64().unwrap();
    let drv = report(&out, "timing-driver.json");
    let published = counter(&drv, "samples_published");
    eprintln!("controller: {steps} answers, {published} real samples, {outside} fakes dropped");
    // how many fakes the rogues manage to send depends on the machine's load: some, at least
    assert!(outside > 100, "{c}");
    assert!(
        steps <= published,
        "{steps} answers for {published} samples"
    );
    // the controller's own estimate of the force, and the real one, never left f_d
    let tel =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/telemetry").unwrap();
    let est: Vec<f64> = tel
        .iter()
        .filter(|t| t["t_mono_ns"].as_u64().is_some())
        .filter_map(|t| t["force_estimate_n"].as_f64())
        .collect();
    let (lo, hi) = est
        .iter()
        .skip(100)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    eprintln!("controller's f_n estimate after its first 100 answers: [{lo:.3}, {hi:.3}] N");
    assert!(lo > 9.5 && hi < 10.5, "[{lo}, {hi}]");
    let (lo, hi, _) = force_band(&out, 0.02);
    assert!(
        (lo - 10.0).abs() < 0.5 && (hi - 10.0).abs() < 0.5,
        "[{lo}, {hi}]"
    );
    // the recording holds the run's samples only
    let sensor =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/sensor").unwrap();
    assert_eq!(sensor.len() as u64, published);
    flexhil_wire::domain::clean(&d).unwrap();
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_parameter_change_from_a_process_the_run_did_not_start_is_ignored_counted_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgparam");
    let run = spawn_run(&["--duration", "3", "--no-rt"], &d, &out);
    child_pid(&d, "plant-emulator");
    std::thread::sleep(Duration::from_millis(600));
    // the force set-point to 0 N, every 10 ms, as if it were the run's live view
    let r = rogue(&d, &["--parameter", "6=0"]);
    let pid = r.id();
    let o = run.wait_with_output().unwrap();
    eprintln!("{}", stop(r));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    assert!(
        stdout.contains(&format!(
            "a process the run did not start published on flexhil/parameters: pid {pid} "
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains(" parameter changes by the controller"),
        "{stdout}"
    );
    assert!(!stdout.contains("live parameters:"), "{stdout}");
    let c = report(&out, "timing-controller.json");
    assert!(counter(&c, "parameters_outside_run") > 50, "{c}");
    assert_eq!(counter(&c, "parameters_applied"), 0, "{c}");
    // the set-point never moved, and the recording holds none of the outsider's samples
    let mcap = out.join("run.mcap");
    let tel = flexhil_runfolder::recording::messages(&mcap, "flexhil/telemetry").unwrap();
    assert!(tel
        .iter()
        .all(|t| t["force_desired_n"].as_f64() == Some(10.0)));
    let counts = flexhil_runfolder::recording::count_messages(&mcap).unwrap();
    assert!(!counts.contains_key("flexhil/parameters"), "{counts:?}");
    flexhil_wire::domain::clean(&d).unwrap();
}

#[test]
fn a_passive_observer_still_attached_at_the_end_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgobs");
    let run = spawn_run(&["--duration", "2", "--no-rt"], &d, &out);
    child_pid(&d, "plant-emulator");
    let r = rogue(&d, &["--observe"]);
    let pid = r.id();
    let o = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    // the run's own result (0, or 3 if the machine stalled): never "a process failed"
    let code = assert_completed(&o);
    assert!(
        !stdout.contains("did not start published"),
        "an observer is no fault: {stdout}"
    );
    assert!(
        stdout.contains(&format!("observer: pid {pid} ")),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("stay while pid {pid} ")),
        "{stdout}"
    );
    assert!(
        !shm_files(&d).is_empty(),
        "the observer's domain vanished under it"
    );
    eprintln!("{}", stop(r));
    flexhil_wire::domain::clean(&d).unwrap();
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
    eprintln!("exit code {code} with an observer attached");
}

#[test]
fn a_process_not_told_whom_to_hear_refuses_to_start() {
    for exe in ["plant-emulator", "controller", "recorder"] {
        let o = Command::new(bin(exe))
            .args(["--domain", &domain("rgwho"), "--duration", "0.2", "--no-rt"])
            .current_dir(root())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{exe}: {err}");
        assert!(
            err.contains("say whom to hear: --launcher-pid PID") && err.contains("--standalone"),
            "{exe}: {err}"
        );
    }
}

/// How a rogue forges the pid in its iceoryx2 ids: an `LD_PRELOAD` shim whose `getpid`
/// returns another process's pid, or a pid namespace of its own where it is given that pid.
#[derive(Clone, Copy, Debug)]
enum Forgery {
    Shim,
    Namespace,
}

/// A shim that makes a process's pid `$FAKE_PID` as iceoryx2 reads it (`getpid`, and the
/// `NSpid` line of `/proc/self/status`): built once per test into `dir`.
fn getpid_shim(dir: &Path) -> PathBuf {
    let src = dir.join("fake_pid.c");
    std::fs::write(&src, SHIM).unwrap();
    let so = dir.join("fake_pid.so");
    let o = Command::new("cc")
        .args(["-shared", "-fPIC", "-O2", "-o"])
        .arg(&so)
        .arg(&src)
        .arg("-ldl")
        .output()
        .expect("cc (.ci/run installs gcc)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    so
}

const SHIM: &str = r#"#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>
pid_t getpid(void) {
    const char *p = getenv("FAKE_PID");
    return p ? (pid_t)atoi(p) : (pid_t)syscall(SYS_getpid);
}
static int fake_status(const char *path) {
    const char *p = getenv("FAKE_PID");
    if (!p || strcmp(path, "/proc/self/status") != 0) return -1;
    int fd = memfd_create("status", 0);
    char b[64];
    int n = snprintf(b, sizeof b, "Name:\trogue\nNSpid:\t%s\n", p);
    if (write(fd, b, n) != n) return -1;
    lseek(fd, 0, SEEK_SET);
    return fd;
}
static int real_open(const char *name, const char *path, int flags, mode_t mode) {
    int (*real)(const char *, int, ...) = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, name);
    return real(path, flags, mode);
}
int open(const char *path, int flags, ...) {
    va_list ap; va_start(ap, flags); mode_t mode = va_arg(ap, int); va_end(ap);
    int fd = fake_status(path);
    return fd >= 0 ? fd : real_open("open", path, flags, mode);
}
int open64(const char *path, int flags, ...) {
    va_list ap; va_start(ap, flags); mode_t mode = va_arg(ap, int); va_end(ap);
    int fd = fake_status(path);
    return fd >= 0 ? fd : real_open("open64", path, flags, mode);
}
"#;

/// A rogue whose ids claim pid `pid`, forged as `how`; `None` when this machine cannot
/// make a pid namespace (not root, or no unshare).
fn forged_rogue(d: &str, pid: u32, how: Forgery, dir: &Path, args: &[&str]) -> Option<Child> {
    let rogue = example("rogue");
    let mut c = match how {
        Forgery::Shim => {
            let mut c = Command::new(&rogue);
            c.env("LD_PRELOAD", getpid_shim(dir))
                .env("FAKE_PID", pid.to_string());
            c
        }
        Forgery::Namespace => {
            let probe = Command::new("unshare")
                .args(["--pid", "--fork", "--mount-proc", "true"])
                .output()
                .ok()?;
            if !probe.status.success() {
                return None;
            }
            // pid 1 of the namespace sets the next pid, then starts the rogue as `pid`
            let mut c = Command::new("unshare");
            c.args([
                "--pid",
                "--fork",
                "--mount-proc",
                "--kill-child",
                "sh",
                "-c",
            ])
            .arg(format!(
                "echo {} > /proc/sys/kernel/ns_last_pid && \"$@\"",
                pid - 1
            ))
            .arg("sh")
            .arg(&rogue);
            c
        }
    };
    Some(
        c.args(["--domain", d])
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the rogue starts"),
    )
}

/// No command the driver recorded as the run's is the rogue's (5, −5 N·m).
fn assert_no_rogue_command_recorded(out: &Path) {
    let cmds =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/command").unwrap();
    let rogue = cmds
        .iter()
        .filter(|c| c["tau_n_m"][0].as_f64() == Some(5.0) && c["tau_n_m"][1].as_f64() == Some(-5.0))
        .count();
    assert!(cmds.len() > 1000, "{} commands recorded", cmds.len());
    assert_eq!(rogue, 0, "the rogue's commands were recorded as the run's");
}

/// A rogue whose ids carry the launcher's own pid, during a stalled controller: the pid
/// proves nothing, the ports it never declared are not the run's.
fn a_forged_pid_never_moves_the_arm(how: Forgery, tag: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain(tag);
    let cfg = scenario(dir.path(), &[]);
    let run = spawn_run(
        &["--config", cfg.to_str().unwrap(), "--duration", "4"],
        &d,
        &out,
    );
    let launcher = run.id();
    let controller = child_pid(&d, "controller");
    child_pid(&d, "plant-emulator");
    std::thread::sleep(Duration::from_millis(1200));
    // it outlives the run by a little, by itself: `unshare --fork` ignores SIGTERM
    let args = ["--commands", "5,-5", "--poll-us", "10", "--seconds", "6"];
    let Some(r) = forged_rogue(&d, launcher, how, dir.path(), &args) else {
        eprintln!("skipped: this machine cannot make a pid namespace (unshare --pid as root)");
        let _ = run.wait_with_output();
        return;
    };
    std::thread::sleep(Duration::from_millis(500));
    stall(controller);
    let o = run.wait_with_output().unwrap();
    eprintln!("{}", stop(r));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    assert!(
        stdout.contains(&format!(
            "flexhil/command: ports whose ids claim pid {launcher}, the run's launcher's, which never declared them"
        )),
        "the forgery is not named:\n{stdout}"
    );
    assert!(
        stdout.contains("mapped the run's shared memory and is not a process of the run"),
        "the rogue's real pid is not named:\n{stdout}"
    );
    assert_pressed_throughout(&out);
    let t = report(&out, "timing-driver.json");
    assert!(counter(&t, "commands_outside_run") > 100, "{t}");
    assert_eq!(counter(&t, "controller_takeovers"), 0, "{t}");
    assert_no_rogue_command_recorded(&out);
    let _ = flexhil_wire::domain::clean(&d);
}

#[test]
fn a_rogue_with_the_launchers_pid_by_a_preload_shim_never_moves_the_arm() {
    a_forged_pid_never_moves_the_arm(Forgery::Shim, "rgshim");
}

#[test]
fn a_rogue_with_the_launchers_pid_in_its_own_pid_namespace_never_moves_the_arm() {
    a_forged_pid_never_moves_the_arm(Forgery::Namespace, "rgns");
}

/// A driver that is a wrapper script starting helpers: one that publishes commands without
/// the identity link (an outsider by its ports), and one that writes a declaration on the
/// link it inherited (refused: it is not the process the run started). Neither moves the arm
/// nor is recorded, during a stall too; both are named.
#[test]
fn a_drivers_own_helpers_are_outsiders_unless_declared_by_the_driver_itself() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("rgkid");
    let cfg = scenario(dir.path(), &[]);
    let pids = dir.path().join("helpers.pid");
    let script = dir.path().join("wrapper.sh");
    let rogue = example("rogue");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\n\
             env -u FLEXHIL_IDENTITY_FD {r} --domain {d} --commands 5,-5 --poll-us 10 --seconds 30 &\n\
             echo $! >> {p}\n\
             python3 -c \"import os, socket, time; s = socket.socket(fileno=int(os.environ['FLEXHIL_IDENTITY_FD'])); s.send(b'port %032x' % (os.getpid() << 64)); time.sleep(8)\" &\n\
             echo $! >> {p}\n\
             exec {e} \"$@\"\n",
            r = rogue.display(),
            p = pids.display(),
            e = bin("plant-emulator").display(),
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let run = spawn_run(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--duration",
            "4",
            "--driver",
            script.to_str().unwrap(),
        ],
        &d,
        &out,
    );
    let controller = child_pid(&d, "controller");
    std::thread::sleep(Duration::from_millis(1700));
    stall(controller);
    let o = run.wait_with_output().unwrap();
    let helpers: Vec<i32> = std::fs::read_to_string(&pids)
        .unwrap()
        .lines()
        .filter_map(|l| l.trim().parse().ok())
        .collect();
    for &h in &helpers {
        signal(h, libc::SIGKILL);
    }
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{stdout}");
    assert_eq!(helpers.len(), 2);
    assert_eq!(assert_completed(&o), 3, "{stdout}");
    assert!(
        stdout.contains(&format!(
            "a process the run did not start published on flexhil/command: pid {} ",
            helpers[0]
        )),
        "the helper outside the link is not named:\n{stdout}"
    );
    assert!(
        stdout.contains(&format!("pid {} (python3 -c", helpers[1]))
            && stdout.contains(
                "wrote on the driver's identity link and is not the process the run started"
            ),
        "the helper on the link is not named:\n{stdout}"
    );
    assert_pressed_throughout(&out);
    let t = report(&out, "timing-driver.json");
    assert_eq!(counter(&t, "controller_takeovers"), 0, "{t}");
    assert_no_rogue_command_recorded(&out);
    // the run's own record replays: nothing of the helpers' is in it
    let r = flexhil(&["replay", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stdout));
    std::thread::sleep(Duration::from_millis(100));
    let _ = flexhil_wire::domain::clean(&d);
}
