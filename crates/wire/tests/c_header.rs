//! The C header of the contract (`include/flexhil_wire.h`) against the Rust types: a C
//! program compiled from the header prints the size and alignment of every struct and the
//! offset of every field, and the values of the constants; each must equal the Rust one.
//! Needs a C compiler (`cc`), which every Rust toolchain on Linux has for linking.

use flexhil_wire::*;
use iceoryx2::prelude::ZeroCopySend;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::mem::{align_of, offset_of, size_of};

/// `(C expression, Rust value)` pairs of one struct: size, alignment, every field's offset.
macro_rules! layout {
    ($c:literal, $rust:ty, [$($f:ident),* $(,)?]) => {{
        let mut v: Vec<(String, u64)> = vec![
            (format!("sizeof({})", $c), size_of::<$rust>() as u64),
            (format!("_Alignof({})", $c), align_of::<$rust>() as u64),
        ];
        $(v.push((format!("offsetof({}, {})", $c, stringify!($f)), offset_of!($rust, $f) as u64));)*
        // every Rust field is listed: the listed fields fill the struct to its end
        let listed = [$(size_of_field::<$rust, _>(|s: &$rust| &s.$f)),*].iter().sum::<usize>();
        assert_eq!(listed, size_of::<$rust>(), "{}: a field is missing from the list", $c);
        v
    }};
}

fn size_of_field<S, F>(_: impl Fn(&S) -> &F) -> usize {
    size_of::<F>()
}

