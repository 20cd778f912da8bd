//! The driver host as a C library: `libflexhil_driver_c.so` and `libflexhil_driver_c.a`, with
//! the header `include/flexhil_driver.h` (which includes `crates/wire/include/flexhil_wire.h`).
//!
//! A C or C++ driver fills a [`flexhil_drive_ops_t`] with its hardware callbacks (configure,
//! activate, write the torque, read the measurement, hold, safe stop, deactivate, and
//! optionally its bus's cycle wait, fault reset and fault injection) and calls
//! [`flexhil_run_driver`] with the process's `argc`/`argv`. Everything else is the library's —
//! the same host the Rust drivers run on ([`flexhil_driver::run_driver`]): the launch
//! arguments `flexhil run` passes, the clock and its skipped cycles, the command selection and
//! binding, the lifecycle and deadline policy, the fault path, the events, the status bits
//! and outcome of every sample, the timing report, the real-time set-up and SIGINT/SIGTERM.
//!
//! The callbacks run on the library's thread, one at a time. `wait_next_cycle`, `write`,
//! `hold` and `read` are the real-time path: they must not block past their cycle, allocate
//! or log. `docs/driver-contract.md` has a minimal complete driver.
#![deny(missing_docs)]
#![allow(non_camel_case_types)]

use flexhil_driver::cli::{prepare, DriverCli, DriverSettings};
use flexhil_driver::{CommandOutcome, Drive, Fault, FaultCode, Measurement};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The version of the callback table's layout: [`flexhil_drive_ops_t::abi_version`] must
/// carry it (`FLEXHIL_DRIVER_ABI_VERSION` in the header).
pub const ABI_VERSION: u32 = 2;

/// What a driver measures at one cycle (`flexhil_measurement_t`), SI units. The library
/// fills the sample's time, state, outcome and its own status bits.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct flexhil_measurement_t {
    /// Joint angles θ1, θ2, rad.
    pub theta_rad: [f64; 2],
    /// Joint velocities, rad/s.
    pub dtheta_rad_per_s: [f64; 2],
    /// Link 2's tip deflection `w_E`, m (0 without strain gauges).
    pub tip_deflection_m: f64,
    /// Tip force along −e_a (axial, the paper's Q), N.
    pub tip_force_axial_n: f64,
    /// Tip force along e_n (transverse), N.
    pub tip_force_transverse_n: f64,
    /// The drive's own status bits (`FLEXHIL_STATUS_TORQUE_SATURATED`, …).
    pub status: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

/// A fault (`flexhil_fault_t`): a `FLEXHIL_FAULT_*` code and the drive's own error code
/// (CiA 402 object 0x603F; 0 if none).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct flexhil_fault_t {
    /// `FLEXHIL_FAULT_*`.
    pub code: u32,
    /// The drive's own error code.
    pub detail: u32,
}

/// What the driver gets at `configure` (`flexhil_settings_t`): the run's settings from the
/// launch arguments and the scenario file. The strings live until `flexhil_run_driver`
/// returns.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct flexhil_settings_t {
    /// The run's domain (iceoryx2 prefix `flexhil_<domain>_`).
    pub domain: *const c_char,
    /// The scenario file, or NULL.
    pub config_path: *const c_char,
    /// The run folder, or NULL.
    pub out_dir: *const c_char,
    /// The cycle period, ns.
    pub period_ns: u64,
    /// Consecutive on-time commands before the drive activates.
    pub activation_ticks: u32,
    /// Cycles a missing command's predecessor is held before the safe action.
    pub hold_ticks: u32,
    /// The safe action: 0 zero torque, 1 hold the last command.
    pub safe_action: u32,
    /// 1: started with `--test-faults` (fault injection requests are honoured).
    pub test_faults: u32,
    /// Saturate each joint's torque at this, N·m (`plant.torque_limit_n_m`), and flag it.
    pub torque_limit_n_m: [f64; 2],
    /// Joint 1's initial angle, rad (`initial.theta1_rad`): `initial_theta_rad[0]`.
    pub initial_theta1_rad: f64,
    /// The surface `a·X + b·Y = c` (`[contact]`), normalised: `a² + b² = 1`, `c` in m. The
    /// solid is the side `a·X + b·Y > c`: a tip there penetrates by `a·X + b·Y − c` and is
    /// pushed back with `F = −f_n·(a, b)`; the base is on the other side.
    pub surface: [f64; 3],
    /// The arm's link lengths `L1`, `L2`, m (`plant.l1_m`, `plant.l2_m`): the controller's
    /// geometry (joint 1 to joint 2, joint 2 to the tip).
    pub link_length_m: [f64; 2],
    /// The pose the controller expects at the start, rad: `[θ1, Ψ(θ1)]`, the undeformed tip on
    /// the surface with the elbow away from it (`initial.kind = "on_surface"`), or
    /// `initial.theta_rad` (`"free"`). An emulating drive starts its arm there.
    pub initial_theta_rad: [f64; 2],
    /// Gravity in the arm's plane, m/s²: 0, the controller's model is an arm moving in a
    /// horizontal plane. An arm in a vertical plane needs its drive to compensate gravity.
    pub gravity_m_per_s2: f64,
}

