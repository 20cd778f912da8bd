//! `flexhil sim` end to end: the default scenario, the CSV trace, determinism, bad input.

use crate::common::*;

fn read_csv(p: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            rec.unwrap()
                .iter()
                .map(|x| x.parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn default_sim_writes_one_row_per_tick_with_the_required_columns() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let out = flexhil(&["sim", "--duration", "0.5", "--csv", csv.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    for word in ["duration", "ticks", "wall time", "real-time"] {
        assert!(stdout.contains(word), "summary lacks {word}: {stdout}");
    }
    let (h, rows) = read_csv(&csv);
    for c in [
        "t",
        "theta1",
        "theta2",
        "dtheta1",
        "dtheta2",
        "q1",
        "q2",
        "dq1",
        "dq2",
        "tau1",
        "tau2",
        "tip_x",
        "tip_y",
        "tip_deflection",
        "contact_force",
    ] {
        assert!(h.iter().any(|x| x == c), "missing column {c} in {h:?}");
    }
    assert_eq!(rows.len(), 500);
    let t = h.iter().position(|x| x == "t").unwrap();
    assert_eq!(rows[0][t], 0.0);
    assert!((rows[499][t] - 0.499).abs() < 1e-12);
    // the paper's pose on X + Y = 1: theta2 = Psi(0.4) ≈ 1.0875
    let th2 = h.iter().position(|x| x == "theta2").unwrap();
    assert!((rows[0][th2] - 1.0875).abs() < 1e-3);
    // the paper model holds the undeformed tip on X + Y = 1: the deflected tip is off the
    // surface by at most the deflection
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (x, y, w) = (col("tip_x"), col("tip_y"), col("tip_deflection"));
    for r in &rows {
        let off = (r[x] + r[y] - 1.0).abs() / 2f64.sqrt();
        assert!(off <= r[w].abs() + 1e-9, "{off} vs {}", r[w]);
    }
}

#[test]
fn sim_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    let cfg = root().join("tests/data/open_loop_noisy.toml");
    for p in [&a, &b] {
        let out = flexhil(&[
            "sim",
            "--config",
            cfg.to_str().unwrap(),
            "--csv",
            p.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (ta, tb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(ta.len() > 1000);
    assert_eq!(ta, tb, "two runs of the same scenario differ");
}

fn refused(toml: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, toml).unwrap();
    let out = flexhil(&["sim", "--config", p.to_str().unwrap(), "--duration", "0.01"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "exit code for {toml:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "message for {toml:?} lacks {n:?}: {err}");
    }
}

#[test]
fn each_class_of_bad_configuration_is_refused_with_exit_code_2() {
    refused("[plant]\nmodes = 5\n", &["plant.modes", "5", "1 to 4"]);
    refused("[plant]\nmodes = 0\n", &["plant.modes", "1 to 4"]);
    refused("[plant]\nl2_m = 0.0\n", &["plant.l2_m", "> 0"]);
    refused("[plant]\nm2_kg = -0.2\n", &["plant.m2_kg", ">= 0"]);
    refused("[plant]\nmass = 1.0\n", &["unknown field", "mass"]);
    refused("[plant]\nl1_m = \"long\"\n", &["l1_m", "invalid type"]);
    refused("[contact]\nmodel = \"sticky\"\n", &["sticky", "rigid"]);
    refused(
        "[contact]\nc_m = 5.0\n",
        &["initial.theta1_rad", "out of the arm's reach"],
    );
    refused(
        "[initial]\ntheta1_rad = 2.5\n",
        &["initial.theta1_rad", "theta1 in about"],
    );
    refused(
        "[contact]\na = 0.0\nb = 0.0\n",
        &["contact.a", "nonzero normal"],
    );
    refused(
        "[timing]\ncontrol_period_s = 0.0\n",
        &["timing.control_period_s", "allowed"],
    );
    refused(
        "[initial]\nkind = \"free\"\nq_m = [0.0]\n",
        &["initial.q_m", "2 entries"],
    );
    refused(
        "[controller]\nkind = \"open-loop\"\n[controller.open_loop]\nschedule = [{ t_s = 1.0, tau_n_m = [0.0, 0.0] }, { t_s = 0.5, tau_n_m = [0.0, 0.0] }]\n",
        &["schedule[1].t_s", "increasing"],
    );
    refused("this is not toml", &["bad.toml"]);
}

#[test]
fn missing_file_and_bad_duration_are_clear_errors() {
    let out = flexhil(&["sim", "--config", "/nonexistent/x.toml"]);
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.toml"));
    let out = flexhil(&["sim", "--duration", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--duration"));
}

#[test]
fn saved_weights_restore_the_network_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    // learn for 2 s and save
    let o = flexhil(&["sim", "--duration", "2", "--save-weights", &p("a.json")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a frozen controller that loads them and saves again writes the same weights
    let frozen = dir.path().join("frozen.toml");
    std::fs::write(&frozen, "[controller.rnn]\nfrozen = true\n").unwrap();
    let o = flexhil(&[
        "sim",
        "--config",
        frozen.to_str().unwrap(),
        "--duration",
        "0.5",
        "--load-weights",
        &p("a.json"),
        "--save-weights",
        &p("b.json"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("a.json")).unwrap()).unwrap();
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("b.json")).unwrap()).unwrap();
    assert_eq!(a, b);
    // they are learned weights: the output layer moved away from its zero start
    let w3 = a[0]["w3"].as_array().unwrap();
    assert!(
        w3.iter().any(|w| w.as_f64().unwrap().abs() > 1e-6),
        "{w3:?}"
    );
    // weights of another size are refused, naming the file
    let other = dir.path().join("h7.toml");
    std::fs::write(&other, "[controller.rnn]\nhidden_units = 7\n").unwrap();
    let o = flexhil(&[
        "sim",
        "--config",
        other.to_str().unwrap(),
        "--duration",
        "0.1",
        "--load-weights",
        &p("a.json"),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("a.json") && err.contains("hidden units"),
        "{err}"
    );
}
