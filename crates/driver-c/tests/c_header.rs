//! The C header of the driver-host library (`include/flexhil_driver.h`) against the Rust side:
//! a C program compiled from the header prints the size and alignment of every struct and the
//! offset of every field, and the constants; each must equal the Rust one. The same program is
//! linked with the static library and calls it: the clock, and `flexhil_run_driver` refusing a
//! NULL table, a table of another ABI version, one without a required callback, and bad
//! arguments, each with exit code 2 and a message naming what was wrong.

use flexhil_driver_c::*;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::mem::{align_of, offset_of, size_of};
use std::path::{Path, PathBuf};

macro_rules! layout {
    ($c:literal, $rust:ty, [$($f:ident),* $(,)?]) => {{
        let mut v: Vec<(String, u64)> = vec![
            (format!("sizeof({})", $c), size_of::<$rust>() as u64),
            (format!("_Alignof({})", $c), align_of::<$rust>() as u64),
        ];
        $(v.push((format!("offsetof({}, {})", $c, stringify!($f)), offset_of!($rust, $f) as u64));)*
        v
    }};
}

fn expected() -> Vec<(String, u64)> {
    let mut v = Vec::new();
    v.extend(layout!(
        "flexhil_measurement_t",
        flexhil_measurement_t,
        [
            theta_rad,
            dtheta_rad_per_s,
            tip_deflection_m,
            tip_force_axial_n,
            tip_force_transverse_n,
            status,
            reserved
        ]
    ));
    v.extend(layout!("flexhil_fault_t", flexhil_fault_t, [code, detail]));
    v.extend(layout!(
        "flexhil_cycle_t",
        flexhil_driver::CycleContext,
        [tick, seq, wake_ns, t_s]
    ));
    v.extend(layout!(
        "flexhil_settings_t",
        flexhil_settings_t,
        [
            domain,
            config_path,
            out_dir,
            period_ns,
            activation_ticks,
            hold_ticks,
            safe_action,
            test_faults,
            torque_limit_n_m,
            initial_theta1_rad,
            surface,
            link_length_m,
            initial_theta_rad,
            gravity_m_per_s2
        ]
    ));
    v.extend(layout!(
        "flexhil_drive_ops_t",
        flexhil_drive_ops_t,
        [
            abi_version,
            flags,
            name,
            user,
            configure,
            activate,
            write,
            read,
            hold,
            safe_stop,
            deactivate,
            wait_next_cycle,
            reset_fault,
            inject_fault
        ]
    ));
    v.push(("FLEXHIL_DRIVER_ABI_VERSION".into(), ABI_VERSION as u64));
    v.push(("FLEXHIL_SAFE_ACTION_ZERO_TORQUE".into(), 0));
    v.push(("FLEXHIL_SAFE_ACTION_HOLD_LAST".into(), 1));
    // the wire header it includes is the checked one (crates/wire/tests/c_header.rs)
    v.push((
        "FLEXHIL_WIRE_VERSION".into(),
        flexhil_wire::WIRE_VERSION as u64,
    ));
    v
}

/// The static library cargo built beside this test (`target/<profile>/`, or its `deps/`).
pub fn static_lib() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let top = deps.parent().unwrap().join("libflexhil_driver_c.a");
    if top.is_file() {
        return top;
    }
    newest(deps, "libflexhil_driver_c", ".a").expect("libflexhil_driver_c.a built")
}

fn newest(dir: &Path, prefix: &str, suffix: &str) -> Option<PathBuf> {
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.starts_with(prefix) && n.ends_with(suffix)
        })
        .max_by_key(|e| e.metadata().and_then(|m| m.modified()).ok())
        .map(|e| e.path())
}