/// `int configure(void *user, const flexhil_settings_t *settings)`.
pub type ConfigureFn = unsafe extern "C" fn(*mut c_void, *const flexhil_settings_t) -> c_int;
/// `int activate(void *user)`, `void hold(void *user)` and the like.
pub type UserFn = unsafe extern "C" fn(*mut c_void) -> c_int;
/// `void hold(void *user)`.
pub type VoidFn = unsafe extern "C" fn(*mut c_void);
/// `int write(void *user, const double tau_n_m[2], uint32_t outcome, flexhil_fault_t *fault)`.
pub type WriteFn =
    unsafe extern "C" fn(*mut c_void, *const f64, u32, *mut flexhil_fault_t) -> c_int;
/// `int read(void *user, flexhil_measurement_t *m, flexhil_fault_t *fault)`.
pub type ReadFn =
    unsafe extern "C" fn(*mut c_void, *mut flexhil_measurement_t, *mut flexhil_fault_t) -> c_int;
/// `uint64_t wait_next_cycle(void *user, uint64_t deadline_ns)`.
pub type WaitFn = unsafe extern "C" fn(*mut c_void, u64) -> u64;
/// `int reset_fault(void *user, flexhil_fault_t *still)`.
pub type ResetFn = unsafe extern "C" fn(*mut c_void, *mut flexhil_fault_t) -> c_int;
/// `int inject_fault(void *user, const flexhil_fault_t *fault)`.
pub type InjectFn = unsafe extern "C" fn(*mut c_void, *const flexhil_fault_t) -> c_int;

