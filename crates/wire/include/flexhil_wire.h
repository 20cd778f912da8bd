/*
 * flexhil_wire.h: the samples of the flexhil wire contract, version 3, for drivers written
 * in C, C++ or any language with a C FFI (Python ctypes: drivers/python/flexhil_wire.py
 * reads this file). A C or C++ driver on the driver-host library includes flexhil_driver.h,
 * which includes this file.
 *
 * The contract in full (services, QoS, timing, lifecycle, faults): docs/driver-contract.md.
 * The Rust definitions (crates/wire/src/lib.rs) are the source; crates/wire/tests/c_header.rs
 * checks every size, alignment and field offset below against them.
 *
 * All samples: plain C structs, natural alignment, no padding holes (every field is at an
 * offset that is a multiple of its size), little-endian as the machine. Timestamps are
 * CLOCK_MONOTONIC ns. SI units, named in the fields.
 */
#ifndef FLEXHIL_WIRE_H
#define FLEXHIL_WIRE_H

#include <stdint.h>

#define FLEXHIL_WIRE_VERSION 3u

/* iceoryx2 type names (the service's payload type must carry exactly this name). */
#define FLEXHIL_SENSOR_SAMPLE_TYPE_NAME "flexhil.SensorSample.v3"
#define FLEXHIL_TORQUE_COMMAND_TYPE_NAME "flexhil.TorqueCommand.v3"
#define FLEXHIL_TELEMETRY_TYPE_NAME "flexhil.ControllerTelemetry.v3"
#define FLEXHIL_GROUND_TRUTH_TYPE_NAME "flexhil.EmulatorGroundTruth.v3"
#define FLEXHIL_EVENT_TYPE_NAME "flexhil.Event.v3"

/* Service names, under the domain's iceoryx2 prefix "flexhil_<domain>_". */
#define FLEXHIL_SERVICE_SENSOR "flexhil/sensor"
#define FLEXHIL_SERVICE_SENSOR_READY "flexhil/sensor/ready"
#define FLEXHIL_SERVICE_COMMAND "flexhil/command"
#define FLEXHIL_SERVICE_TELEMETRY "flexhil/telemetry"
#define FLEXHIL_SERVICE_TRUTH "flexhil/truth"
#define FLEXHIL_SERVICE_EVENTS "flexhil/events"
#define FLEXHIL_SERVICE_SHADOW "flexhil/shadow"   /* the shadow plant's predictions (ShadowSample) */
#define FLEXHIL_SERVICE_PARAMETERS "flexhil/parameters" /* live parameter changes, live view -> controller */

/*
 * The scenario keys a driver honours (crates/wire/src/keys.rs), key, unit, allowed (default):
 *   timing.control_period_s        s          0.00001 to 0.1 (default 0.001)
 *   hil.activation_ticks           ticks      1 to 100000 (default 20)
 *   hil.deadline.hold_ticks        ticks      0 to 100000 (default 3)
 *   hil.deadline.safe_action       -          zero-torque, hold-last (default zero-torque)
 *   hil.plant_rt.fifo_priority     -          1 to 99 (default 80)
 *   hil.plant_rt.mlockall          -          true, false (default true)
 *   hil.plant_rt.cpu               CPU number 0 to 1023 (a CPU number of this machine) (default absent)
 *   hil.plant_rt.dma_latency_zero  -          true, false (default true)
 *   hil.plant_rt.strict            -          true, false (default false)
 *   plant.torque_limit_n_m         N·m        a finite number > 0 (default [20.0, 20.0])
 *   plant.l1_m                     m          a finite number > 0 (default 0.45)
 *   plant.l2_m                     m          a finite number > 0 (default 0.38)
 *   initial.kind                   -          on_surface, free (default on_surface)
 *   initial.theta1_rad             rad        a finite number (default 0.4)
 *   initial.theta_rad              rad        a finite number (default [0.4, 1.0])
 *   contact.a                      -          a finite number (default 1.0)
 *   contact.b                      -          a finite number (default 1.0)
 *   contact.c_m                    m          a finite number (default 1.0)
 */

/* SensorSample.status bits. */
#define FLEXHIL_STATUS_NON_FINITE_TORQUE (1u << 0)
#define FLEXHIL_STATUS_TORQUE_SATURATED (1u << 1)
#define FLEXHIL_STATUS_CONTACT_PULLING (1u << 2)
#define FLEXHIL_STATUS_NUMERICAL_FAULT (1u << 3)
#define FLEXHIL_STATUS_SAFE_ACTION (1u << 4)
#define FLEXHIL_STATUS_COMMAND_HELD (1u << 5)
#define FLEXHIL_STATUS_COMMAND_REFUSED (1u << 6) /* in any state, fault included */

/* SensorSample.drive_state (CiA 402: inactive = switch on disabled / ready to switch on /
 * switched on; active = operation enabled; fault = fault reaction active and fault). */
#define FLEXHIL_DRIVE_INACTIVE 1u
#define FLEXHIL_DRIVE_ACTIVE 2u
#define FLEXHIL_DRIVE_FAULT 3u