const PROGRAM: &str = r#"
#include <stdio.h>
#include <string.h>
static int ok(void *u) { (void)u; return 0; }
static void nothing(void *u) { (void)u; }
static int wr(void *u, const double t[2], uint32_t o, flexhil_fault_t *f) { (void)u; (void)t; (void)o; (void)f; return 0; }
static int rd(void *u, flexhil_measurement_t *m, flexhil_fault_t *f) { (void)u; (void)m; (void)f; return 0; }
/* prints what it was given, then fails: the run ends before its first cycle */
static int print_and_fail(void *u, const flexhil_settings_t *s) {
    (void)u;
    printf("l1\t%.6f\nl2\t%.6f\ntheta1\t%.6f\ntheta2\t%.6f\ngravity\t%.6f\n",
           s->link_length_m[0], s->link_length_m[1], s->initial_theta_rad[0],
           s->initial_theta_rad[1], s->gravity_m_per_s2);
    printf("theta1_old\t%.6f\nsurface\t%.6f %.6f %.6f\nperiod\t%llu\n", s->initial_theta1_rad,
           s->surface[0], s->surface[1], s->surface[2], (unsigned long long)s->period_ns);
    fflush(stdout);
    return 7;
}
int main(int argc, char **argv) {
    flexhil_drive_ops_t ops;
    memset(&ops, 0, sizeof ops);
    ops.abi_version = FLEXHIL_DRIVER_ABI_VERSION;
    ops.name = "header-test";
    ops.activate = ok; ops.write = wr; ops.read = rd; ops.hold = nothing; ops.safe_stop = nothing;
    if (argc > 1 && strcmp(argv[1], "layout") == 0) {
LAYOUT        printf("now\t%d\n", flexhil_now_ns() > 0);
        return 0;
    }
    if (argc > 1 && strcmp(argv[1], "null") == 0) return flexhil_run_driver(argc - 1, argv + 1, NULL);
    if (argc > 1 && strcmp(argv[1], "abi") == 0) { ops.abi_version = 99; }
    if (argc > 1 && strcmp(argv[1], "missing") == 0) { ops.read = NULL; }
    if (argc > 1 && strcmp(argv[1], "settings") == 0) { ops.configure = print_and_fail; }
    return flexhil_run_driver(argc - 1, argv + 1, &ops);
}
"#;

#[test]
fn the_driver_header_matches_the_rust_abi_and_the_library_links_and_refuses_bad_tables() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let exp = expected();
    let mut lines = String::new();
    for (e, _) in &exp {
        writeln!(
            lines,
            "        printf(\"%s\\t%llu\\n\", \"{e}\", (unsigned long long)({e}));"
        )
        .unwrap();
    }
    let src = format!(
        "#include <stddef.h>\n#include \"flexhil_driver.h\"\n{}",
        PROGRAM.replace("LAYOUT", &lines)
    );
    let dir = std::env::temp_dir().join(format!("flexhil-driver-h-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c = dir.join("t.c");
    let exe = dir.join("t");
    std::fs::write(&c, src).unwrap();
    let cc = std::process::Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("include"))
        .arg("-I")
        .arg(root.join("../wire/include"))
        .arg("-o")
        .arg(&exe)
        .arg(&c)
        .arg(static_lib())
        .args(["-lpthread", "-ldl", "-lm", "-lrt"])
        .output()
        .expect("a C compiler (cc)");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = |arg: &[&str]| std::process::Command::new(&exe).args(arg).output().unwrap();
    let o = run(&["layout"]);
    let text = String::from_utf8(o.stdout).unwrap();
    let got: BTreeMap<&str, &str> = text.lines().filter_map(|l| l.split_once('\t')).collect();
    for (e, want) in &exp {
        assert_eq!(
            got.get(e.as_str()).copied(),
            Some(want.to_string().as_str()),
            "{e} in flexhil_driver.h"
        );
    }
    assert_eq!(got.get("now").copied(), Some("1"), "flexhil_now_ns");

    for (arg, says) in [
        (&["null"][..], "no callback table"),
        (&["abi", "--domain", "x"][..], "ABI version 99"),
        (&["missing", "--domain", "x"][..], "no read callback"),
        (&["ok", "--bogus"][..], "--bogus"),
        (&["ok", "--domain", "a/b"][..], "a/b"),
        (
            &["ok", "--domain", "x", "--duration", "-1"][..],
            "--duration",
        ),
    ] {
        let o = run(arg);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{arg:?}: {err}");
        assert!(err.contains(says), "{arg:?}: {err}");
    }
    settings_reach_configure_and_a_failed_configure_leaves_nothing(&exe, &dir);
    std::fs::remove_dir_all(&dir).ok();
}

