//! Real-time set-up that degrades gracefully: every setting the OS refuses becomes a warning
//! (or, in strict mode, an error naming it), never a silent no-op. And the clock of the rig:
//! `CLOCK_MONOTONIC` and absolute-deadline sleeps (`clock_nanosleep` with `TIMER_ABSTIME`).
//!
//! Beside them, what every process of the rig shares and no process owns: the per-tick
//! timing histograms ([`timing`]), the limits every process checks ([`limits`]), the run
//! folder's file names ([`run_files`]), the machine's description and its receipt
//! ([`receipt`]), the built-in default scenario ([`scenario_file`]), and the owner-only file
//! helpers the run folder's writers use.
#![deny(missing_docs)]

use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::Write;

/// Real-time options of one process.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtOptions {
    /// SCHED_FIFO priority 1–99; absent: the default scheduler.
    pub fifo_priority: Option<i32>,
    /// Lock all current pages in memory, and later ones as they are first touched.
    pub mlockall: bool,
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
    /// Hold `/dev/cpu_dma_latency` at 0 µs for the process's life (as cyclictest does).
    pub dma_latency_zero: bool,
    /// Fail instead of warning when a setting is refused.
    pub strict: bool,
}

/// CPUs a pinning may name: `CPU_SETSIZE` (a larger number would write past the CPU set).
pub const MAX_CPUS: usize = libc::CPU_SETSIZE as usize;

pub mod granted;
pub mod limits;
pub mod receipt;
pub mod run_files;
pub mod scenario_file;
pub use granted::RtGranted;
pub use limits::{check_run_s, period_ns, BadRunLength, CONTROL_PERIOD_S, MAX_RUN_S};

/// `--rt-priority` outside 1–99.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("--rt-priority {0}: allowed: 1 to 99")]
pub struct BadPriority(pub i32);

impl RtOptions {
    /// These options with the command line's overrides, as every process takes them:
    /// `--rt-priority P` (1 to 99), `--strict-rt`, and `--no-rt` (none of the options at all).
    pub fn with_overrides(
        mut self,
        priority: Option<i32>,
        strict: bool,
        no_rt: bool,
    ) -> Result<Self, BadPriority> {
        if let Some(p) = priority {
            if !(1..=99).contains(&p) {
                return Err(BadPriority(p));
            }
            self.fifo_priority = Some(p);
        }
        self.strict |= strict;
        Ok(if no_rt { RtOptions::default() } else { self })
    }
}

impl RtOptions {
    /// The settings these options ask for, each named as a refusal names it
    /// (`SCHED_FIFO priority 80`, `mlockall`, `pinning to CPU 1`, `/dev/cpu_dma_latency = 0`).
    pub fn settings(&self) -> Vec<String> {
        let mut v = Vec::new();
        if self.mlockall {
            v.push(MLOCKALL.to_string());
        }
        if let Some(cpu) = self.cpu {
            v.push(pinning(cpu));
        }
        if let Some(p) = self.fifo_priority {
            v.push(fifo(p));
        }
        if self.dma_latency_zero {
            v.push(DMA_LATENCY.to_string());
        }
        v
    }
}

/// The settings in plain words: `SCHED_FIFO priority 80, mlockall, /dev/cpu_dma_latency = 0`,
/// or `none (the default scheduler)`.
impl std::fmt::Display for RtOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.settings();
        if v.is_empty() {
            f.write_str("none (the default scheduler)")
        } else {
            f.write_str(&v.join(", "))
        }
    }
}

const MLOCKALL: &str = "mlockall";
const DMA_LATENCY: &str = "/dev/cpu_dma_latency = 0";
fn pinning(cpu: usize) -> String {
    format!("pinning to CPU {cpu}")
}
fn fifo(p: i32) -> String {
    format!("SCHED_FIFO priority {p}")
}

/// Whether one real-time setting was granted.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtSetting {
    /// The setting, as [`RtOptions::settings`] names it.
    pub setting: String,
    /// The OS granted it.
    pub granted: bool,
    /// Why not, as the OS said it.
    pub reason: Option<String>,
}

