//! `flexhil export RUN_DIR --csv OUT_DIR`: one CSV per channel, with the column names of
//! `flexhil sim --csv` wherever the quantity is the same, and `ticks.csv`: one row per tick
//! joined across the channels, column for column the file `flexhil sim --csv` writes (a
//! missing sample, e.g. a command that never came, leaves `NaN` in its columns).

use flexhil_control::Telemetry;
use flexhil_core::signals::Measurement;
use flexhil_runfolder::opened::open_warned;
use flexhil_runfolder::{io, Run, RunFolderError};
use flexhil_sim::{columns, CsvTrace, Row};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

struct Table {
    path: PathBuf,
    w: csv::Writer<std::fs::File>,
}

impl Table {
    fn new(dir: &Path, name: &str, header: &[String]) -> Result<Self, RunFolderError> {
        let path = dir.join(name);
        let f = std::fs::File::create(&path).map_err(io(&path))?;
        let mut w = csv::Writer::from_writer(f);
        w.write_record(header)
            .map_err(|source| RunFolderError::Csv {
                path: path.clone(),
                source,
            })?;
        Ok(Table { path, w })
    }

    fn row(&mut self, fields: &[String]) -> Result<(), RunFolderError> {
        self.w
            .write_record(fields)
            .map_err(|source| RunFolderError::Csv {
                path: self.path.clone(),
                source,
            })
    }

    fn finish(mut self) -> Result<PathBuf, RunFolderError> {
        self.w.flush().map_err(io(&self.path))?;
        Ok(self.path)
    }
}

macro_rules! fields {
    ($($x:expr),* $(,)?) => { Vec::from([$($x.to_string()),*]) };
}

/// Write the run's channels as CSV files into `out` (created); returns the files written:
/// one per channel the run has, and `ticks.csv` when it has a ground truth.
pub fn export_csv(run: &Run, out: &Path) -> Result<Vec<PathBuf>, RunFolderError> {
    // the CSV files say what the run's recording says: as private as its folder
    flexhil_rt::private_as(&run.dir);
    std::fs::create_dir_all(out).map_err(io(out))?;
    let t_of_seq: HashMap<u64, f64> = run.sensor.iter().map(|s| (s.seq, s.t_s)).collect();
    // a command's or a telemetry sample's time: the time of the sensor sample it answers
    let t_of = |seq: u64| t_of_seq.get(&seq).copied().unwrap_or(f64::NAN);
    let mut written = vec![
        sensor_csv(run, out)?,
        command_csv(run, out, &t_of)?,
        telemetry_csv(run, out, &t_of)?,
    ];
    if !run.truth.is_empty() {
        written.push(truth_csv(run, out)?);
    }
    if !run.events.is_empty() {
        written.push(events_csv(run, out)?);
    }
    if !run.truth.is_empty() {
        written.push(ticks(run, out)?);
    }
    Ok(written)
}

/// `sensor.csv`: every sensor sample as the drive published it.
fn sensor_csv(run: &Run, out: &Path) -> Result<PathBuf, RunFolderError> {
    let header = columns::strings(&[
        &["seq", "tick", "t_mono_ns", columns::T],
        &columns::JOINTS,
        &[columns::TIP_DEFLECTION],
        &columns::MEASURED_TIP_FORCE,
        &[columns::STATUS, "drive_state", "command"],
    ]);
    let mut t = Table::new(out, "sensor.csv", &header)?;
    for s in &run.sensor {
        t.row(&fields![
            s.seq,
            s.tick,
            s.t_mono_ns,
            s.t_s,
            s.theta_rad[0],
            s.theta_rad[1],
            s.dtheta_rad_per_s[0],
            s.dtheta_rad_per_s[1],
            s.tip_deflection_m,
            s.tip_force_axial_n,
            s.tip_force_transverse_n,
            s.status,
            s.drive_state,
            s.command
        ])?;
    }
    t.finish()
}