fn expected() -> Vec<(String, u64)> {
    let mut v = Vec::new();
    v.extend(layout!(
        "flexhil_sensor_sample_t",
        SensorSample,
        [
            version,
            status,
            drive_state,
            command,
            fault_code,
            fault_detail,
            seq,
            tick,
            t_mono_ns,
            t_s,
            theta_rad,
            dtheta_rad_per_s,
            tip_deflection_m,
            tip_force_axial_n,
            tip_force_transverse_n
        ]
    ));
    v.extend(layout!(
        "flexhil_torque_command_t",
        TorqueCommandSample,
        [
            version,
            status,
            seq,
            answers_seq,
            t_recv_ns,
            t_send_ns,
            tau_n_m
        ]
    ));
    v.extend(layout!(
        "flexhil_telemetry_t",
        TelemetrySample,
        [
            version,
            reserved,
            seq,
            answers_seq,
            t_mono_ns,
            compute_ns,
            e_rad,
            nu1d_rad,
            force_desired_n,
            force_estimate_n,
            network_output_n_m,
            learning_error_n_m,
            learning_rate
        ]
    ));
    v.extend(layout!(
        "flexhil_ground_truth_t",
        GroundTruthSample,
        [
            version,
            marker,
            seq,
            t_mono_ns,
            n_modes,
            status,
            t_s,
            theta_rad,
            dtheta_rad_per_s,
            q_m,
            dq_m_per_s,
            tip_deflection_m,
            tip_xy_m,
            contact_force_n,
            constraint_m,
            energy_j,
            applied_torque_n_m,
            dt_s
        ]
    ));
    v.extend(layout!(
        "flexhil_event_t",
        EventSample,
        [version, source, kind, code, seq, t_mono_ns, value]
    ));
    let consts: [(&str, u64); 24] = [
        ("FLEXHIL_WIRE_VERSION", WIRE_VERSION as u64),
        (
            "FLEXHIL_STATUS_NON_FINITE_TORQUE",
            status::NON_FINITE_TORQUE as u64,
        ),
        (
            "FLEXHIL_STATUS_TORQUE_SATURATED",
            status::TORQUE_SATURATED as u64,
        ),
        (
            "FLEXHIL_STATUS_CONTACT_PULLING",
            status::CONTACT_PULLING as u64,
        ),
        (
            "FLEXHIL_STATUS_NUMERICAL_FAULT",
            status::NUMERICAL_FAULT as u64,
        ),
        ("FLEXHIL_STATUS_SAFE_ACTION", status::SAFE_ACTION as u64),
        ("FLEXHIL_STATUS_COMMAND_HELD", status::COMMAND_HELD as u64),
        (
            "FLEXHIL_STATUS_COMMAND_REFUSED",
            status::COMMAND_REFUSED as u64,
        ),
        ("FLEXHIL_DRIVE_INACTIVE", DriveState::Inactive as u64),
        ("FLEXHIL_DRIVE_ACTIVE", DriveState::Active as u64),
        ("FLEXHIL_DRIVE_FAULT", DriveState::Fault as u64),
        (
            "FLEXHIL_COMMAND_NOT_APPLIED",
            CommandOutcome::NotApplied as u64,
        ),
        ("FLEXHIL_COMMAND_APPLIED", CommandOutcome::Applied as u64),
        ("FLEXHIL_COMMAND_HELD", CommandOutcome::Held as u64),
        (
            "FLEXHIL_COMMAND_SAFE_ACTION",
            CommandOutcome::SafeAction as u64,
        ),
        ("FLEXHIL_SOURCE_PLANT", Source::Plant as u64),
        ("FLEXHIL_SOURCE_CONTROLLER", Source::Controller as u64),
        ("FLEXHIL_SOURCE_RECORDER", Source::Recorder as u64),
        ("FLEXHIL_SOURCE_LAUNCHER", Source::Launcher as u64),
        ("FLEXHIL_EVENT_READY", EventKind::Ready as u64),
        ("FLEXHIL_EVENT_ACTIVATED", EventKind::Activated as u64),
        ("FLEXHIL_EVENT_DEACTIVATED", EventKind::Deactivated as u64),
        (
            "FLEXHIL_EVENT_COMMAND_REFUSED",
            EventKind::CommandRefused as u64,
        ),
        (
            "FLEXHIL_GROUND_TRUTH_MARKER",
            GroundTruthSample::EMULATED_GROUND_TRUTH as u64,
        ),
    ];
    v.extend(consts.iter().map(|(c, x)| (c.to_string(), *x)));
    for (bit, name, _) in flexhil_wire::capability::NAMES {
        v.push((format!("FLEXHIL_CAP_{name}"), bit as u64));
    }
    for (r, name) in [
        ("NOT_IN_FAULT", flexhil_wire::refusal::NOT_IN_FAULT),
        (
            "NO_FAULT_INJECTION",
            flexhil_wire::refusal::NO_FAULT_INJECTION,
        ),
        ("ALREADY_IN_FAULT", flexhil_wire::refusal::ALREADY_IN_FAULT),
        ("BAD_CODE", flexhil_wire::refusal::BAD_CODE),
    ] {
        v.push((format!("FLEXHIL_REFUSED_{r}"), name as u64));
    }
    for (k, name, _) in EventKind::NAMES {
        assert!(EventKind::from_code(k).is_some());
        v.push((screaming("FLEXHIL_EVENT_", name), k as u64));
    }
    // every fault code, by its name: FLEXHIL_FAULT_OVER_TEMPERATURE = FaultCode::OverTemperature
    for (k, name, _) in FaultCode::NAMES {
        assert!(FaultCode::from_code(k).is_some());
        v.push((screaming("FLEXHIL_FAULT_", name), k as u64));
        let f = FaultCode::from_code(k).unwrap();
        if f != FaultCode::None {
            v.push((
                screaming("FLEXHIL_ERROR_CODE_", name),
                f.error_code() as u64,
            ));
        }
    }
    v
}

/// `DriveFault` → `FLEXHIL_EVENT_DRIVE_FAULT`.
fn screaming(prefix: &str, name: &str) -> String {
    let mut c = String::from(prefix);
    for (i, ch) in name.chars().enumerate() {
        if ch.is_uppercase() && i > 0 {
            c.push('_');
        }
        c.push(ch.to_ascii_uppercase());
    }
    c
}