/// What one process of a run asked for and got.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtStatus {
    /// The process (`driver`, `controller`, `recorder`).
    pub process: String,
    /// `false`: the process does not say what it got (a driver of its own making).
    pub known: bool,
    /// Each setting asked for.
    pub settings: Vec<RtSetting>,
    /// What the process reports it has (a driver's `timing-driver.json`, `realtime`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub granted: Option<RtGranted>,
    /// Why the process's own record could not be read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unreadable: Option<String>,
}

impl RtStatus {
    /// The status of a process that applied `o` with [`apply`] and wrote its warnings to
    /// `log` (a refused setting is the line `warning: <setting> refused: <reason> (…)`).
    pub fn from_log(process: &str, o: &RtOptions, log: &str) -> RtStatus {
        let settings = o
            .settings()
            .into_iter()
            .map(|setting| {
                let needle = format!("{setting} refused: ");
                let reason = log.lines().find_map(|l| {
                    l.find(&needle).map(|at| {
                        let r = &l[at + needle.len()..];
                        r.split(" (continuing")
                            .next()
                            .unwrap_or(r)
                            .trim()
                            .to_string()
                    })
                });
                RtSetting {
                    granted: reason.is_none(),
                    setting,
                    reason,
                }
            })
            .collect();
        RtStatus {
            process: process.to_string(),
            known: true,
            settings,
            granted: None,
            unreadable: None,
        }
    }

    /// This status with what the process reported of itself: its record (`v`, a report's
    /// `realtime`) read, or why it could not be.
    pub fn with_report(mut self, v: &serde_json::Value) -> RtStatus {
        match RtGranted::from_value(v) {
            Ok(g) => {
                self.known = true;
                self.granted = Some(g);
            }
            Err(e) => self.unreadable = Some(e.to_string()),
        }
        self
    }

    /// A process that does not report what it got.
    pub fn unknown(process: &str) -> RtStatus {
        RtStatus {
            process: process.to_string(),
            known: false,
            settings: Vec::new(),
            granted: None,
            unreadable: None,
        }
    }
}

impl std::fmt::Display for RtStatus {
    /// `controller: SCHED_FIFO priority 70 granted, mlockall refused (Operation not permitted)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: ", self.process)?;
        if let Some(g) = &self.granted {
            return write!(f, "{g} (as it reports)");
        }
        if let Some(e) = &self.unreadable {
            return write!(
                f,
                "not known: its report's real-time record does not read ({e}; \
                 docs/driver-contract.md, \"Real-time options\")"
            );
        }
        if !self.known {
            return write!(
                f,
                "not known (the driver does not report its real-time settings)"
            );
        }
        if self.settings.is_empty() {
            return write!(f, "none asked (the default scheduler)");
        }
        let parts: Vec<String> = self
            .settings
            .iter()
            .map(|s| match &s.reason {
                None => format!("{} granted", s.setting),
                Some(r) => format!("{} refused ({r})", s.setting),
            })
            .collect();
        write!(f, "{}", parts.join(", "))
    }
}

/// A setting the OS refused.
#[derive(Debug, thiserror::Error)]
#[error("{setting} refused: {source}")]
pub struct RtRefused {
    /// What was asked, e.g. `SCHED_FIFO priority 80`.
    pub setting: String,
    /// The OS's answer.
    pub source: std::io::Error,
}

/// What [`apply`] achieved; keep it alive for the process's life (it holds the DMA-latency file).
#[derive(Debug, Default)]
pub struct RtGuard {
    _dma: Option<File>,
    /// `mlockall` succeeded.
    locked: bool,
    /// Settings refused (as warnings).
    pub refused: Vec<RtRefused>,
}

impl RtRefused {
    /// The OS's error number (what an `RtRefused` event carries as its code), 0 if none.
    pub fn errno(&self) -> u32 {
        self.source.raw_os_error().unwrap_or(0).max(0) as u32
    }
}

impl RtGuard {
    /// The error number of each refused setting, in the order they were asked.
    pub fn refused_errno(&self) -> Vec<u32> {
        self.refused.iter().map(RtRefused::errno).collect()
    }

    /// What the calling thread has now (its scheduler and CPUs measured) with what this set-up
    /// got of the memory lock and the DMA latency, and each refusal: the record a driver
    /// reports.
    pub fn granted(&self) -> RtGranted {
        let refused = self
            .refused
            .iter()
            .map(|r| format!("{}: {}", r.setting, r.source))
            .collect();
        RtGranted::measure(self.locked, self._dma.as_ref().map(|_| 0), refused)
    }
}