/// The driver's callbacks (`flexhil_drive_ops_t`). Each gets `user` first. Required:
/// `activate`, `write`, `read`, `hold`, `safe_stop`; the others may be NULL.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct flexhil_drive_ops_t {
    /// [`ABI_VERSION`] (`FLEXHIL_DRIVER_ABI_VERSION`).
    pub abi_version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// The process's iceoryx2 node name and the name in its timing report, e.g. `"c-drive"`.
    pub name: *const c_char,
    /// Handed back to every callback.
    pub user: *mut c_void,
    /// Bring the hardware up, torque off (brakes on, if any); 0 ok, else exit 1 with nothing
    /// left in the domain. Called once, before the first cycle. NULL: nothing to do.
    pub configure: Option<ConfigureFn>,
    /// Enable torque (CiA 402 switch on, enable operation); 0 ok, else the run ends. Called
    /// at the first activation and again after each fault reset.
    pub activate: Option<UserFn>,
    /// Apply `tau_n_m` for the cycle that starts now (`outcome`: `FLEXHIL_COMMAND_APPLIED`,
    /// `_HELD` or `_SAFE_ACTION`: the library chose the torque; the safe action is zero
    /// torque or the last command, never the brakes), saturating at the limit (then set
    /// `FLEXHIL_STATUS_TORQUE_SATURATED` in the next read); 0 ok, else a fault: fill `*fault`
    /// (a zero code reads as `FLEXHIL_FAULT_OTHER` with the return value as detail).
    pub write: Option<WriteFn>,
    /// Fill `*m` with what the drive measures now, every cycle in every state (after `write`
    /// or `hold`); 0 ok, else a fault as for `write` (the library publishes the last good
    /// measurement; in fault the error is ignored).
    pub read: Option<ReadFn>,
    /// A cycle without torque (inactive, fault): torque off, holding brakes on if any.
    pub hold: Option<VoidFn>,
    /// Torque off now, brakes on if any (a fault; the end of the run).
    pub safe_stop: Option<VoidFn>,
    /// Torque off at the end of the run, close the bus. NULL: `safe_stop`.
    pub deactivate: Option<VoidFn>,
    /// Wait for the cycle due at `deadline_ns` (CLOCK_MONOTONIC) and return the wake's
    /// CLOCK_MONOTONIC time: a bus driver returns on its bus cycle. NULL: the library sleeps
    /// to the deadline.
    pub wait_next_cycle: Option<WaitFn>,
    /// Clear the drive's fault (CiA 402 fault reset) on a reset request; 0 cleared, else the
    /// fault persists (fill `*still`). NULL: always cleared.
    pub reset_fault: Option<ResetFn>,
    /// A test bench's request (`--test-faults`): make the hardware fault with `*fault` at its
    /// next write or read (this cycle's) and latch it until `reset_fault`; a zero `detail`:
    /// report the drive's own error code, if any. 1 if it will, 0 if it cannot (the library
    /// then faults with `*fault` as if it had). NULL: cannot.
    pub inject_fault: Option<InjectFn>,
}

/// A callback that returned an error (configure, activate).
#[derive(Debug, thiserror::Error)]
#[error("the drive's {callback} callback returned {code}")]
pub struct CallbackError {
    /// Which callback.
    pub callback: &'static str,
    /// What it returned.
    pub code: c_int,
}

/// The C callbacks as a [`Drive`].
struct CDrive {
    ops: flexhil_drive_ops_t,
    name: &'static str,
    settings: flexhil_settings_t,
}

/// The fault a callback returned: its code from the table; 0 reads as "other" with the
/// return value as detail; a code outside the table is counted and named at the end (the
/// drive still faults, as "other" with the code as its detail).
fn fault_of(rc: c_int, f: flexhil_fault_t) -> Fault {
    use std::sync::atomic::Ordering::Relaxed;
    if f.code != 0 && FaultCode::from_code(f.code).is_none() {
        if BAD_FAULT_CODES.fetch_add(1, Relaxed) == 0 {
            FIRST_BAD_FAULT_CODE.store(f.code, Relaxed);
        }
        return Fault {
            code: FaultCode::Other,
            detail: f.code,
        };
    }
    match FaultCode::from_code(f.code).filter(|c| *c != FaultCode::None) {
        Some(code) => Fault {
            code,
            detail: f.detail,
        },
        None => Fault {
            code: FaultCode::Other,
            detail: if f.detail != 0 { f.detail } else { rc as u32 },
        },
    }
}

thread_local! {
    /// The cycle under way, for [`flexhil_current_cycle`] (the callbacks' thread).
    static CYCLE: std::cell::Cell<flexhil_driver::CycleContext> =
        const { std::cell::Cell::new(flexhil_driver::CycleContext { tick: 0, seq: 0, wake_ns: 0, t_s: 0.0 }) };
}

/// The driver's own arguments: those after `--` on its command line.
static DRIVER_ARGS: std::sync::OnceLock<Vec<CString>> = std::sync::OnceLock::new();

