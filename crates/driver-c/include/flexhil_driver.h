/*
 * flexhil_driver.h: the flexhil driver host as a C library (libflexhil_driver_c.so or .a).
 *
 * A driver in C or C++ implements the hardware callbacks below and calls flexhil_run_driver()
 * with its argc/argv; the library does the rest, exactly as for the Rust drivers: the launch
 * arguments flexhil run passes (--domain D --config F --out DIR --duration S [--no-rt]
 * [--rt-priority P] [--strict-rt] [--test-faults] --launcher-pid P, or --standalone by hand), the cycle clock (absolute-deadline sleeps,
 * skipped cycles), the identity link (FLEXHIL_IDENTITY_FD: every port declared to flexhil run,
 * only the run's named ports heard; the library takes the descriptor and closes it on exec, so
 * a program your driver starts does not inherit it; a wrapper script must exec the driver),
 * the command selection and binding, the lifecycle (inactive, active, fault)
 * and the deadline policy (held, then the safe action), the fault path, the events, the
 * status bits and outcome of every sample, timing-driver.json, the real-time set-up and
 * SIGINT/SIGTERM. What the process was granted of real time goes into timing-driver.json's
 * "realtime" record (scheduler, priority, CPUs, mlockall, DMA latency), measured after
 * configure returns on the thread that runs the callbacks: a driver that sets its own
 * scheduler or affinity in configure is reported as it left them. The contract: docs/driver-contract.md (with a minimal complete driver).
 *
 * Build: cargo build --release -p flexhil-driver-c (or the README's cargo build --release,
 * which builds every crate; --bins alone does not build the library), then
 *   cc -I crates/wire/include -I crates/driver-c/include my_drive.c \
 *      target/release/libflexhil_driver_c.a -lpthread -ldl -lm -lrt -o my_drive
 * (or -Ltarget/release -lflexhil_driver_c for the shared library).
 *
 * The Rust definitions (crates/driver-c/src/lib.rs) are the source; crates/driver-c/tests/
 * c_header.rs checks every size and offset below against them, and links and runs a program.
 *
 * Threads: every callback runs on the thread that called flexhil_run_driver, one at a time.
 * wait_next_cycle, write, hold and read are the real-time path: no blocking past the cycle,
 * no allocation, no logging there.
 *
 * Order: configure once (the ports are open, no sample yet); then every cycle
 *   1. wait_next_cycle(deadline_ns)
 *   2. reset_fault (a reset request while in fault), inject_fault (an injection request with
 *      --test-faults, not in fault)
 *   3. activate (the cycle that activates: the first, and the first after each fault reset)
 *   4. write (active: the command, a held one or the safe action) or hold (inactive, fault)
 *   5. read (every cycle, in every state; in fault its error is ignored)
 *   6. safe_stop (a new fault this cycle: write or read failed, or an injection the drive
 *      cannot do), then the library publishes the sample;
 * and deactivate at the end (SIGINT, SIGTERM, --duration).
 *
 * Where the process names itself (its stderr lines, its iceoryx2 node, timing-driver.json,
 * the run's summary) it uses ops->name.
 */
#ifndef FLEXHIL_DRIVER_H
#define FLEXHIL_DRIVER_H

#include <stdint.h>

#include "flexhil_wire.h"