fn check(rc: i32, setting: String) -> Result<(), RtRefused> {
    if rc == 0 {
        Ok(())
    } else {
        Err(RtRefused {
            setting,
            source: std::io::Error::last_os_error(),
        })
    }
}

/// Apply the options to the calling process. Refusals are collected in the guard (and printed
/// as warnings to stderr) unless `strict`, where the first one is returned.
pub fn apply(o: &RtOptions) -> Result<RtGuard, RtRefused> {
    let mut g = RtGuard::default();
    let note = |r: Result<(), RtRefused>, g: &mut RtGuard| -> Result<(), RtRefused> {
        match r {
            Ok(()) => Ok(()),
            Err(e) if o.strict => Err(e),
            Err(e) => {
                crate::errln!("warning: {e} (continuing without it; use strict mode to fail)");
                g.refused.push(e);
                Ok(())
            }
        }
    };
    if o.mlockall {
        let rc = lock_memory();
        if rc == 0 {
            MEMORY_LOCKED.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        g.locked = rc == 0;
        note(check(rc, MLOCKALL.into()), &mut g)?;
    }
    if let Some(cpu) = o.cpu.filter(|&c| c >= MAX_CPUS) {
        note(
            Err(RtRefused {
                setting: pinning(cpu),
                source: std::io::Error::from_raw_os_error(libc::EINVAL),
            }),
            &mut g,
        )?;
    }
    if let Some(cpu) = o.cpu.filter(|&c| c < MAX_CPUS) {
        // SAFETY: cpu_set_t is plain data; CPU_SET writes inside it (cpu < CPU_SETSIZE).
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        note(check(rc, pinning(cpu)), &mut g)?;
    }
    if let Some(p) = o.fifo_priority {
        let param = libc::sched_param { sched_priority: p };
        // SAFETY: valid pointer to a local sched_param.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        note(check(rc, fifo(p)), &mut g)?;
    }
    if o.dma_latency_zero {
        let r = File::options()
            .write(true)
            .open("/dev/cpu_dma_latency")
            .and_then(|mut f| f.write_all(&0i32.to_ne_bytes()).map(|_| f));
        match r {
            Ok(f) => g._dma = Some(f),
            Err(source) => note(
                Err(RtRefused {
                    setting: DMA_LATENCY.into(),
                    source,
                }),
                &mut g,
            )?,
        }
    }
    Ok(g)
}

/// This process asked for `mlockall` and got it.
static MEMORY_LOCKED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Lock every page mapped now, faulting it in (`MCL_CURRENT`), and every page mapped later
/// as it is first touched (`MCL_FUTURE | MCL_ONFAULT`): a mapping made later is locked page by
/// page, never faulted in whole when it is made. The difference is the loop's: iceoryx2 maps a
/// peer's shared memory (its data segment, 0.7–1.4 MB with the contract's buffers) on the
/// real-time thread inside the receive or send that first sees the peer, and with
/// `MCL_FUTURE` alone that mapping faulted in every page of it there and then (10–11 ms of
/// the driver's cycle when a process joined the run; `docs/performance.md`). Returns the
/// first call's result (0, or -1 with errno set).
fn lock_memory() -> i32 {
    // SAFETY: plain syscalls with constant flags. The second call, without MCL_CURRENT,
    // changes only how later mappings are locked (the kernel's default flags of the process).
    unsafe {
        let rc = libc::mlockall(libc::MCL_CURRENT);
        if rc != 0 {
            return rc;
        }
        libc::mlockall(libc::MCL_FUTURE | libc::MCL_ONFAULT)
    }
}

/// After a process has opened its own ports (its shared memory mapped): fault in and lock
/// them now, before its loop, as `mlockall` did for everything mapped before it (a no-op when
/// the process did not lock its memory). Later mappings stay locked on first touch.
pub fn lock_mapped_memory() {
    if MEMORY_LOCKED.load(std::sync::atomic::Ordering::Relaxed) {
        let _ = lock_memory();
    }
}

/// Files and folders this process creates from now on are its owner's alone (umask 077; the
/// children it starts inherit it): a run folder, its logs, reports and recording.
pub fn owner_only() {
    // SAFETY: umask has no preconditions.
    unsafe { libc::umask(0o077) };
}

/// What this process writes from now on is as private as the folder `dir` it comes from: when
/// `dir` is its owner's alone (no group or other bits, as a run folder is), [`owner_only`]; a
/// report, a CSV export or a fit of a private run is never readable by other users.
pub fn private_as(dir: &std::path::Path) {
    use std::os::unix::fs::PermissionsExt;
    if std::fs::metadata(dir).is_ok_and(|m| m.permissions().mode() & 0o077 == 0) {
        owner_only();
    }
}

/// Make the folder `dir` and its missing parents, owner-only (0700); returns the topmost
/// folder it created (`None`: `dir` existed, and keeps its mode), which a caller that fails
/// later removes to leave nothing behind.
pub fn make_private_dir(dir: &std::path::Path) -> std::io::Result<Option<std::path::PathBuf>> {
    use std::os::unix::fs::DirBuilderExt;
    owner_only();
    let mut top = None;
    let mut p = dir;
    while !p.as_os_str().is_empty() && std::fs::symlink_metadata(p).is_err() {
        top = Some(p.to_path_buf());
        match p.parent() {
            Some(q) => p = q,
            None => break,
        }
    }
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)?;
    Ok(top)
}