/// The cycle under way (`flexhil_cycle_t`): its tick, the `seq` of the sample it publishes,
/// the wake stamp and the run's time. Called from a callback (on the library's thread); all
/// zero before the first cycle.
///
/// # Safety
/// `out` points to a `flexhil_cycle_t` (or is NULL: nothing is written).
#[no_mangle]
pub unsafe extern "C" fn flexhil_current_cycle(out: *mut flexhil_driver::CycleContext) {
    // SAFETY: the caller's promise; NULL checked.
    if let Some(o) = unsafe { out.as_mut() } {
        *o = CYCLE.with(|c| c.get());
    }
}

/// The driver's own arguments, those after `--` on its command line (`prog --domain D … --
/// --bus can0`): `*argc` of them, NUL-terminated, valid for the process's life; none (and
/// `*argc` 0) before `flexhil_run_driver` parsed them, i.e. from `configure` on.
///
/// # Safety
/// `argc` points to an `int` (or is NULL).
#[no_mangle]
pub unsafe extern "C" fn flexhil_driver_args(argc: *mut c_int) -> *const *const c_char {
    thread_local! {
        static PTRS: std::cell::RefCell<Vec<*const c_char>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    let args = DRIVER_ARGS.get().map_or(&[][..], |a| &a[..]);
    // SAFETY: the caller's promise; NULL checked.
    if let Some(n) = unsafe { argc.as_mut() } {
        *n = args.len() as c_int;
    }
    PTRS.with(|p| {
        let mut p = p.borrow_mut();
        p.clear();
        p.extend(args.iter().map(|a| a.as_ptr()));
        p.push(std::ptr::null());
        p.as_ptr()
    })
}

impl Drive for CDrive {
    type Error = CallbackError;

    #[inline]
    fn begin_cycle(&mut self, cycle: flexhil_driver::CycleContext) {
        CYCLE.with(|c| c.set(cycle));
    }

    fn name(&self) -> &'static str {
        self.name
    }

    fn configure(&mut self) -> Result<(), CallbackError> {
        let Some(f) = self.ops.configure else {
            return Ok(());
        };
        // SAFETY: the callback and `user` are the driver's; `settings` outlives the call.
        let rc = unsafe { f(self.ops.user, &self.settings) };
        match rc {
            0 => Ok(()),
            code => Err(CallbackError {
                callback: "configure",
                code,
            }),
        }
    }

    #[inline]
    fn wait_next_cycle(&mut self, deadline_ns: u64) -> u64 {
        match self.ops.wait_next_cycle {
            // SAFETY: the driver's callback with its own `user`.
            Some(f) => unsafe { f(self.ops.user, deadline_ns) },
            None => {
                flexhil_rt::sleep_until_ns(deadline_ns);
                flexhil_rt::now_ns()
            }
        }
    }

    fn activate(&mut self) -> Result<(), CallbackError> {
        let f = self.ops.activate.expect("checked at start");
        // SAFETY: the driver's callback with its own `user`.
        match unsafe { f(self.ops.user) } {
            0 => Ok(()),
            code => Err(CallbackError {
                callback: "activate",
                code,
            }),
        }
    }

    #[inline]
    fn write(&mut self, tau_n_m: [f64; 2], outcome: CommandOutcome) -> Result<(), Fault> {
        let f = self.ops.write.expect("checked at start");
        let mut fault = flexhil_fault_t::default();
        // SAFETY: `tau_n_m` is two doubles that outlive the call; `fault` is ours.
        let rc = unsafe { f(self.ops.user, tau_n_m.as_ptr(), outcome as u32, &mut fault) };
        if rc == 0 {
            Ok(())
        } else {
            Err(fault_of(rc, fault))
        }
    }

    #[inline]
    fn hold(&mut self) {
        let f = self.ops.hold.expect("checked at start");
        // SAFETY: the driver's callback with its own `user`.
        unsafe { f(self.ops.user) }
    }

    #[inline]
    fn read(&mut self) -> Result<Measurement, Fault> {
        let f = self.ops.read.expect("checked at start");
        let mut m = flexhil_measurement_t::default();
        let mut fault = flexhil_fault_t::default();
        // SAFETY: `m` and `fault` are ours and outlive the call.
        let rc = unsafe { f(self.ops.user, &mut m, &mut fault) };
        if rc != 0 {
            return Err(fault_of(rc, fault));
        }
        Ok(Measurement {
            theta_rad: m.theta_rad,
            dtheta_rad_per_s: m.dtheta_rad_per_s,
            tip_deflection_m: m.tip_deflection_m,
            tip_force_axial_n: m.tip_force_axial_n,
            tip_force_transverse_n: m.tip_force_transverse_n,
            status: m.status,
            ..Measurement::default()
        })
    }

    fn safe_stop(&mut self) {
        let f = self.ops.safe_stop.expect("checked at start");
        // SAFETY: the driver's callback with its own `user`.
        unsafe { f(self.ops.user) }
    }

    fn deactivate(&mut self) {
        match self.ops.deactivate {
            // SAFETY: the driver's callback with its own `user`.
            Some(f) => unsafe { f(self.ops.user) },
            None => self.safe_stop(),
        }
    }

    fn reset_fault(&mut self) -> Result<(), Fault> {
        let Some(f) = self.ops.reset_fault else {
            return Ok(());
        };
        let mut still = flexhil_fault_t::default();
        // SAFETY: `still` is ours.
        match unsafe { f(self.ops.user, &mut still) } {
            0 => Ok(()),
            rc => Err(fault_of(rc, still)),
        }
    }

    fn inject_fault(&mut self, fault: Fault) -> bool {
        let Some(f) = self.ops.inject_fault else {
            return false;
        };
        let c = flexhil_fault_t {
            code: fault.code as u32,
            detail: fault.detail,
        };
        // SAFETY: `c` outlives the call.
        unsafe { f(self.ops.user, &c) != 0 }
    }
}

