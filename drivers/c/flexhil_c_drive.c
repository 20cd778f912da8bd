/*
 * A flexhil motor driver in C on the driver-host library: the hardware callbacks of a mock
 * drive (rigid_arm.h: a rigid two-link arm on a compliant wall) and one call to
 * flexhil_run_driver. Launch arguments, lifecycle, deadline policy, command selection, events,
 * timing report, real-time set-up and signals are the library's.
 *
 *   make -C drivers/c            (builds the library with cargo, then this driver)
 *   target/release/flexhil run --driver drivers/c/flexhil_c_drive
 *   drivers/c/flexhil_c_drive --domain bench --standalone --test-faults &
 *   target/release/flexhil check-driver --domain bench --probe
 */
#include <stdio.h>
#include <string.h>

#include "flexhil_driver.h"
#include "rigid_arm.h"

typedef struct {
    rigid_arm_t arm;
    double limit_n_m[2];
    uint64_t last_write_ns;     /* when the torque now acting was written (0: none) */
    uint32_t status;            /* the drive's own bits for the next read */
    flexhil_fault_t pending;    /* a test bench's injected fault, at the next write or read */
} drive_t;

static int configure(void *user, const flexhil_settings_t *s) {
    drive_t *d = user;
    rigid_arm_init(&d->arm, s->surface, s->initial_theta1_rad);
    d->limit_n_m[0] = s->torque_limit_n_m[0];
    d->limit_n_m[1] = s->torque_limit_n_m[1];
    return 0;
}

/* a real drive: CiA 402 shutdown, switch on, enable operation; release the brakes */
static int activate(void *user) {
    drive_t *d = user;
    d->last_write_ns = 0;
    return 0;
}

/* a real drive: the target torque into the output PDO. Here the mock integrates the arm under
 * it over the interval since the last cycle (the emulator's zero-order hold). */
static int write_torque(void *user, const double tau_n_m[2], uint32_t outcome, flexhil_fault_t *fault) {
    drive_t *d = user;
    (void)outcome;
    if (d->pending.code != FLEXHIL_FAULT_NONE && d->pending.code != FLEXHIL_FAULT_ENCODER) {
        *fault = d->pending;  /* the power stage trips: the torque is not taken */
        return 1;
    }
    uint64_t now = flexhil_now_ns();
    double tau[2];
    d->status = 0;
    for (int i = 0; i < 2; i++) {
        double t = tau_n_m[i], l = d->limit_n_m[i];
        tau[i] = t > l ? l : (t < -l ? -l : t);
        if (tau[i] != t) d->status |= FLEXHIL_STATUS_TORQUE_SATURATED;
    }
    double dt = d->last_write_ns ? (double)(now - d->last_write_ns) * 1e-9 : 0.0;
    rigid_arm_step(&d->arm, tau, dt > 0.01 ? 0.01 : dt);
    d->last_write_ns = now;
    return 0;
}

/* a real drive: torque off, brakes on */
static void hold(void *user) {
    drive_t *d = user;
    d->arm.dth[0] = d->arm.dth[1] = 0;
    d->last_write_ns = 0;
    d->status = 0;
}

/* a real drive: encoders, strain gauges and the force sensor from the input PDO */
static int read_measurement(void *user, flexhil_measurement_t *m, flexhil_fault_t *fault) {
    drive_t *d = user;
    if (d->pending.code == FLEXHIL_FAULT_ENCODER) {
        *fault = d->pending;  /* no position: no reading */
        return 1;
    }
    memcpy(m->theta_rad, d->arm.th, sizeof m->theta_rad);
    memcpy(m->dtheta_rad_per_s, d->arm.dth, sizeof m->dtheta_rad_per_s);
    m->tip_deflection_m = 0;
    rigid_arm_tip_force(&d->arm, &m->tip_force_axial_n, &m->tip_force_transverse_n);
    m->status = d->status;
    return 0;
}

/* a real drive: quick stop, brakes on */
static void safe_stop(void *user) { hold(user); }

/* a real drive: CiA 402 fault reset (controlword bit 7); refused while the cause persists */
static int reset_fault(void *user, flexhil_fault_t *still) {
    drive_t *d = user;
    (void)still;
    d->pending.code = FLEXHIL_FAULT_NONE;
    return 0;
}

static int inject_fault(void *user, const flexhil_fault_t *f) {
    drive_t *d = user;
    d->pending = *f;
    return 1;
}

int main(int argc, char **argv) {
    static drive_t drive;
    flexhil_drive_ops_t ops = {
        .abi_version = FLEXHIL_DRIVER_ABI_VERSION,
        .name = "c-drive",
        .user = &drive,
        .configure = configure,
        .activate = activate,
        .write = write_torque,
        .read = read_measurement,
        .hold = hold,
        .safe_stop = safe_stop,
        .reset_fault = reset_fault,
        .inject_fault = inject_fault,
    };
    return flexhil_run_driver(argc, argv, &ops);
}