/// Bytes an unprivileged writer may still write on the file system holding `dir` (`None`:
/// it cannot be asked).
pub fn free_bytes(dir: &std::path::Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    // SAFETY: a NUL-terminated path and a zeroed statvfs to fill.
    unsafe {
        let mut st: libc::statvfs = std::mem::zeroed();
        (libc::statvfs(c.as_ptr(), &mut st) == 0).then(|| st.f_bavail as u64 * st.f_frsize as u64)
    }
}

/// Write `bytes` to `path` whole or not at all: into `path.tmp`, then renamed over it (a full
/// disk leaves the previous file, or none, never a truncated one).
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    let r = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// What a command of the command line ended with: its exit code and what it prints where,
/// decided by the crate that owns the command (the binary only hands both streams over).
pub trait Outcome: std::fmt::Display {
    /// The process's exit code for it (default 0: success).
    fn exit_code(&self) -> u8 {
        0
    }

    /// Print it: by default its `Display` as a line on stdout; an outcome that also warns (what
    /// is missing, a run's fault) or is a refusal (a domain in use) says so on `stderr`.
    fn print(
        &self,
        stdout: &mut dyn std::io::Write,
        _stderr: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        writeln!(stdout, "{self}")
    }
}

/// `println!` that never panics: a closed pipe or a full disk loses the line, not the
/// process (a supervisor's summary, a child's log in the run folder).
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => {{
        use ::std::io::Write as _;
        let _ = writeln!(::std::io::stdout(), $($t)*);
    }};
}

/// `eprintln!` that never panics: a child's stderr is its log file in the run folder, and a
/// full disk must not turn a failed log line into a crash.
#[macro_export]
macro_rules! errln {
    ($($t:tt)*) => {{
        use ::std::io::Write as _;
        let _ = writeln!(::std::io::stderr(), $($t)*);
    }};
}

/// Give `SIGPIPE` back its default action (end the process quietly), which Rust's runtime
/// ignores: a command that only prints (`flexhil bench | head -1`) then stops when its reader
/// goes away instead of panicking in `println!`. Not for a process that supervises children:
/// a closed terminal pipe must not kill it while they run.
pub fn default_sigpipe() {
    // SAFETY: setting a signal's disposition to its default has no preconditions.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
}

/// `CLOCK_MONOTONIC` now, ns.
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid pointer to a local timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until `CLOCK_MONOTONIC` reaches `deadline_ns` (absolute: no drift, no accumulation of
/// wake-up lateness). Returns at once if the deadline has passed; retries on EINTR.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid pointer; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// The value of the first line of a `/proc` (or any text) file that starts with `key`, after
/// its last `:` (`""`: the first line whole); `""` when the file or the line is missing. For
/// describing the machine (`/proc/cpuinfo`'s `model name`, the kernel release) in reports.
pub fn proc_value(path: &str, key: &str) -> String {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| key.is_empty() || l.starts_with(key))
                .map(|l| l.split(':').next_back().unwrap_or(l).trim().to_string())
        })
        .unwrap_or_default()
}