/* SensorSample.command: what this cycle did with the command answering the previous sample.
 * APPLIED only when that command is the torque the drive took; NOT_APPLIED while inactive and
 * in fault, the fault cycle included (a command late on the fault cycle is still a
 * FLEXHIL_EVENT_DEADLINE_MISS, sent after the fault's events). */
#define FLEXHIL_COMMAND_NOT_APPLIED 0u
#define FLEXHIL_COMMAND_APPLIED 1u
#define FLEXHIL_COMMAND_HELD 2u
#define FLEXHIL_COMMAND_SAFE_ACTION 3u

/* SensorSample.fault_code (0 unless drive_state is FLEXHIL_DRIVE_FAULT); fault_detail holds
 * the drive's own error code (CiA 402 object 0x603F). */
#define FLEXHIL_FAULT_NONE 0u
#define FLEXHIL_FAULT_OVERCURRENT 1u        /* CiA 402 0x2310 */
#define FLEXHIL_FAULT_OVERVOLTAGE 2u        /* 0x3210 */
#define FLEXHIL_FAULT_UNDERVOLTAGE 3u       /* 0x3220 */
#define FLEXHIL_FAULT_OVER_TEMPERATURE 4u   /* 0x4310 */
#define FLEXHIL_FAULT_ENCODER 5u            /* 0x7305 */
#define FLEXHIL_FAULT_FOLLOWING_ERROR 6u    /* 0x8611 */
#define FLEXHIL_FAULT_BUS_LOST 7u           /* 0x8130 */
#define FLEXHIL_FAULT_SAFE_TORQUE_OFF 8u    /* 0x5441 */
#define FLEXHIL_FAULT_NUMERICAL 9u          /* the emulated arm went non-finite */
#define FLEXHIL_FAULT_OTHER 10u             /* see fault_detail */

/* The contract's CiA 402 error code of each fault: the fault_detail of a drive that has none of
 * its own, or that answers an injection whose value is 0 (the host faulting for a drive that
 * cannot inject says the same). 0 for the numerical fault and for "other" without a code. */
#define FLEXHIL_ERROR_CODE_OVERCURRENT 0x2310u
#define FLEXHIL_ERROR_CODE_OVERVOLTAGE 0x3210u
#define FLEXHIL_ERROR_CODE_UNDERVOLTAGE 0x3220u
#define FLEXHIL_ERROR_CODE_OVER_TEMPERATURE 0x4310u
#define FLEXHIL_ERROR_CODE_ENCODER 0x7305u
#define FLEXHIL_ERROR_CODE_FOLLOWING_ERROR 0x8611u
#define FLEXHIL_ERROR_CODE_BUS_LOST 0x8130u
#define FLEXHIL_ERROR_CODE_SAFE_TORQUE_OFF 0x5441u
#define FLEXHIL_ERROR_CODE_NUMERICAL 0u
#define FLEXHIL_ERROR_CODE_OTHER 0u

/* EventSample.source */
#define FLEXHIL_SOURCE_PLANT 1u
#define FLEXHIL_SOURCE_CONTROLLER 2u
#define FLEXHIL_SOURCE_RECORDER 3u
#define FLEXHIL_SOURCE_LAUNCHER 4u

/* EventSample.kind */
#define FLEXHIL_EVENT_READY 1u
#define FLEXHIL_EVENT_STOPPING 2u
#define FLEXHIL_EVENT_DEADLINE_MISS 3u
#define FLEXHIL_EVENT_SAFE_ACTION 4u
#define FLEXHIL_EVENT_RECOVERED 5u
#define FLEXHIL_EVENT_PLANT_SILENT 6u
#define FLEXHIL_EVENT_VERSION_MISMATCH 7u
#define FLEXHIL_EVENT_RT_REFUSED 8u
#define FLEXHIL_EVENT_TICKS_SKIPPED 9u
#define FLEXHIL_EVENT_ACTIVATED 10u
#define FLEXHIL_EVENT_DEACTIVATED 11u
#define FLEXHIL_EVENT_COMMAND_REFUSED 12u
#define FLEXHIL_EVENT_DRIVE_FAULT 13u       /* code: fault code, value: the drive's error code */
#define FLEXHIL_EVENT_RESET_REQUEST 14u     /* to the driver: reset the fault; code: 0 or the fault code */
#define FLEXHIL_EVENT_FAULT_RESET 15u       /* the drive left the fault (inactive); code: the fault code */
#define FLEXHIL_EVENT_INJECT_FAULT 16u      /* to a driver with --test-faults: fault now; code: fault code */
#define FLEXHIL_EVENT_REQUEST_REFUSED 17u   /* the driver's answer to a request it does not honour;
                                               code: the request's kind, value: FLEXHIL_REFUSED_* */
#define FLEXHIL_EVENT_DESCRIBE_REQUEST 18u  /* to the driver: answer with FLEXHIL_EVENT_CAPABILITIES */
#define FLEXHIL_EVENT_CAPABILITIES 19u      /* the driver's capability word (code); Ready carries it too */
#define FLEXHIL_EVENT_IMPLAUSIBLE_SAMPLES 20u /* the recorder: a run of implausible samples; code: its
                                                 channel (1-7), value: samples, stamp: its first */
