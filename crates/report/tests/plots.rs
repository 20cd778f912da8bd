//! The pictures read right: every line stays in its panel, one colour per kind of series in
//! every panel and picture, legends off the data, plain tick labels.

use flexhil_report::plot::{self, colour, Line, Panel, Rgb, Stroke, Unit};
use flexhil_report::series::{Measured, Trace};

/// A line that zig-zags hard (a bucket's min and max, then the next's), with a start-up step
/// far off its scale: what a noisy 60 s run gives.
fn spiky() -> Line {
    let t: Vec<f64> = (0..60_000).map(|i| i as f64 * 1e-3).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 0.01 {
                10.0
            } else {
                0.05 * (t * 300.0).sin() * (1.0 + 5.0 * (-(t - 40.0f64).powi(2)).exp())
            }
        })
        .collect();
    Line::new(colour::ARM, Stroke::Solid, "a spiky line", &t, &y)
}

fn rgb(buf: &[u8], w: usize, x: usize, y: usize) -> (u8, u8, u8) {
    let i = 3 * (y * w + x);
    (buf[i], buf[i + 1], buf[i + 2])
}

#[test]
fn a_dense_line_stays_inside_its_panel() {
    let (w, h) = (1000usize, 800usize);
    let top = Panel {
        title: "dense".into(),
        symbol: "f".into(),
        unit: Unit::Newton,
        lines: vec![spiky()],
        focus_from_s: Some(1.0),
        exclude_s: Vec::new(),
        note: None,
    };
    let empty = Panel {
        lines: vec![Line::constant(
            colour::OTHER,
            Stroke::Solid,
            "flat",
            0.0,
            (0.0, 60.0),
        )],
        ..top.clone()
    };
    let figure = plot::Figure {
        title: "two panels",
        rows: vec![vec![top], vec![empty]],
        episodes: &[],
    };
    let buf = plot::pixels((w as u32, h as u32), &figure).unwrap();
    let arm = (colour::ARM.0, colour::ARM.1, colour::ARM.2);
    let count = |ys: std::ops::Range<usize>| {
        ys.flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb(&buf, w, x, y) == arm)
            .count()
    };
    // the legend strip and the title hold the key's sample line (a few dozen pixels)
    let strip = count(0..60);
    assert!(strip < 200, "{strip} blue pixels in the title and legend");
    assert!(count(60..h / 2) > 10_000, "the dense line is drawn");
    // the second panel holds no blue line: any blue pixel there escaped the first
    assert_eq!(
        count(h / 2 + 5..h),
        0,
        "a line of the first panel escaped into the second"
    );
}

#[test]
fn tick_labels_are_plain_numbers() {
    assert_eq!(plot::tick_label(-6.62e-24, 2.0), "0.0");
    assert_eq!(plot::tick_label(-0.0001, 2.0), "0.0");
    assert_eq!(plot::tick_label(10.0, 2.0), "10.0");
    assert_eq!(plot::tick_label(10.0, 10.0), "10");
    assert_eq!(plot::tick_label(2.5, 40.0), "2");
    assert_eq!(plot::tick_label(0.25, 0.5), "0.25");
    for (v, span) in [(-1e-9, 1e-3), (-3e-7, 1e-6), (-0.04, 1.0)] {
        let s = plot::tick_label(v, span);
        assert!(
            !s.contains('e') && !s.starts_with("-0.0") || s == "-0.04",
            "{v}: {s}"
        );
    }
    // one prefix per quantity, whatever the values: angle errors in µrad, deflections in
    // µm, force errors in mN
    assert_eq!(Unit::MicroRad.axis(), (1e6, "µrad"));
    assert_eq!(Unit::MicroMetre.axis(), (1e6, "µm"));
    assert_eq!(Unit::MilliNewton.axis(), (1e3, "mN"));
    assert_eq!(Unit::Newton.axis(), (1.0, "N"));
    assert_eq!(plot::log_label(1000.0), "1000");
    assert_eq!(
        plot::log_label(1e-4),
        "1e-4",
        "small decades keep their value"
    );
    assert_eq!(
        plot::log_label(700.0),
        "",
        "no crowded labels between decades"
    );
}

fn trace(n: usize) -> Trace {
    let mut t = Trace::default();
    for i in 0..n {
        let s = i as f64 * 1e-3;
        t.t_s.push(s);
        t.e1_rad.push(1e-6 * s.sin());
        t.e2_rad.push(2e-6 * s.cos());
        t.theta_rad[0].push(0.4 + 0.01 * s);
        t.theta_rad[1].push(1.0 - 0.01 * s);
        t.reference_rad[0].push(0.4 + 0.01 * s + 1e-6 * s.sin());
        t.reference_rad[1].push(1.0 - 0.01 * s + 2e-6 * s.cos());
        t.f_n.push(10.0 - 1e-4 * s.sin());
        t.f_d.push(10.0);
        t.w_e_m.push(1e-5 * s.sin());
        t.tau_applied_n_m[0].push(-1.0);
        t.tau_applied_n_m[1].push(-2.5);
    }
    t
}

