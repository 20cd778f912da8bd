//! A run folder written offline and read back: every field of every sample intact, the
//! channels' CSV with the simulator's columns.

use flexhil_report::export;
use flexhil_runfolder::{Mode, Run, RunFolderError};
use flexhil_scenario::config::Scenario;
use flexhil_sim::run_folder::{write_offline, WriteOfflineError};
use flexhil_sim::Simulation;

fn scenario() -> Scenario {
    Scenario::default()
}

#[test]
fn every_field_of_every_sample_survives_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario();
    let mut calls = 0;
    let r = write_offline(&s, 1.2, dir.path(), None, |_, _| calls += 1).unwrap();
    assert_eq!(r.summary.ticks, 1200);
    assert!(calls >= 2, "progress is reported");
    let run = Run::open(dir.path()).unwrap();
    assert_eq!(run.mode, Mode::Offline);
    assert_eq!(
        (
            run.sensor.len(),
            run.command.len(),
            run.telemetry.len(),
            run.truth.len()
        ),
        (1200, 1200, 1200, 1200)
    );
    // the same scenario stepped again, sample by sample
    let mut sim = Simulation::new(&s).unwrap();
    for k in 0..1200usize {
        let row = sim.tick();
        let t_ns = (row.truth.t_s * 1e9).round() as u64;
        let sensor = flexhil_wire::SensorSample::from_measurement(
            &row.measurement,
            k as u64,
            k as u64,
            t_ns,
        );
        assert_eq!(run.sensor[k], sensor, "sensor sample {k}");
        let g = &run.truth[k];
        let back = flexhil_scenario::model_wire::truth_of(g);
        assert_eq!(
            back,
            flexhil_plant::Truth {
                tip_force_axial_n: 0.0,
                tip_force_transverse_n: 0.0,
                ..row.truth
            },
            "truth {k}"
        );
        assert_eq!(
            (g.seq, g.t_mono_ns, g.status),
            (k as u64, t_ns, row.measurement.status)
        );
        let c = &run.command[k];
        assert_eq!(
            (c.seq, c.answers_seq, c.tau_n_m.map(f64::to_bits)),
            (k as u64, k as u64, row.tau_n_m.map(f64::to_bits))
        );
        let tel = &run.telemetry[k];
        assert_eq!(
            tel.e_rad.map(f64::to_bits),
            row.telemetry.e_rad.map(f64::to_bits)
        );
        assert_eq!(
            tel.learning_error_n_m.map(f64::to_bits),
            row.telemetry.learning_error_n_m.map(f64::to_bits)
        );
    }
    assert_eq!(run.figures.unwrap(), r.figures);
    let m = &run.metadata["flexhil"];
    assert_eq!(m["mode"], "offline");
    assert!(run.dir.join("weights.initial.json").exists() && run.dir.join("weights.json").exists());
}

#[test]
fn a_folder_that_holds_a_run_is_refused_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    write_offline(&scenario(), 0.05, dir.path(), None, |_, _| {}).unwrap();
    let before = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let e = write_offline(&scenario(), 0.05, dir.path(), None, |_, _| {}).unwrap_err();
    assert!(
        matches!(e, WriteOfflineError::Folder(RunFolderError::Used { .. })),
        "{e}"
    );
    assert_eq!(std::fs::read(dir.path().join("run.mcap")).unwrap(), before);
    let e = Run::open(&dir.path().join("nothing"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not a run folder") && e.contains("config.toml"),
        "{e}"
    );
}

#[test]
fn exported_ticks_have_the_simulators_columns_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario();
    write_offline(&s, 0.5, dir.path(), None, |_, _| {}).unwrap();
    let run = Run::open(dir.path()).unwrap();
    let out = dir.path().join("csv");
    let files = export::export_csv(&run, &out).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "sensor.csv",
            "command.csv",
            "telemetry.csv",
            "truth.csv",
            "ticks.csv"
        ]
    );
    // the simulator's own CSV of the same run
    let mut sim = Simulation::new(&s).unwrap();
    let mut buf = Vec::new();
    {
        let mut t = flexhil_sim::CsvTrace::new(&mut buf, s.plant.modes).unwrap();
        sim.run(0.5, |r| t.write(r).unwrap());
        t.flush().unwrap();
    }
    let sim_csv = String::from_utf8(buf).unwrap();
    let ticks = std::fs::read_to_string(out.join("ticks.csv")).unwrap();
    let (a, b): (Vec<&str>, Vec<&str>) = (sim_csv.lines().collect(), ticks.lines().collect());
    assert_eq!(a.len(), b.len());
    assert_eq!(a[0], b[0], "the header");
    for i in 1..a.len() - 1 {
        assert_eq!(a[i], b[i], "row {i}");
    }
    // the last tick's applied torque is the next sample's, which was never recorded
    let header: Vec<&str> = a[0].split(',').collect();
    let (la, lb): (Vec<&str>, Vec<&str>) = (
        a[a.len() - 1].split(',').collect(),
        b[b.len() - 1].split(',').collect(),
    );
    for (j, h) in header.iter().enumerate() {
        if *h == "tau1" || *h == "tau2" {
            assert_eq!(lb[j], "NaN");
        } else {
            assert_eq!(la[j], lb[j], "last row, {h}");
        }
    }
    // every channel's columns use the simulator's names where the quantity is the same
    let sensor_h = std::fs::read_to_string(out.join("sensor.csv")).unwrap();
    for c in [
        "t",
        "theta1",
        "theta2",
        "dtheta1",
        "dtheta2",
        "tip_deflection",
        "meas_tip_force_axial",
        "status",
    ] {
        assert!(
            sensor_h.lines().next().unwrap().split(',').any(|h| h == c),
            "sensor.csv lacks {c}"
        );
        assert!(header.contains(&c));
    }
    let cmd_h = std::fs::read_to_string(out.join("command.csv")).unwrap();
    assert!(cmd_h.starts_with("seq,answers_seq,t,t_recv_ns,t_send_ns,tau1_cmd,tau2_cmd,status"));
}

#[test]
fn utc_labels_are_civil_dates() {
    assert_eq!(
        flexhil_runfolder::naming::utc_label(0),
        "1970-01-01 00:00:00.000 UTC"
    );
    // 2024-02-29 12:34:56.789 UTC, a leap day
    assert_eq!(
        flexhil_runfolder::naming::utc_label(1_709_210_096_789_000_000),
        "2024-02-29 12:34:56.789 UTC"
    );
    assert_eq!(
        flexhil_runfolder::naming::utc_label(951_782_400_000_000_000),
        "2000-02-29 00:00:00.000 UTC"
    );
}

#[test]
fn dated_folders_never_collide() {
    let d = tempfile::tempdir().unwrap();
    let a = flexhil_runfolder::naming::new_dated_dir(d.path()).unwrap();
    let b = flexhil_runfolder::naming::new_dated_dir(d.path()).unwrap();
    let c = flexhil_runfolder::naming::new_dated_dir(d.path()).unwrap();
    assert!(a != b && b != c && a != c);
    let name = a.file_name().unwrap().to_string_lossy().to_string();
    // YYYY-MM-DD_HH-MM-SS
    assert_eq!(name.len(), 19, "{name}");
    assert_eq!(&name[4..5], "-");
    assert_eq!(&name[10..11], "_");
    assert!(name[..4].parse::<u32>().unwrap() >= 2024);
    assert!(b.is_dir() && c.is_dir());
}