/// Set by the first call of [`flexhil_run_driver`]: a second one is refused.
static CALLED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The fault codes outside the table a callback returned: how many, and the first.
static BAD_FAULT_CODES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
static FIRST_BAD_FAULT_CODE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

/// The process's arguments as strings (`argv[0]` first).
///
/// # Safety
/// `argv` holds `argc` NUL-terminated strings (or is NULL with `argc` 0).
unsafe fn args(argc: c_int, argv: *const *const c_char) -> Vec<String> {
    (0..argc.max(0) as usize)
        .map(|i| {
            // SAFETY: the caller's promise.
            let p = unsafe { *argv.add(i) };
            if p.is_null() {
                String::new()
            } else {
                // SAFETY: a NUL-terminated string by the caller's promise.
                unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
            }
        })
        .collect()
}

/// Run the driver whose callbacks are `ops` with the process's arguments (`--domain D
/// --config F --out DIR --duration S [--no-rt] [--rt-priority P] [--strict-rt]
/// [--test-faults] --launcher-pid P`, as `flexhil run` passes them, or `--standalone` by hand) until SIGINT, SIGTERM or the duration.
/// Returns the process's exit code: 0 a clean stop, 1 a failure at run time (a port, a
/// callback's error), 2 bad arguments, a bad scenario or a bad callback table. Call it once
/// per process (it installs the SIGINT/SIGTERM handler).
///
/// # Safety
/// `argv` holds `argc` NUL-terminated strings; `ops` points to a valid table whose `name` is
/// NUL-terminated and whose callbacks may be called with `ops->user` until it returns.
#[no_mangle]
pub unsafe extern "C" fn flexhil_run_driver(
    argc: c_int,
    argv: *const *const c_char,
    ops: *const flexhil_drive_ops_t,
) -> c_int {
    if argv.is_null() && argc != 0 {
        eprintln!(
            "driver: error: flexhil_run_driver was given argv NULL with argc {argc}: pass \
             main's argc and argv"
        );
        return 2;
    }
    if CALLED.swap(true, std::sync::atomic::Ordering::SeqCst) {
        eprintln!(
            "driver: error: flexhil_run_driver was called a second time in this process: it \
             runs the driver once per process (its signal handler, its node)"
        );
        return 2;
    }
    // SAFETY: the caller's promises, passed on.
    let args = unsafe { args(argc, argv) };
    let prog = args
        .first()
        .and_then(|a| a.rsplit('/').next())
        .filter(|a| !a.is_empty())
        .unwrap_or("driver")
        .to_string();
    // SAFETY: the caller's promise.
    let ops = match unsafe { ops.as_ref() } {
        Some(o) => *o,
        None => {
            eprintln!("{prog}: error: flexhil_run_driver was given no callback table (NULL)");
            return 2;
        }
    };
    // a panic must not unwind into C: it ends the run with exit code 1
    catch_unwind(AssertUnwindSafe(|| run(&prog, &args, ops))).unwrap_or_else(|_| {
        eprintln!("{prog}: error: internal error in the driver host (a panic)");
        1
    })
}