fn measured(n: usize) -> Measured {
    let tr = trace(n);
    Measured {
        t_s: tr.t_s.clone(),
        e1_rad: tr.e1_rad.clone(),
        e2_rad: tr.e2_rad.clone(),
        f_n: tr.f_n.clone(),
        f_d: tr.f_d.clone(),
        theta_rad: tr.theta_rad.clone(),
        reference_rad: tr.reference_rad.clone(),
        nn_n_m: [vec![0.0; n], vec![0.0; n]],
        w_t_s: tr.t_s.clone(),
        w_e_m: tr.w_e_m.clone(),
        cmd_t_s: tr.t_s.clone(),
        tau_cmd_n_m: tr.tau_applied_n_m.clone(),
        applied_t_s: tr.t_s.clone(),
        tau_applied_n_m: tr.tau_applied_n_m.clone(),
        ..Measured::default()
    }
}

#[test]
fn every_series_has_one_colour_in_every_panel() {
    let (tr, off, m) = (trace(3000), trace(3000), measured(3000));
    for c in [
        // an emulated drive: truth, measurements, offline twin
        plot::Control {
            truth: Some((&tr, "truth")),
            measured: Some(&m),
            other: Some((&off, "offline")),
            from_s: 1.0,
            torque_limit_n_m: [20.0; 2],
        },
        // a real drive: measurements only
        plot::Control {
            truth: None,
            measured: Some(&m),
            other: None,
            from_s: 1.0,
            torque_limit_n_m: [1.5; 2],
        },
    ] {
        let rows = plot::control_rows(&c, &[]);
        let panels: Vec<&Panel> = rows.iter().flatten().collect();
        assert_eq!(
            panels.len(),
            9,
            "angles, errors, force, force error, deflection, torques"
        );
        let mut seen: Vec<(String, Rgb)> = Vec::new();
        for p in &panels {
            assert!(!p.lines.is_empty(), "{} has no line", p.title);
            for l in &p.lines {
                match seen.iter().find(|s| s.0 == l.label) {
                    Some(s) => assert_eq!(s.1, l.colour, "{} in {}", l.label, p.title),
                    None => seen.push((l.label.clone(), l.colour)),
                }
            }
        }
        // the measured series is the controller's colour, the reference black
        assert!(seen.contains(&(plot::MEASURED.to_string(), colour::CONTROLLER)));
        assert!(seen.contains(&(plot::REFERENCE.to_string(), colour::REFERENCE)));
        // a torque panel: commanded and applied
        let tau = panels.iter().find(|p| p.symbol == "τ1").unwrap();
        assert!(tau.lines.iter().any(|l| l.colour == colour::CONTROLLER));
        assert!(tau.lines.iter().any(|l| l.colour == colour::ARM));
        // the limit is drawn when the torque (1 N·m) comes near it (1.5 N·m, not 20)
        let limit = tau.lines.iter().any(|l| l.colour == colour::LIMIT);
        assert_eq!(limit, c.torque_limit_n_m[0] < 2.0);
        // the force error is scaled after the start
        let fe = panels.iter().find(|p| p.symbol == "f_d − f_n").unwrap();
        assert_eq!(fe.focus_from_s, Some(1.0));
        // each label once in the legend
        let keys = plot::keys_of(&rows.concat(), &[]);
        assert_eq!(keys.len(), seen.len(), "{keys:?}");
    }
    // the timing pictures: a name has its colour in every panel
    assert_eq!(colour::of("bare loop"), colour::of("bare loop"));
    assert_ne!(colour::of("bare loop"), colour::of("rig"));
    assert_ne!(colour::of("cyclictest"), colour::of("rig, no recorder"));
}

#[test]
fn the_overlay_draws_each_name_in_its_colour_in_both_panels_without_fill() {
    let dir = tempfile::tempdir().unwrap();
    let h = |shift: u64| -> Vec<(u64, u64)> {
        (1..40)
            .map(|i| (i * 1000 * shift, 100 * i % 37 + 1))
            .collect()
    };
    let left = [("cyclictest", h(1)), ("bare loop", h(2)), ("rig", h(3))];
    let right = [("bare loop", h(2)), ("rig", h(3))];
    let picture = plot::Overlays {
        title: "two panels",
        panels: [("left", &left), ("right", &right)],
        period_us: 1000.0,
    };
    plot::both(dir.path(), "o", (1400, 560), &picture).unwrap();
    let svg = std::fs::read_to_string(dir.path().join("o.svg")).unwrap();
    let hex = |c: Rgb| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    // the bare loop's outline in its colour: in both panels (two polylines)
    let bare = hex(colour::of("bare loop"));
    let outlines = svg
        .lines()
        .filter(|l| l.contains("<polyline") && l.contains(&format!("stroke=\"{bare}\"")))
        .count();
    assert!(
        outlines >= 2,
        "{outlines} outlines of the bare loop in {bare}"
    );
    // no opaque white box over the data (the legends are in their strips)
    assert!(
        !svg.contains("fill=\"#FFFFFF\" fill-opacity=\"0.85\""),
        "a translucent white legend box"
    );
}