/// `command.csv`: every command, at the time of the sample it answers.
fn command_csv(
    run: &Run,
    out: &Path,
    t_of: &dyn Fn(u64) -> f64,
) -> Result<PathBuf, RunFolderError> {
    let header = columns::strings(&[
        &["seq", "answers_seq", columns::T, "t_recv_ns", "t_send_ns"],
        &columns::TORQUE_COMMANDED,
        &[columns::STATUS],
    ]);
    let mut t = Table::new(out, "command.csv", &header)?;
    for c in &run.command {
        t.row(&fields![
            c.seq,
            c.answers_seq,
            t_of(c.answers_seq),
            c.t_recv_ns,
            c.t_send_ns,
            c.tau_n_m[0],
            c.tau_n_m[1],
            c.status
        ])?;
    }
    t.finish()
}

/// `telemetry.csv`: the controller's internals at every step.
fn telemetry_csv(
    run: &Run,
    out: &Path,
    t_of: &dyn Fn(u64) -> f64,
) -> Result<PathBuf, RunFolderError> {
    let header = columns::strings(&[
        &["seq", "answers_seq", columns::T, "t_mono_ns", "compute_ns"],
        &columns::JOINT_ERRORS,
        &[
            "nu1d",
            "force_desired",
            "force_estimate",
            columns::FORCE_ERROR,
        ],
        &columns::NETWORKS,
        &["eps1", "eps2"],
        &[
            "alpha1_1", "alpha1_2", "alpha1_3", "alpha2_1", "alpha2_2", "alpha2_3",
        ],
    ]);
    let mut t = Table::new(out, "telemetry.csv", &header)?;
    for x in &run.telemetry {
        let a = x.learning_rate;
        t.row(&fields![
            x.seq,
            x.answers_seq,
            t_of(x.answers_seq),
            x.t_mono_ns,
            x.compute_ns,
            x.e_rad[0],
            x.e_rad[1],
            x.nu1d_rad,
            x.force_desired_n,
            x.force_estimate_n,
            x.force_desired_n - x.force_estimate_n,
            x.network_output_n_m[0],
            x.network_output_n_m[1],
            x.learning_error_n_m[0],
            x.learning_error_n_m[1],
            a[0],
            a[1],
            a[2],
            a[3],
            a[4],
            a[5]
        ])?;
    }
    t.finish()
}

/// `truth.csv`: the ground truth the driver published, its modal state included.
fn truth_csv(run: &Run, out: &Path) -> Result<PathBuf, RunFolderError> {
    let n = run.scenario.plant.modes;
    let mut header = columns::strings(&[&["seq", "t_mono_ns", columns::T], &columns::JOINTS]);
    header.extend(columns::modal(n));
    header.extend(columns::strings(&[
        &columns::TORQUE_LAST,
        &columns::TIP_XY,
        &[columns::TIP_DEFLECTION],
        &columns::CONTACT,
        &["dt", columns::STATUS],
    ]));
    let mut t = Table::new(out, "truth.csv", &header)?;
    for g in &run.truth {
        let mut f = fields![
            g.seq,
            g.t_mono_ns,
            g.t_s,
            g.theta_rad[0],
            g.theta_rad[1],
            g.dtheta_rad_per_s[0],
            g.dtheta_rad_per_s[1]
        ];
        f.extend(
            g.q_m[..n]
                .iter()
                .chain(&g.dq_m_per_s[..n])
                .map(|x| x.to_string()),
        );
        f.extend(fields![
            g.applied_torque_n_m[0],
            g.applied_torque_n_m[1],
            g.tip_xy_m[0],
            g.tip_xy_m[1],
            g.tip_deflection_m,
            g.contact_force_n,
            g.constraint_m,
            g.energy_j,
            g.dt_s,
            g.status
        ]);
        t.row(&f)?;
    }
    t.finish()
}

/// `events.csv`: every event with the names of its source and kind.
fn events_csv(run: &Run, out: &Path) -> Result<PathBuf, RunFolderError> {
    let header = columns::strings(&[&[
        columns::T,
        "t_mono_ns",
        "source",
        "source_name",
        "kind",
        "kind_name",
        "code",
        "value",
    ]]);
    let name = |rows: &[(u32, &str, &str)], c: u32| {
        rows.iter()
            .find(|r| r.0 == c)
            .map(|r| r.1.to_string())
            .unwrap_or_else(|| format!("unknown({c})"))
    };
    let mut t = Table::new(out, "events.csv", &header)?;
    for e in &run.events {
        t.row(&fields![
            run.time_s(e.t_mono_ns),
            e.t_mono_ns,
            e.source,
            name(&flexhil_wire::Source::NAMES, e.source),
            e.kind,
            name(&flexhil_wire::EventKind::NAMES, e.kind),
            e.code,
            e.value
        ])?;
    }
    t.finish()
}