fn run(prog: &str, args: &[String], ops: flexhil_drive_ops_t) -> c_int {
    if let Err(e) = check_ops(&ops) {
        eprintln!("{prog}: error: {e}");
        return 2;
    }
    let cli = match parse(args) {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    // SAFETY: checked non-NULL; NUL-terminated by the caller's promise.
    let name = unsafe { CStr::from_ptr(ops.name) }
        .to_string_lossy()
        .into_owned();
    // from here on the process is named as the run's summary and timing report name it
    let prog = name.as_str();
    let (options, _rt) = match prepare(&cli) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{prog}: error: {e}");
            return if e.exit_code() == 2 { 2 } else { 1 };
        }
    };
    let held = settings_for(&cli, &options);
    let mut drive = CDrive {
        ops,
        // the node's name for the process's life (one driver per process)
        name: Box::leak(name.clone().into_boxed_str()),
        settings: held.settings,
    };
    let result = flexhil_driver::run_driver(&options, &mut drive);
    finish(prog, result, options.period_ns)
}

/// The host's flags from the command line, the driver's own (after `--`) kept for
/// `flexhil_driver_args()`; `Err`: the exit code (usage printed: 2, `--help`: 0).
fn parse(args: &[String]) -> Result<DriverCli, c_int> {
    match <ParseArgs as clap::Parser>::try_parse_from(args) {
        Ok(p) => {
            let own = p
                .driver_args
                .iter()
                .map(|a| CString::new(a.as_str()).unwrap_or_default());
            let _ = DRIVER_ARGS.set(own.collect());
            Ok(p.driver)
        }
        Err(e) => {
            let _ = e.print();
            Err(if e.use_stderr() { 2 } else { 0 })
        }
    }
}

/// The settings handed to `configure`, with the C strings they point into (a `CString`'s
/// buffer does not move with it, so the pointers stay valid while this lives).
struct HeldSettings {
    settings: flexhil_settings_t,
    _strings: [Option<CString>; 3],
}

/// What `configure` is told: the run's flags, and what the host read of the scenario.
fn settings_for(cli: &DriverCli, options: &flexhil_driver::DriverOptions) -> HeldSettings {
    // prepare() has read and range-checked the same file
    let s = DriverSettings::load(cli.process.config.as_deref()).unwrap_or_default();
    // load() refused a pose out of the arm's reach
    let pose = s.initial_pose_rad().unwrap_or([s.initial.theta1_rad, 0.0]);
    let cstr = |t: &str| CString::new(t).unwrap_or_default();
    let path = |p: &Option<std::path::PathBuf>| p.as_ref().map(|p| cstr(&p.to_string_lossy()));
    let strings = [
        Some(cstr(&cli.process.domain)),
        path(&cli.process.config),
        path(&cli.process.out),
    ];
    let ptr = |c: &Option<CString>| c.as_ref().map_or(std::ptr::null(), |c| c.as_ptr());
    let settings = flexhil_settings_t {
        domain: ptr(&strings[0]),
        config_path: ptr(&strings[1]),
        out_dir: ptr(&strings[2]),
        period_ns: options.period_ns,
        activation_ticks: options.activation_ticks,
        hold_ticks: options.policy.hold_ticks,
        safe_action: match options.policy.safe_action {
            flexhil_core::deadline::SafeAction::ZeroTorque => 0,
            flexhil_core::deadline::SafeAction::HoldLast => 1,
        },
        test_faults: options.test_faults as u32,
        torque_limit_n_m: s.plant.torque_limit_n_m,
        initial_theta1_rad: pose[0],
        surface: s.contact.normalised(),
        link_length_m: [s.plant.l1_m, s.plant.l2_m],
        initial_theta_rad: pose,
        gravity_m_per_s2: flexhil_driver::cli::GRAVITY_M_PER_S2,
    };
    HeldSettings {
        settings,
        _strings: strings,
    }
}

