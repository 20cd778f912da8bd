/*
 * flexhil_driver.h: the flexhil driver host as a C library (libflexhil_driver_c.so or .a).
 *
 * A driver in C or C++ implements the hardware callbacks below and calls flexhil_run_driver()
 * with its argc/argv; the library does the rest, exactly as for the Rust drivers: the launch
 * arguments flexhil run passes (--domain D --config F --out DIR --duration S [--no-rt]
 * [--rt-priority P] [--strict-rt] [--test-faults] --launcher-pid P, or --standalone by hand), the cycle clock (absolute-deadline sleeps,
 * skipped cycles), the command selection and binding, the lifecycle (inactive, active, fault)
 * and the deadline policy (held, then the safe action), the fault path, the events, the
 * status bits and outcome of every sample, timing-driver.json, the real-time set-up and
 * SIGINT/SIGTERM. The contract: docs/driver-contract.md (with a minimal complete driver).
 *
 * Build: cargo build --release -p flexhil-driver-c, then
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
 */
#ifndef FLEXHIL_DRIVER_H
#define FLEXHIL_DRIVER_H

#include <stdint.h>

#include "flexhil_wire.h"

#ifdef __cplusplus
extern "C" {
#endif

/* flexhil_drive_ops_t.abi_version must hold this. */
#define FLEXHIL_DRIVER_ABI_VERSION 1u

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
    uint32_t status;                /* the drive's own FLEXHIL_STATUS_* bits (TORQUE_SATURATED) */
    uint32_t reserved;              /* 0 */
} flexhil_measurement_t;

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
    uint32_t activation_ticks;      /* on-time commands before activation (the library's) */
    uint32_t hold_ticks;            /* hold before the safe action (the library's) */
    uint32_t safe_action;           /* FLEXHIL_SAFE_ACTION_* (the library's) */
    uint32_t test_faults;           /* 1: started with --test-faults */
    double torque_limit_n_m[2];     /* plant.torque_limit_n_m: saturate at it and flag it */
    double initial_theta1_rad;      /* initial.theta1_rad: an emulating drive starts there */
    double surface[3];              /* [contact] a, b, c (m), normalised: a^2 + b^2 = 1 */
} flexhil_settings_t;

/*
 * The driver's callbacks. Each gets `user` first. Required: activate, write, read, hold,
 * safe_stop; the others may be NULL. Return 0 for success.
 */
typedef struct {
    uint32_t abi_version;           /* FLEXHIL_DRIVER_ABI_VERSION */
    uint32_t flags;                 /* reserved, 0 */
    const char *name;               /* the iceoryx2 node name and the timing report's, e.g. "c-drive" */
    void *user;                     /* handed back to every callback */

    /* Bring the hardware up: torque off, brakes on. NULL: nothing to do. Nonzero: exit 1. */
    int (*configure)(void *user, const flexhil_settings_t *settings);
    /* Enable torque (CiA 402 switch on, enable operation). Called at the first activation and
     * again after each fault reset. Nonzero: the run ends (exit 1). */
    int (*activate)(void *user);
    /* Apply tau_n_m for the cycle that starts now; `outcome` is FLEXHIL_COMMAND_APPLIED, _HELD
     * or _SAFE_ACTION (the library chose the torque). Saturate at the limit and set
     * FLEXHIL_STATUS_TORQUE_SATURATED in the next read. Nonzero: the drive faulted and did not
     * take the torque: fill *fault (a zero code reads as FLEXHIL_FAULT_OTHER). */
    int (*write)(void *user, const double tau_n_m[2], uint32_t outcome, flexhil_fault_t *fault);
    /* Fill *m with what the drive measures now. Nonzero: a fault, as for write (the library
     * publishes the last good measurement with the fault state). */
    int (*read)(void *user, flexhil_measurement_t *m, flexhil_fault_t *fault);
    /* A cycle without torque: the brakes hold the arm (inactive, fault). */
    void (*hold)(void *user);
    /* Torque off, brakes on, now (a fault, the end of the run). */
    void (*safe_stop)(void *user);
    /* Torque off at the end of the run, close the bus. NULL: safe_stop. */
    void (*deactivate)(void *user);
    /* Wait for the cycle due at deadline_ns (CLOCK_MONOTONIC) and return the wake's
     * CLOCK_MONOTONIC time: a bus driver returns on its bus cycle (EtherCAT SYNC0, CAN SYNC).
     * NULL: the library sleeps to the deadline. */
    uint64_t (*wait_next_cycle)(void *user, uint64_t deadline_ns);
    /* Clear the fault on a reset request (CiA 402 fault reset). 0: cleared (the drive is
     * inactive and activates again on on-time commands); nonzero: it persists, fill *still.
     * NULL: always cleared. */
    int (*reset_fault)(void *user, flexhil_fault_t *still);
    /* A test bench's request (--test-faults): fault with *fault at the next write or read as
     * the hardware would. Return 1 if it will, 0 if it cannot (the library then faults as if
     * it had). NULL: cannot. */
    int (*inject_fault)(void *user, const flexhil_fault_t *fault);
} flexhil_drive_ops_t;

/*
 * Run the driver until SIGINT, SIGTERM or --duration. Returns the process's exit code: 0 a
 * clean stop, 1 a failure at run time, 2 bad arguments, a bad scenario or a bad table (the
 * message is on stderr). Call it once per process.
 */
int flexhil_run_driver(int argc, char *const *argv, const flexhil_drive_ops_t *ops);

/* CLOCK_MONOTONIC now, ns (the samples' clock). */
uint64_t flexhil_now_ns(void);

/* Sleep until deadline_ns on CLOCK_MONOTONIC (clock_nanosleep, TIMER_ABSTIME). */
void flexhil_sleep_until_ns(uint64_t deadline_ns);

#ifdef __cplusplus
}
#endif

#endif /* FLEXHIL_DRIVER_H */