/// `ticks.csv`: the rows `flexhil sim --csv` writes, joined from the channels by sample number.
fn ticks(run: &Run, out: &Path) -> Result<PathBuf, RunFolderError> {
    let path = out.join("ticks.csv");
    let f = std::fs::File::create(&path).map_err(io(&path))?;
    let csv_err = |source| RunFolderError::Csv {
        path: path.clone(),
        source,
    };
    let mut trace =
        CsvTrace::new(std::io::BufWriter::new(f), run.scenario.plant.modes).map_err(csv_err)?;
    let sensor: HashMap<u64, &flexhil_wire::SensorSample> =
        run.sensor.iter().map(|s| (s.seq, s)).collect();
    // the first command answering a sample is the one the drive could use
    let mut command = HashMap::new();
    for c in &run.command {
        command.entry(c.answers_seq).or_insert(c);
    }
    let mut telemetry = HashMap::new();
    for x in &run.telemetry {
        telemetry.entry(x.answers_seq).or_insert(x);
    }
    let nan2 = [f64::NAN; 2];
    for (i, g) in run.truth.iter().enumerate() {
        let mut truth = flexhil_scenario::model_wire::truth_of(g);
        let measurement = match sensor.get(&g.seq) {
            Some(s) => {
                truth.tip_force_axial_n = s.tip_force_axial_n;
                truth.tip_force_transverse_n = s.tip_force_transverse_n;
                Measurement::from(*s)
            }
            None => Measurement {
                tip_force_axial_n: f64::NAN,
                tip_force_transverse_n: f64::NAN,
                ..Measurement::default()
            },
        };
        let tel = telemetry.get(&g.seq).map(|x| Telemetry {
            t_s: g.t_s,
            e_rad: x.e_rad,
            nu1d_rad: x.nu1d_rad,
            force_desired_n: x.force_desired_n,
            force_estimate_n: x.force_estimate_n,
            force_error_n: x.force_desired_n - x.force_estimate_n,
            network_output_n_m: x.network_output_n_m,
            learning_error_n_m: x.learning_error_n_m,
            ..Telemetry::default()
        });
        let row = Row {
            truth,
            measurement,
            tau_n_m: command.get(&g.seq).map(|c| c.tau_n_m).unwrap_or(nan2),
            // the torque of the coming interval is the next tick's "last" torque
            applied_tau_n_m: run
                .truth
                .get(i + 1)
                .map(|n| n.applied_torque_n_m)
                .unwrap_or(nan2),
            telemetry: tel.unwrap_or(Telemetry {
                e_rad: nan2,
                force_error_n: f64::NAN,
                network_output_n_m: nan2,
                ..Telemetry::default()
            }),
        };
        trace.write(&row).map_err(csv_err)?;
    }
    trace.flush().map_err(io(&path))?;
    Ok(path)
}

/// Why `flexhil export` wrote nothing, or not everything.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The folder is no readable run (exit code 2).
    #[error(transparent)]
    Open(RunFolderError),
    /// A CSV file could not be written (exit code 1).
    #[error(transparent)]
    Write(RunFolderError),
}

impl ExportError {
    /// 2 for a folder that is no run, 1 for a failed write.
    pub fn exit_code(&self) -> u8 {
        match self {
            ExportError::Open(_) => 2,
            ExportError::Write(_) => 1,
        }
    }
}

/// The CSV files `flexhil export` wrote, one per line.
#[derive(Debug, Clone)]
pub struct Exported(pub Vec<PathBuf>);

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for Exported {}

impl std::fmt::Display for Exported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let lines: Vec<String> = self.0.iter().map(|p| p.display().to_string()).collect();
        write!(f, "{}", lines.join("\n"))
    }
}

/// `flexhil export RUN_DIR --csv OUT`: every channel of the run as CSV into `out`.
pub fn export(dir: &Path, out: &Path) -> Result<Exported, ExportError> {
    let run = open_warned(dir).map_err(ExportError::Open)?;
    export_csv(&run, out)
        .map(Exported)
        .map_err(ExportError::Write)
}
