//! The table of limits: one row per key, words tied to the ranges, ranges that admit what
//! they say, and the validation refusing by the table's words.

use flexhil_scenario::config::limits::{limit, Range::*, LIMITS};
use flexhil_scenario::config::Scenario;

#[test]
fn every_key_has_one_row() {
    for (i, l) in LIMITS.iter().enumerate() {
        assert!(
            LIMITS[..i].iter().all(|m| m.key != l.key),
            "{} twice",
            l.key
        );
    }
}

#[test]
fn the_words_say_the_range_of_the_constants() {
    // words written out where they say more than the range: tied to the range here
    for l in LIMITS.iter().filter(|l| l.words.is_some()) {
        let w = l.allowed();
        match l.range {
            Count(lo, hi) if lo == 0 && l.unit == "entries" => {
                assert!(w.contains(&format!("at most {hi} entries")), "{w}")
            }
            Count(lo, hi) => assert!(w.contains(&format!("{lo} to {hi}")), "{w}"),
            OpenFraction => assert!(w.contains("0 < f < 1"), "{w}"),
            r => panic!("{}: words over {r:?}", l.key),
        }
    }
}

#[test]
fn ranges_admit_what_they_say() {
    let l = limit("hil.restart.checkpoint_ms");
    assert!(l.admits(0.0) && l.admits(10.0) && l.admits(3_600_000.0));
    assert!(!l.admits(5.0) && !l.admits(3_600_001.0) && !l.admits(10.5));
    let d = limit("run.duration_s");
    assert!(d.admits(1.0) && d.admits(flexhil_rt::MAX_RUN_S));
    assert!(!d.admits(0.0) && !d.admits(1e20) && !d.admits(f64::NAN));
    let f = limit("controller.rnn.learning_rate_fraction");
    assert!(f.admits(0.5) && !f.admits(0.0) && !f.admits(1.0));
    let p = limit("plant.l1_m");
    assert!(!p.admits(0.0) && !p.admits(f64::INFINITY) && p.admits(0.5));
    assert_eq!(
        p.check(-1.0).unwrap_err().allowed,
        "allowed: a finite number > 0"
    );
}

#[test]
fn validation_refuses_with_the_rows_words() {
    for (text, key, allowed) in [
        (
            "[plant]\nl1_m = 0.0\n",
            "plant.l1_m",
            "allowed: a finite number > 0",
        ),
        (
            "[hil]\nwatchdog_ms = 0\n",
            "hil.watchdog_ms",
            "allowed: 1 to 10000",
        ),
        (
            "[hil.controller_rt]\nfifo_priority = -3\n",
            "hil.controller_rt.fifo_priority",
            "allowed: 1 to 99",
        ),
        (
            "[sensors.force_n]\nnoise_std = -1.0\n",
            "sensors.force_n.noise_std",
            "allowed: a finite number >= 0",
        ),
        (
            "[run]\nduration_s = 1e20\n",
            "run.duration_s",
            "allowed: a number of seconds > 0 and at most 3.2e7",
        ),
        (
            "[timing]\ncontrol_period_s = 0.5\n",
            "timing.control_period_s",
            "allowed: 0.00001 to 0.1",
        ),
    ] {
        let e = Scenario::from_toml_str(text, "t").unwrap_err().to_string();
        assert!(e.contains(key) && e.ends_with(allowed), "{text}: {e}");
        assert_eq!(
            limit(if key.contains("_rt.") {
                "hil.*.fifo_priority"
            } else if key.starts_with("sensors.") {
                "sensors.*.noise_std"
            } else {
                key
            })
            .allowed(),
            allowed
        );
    }
}

#[test]
fn the_run_length_row_is_the_check_of_every_duration_flag() {
    // `--duration` goes through `flexhil_rt::check_run_s`: the row admits and says the same
    let d = limit("run.duration_s");
    assert_eq!(d.range, RunLength);
    for v in [
        1.0,
        flexhil_rt::MAX_RUN_S,
        0.0,
        -1.0,
        1e20,
        f64::NAN,
        f64::INFINITY,
    ] {
        let flag = flexhil_rt::check_run_s("--duration", v);
        assert_eq!(d.admits(v), flag.is_ok(), "{v}");
        if let Err(e) = flag {
            assert!(
                e.to_string().ends_with(&format!(": {}", d.allowed())),
                "{e}"
            );
        }
    }
    assert_eq!(
        d.allowed(),
        format!(
            "allowed: a number of seconds > 0 and at most {:e}",
            flexhil_rt::MAX_RUN_S
        )
    );
}

#[test]
fn every_branch_of_the_validation_finds_its_rows() {
    // `limit` panics on a key the table lacks: reach every check once, valid and refused
    for text in [
        "",
        "[contact]\nmodel = \"compliant\"\nstiffness_n_per_m = 2000.0\n",
        "[initial]\nkind = \"free\"\nq_m = [0.0, 0.0]\ndq_m_per_s = [0.0, 0.0]\n",
        "[controller]\nkind = \"open-loop\"\n[controller.open_loop]\nschedule = [{t_s = 0.0, tau_n_m = [0.0, 0.0]}, {t_s = 1.0, tau_n_m = [0.1, 0.0]}]\n",
        "[controller]\nkind = \"pd-hold\"\n[controller.pd_hold]\ntheta_rad = [0.4, 1.0]\n",
        "[hil.plant_rt]\ncpu = 0\nfifo_priority = 50\n[hil.controller_rt]\ncpu = 1\n[hil.recorder_rt]\nfifo_priority = 10\n",
        "[hil.restart]\ncheckpoint_ms = 100\n",
    ] {
        let r = Scenario::from_toml_str(text, "t");
        assert!(r.is_ok(), "{text}: {}", r.unwrap_err());
    }
}