#ifdef __cplusplus
extern "C" {
#endif

/* flexhil_drive_ops_t.abi_version must hold this. */
#define FLEXHIL_DRIVER_ABI_VERSION 2u

/* flexhil_settings_t.safe_action */
#define FLEXHIL_SAFE_ACTION_ZERO_TORQUE 0u
#define FLEXHIL_SAFE_ACTION_HOLD_LAST 1u

/* What the drive measures at one cycle, SI units (docs/driver-contract.md, "Units"). */
typedef struct {
    double theta_rad[2];            /* joint angles */
    double dtheta_rad_per_s[2];     /* joint velocities */
    double tip_deflection_m;        /* w_E of link 2 (0 without strain gauges) */
    double tip_force_axial_n;       /* tip force along -e_a (the paper's Q) */
    double tip_force_transverse_n;  /* tip force along e_n */
    /* The drive's own FLEXHIL_STATUS_* bits. A drive may set bits 0-2 only:
     * NON_FINITE_TORQUE (its own guard replaced a non-finite torque by zero),
     * TORQUE_SATURATED (it clipped the torque at the limit), CONTACT_PULLING (an emulated
     * contact pulled on the tip). Bit 3 (NUMERICAL_FAULT) is an emulator's, bits 4-6 the
     * library's: any other bit is masked off, counted and named in the log at the end. */
    uint32_t status;
    uint32_t reserved;              /* 0 */
} flexhil_measurement_t;

/* The library's guards, every cycle (docs/driver-contract.md, "The host's guards"): a
 * measurement outside the contract's bounds (non-finite, |theta| > 1000 rad, |dtheta| > 1000
 * rad/s, |w_E| > 10 m, |F| > 1e6 N) is never published: the cycle is an encoder fault
 * (FLEXHIL_FAULT_ENCODER) and the last good measurement goes out; a wake from
 * wait_next_cycle before its deadline, not after the previous one, or after the clock's now
 * is replaced (the library sleeps to the deadline itself); write and read together longer
 * than a period are named with the cycle and the duration; a fault code outside the table
 * faults the drive as FLEXHIL_FAULT_OTHER with the code as detail; an inject_fault that
 * returned 1 but neither write nor read faulted on that cycle faults the drive anyway.
 * Each is named in the driver's log at the end, with its first cycle. */

/* The cycle under way, for flexhil_current_cycle(). */
typedef struct {
    uint64_t tick;                  /* the cycle k (t0 + k T; skipped cycles leave gaps) */
    uint64_t seq;                   /* the seq of the sample this cycle publishes */
    uint64_t wake_ns;               /* the wake stamp: the sample's t_mono_ns */
    double t_s;                     /* the run's time, s: since the first activation, 0 before */
} flexhil_cycle_t;

/* A fault: FLEXHIL_FAULT_* and the drive's own error code (CiA 402 0x603F; 0 if none). */
typedef struct {
    uint32_t code;
    uint32_t detail;
} flexhil_fault_t;

/* The run's settings, given to configure(); the strings live until flexhil_run_driver returns. */
typedef struct {
    const char *domain;             /* iceoryx2 prefix "flexhil_<domain>_" (the library's) */
    const char *config_path;        /* the scenario file, or NULL */
    const char *out_dir;            /* the run folder, or NULL: a driver may write its own report */
    uint64_t period_ns;             /* the cycle period (timing.control_period_s) */
    uint32_t activation_ticks;      /* hil.activation_ticks: on-time commands before activation */
    uint32_t hold_ticks;            /* hil.deadline.hold_ticks: hold before the safe action */
    uint32_t safe_action;           /* hil.deadline.safe_action: FLEXHIL_SAFE_ACTION_* */
    uint32_t test_faults;           /* 1: started with --test-faults */
    double torque_limit_n_m[2];     /* plant.torque_limit_n_m: saturate at it and flag it */
    double initial_theta1_rad;      /* initial_theta_rad[0] (initial.theta1_rad on the surface) */
    /* contact.a, contact.b, contact.c_m (m) as a, b, c, normalised: a^2 + b^2 = 1. The
     * surface a X + b Y = c; the solid is the side a X + b Y > c: a tip there penetrates by
     * a X + b Y - c and is pushed back with F = -f_n (a, b), f_n > 0; the arm's base is on
     * the other side. */
    double surface[3];
    /* plant.l1_m, plant.l2_m: the arm the controller assumes (joint 1 to joint 2, joint 2 to
     * the tip), m. */
    double link_length_m[2];
    /* The pose the controller expects at the start, rad: {theta1, Psi(theta1)}, the
     * undeformed tip on the surface with the elbow away from it (initial.kind =
     * "on_surface", the default), or initial.theta_rad ("free"). An emulating drive starts
     * its arm there; a real drive reports where its arm is. */
    double initial_theta_rad[2];
    /* 0: the controller's model is an arm in a horizontal plane, without gravity (an arm in a
     * vertical plane needs its drive to compensate gravity). */
    double gravity_m_per_s2;
} flexhil_settings_t;

/*
 * The driver's callbacks. Each gets `user` first. Required: activate, write, read, hold,
 * safe_stop; the others may be NULL. Return 0 for success.
 */
typedef struct {
    uint32_t abi_version;           /* FLEXHIL_DRIVER_ABI_VERSION */
    uint32_t flags;                 /* reserved: 0 (anything else: exit 2, saying so) */
    const char *name;               /* the iceoryx2 node name and the timing report's, e.g. "c-drive" */
    void *user;                     /* handed back to every callback */

    /* Bring the hardware up: torque off (brakes on, if any). NULL: nothing to do. Nonzero:
     * exit 1, nothing left in the domain. */
    int (*configure)(void *user, const flexhil_settings_t *settings);
    /* Enable torque (CiA 402 switch on, enable operation). Called at the first activation and
     * again after each fault reset. Nonzero: the run ends (exit 1). */
    int (*activate)(void *user);
    /* Apply tau_n_m for the cycle that starts now; `outcome` is FLEXHIL_COMMAND_APPLIED, _HELD
     * or _SAFE_ACTION (the library chose the torque: the safe action is zero torque or the
     * last command, per hil.deadline.safe_action, and still a write: it never brakes).
     * Saturate at the limit and set FLEXHIL_STATUS_TORQUE_SATURATED in the next read.
     * A real drive's torque acts from now to the next cycle (its effect shows from the next
     * sample); an emulating drive integrates its arm here over the last period under tau_n_m
     * (the emulator's and flexhil sim's zero-order hold: this cycle's sample shows it), or
     * emulates a real drive's timing: docs/driver-contract.md, "Which interval a sample's
     * command describes".
     * Nonzero: the drive faulted and did not take the torque: fill *fault (a zero code reads
     * as FLEXHIL_FAULT_OTHER with the return value as detail). */
    int (*write)(void *user, const double tau_n_m[2], uint32_t outcome, flexhil_fault_t *fault);
    /* Fill *m with what the drive measures now; called every cycle, in every state, after
     * write or hold. Nonzero: a fault, as for write (the library publishes the last good
     * measurement with the fault state; in fault, the error is ignored). */
    int (*read)(void *user, flexhil_measurement_t *m, flexhil_fault_t *fault);
    /* A cycle without torque (inactive, fault): torque off; holding brakes, if the axes have
     * any, hold the arm (an emulating drive freezes its arm). */
    void (*hold)(void *user);
    /* Torque off now, brakes on if any (a fault, the end of the run). */
    void (*safe_stop)(void *user);
    /* Torque off at the end of the run, close the bus. NULL: safe_stop. */
    void (*deactivate)(void *user);
    /* Wait for the cycle due at deadline_ns (CLOCK_MONOTONIC) and return the wake's
     * CLOCK_MONOTONIC time: a bus driver returns on its bus cycle (EtherCAT SYNC0, CAN SYNC).
     * NULL: the library sleeps to the deadline. deadline_ns is always t0 + k T for the cycle
     * k due next: after a wake a period or more late the library skips the missed cycles
     * (tick jumps, TicksSkipped), so the next deadline_ns is that many periods further on. */
    uint64_t (*wait_next_cycle)(void *user, uint64_t deadline_ns);
    /* Clear the fault on a reset request (CiA 402 fault reset). 0: cleared (the drive is
     * inactive and activates again on on-time commands); nonzero: it persists, fill *still.
     * NULL: always cleared. */
    int (*reset_fault)(void *user, flexhil_fault_t *still);
    /* A test bench's request (--test-faults): fault with *fault at the next write or read
     * (this cycle's) as the hardware would, and latch it until reset_fault clears it.
     * fault->detail is the request's value, or the contract's FLEXHIL_ERROR_CODE_* of the
     * fault when the value was 0 (what flexhil fault inject and check-driver send): report it,
     * or the drive's own error code for that fault (the sample's fault_detail is what write
     * or read put in *fault). Return 1 if it will, 0 if it cannot (the library then faults
     * with *fault as it came, that error code included). NULL: cannot. */
    int (*inject_fault)(void *user, const flexhil_fault_t *fault);
} flexhil_drive_ops_t;

/*
 * Run the driver until SIGINT, SIGTERM or --duration. Returns the process's exit code: 0 a
 * clean stop, 1 a failure at run time, 2 bad arguments, a bad scenario or a bad table (the
 * message is on stderr). Call it once per process: a second call returns 2, saying so;
 * argv NULL with argc > 0 returns 2. The arguments after "--" are the driver's own
 * (flexhil_driver_args); the library parses those before it. The set-up order: the
 * arguments, the real-time set-up (hil.plant_rt), the ports, configure, then Ready: the
 * launcher's 15 s wait for Ready covers all of them. At the end: deactivate (or safe_stop)
 * only; no callback runs after flexhil_run_driver returns.
 */
int flexhil_run_driver(int argc, char *const *argv, const flexhil_drive_ops_t *ops);

/* The driver's own arguments, those after "--" on its command line (prog --domain D ... --
 * --bus can0): *argc of them, a NULL-terminated array valid until the next call; none
 * before flexhil_run_driver has parsed them (from configure on they are there). */
const char *const *flexhil_driver_args(int *argc);

/* The cycle under way (from a callback): its tick, seq, wake stamp and run time. */
void flexhil_current_cycle(flexhil_cycle_t *out);

/* CLOCK_MONOTONIC now, ns (the samples' clock). */
uint64_t flexhil_now_ns(void);

/* Sleep until deadline_ns on CLOCK_MONOTONIC (clock_nanosleep, TIMER_ABSTIME). */
void flexhil_sleep_until_ns(uint64_t deadline_ns);

#ifdef __cplusplus
}
#endif

#endif /* FLEXHIL_DRIVER_H */