#[test]
fn the_c_header_matches_the_rust_layouts_and_constants() {
    let header = concat!(env!("CARGO_MANIFEST_DIR"), "/include/flexhil_wire.h");
    let exp = expected();
    let mut c = format!(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"{header}\"\nint main(void) {{\n"
    );
    for (e, _) in &exp {
        writeln!(
            c,
            "  printf(\"%s\\t%llu\\n\", \"{e}\", (unsigned long long)({e}));"
        )
        .unwrap();
    }
    // the type names, as strings
    // SAFETY: `type_name` returns the literal of the derive's attribute.
    let names = unsafe {
        [
            (
                "FLEXHIL_SENSOR_SAMPLE_TYPE_NAME",
                <SensorSample as ZeroCopySend>::type_name(),
            ),
            (
                "FLEXHIL_TORQUE_COMMAND_TYPE_NAME",
                <TorqueCommandSample as ZeroCopySend>::type_name(),
            ),
            (
                "FLEXHIL_TELEMETRY_TYPE_NAME",
                <TelemetrySample as ZeroCopySend>::type_name(),
            ),
            (
                "FLEXHIL_GROUND_TRUTH_TYPE_NAME",
                <GroundTruthSample as ZeroCopySend>::type_name(),
            ),
            (
                "FLEXHIL_EVENT_TYPE_NAME",
                <EventSample as ZeroCopySend>::type_name(),
            ),
        ]
    };
    // every channel of the contract's table, and the doorbell
    let mut services: Vec<(String, &str)> = flexhil_wire::channels::CHANNELS
        .iter()
        .map(|c| {
            let kind = format!("{:?}", c.kind).to_uppercase();
            (format!("FLEXHIL_SERVICE_{kind}"), c.topic)
        })
        .collect();
    services.push(("FLEXHIL_SERVICE_SENSOR_READY".into(), service::SENSOR_READY));
    let named = names.iter().map(|(m, v)| (m.to_string(), *v));
    let named: Vec<(String, &str)> = named.chain(services).collect();
    for (m, _) in &named {
        writeln!(c, "  printf(\"%s\\t%s\\n\", \"{m}\", {m});").unwrap();
    }
    c.push_str("  return 0;\n}\n");

    let dir = tempfile_dir();
    let src = dir.join("layout.c");
    let exe = dir.join("layout");
    std::fs::write(&src, c).unwrap();
    let cc = std::process::Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-std=c11", "-Wall", "-Werror", "-o"])
        .arg(&exe)
        .arg(&src)
        .output()
        .expect("a C compiler (cc) is needed for this test");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = std::process::Command::new(&exe).output().unwrap();
    let text = String::from_utf8(run.stdout).unwrap();
    let got: BTreeMap<&str, &str> = text.lines().filter_map(|l| l.split_once('\t')).collect();
    for (e, want) in &exp {
        assert_eq!(
            got.get(e.as_str()).copied(),
            Some(want.to_string().as_str()),
            "{e} in the C header"
        );
    }
    for (m, want) in &named {
        assert_eq!(
            got.get(m.as_str()).copied(),
            Some(*want),
            "{m} in the C header"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn tempfile_dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flexhil-c-header-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The lines of `include/flexhil_wire.h`'s key block (after its title, to the comment's end).
fn header_key_block(header: &str) -> Vec<String> {
    header
        .lines()
        .skip_while(|l| !l.contains("The scenario keys a driver honours"))
        .skip(1)
        .take_while(|l| !l.starts_with(" */"))
        .map(str::to_string)
        .collect()
}

/// The header states every key a driver honours with its unit, its range and its default,
/// as `flexhil_wire::keys` has them.
#[test]
fn the_headers_key_block_is_the_table_of_the_keys_a_driver_honours() {
    let header = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/include/flexhil_wire.h"
    ))
    .unwrap();
    let want = flexhil_wire::keys::header_block();
    let got = header_key_block(&header);
    if got != want {
        std::fs::write(
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../target/driver-keys.h.txt"
            ),
            want.join("\n") + "\n",
        )
        .unwrap();
    }
    assert_eq!(
        got, want,
        "include/flexhil_wire.h's key block differs (the wanted lines: target/driver-keys.h.txt)"
    );
}