/// The machine a run or a measurement was made on, in the reports' words: `host`, `kernel`
/// (release), `cpu` (model name) and `cpus` (available to the process). The one description
/// of the machine: the recording's metadata and the jitter report both write it.
pub fn machine() -> [(&'static str, String); 4] {
    [
        ("host", proc_value("/proc/sys/kernel/hostname", "")),
        ("kernel", proc_value("/proc/sys/kernel/osrelease", "")),
        ("cpu", proc_value("/proc/cpuinfo", "model name")),
        (
            "cpus",
            std::thread::available_parallelism()
                .map(|n| n.get().to_string())
                .unwrap_or_default(),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_machine_is_named_by_host_kernel_cpu_and_cpu_count() {
        let m = machine();
        let keys: Vec<&str> = m.iter().map(|(k, _)| *k).collect();
        assert_eq!(keys, ["host", "kernel", "cpu", "cpus"]);
        assert!(m[3].1.parse::<usize>().is_ok_and(|n| n >= 1), "{m:?}");
        assert!(!m[1].1.is_empty(), "the kernel release is read: {m:?}");
    }

    #[test]
    fn absolute_sleep_reaches_its_deadline() {
        let t0 = now_ns();
        sleep_until_ns(t0 + 2_000_000);
        let t1 = now_ns();
        assert!(t1 >= t0 + 2_000_000);
        // a past deadline returns at once
        sleep_until_ns(t0);
        assert!(now_ns() - t1 < 50_000_000);
    }

    #[test]
    fn refused_settings_warn_unless_strict() {
        // CPU 1023 does not exist on this machine: refused either way
        let o = RtOptions {
            cpu: Some(1023),
            ..RtOptions::default()
        };
        let g = apply(&o).unwrap();
        assert_eq!(g.refused.len(), 1);
        assert!(g.refused[0].setting.contains("CPU 1023"));
        let strict = RtOptions { strict: true, ..o };
        assert!(apply(&strict).is_err());
    }

    #[test]
    fn a_refusal_in_the_log_names_the_setting_it_refused_and_the_rest_were_granted() {
        let o = RtOptions {
            fifo_priority: Some(80),
            mlockall: true,
            cpu: Some(1023),
            dma_latency_zero: true,
            strict: false,
        };
        // the warning exactly as apply prints it
        let g = apply(&RtOptions {
            cpu: Some(1023),
            ..RtOptions::default()
        })
        .unwrap();
        let log = format!(
            "plant-emulator: starting\nwarning: {} (continuing without it; use strict mode to fail)\n",
            g.refused[0]
        );
        let st = RtStatus::from_log("driver", &o, &log);
        assert_eq!(st.settings.len(), 4);
        let by = |n: &str| st.settings.iter().find(|s| s.setting.contains(n)).unwrap();
        assert!(!by("CPU 1023").granted);
        assert_eq!(
            by("CPU 1023").reason.as_deref(),
            Some("Invalid argument (os error 22)")
        );
        assert!(by("SCHED_FIFO").granted && by("mlockall").granted && by("dma").granted);
        let text = st.to_string();
        assert_eq!(
            text,
            "driver: mlockall granted, pinning to CPU 1023 refused (Invalid argument (os error 22)), \
             SCHED_FIFO priority 80 granted, /dev/cpu_dma_latency = 0 granted"
        );
        assert!(!text.contains("Some(") && !text.contains("RtOptions"));
        assert_eq!(
            RtStatus::from_log("recorder", &RtOptions::default(), "").to_string(),
            "recorder: none asked (the default scheduler)"
        );
        assert_eq!(
            RtOptions::default().to_string(),
            "none (the default scheduler)"
        );
        let asked = RtOptions {
            fifo_priority: Some(80),
            mlockall: true,
            dma_latency_zero: true,
            ..RtOptions::default()
        };
        assert_eq!(
            asked.to_string(),
            "mlockall, SCHED_FIFO priority 80, /dev/cpu_dma_latency = 0"
        );
    }
}
pub mod timing;