/// The arm's geometry reaches `configure` (the default scenario's and another's, whose θ2 is
/// the controller's `Ψ(θ1)`); a `configure` that fails ends the process with exit 1, the
/// message naming the driver by its table's name, and leaves nothing in its domain; without
/// `--config` a line on stderr says which scenario was used.
fn settings_reach_configure_and_a_failed_configure_leaves_nothing(exe: &Path, dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        "[plant]\nl1_m = 0.5\nl2_m = 0.5\n[initial]\ntheta1_rad = 0.3\n",
    )
    .unwrap();
    let d = format!("hdr{}", std::process::id());
    let cases = [
        (Some(root.join("config/default.toml")), 0.45, 0.38, 0.4),
        (Some(other), 0.5, 0.5, 0.3),
        (None, 0.45, 0.38, 0.4),
    ];
    for (config, l1, l2, th1) in cases {
        let mut cmd = std::process::Command::new(exe);
        cmd.args(["settings", "--domain", &d, "--standalone", "--no-rt"])
            // a working directory without config/default.toml
            .current_dir(dir);
        if let Some(c) = &config {
            cmd.arg("--config").arg(c);
        }
        let o = cmd.output().unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        let got: BTreeMap<&str, &str> = out.lines().filter_map(|l| l.split_once('\t')).collect();
        let num = |k: &str| -> f64 { got[k].parse().unwrap() };
        let task = flexhil_core::kinematics::TaskGeometry {
            l1_m: l1,
            l2_m: l2,
            surface: flexhil_core::kinematics::Surface::paper(),
        };
        let th2 = task.psi(th1, 0.0).unwrap();
        eprintln!("{config:?}: {out}{err}");
        assert_eq!((num("l1"), num("l2")), (l1, l2), "{out}");
        assert!((num("theta1") - th1).abs() < 1e-6, "{out}");
        assert!((num("theta2") - th2).abs() < 1e-6, "{out}: Ψ = {th2}");
        assert_eq!(num("theta1_old"), num("theta1"));
        assert_eq!(num("gravity"), 0.0);
        assert_eq!(got["period"], "1000000");
        // the tip at the start is on the surface
        let phi = th1 + th2;
        let (x, y) = (
            l1 * th1.cos() + l2 * phi.cos(),
            l1 * th1.sin() + l2 * phi.sin(),
        );
        let sfc: Vec<f64> = got["surface"]
            .split(' ')
            .map(|v| v.parse().unwrap())
            .collect();
        assert!((sfc[0] * x + sfc[1] * y - sfc[2]).abs() < 1e-5, "{out}");
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("header-test: error: configuring the drive: the drive's configure callback returned 7"),
            "{err}"
        );
        assert!(
            flexhil_wire::domain::files(&d).is_empty(),
            "left behind: {:?}",
            flexhil_wire::domain::files(&d)
        );
        match config {
            Some(_) => assert!(!err.contains("--config"), "{err}"),
            None => assert!(
                err.contains("warning: no --config given and no config/default.toml in")
                    && err.contains("the built-in defaults"),
                "{err}"
            ),
        }
    }
}

/// The scenario keys `include/flexhil_driver.h` names (`plant.l1_m`, `hil.plant_rt`, …).
fn keys_named(header: &str) -> Vec<String> {
    let mut keys = Vec::new();
    for table in ["timing.", "hil.", "plant.", "initial.", "contact."] {
        for (i, _) in header.match_indices(table) {
            let before = header[..i].chars().last().unwrap_or(' ');
            if before.is_ascii_alphanumeric() || before == '_' || before == '.' {
                continue;
            }
            let key: String = header[i..]
                .chars()
                .take_while(|c| {
                    c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_' || *c == '.'
                })
                .collect();
            keys.push(key.trim_end_matches('.').to_string());
        }
    }
    keys
}

/// The driver header names the keys of the contract's table (`flexhil_wire::keys`) and no
/// other: every key a field of `flexhil_settings_t` comes from, and the real-time table the
/// library applies.
#[test]
fn the_driver_header_names_exactly_the_keys_a_driver_honours() {
    let header = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/include/flexhil_driver.h"
    ))
    .unwrap();
    let named = keys_named(&header);
    let rows = flexhil_wire::keys::DRIVER_KEYS;
    for key in &named {
        let is_row = rows.iter().any(|k| k.key == key);
        let is_table = rows.iter().any(|k| k.key.starts_with(&format!("{key}.")));
        assert!(
            is_row || is_table,
            "flexhil_driver.h names {key}, which no driver honours"
        );
    }
    for k in rows {
        // the library applies the real-time options itself: the header names their table
        let shown = match k.key.strip_prefix("hil.plant_rt.") {
            Some(_) => "hil.plant_rt",
            None => k.key,
        };
        assert!(
            named.iter().any(|n| n == shown),
            "flexhil_driver.h does not say where {} goes",
            k.key
        );
    }
}