#define FLEXHIL_EVENT_PARAMETER_SET 21u     /* the controller applied a live parameter change; code:
                                               the parameter, value: the new value */
#define FLEXHIL_EVENT_PARAMETER_REFUSED 22u /* the live view refused a parameter change; code: the
                                               parameter, value: the value refused */

/* The driver's capability word: the code of its Ready and Capabilities events. */
#define FLEXHIL_CAP_FAULT_INJECTION 0x1u    /* honours InjectFault (--test-faults) */
#define FLEXHIL_CAP_SCENARIO_PLANT 0x2u     /* its arm is the scenario's plant model (an emulator) */

/* RequestRefused.value: why. */
#define FLEXHIL_REFUSED_NOT_IN_FAULT 1u       /* a reset request while not in fault */
#define FLEXHIL_REFUSED_NO_FAULT_INJECTION 2u /* an injection without --test-faults */
#define FLEXHIL_REFUSED_ALREADY_IN_FAULT 3u   /* an injection while in fault */
#define FLEXHIL_REFUSED_BAD_CODE 4u           /* a code outside the table, or not the drive's fault */

#define FLEXHIL_GROUND_TRUTH_MARKER 0x47544d45u /* "EMTG" */

/* flexhil/sensor: driver -> controller, recorder; one per cycle. 112 bytes. */
typedef struct {
    uint32_t version;               /* FLEXHIL_WIRE_VERSION */
    uint32_t status;                /* FLEXHIL_STATUS_* bits */
    uint32_t drive_state;           /* FLEXHIL_DRIVE_* */
    uint32_t command;               /* FLEXHIL_COMMAND_*: this cycle's use of the last answer */
    uint32_t fault_code;            /* FLEXHIL_FAULT_* (0 unless in fault) */
    uint32_t fault_detail;          /* the drive's own error code (CiA 402 0x603F), 0 if none */
    uint64_t seq;                   /* +1 per published sample, from 0: a gap is a lost sample */
    uint64_t tick;                  /* cycle number k (t0 + k*T): skipped cycles leave gaps */
    uint64_t t_mono_ns;             /* CLOCK_MONOTONIC of the cycle's wake, stamped before
                                       the commands are taken and before the drive's read */
    double t_s;                     /* time since the first activation, s (0 before) */
    double theta_rad[2];            /* joint angles */
    double dtheta_rad_per_s[2];     /* joint velocities */
    double tip_deflection_m;        /* w_E of link 2 */
    double tip_force_axial_n;       /* tip force along -e_a (the paper's Q) */
    double tip_force_transverse_n;  /* tip force along e_n */
} flexhil_sensor_sample_t;

/* flexhil/command: controller -> driver, recorder; one per sensor sample. 56 bytes. */
typedef struct {
    uint32_t version;               /* FLEXHIL_WIRE_VERSION */
    uint32_t status;                /* reserved, 0 */
    uint64_t seq;                   /* the command's own sequence number */
    uint64_t answers_seq;           /* seq of the sensor sample this answers */
    uint64_t t_recv_ns;             /* CLOCK_MONOTONIC when that sample was received */
    uint64_t t_send_ns;             /* CLOCK_MONOTONIC when this was sent */
    double tau_n_m[2];              /* joint torques tau1, tau2 */
} flexhil_torque_command_t;

/* flexhil/telemetry: controller -> recorder. */
typedef struct {
    uint32_t version;
    uint32_t reserved;
    uint64_t seq;
    uint64_t answers_seq;
    uint64_t t_mono_ns;
    uint64_t compute_ns;
    double e_rad[2];
    double nu1d_rad;
    double force_desired_n;
    double force_estimate_n;
    double network_output_n_m[2];
    double learning_error_n_m[2];
    double learning_rate[6];
} flexhil_telemetry_t;

/* flexhil/truth: emulator only (a real driver publishes none). */
typedef struct {
    uint32_t version;
    uint32_t marker;                /* FLEXHIL_GROUND_TRUTH_MARKER */
    uint64_t seq;
    uint64_t t_mono_ns;
    uint32_t n_modes;
    uint32_t status;
    double t_s;
    double theta_rad[2];
    double dtheta_rad_per_s[2];
    double q_m[4];
    double dq_m_per_s[4];
    double tip_deflection_m;
    double tip_xy_m[2];
    double contact_force_n;
    double constraint_m;
    double energy_j;
    double applied_torque_n_m[2];
    double dt_s;
} flexhil_ground_truth_t;

/* flexhil/events: every process. */
typedef struct {
    uint32_t version;
    uint32_t source;                /* FLEXHIL_SOURCE_* */
    uint32_t kind;                  /* FLEXHIL_EVENT_* */
    uint32_t code;
    uint64_t seq;
    uint64_t t_mono_ns;
    double value;
} flexhil_event_t;

#endif /* FLEXHIL_WIRE_H */
