//! The report of an offline run shows this controller: each angle against its reference as
//! recorded, the networks' outputs and learning, the spectra with the flexible mode at its
//! frequency; shading that stays visible at run scale; the timing trace of the histogram's
//! quantity; one legend key per line that can be told apart; flat panels said in words; the
//! files as private as the run.

use flexhil_report::plot::{self, colour, Line, Panel, Stroke, Unit};
use flexhil_report::series::{self, Episode};
use flexhil_report::spectrum;
use flexhil_runfolder::Run;
use flexhil_scenario::config::Scenario;
use flexhil_sim::run_folder::write_offline;
use std::os::unix::fs::PermissionsExt as _;

/// A 6 s offline run of the default scenario, reported in its own folder.
fn reported() -> (tempfile::TempDir, Run) {
    let dir = tempfile::tempdir().unwrap();
    write_offline(&Scenario::default(), 6.0, dir.path(), None, |_, _| {}).unwrap();
    // an older report's picture, world-readable, is written over and made private
    let old = dir.path().join("panels.png");
    std::fs::write(&old, b"old").unwrap();
    std::fs::set_permissions(&old, std::fs::Permissions::from_mode(0o644)).unwrap();
    flexhil_report::report(dir.path(), None).unwrap();
    let run = Run::open(dir.path()).unwrap();
    (dir, run)
}

#[test]
fn the_report_draws_the_references_the_networks_and_the_spectra_of_this_run() {
    let (dir, run) = reported();
    for stem in ["panels", "networks", "spectrum"] {
        for ext in ["png", "svg"] {
            let f = dir.path().join(format!("{stem}.{ext}"));
            let meta = std::fs::metadata(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(meta.len() > 10_000, "{} is nearly empty", f.display());
            // as private as the run's other files
            assert_eq!(meta.permissions().mode() & 0o777, 0o600, "{}", f.display());
        }
    }
    let md = std::fs::metadata(dir.path().join("report.md")).unwrap();
    assert_eq!(md.permissions().mode() & 0o777, 0o600);
    let text = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        text.contains("networks.png") && text.contains("spectrum.png"),
        "{text}"
    );
    assert!(text.contains("mode 1 at 2.54 Hz"), "{text}");

    // the reference drawn is the one the controller recorded, bit for bit
    let m = series::measured(&run);
    assert_eq!(m.t_s.len(), run.telemetry.len());
    for (r, t) in m.reference_rad[0].iter().zip(&run.telemetry) {
        assert_eq!(r.to_bits(), t.nu1d_rad.to_bits());
    }
    // and the truth's reference less its angle is the error drawn beside it, to rounding
    let (tr, _) = series::recorded(&run);
    for i in (0..tr.t_s.len()).step_by(97) {
        let back = tr.reference_rad[0][i] - tr.theta_rad[0][i];
        assert!((back - tr.e1_rad[i]).abs() < 1e-12, "tick {i}");
    }
    for (a, t) in m.learning_rate[0].iter().zip(&run.telemetry) {
        assert_eq!(a.to_bits(), t.learning_rate[0].to_bits());
    }
    for (n, t) in m.nn_n_m[1].iter().zip(&run.telemetry) {
        assert_eq!(n.to_bits(), t.network_output_n_m[1].to_bits());
    }

    // the tip deflection's spectrum peaks at the flexible link's first mode (2.54 Hz)
    let modes = spectrum::mode_frequencies_hz(&run.scenario);
    let s = spectrum::amplitude(&tr.t_s, &tr.w_e_m, 1.0, run.period_s()).unwrap();
    let peak = s.peak_hz(0.5, 20.0).unwrap();
    let df = s.f_hz[0];
    assert!(
        (peak - modes[0]).abs() <= 2.0 * df,
        "w_E peaks at {peak} Hz, mode 1 at {} Hz (resolution {df} Hz)",
        modes[0]
    );
    let fe = spectrum::amplitude(&tr.t_s, &tr.force_error_n(), 1.0, run.period_s()).unwrap();
    let peak = fe.peak_hz(0.5, 20.0).unwrap();
    assert!(
        (peak - modes[0]).abs() <= 2.0 * df,
        "f_d − f_n peaks at {peak} Hz"
    );
}

#[test]
fn a_flat_force_is_said_in_words_and_identical_lines_share_one_key() {
    let (_dir, run) = reported();
    let (tr, _) = series::recorded(&run);
    let m = series::measured(&run);
    let c = plot::Control {
        truth: Some((&tr, "ground truth")),
        measured: Some(&m),
        other: None,
        from_s: 1.0,
        torque_limit_n_m: run.scenario.plant.torque_limit_n_m,
    };
    let rows = plot::control_rows(&c, &[]);
    let force = rows.iter().flatten().find(|p| p.symbol == "f_n").unwrap();
    let note = force
        .note
        .as_deref()
        .expect("the 10 N set-point held: said in words");
    assert!(note.contains("f_d = 10.00 N"), "{note}");
    let error = rows
        .iter()
        .flatten()
        .find(|p| p.symbol == "f_d − f_n")
        .unwrap();
    assert!(error.note.is_none(), "the force error is drawn");
    assert_eq!(error.unit, Unit::MilliNewton);

    let fig = plot::Figure::control("t", &c, &[]);
    let (drawn, keys) = fig.distinct();
    // the offline run's sensors are exact: in the error panels the measured line is the truth's
    let e1 = drawn.iter().flatten().find(|p| p.symbol == "e1").unwrap();
    assert_eq!(e1.lines.len(), 1, "measured = truth: one line drawn");
    // one key per text, the three references one key
    let texts: Vec<&str> = keys.iter().map(|k| k.text()).collect();
    let mut unique = texts.clone();
    unique.dedup();
    assert_eq!(unique.len(), texts.len(), "{texts:?}");
    assert_eq!(
        texts.iter().filter(|t| t.contains("reference")).count(),
        1,
        "{texts:?}"
    );
}

