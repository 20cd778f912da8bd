//! Starting and stopping the run's processes: which program each one is, its command line,
//! its log, its process group and death signal; the stop with SIGINT, SIGKILL after a timeout.

use crate::identity::Registry;
use crate::plan::Run;
use crate::{LaunchError, RunOptions};
use flexhil_wire::peers::Hearing;
use flexhil_wire::Source;
use std::os::fd::AsRawFd;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The processes, in start order: the driver, the clock, comes last. The shadow and the
/// monitor run only when asked for; like the recorder they are outside the loop.
pub(crate) const CHILDREN: [(&str, Source); 5] = [
    ("recorder", Source::Recorder),
    ("shadow", Source::Shadow),
    ("monitor", Source::Monitor),
    ("controller", Source::Controller),
    ("driver", Source::Plant),
];

/// Where the live view listens unless told otherwise.
pub const DEFAULT_LIVE: &str = "127.0.0.1:8765";

/// The program and leading arguments of a child: the sibling binary, or for the driver the
/// configured command.
fn command_of(
    o: &RunOptions,
    name: &'static str,
    driver: &[String],
) -> Result<(PathBuf, Vec<String>), LaunchError> {
    if name == "driver" && !driver.is_empty() {
        let p = PathBuf::from(&driver[0]);
        return Ok((p, driver[1..].to_vec()));
    }
    let bin = if name == "driver" {
        "plant-emulator"
    } else {
        name
    };
    let exe = o.bin_dir.join(bin);
    if !exe.is_file() {
        return Err(LaunchError::MissingBinary(exe));
    }
    let mut lead = Vec::new();
    if name == "monitor" {
        lead.push("--listen".to_string());
        lead.push(o.live.clone().unwrap_or_else(|| DEFAULT_LIVE.to_string()));
        if let Some(w) = o.live_wait_s {
            lead.push("--wait-viewer".to_string());
            lead.push(w.to_string());
        }
    }
    Ok((exe, lead))
}

/// The live view's URL: the address asked for, with the port the monitor reported (its
/// `Ready` event's value: the port it bound, which differs when port 0 was asked for).
pub(crate) fn live_address(asked: Option<&str>, port: f64) -> String {
    let asked = asked.unwrap_or(DEFAULT_LIVE);
    let host = asked.rsplit_once(':').map_or(asked, |(h, _)| h);
    if port >= 1.0 && port <= u16::MAX as f64 {
        format!("ws://{host}:{}", port as u16)
    } else {
        format!("ws://{asked}")
    }
}

/// A child named by what it is: the driver with its program (the emulator's or the user's
/// command), the others by name.
pub(crate) fn what_is(name: &str, driver: &[String]) -> String {
    match (name, driver.first()) {
        ("driver", Some(_)) => format!("driver ({})", driver.join(" ")),
        ("driver", None) => "driver (plant-emulator)".to_string(),
        _ => name.to_string(),
    }
}

/// Start one child of the run: its own process group, its stderr to `NAME.log` in the run
/// folder, SIGTERM when the launcher dies, a dead-man's `--duration`, and its identity link
/// (the one descriptor it inherits, its number in `FLEXHIL_IDENTITY_FD`). `restart`: the
/// extra arguments of a restarted process (which appends to its predecessor's log).
pub(crate) fn spawn(
    run: &Run,
    ids: &Registry,
    name: &'static str,
    restart: Option<&[String]>,
) -> Result<Child, LaunchError> {
    let spawn_error = |source| LaunchError::Spawn {
        name: what_is(name, &run.driver),
        source,
    };
    let (ours, theirs) = Registry::pair().map_err(spawn_error)?;
    let link = theirs.as_raw_fd();
    let (exe, lead) = command_of(run.o, name, &run.driver)?;
    let log = run.log(name);
    // a restarted process appends to its predecessor's log
    let err = std::fs::OpenOptions::new()
        .create(true)
        .append(restart.is_some())
        .write(true)
        .truncate(restart.is_none())
        .open(&log)
        .map_err(|source| LaunchError::Io { path: log, source })?;
    let mut cmd = Command::new(&exe);
    cmd.args(&lead)
        .args(restart.unwrap_or_default())
        .args(["--domain", &run.domain, "--config"])
        .arg(&run.cfg)
        .arg("--out")
        .arg(&run.out)
        // a dead-man's limit: a child never outlives a lost launcher by long
        .args(["--duration", &format!("{}", run.limit_s())])
        // hear only the processes this launcher started
        .args(
            Hearing::Run {
                launcher_pid: std::process::id(),
            }
            .args(),
        )
        .env(flexhil_wire::identity::ENV, link.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .process_group(0);
    if run.o.no_rt {
        cmd.arg("--no-rt");
    }
    // SAFETY: prctl and fcntl are async-signal-safe; one asks for SIGTERM when the launcher
    // dies, the other lets this child (and only it) inherit its end of the link.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            libc::fcntl(link, libc::F_SETFD, 0);
            Ok(())
        });
    }
    let child = cmd.spawn().map_err(spawn_error)?;
    ids.attach(name, child.id(), ours);
    drop(theirs);
    Ok(child)
}

/// Stop a child: SIGINT, then SIGKILL after `timeout`. Its exit status, and whether it had
/// to be killed.
pub(crate) fn stop_child(c: &mut Child, timeout: Duration) -> (Option<ExitStatus>, bool) {
    if let Ok(Some(s)) = c.try_wait() {
        return (Some(s), false);
    }
    // SAFETY: signalling our own child by pid.
    unsafe { libc::kill(c.id() as i32, libc::SIGINT) };
    let t = Instant::now();
    while t.elapsed() < timeout {
        if let Ok(Some(s)) = c.try_wait() {
            return (Some(s), false);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = c.kill();
    (c.wait().ok(), true)
}