/// The run's last words and exit code: the callbacks' fault codes outside the table, then
/// the host's end line (0) or its error (1).
fn finish(
    prog: &str,
    result: Result<flexhil_rt::timing::TimingReport, flexhil_driver::host::HostError>,
    period_ns: u64,
) -> c_int {
    let bad = BAD_FAULT_CODES.load(std::sync::atomic::Ordering::Relaxed);
    if bad > 0 {
        eprintln!(
            "error: {prog}: a callback returned a fault code outside the table {bad} times \
             (first 0x{:x}; allowed: 1-10, FLEXHIL_FAULT_*): faulted as other (10) with the \
             code as detail",
            FIRST_BAD_FAULT_CODE.load(std::sync::atomic::Ordering::Relaxed)
        );
    }
    match result {
        Ok(r) => {
            eprintln!("{}", flexhil_driver::host::end_line(&r, period_ns));
            0
        }
        Err(e) => {
            eprintln!("{prog}: error: {e}");
            1
        }
    }
}

#[derive(clap::Parser)]
#[command(about = "A flexhil motor driver on the driver-host library (docs/driver-contract.md)")]
struct ParseArgs {
    #[command(flatten)]
    driver: DriverCli,
    /// The driver's own options, after `--` (`flexhil_driver_args`).
    #[arg(last = true)]
    driver_args: Vec<String>,
}

/// Why a callback table was refused.
#[derive(Debug, thiserror::Error)]
pub enum OpsError {
    /// Built against another header.
    #[error("the callback table has ABI version {0}, this library {ABI_VERSION}: rebuild the driver against this library's flexhil_driver.h")]
    AbiVersion(u32),
    /// A required callback is NULL.
    #[error(
        "the callback table has no {0} callback (required: activate, write, read, hold, safe_stop)"
    )]
    Missing(&'static str),
    /// Reserved flags set.
    #[error("the callback table's flags are 0x{0:x}: reserved, they must be 0")]
    Flags(u32),
    /// The name is NULL or not a valid node name.
    #[error("the callback table's name is NULL or empty (a node name such as \"c-drive\")")]
    Name,
}

fn check_ops(o: &flexhil_drive_ops_t) -> Result<(), OpsError> {
    if o.abi_version != ABI_VERSION {
        return Err(OpsError::AbiVersion(o.abi_version));
    }
    if o.flags != 0 {
        return Err(OpsError::Flags(o.flags));
    }
    for (name, present) in [
        ("activate", o.activate.is_some()),
        ("write", o.write.is_some()),
        ("read", o.read.is_some()),
        ("hold", o.hold.is_some()),
        ("safe_stop", o.safe_stop.is_some()),
    ] {
        if !present {
            return Err(OpsError::Missing(name));
        }
    }
    // SAFETY: non-NULL checked first; NUL-terminated by the caller's promise.
    if o.name.is_null() || unsafe { CStr::from_ptr(o.name) }.is_empty() {
        return Err(OpsError::Name);
    }
    Ok(())
}

/// CLOCK_MONOTONIC now, ns: the clock of the samples.
#[no_mangle]
pub extern "C" fn flexhil_now_ns() -> u64 {
    flexhil_rt::now_ns()
}

/// Sleep until `deadline_ns` on CLOCK_MONOTONIC (`clock_nanosleep`, `TIMER_ABSTIME`).
#[no_mangle]
pub extern "C" fn flexhil_sleep_until_ns(deadline_ns: u64) {
    flexhil_rt::sleep_until_ns(deadline_ns)
}