fn rgb(buf: &[u8], w: usize, x: usize, y: usize) -> (u8, u8, u8) {
    let i = 3 * (y * w + x);
    (buf[i], buf[i + 1], buf[i + 2])
}

#[test]
fn a_one_tick_hold_on_a_minute_long_run_is_a_visible_band() {
    let (w, h) = (1200usize, 500usize);
    let t: Vec<f64> = (0..60_000).map(|i| i as f64 * 1e-3).collect();
    let y: Vec<f64> = t.iter().map(|t| (t * 2.0).sin()).collect();
    let episodes = [Episode {
        from_s: 30.0,
        to_s: 30.001,
        outcome: flexhil_core::signals::CommandOutcome::Held,
        ticks: 1,
    }];
    let fig = plot::Figure {
        title: "one held tick",
        rows: vec![vec![Panel {
            title: "a sine".into(),
            symbol: "y".into(),
            unit: Unit::Newton,
            lines: vec![Line::new(colour::ARM, Stroke::Solid, "y", &t, &y)],
            focus_from_s: None,
            exclude_s: Vec::new(),
            note: None,
        }]],
        episodes: &episodes,
    };
    let buf = plot::pixels((w as u32, h as u32), &fig).unwrap();
    // the band's orange over white: red stays high, blue drops (in most of the column: the
    // sine and the mesh cross it)
    let band = |x: usize| {
        let orange = (h / 3..2 * h / 3)
            .filter(|&y| {
                let (r, g, b) = rgb(&buf, w, x, y);
                r > 240 && b < 200 && g > b
            })
            .count();
        orange > h / 3 * 8 / 10
    };
    let columns = (0..w).filter(|&x| band(x)).count();
    assert!(
        columns >= plot::MIN_BAND_PX as usize - 1,
        "the held tick is {columns} pixel columns wide"
    );
    let (a, b) = plot::band_span(&episodes[0], 0.2);
    assert!((b - a - 0.2).abs() < 1e-12 && (a + b) / 2.0 - 30.0005 < 1e-9);
}

#[test]
fn the_timing_trace_shows_a_stall_at_its_height() {
    let dir = tempfile::tempdir().unwrap();
    write_offline(&Scenario::default(), 1.0, dir.path(), None, |_, _| {}).unwrap();
    let mut run = Run::open(dir.path()).unwrap();
    // the driver woke 8.3 ms late at sample 500: it skipped 8 ticks, then kept its schedule
    for s in run.sensor.iter_mut().skip(500) {
        s.t_mono_ns += 8_000_000;
        s.tick += 8;
    }
    run.sensor[500].t_mono_ns += 300_000;
    let a = series::along(&run);
    let worst = a.sample_lateness_us.iter().copied().fold(0.0, f64::max);
    assert!((worst - 8300.0).abs() < 1.0, "the stall reads {worst} µs");
    let at = a
        .sample_lateness_us
        .iter()
        .position(|v| *v == worst)
        .unwrap();
    assert_eq!(at, 500);
    // every other wake on time
    let late = a.sample_lateness_us.iter().filter(|v| **v > 1.0).count();
    assert_eq!(late, 1);
}

#[test]
fn a_constant_panel_is_said_in_words() {
    let t: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
    let p = Panel {
        title: "set-point".into(),
        symbol: "f_d".into(),
        unit: Unit::Newton,
        lines: vec![Line::new(
            colour::REFERENCE,
            Stroke::Dashed,
            "f_d",
            &t,
            &vec![10.0; 1000],
        )],
        focus_from_s: None,
        exclude_s: Vec::new(),
        note: None,
    };
    let fig = plot::Figure {
        title: "flat",
        rows: vec![vec![p]],
        episodes: &[],
    };
    let (w, h) = (800usize, 400usize);
    let buf = plot::pixels((w as u32, h as u32), &fig).unwrap();
    // no dashed black line across the panel: a flat series draws no axis to read it off
    let dark_rows = (60..h - 20)
        .filter(|&y| (0..w).filter(|&x| rgb(&buf, w, x, y).0 < 60).count() > w / 3)
        .count();
    assert_eq!(dark_rows, 0, "a constant drawn as a line");
}

#[test]
fn an_exact_zero_residual_is_said_not_drawn_on_an_arbitrary_axis() {
    let n = 2000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let theta: Vec<f64> = t.iter().map(|t| 0.4 + 0.01 * t).collect();
    let field = |residual: Vec<f64>| plot::ShadowField {
        label: "θ1".into(),
        unit: Unit::Rad,
        residual_unit: Unit::MicroRad,
        measured: theta.clone(),
        predicted: theta.clone(),
        residual,
        bound: 0.0,
    };
    let green = |residual: Vec<f64>| {
        let p = plot::ShadowPanels {
            title: "shadow",
            t_s: t.clone(),
            fields: vec![field(residual)],
        };
        let (w, h) = (1000usize, 300usize);
        let buf = plot::pixels((w as u32, h as u32), &p).unwrap();
        // the residual's green, in the right half
        (0..h)
            .flat_map(|y| (w / 2..w).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb(&buf, w, x, y) == (44, 160, 44))
            .count()
    };
    assert_eq!(green(vec![0.0; n]), 0, "an exact zero drawn as a line");
    let small: Vec<f64> = t.iter().map(|t| 1e-7 * (t * 9.0).sin()).collect();
    assert!(green(small) > 300, "a residual that is not zero is drawn");
}
