//! Cells drawn at random from the encoder map's axes' ranges (`config/sweeps/encoders.toml`),
//! so that the map's worst is checked against the world's: encoders of 12 to 20 bits, the
//! velocity from a noisy sensor or differenced over 1 to 16 ticks, angle noise, 0 to 3 ticks of
//! delay, a noisy and quantised force sensor. Each cell runs in both shipped scenarios with
//! both laws; the draw is fixed by its seed (`flexhil bench random-cells`, and a few cells in
//! the test `tests/e2e/robustness.rs`).

use crate::robustness::{run, Map, MapError, Select};
use std::fmt::Write as _;
use std::path::Path;

/// SplitMix64: a small, fixed generator (the draw must not move with a dependency's version).
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `lo..=hi`.
    fn int(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo + 1)
    }
}

/// One drawn cell: its name and its overrides (dotted keys, TOML values).
fn cell(d: &mut Draw) -> (String, String) {
    let bits = d.int(12, 20);
    let quantum = std::f64::consts::TAU / (1u64 << bits) as f64;
    let angle_noise = d.uniform(0.0, 2e-5);
    let delay = d.int(0, 3);
    let (force_std, force_q) = (d.uniform(0.0, 0.1), d.uniform(0.0, 0.01));
    let (velocity_name, velocity) = if d.int(0, 3) == 0 {
        let std = d.uniform(0.0, 1e-3);
        (
            format!("sensor {std:.1e} rad/s"),
            format!(
                "\"sensors.velocity_source\" = \"sensor\", \"sensors.velocity_rad_per_s.noise_std\" = {std:e}"
            ),
        )
    } else {
        let n = d.int(1, 16);
        (
            format!("diff {n}"),
            format!(
                "\"sensors.velocity_source\" = \"angle-difference\", \"sensors.velocity_window_ticks\" = {n}"
            ),
        )
    };
    let name = format!(
        "{bits} bit + {angle_noise:.1e} rad, {velocity_name}, delay {delay}, force {force_std:.3} N / {force_q:.4} N"
    );
    let set = format!(
        "{{ \"sensors.angle_rad.quantum\" = {quantum:e}, \"sensors.angle_rad.noise_std\" = {angle_noise:e}, {velocity}, \"timing.command_delay_ticks\" = {delay}, \"sensors.force_n.noise_std\" = {force_std:e}, \"sensors.force_n.quantum\" = {force_q:e} }}"
    );
    (name, set)
}

/// The sweep spec of `count` cells drawn with `seed`, `duration_s` per run, on the scenarios
/// of `config_dir` (`default.toml`, `physical.toml`).
pub fn spec(config_dir: &Path, seed: u64, count: usize, duration_s: f64) -> String {
    let mut d = Draw(seed);
    let cells: Vec<(String, String)> = (0..count).map(|_| cell(&mut d)).collect();
    let file = |f: &str| format!("{:?}", config_dir.join(f).display().to_string());
    let mut s = format!(
        "duration_s = {duration_s:?}\n\n[[axis]]\nkey = \"file\"\ntitle = \"scenario\"\nvalues = [{}, {}]\nnames = [\"default\", \"physical\"]\n\n[[axis]]\nkey = \"set\"\ntitle = \"drawn cell (seed {seed})\"\nnames = [\n",
        file("default.toml"),
        file("physical.toml")
    );
    for (name, _) in &cells {
        let _ = writeln!(s, "  {name:?},");
    }
    s.push_str("]\nvalues = [\n");
    for (_, set) in &cells {
        let _ = writeln!(s, "  {set},");
    }
    s.push_str("]\n\n[[axis]]\nkey = \"controller.kind\"\nvalues = [\"rnn\", \"pid\"]\n");
    s
}

/// Run `count` cells drawn with `seed` (30 s each) on `jobs` threads.
pub fn run_drawn(
    config_dir: &Path,
    seed: u64,
    count: usize,
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Map, MapError> {
    let work = tempfile::Builder::new()
        .prefix("flexhil-random-cells-")
        .tempdir()
        .map_err(|e| MapError::Shape(format!("making a folder for the drawn cells: {e}")))?;
    let config_dir = std::path::absolute(config_dir).unwrap_or_else(|_| config_dir.into());
    let path = work.path().join("drawn.toml");
    std::fs::write(&path, spec(&config_dir, seed, count, DURATION_S)).map_err(|e| {
        MapError::Write {
            path: path.clone(),
            message: e.to_string(),
        }
    })?;
    let all: Box<Select> = Box::new(|_: &[String]| true);
    run(&path, work.path(), jobs, &*all, progress)
}

/// The length of each drawn cell's runs, s.
pub const DURATION_S: f64 = 30.0;

/// `flexhil bench random-cells`: the drawn cells' table, the worst ratio, and the cells that
/// fail.
#[derive(Debug, Clone)]
pub struct Drawn {
    /// The cells.
    pub map: Map,
    /// The seed.
    pub seed: u64,
}

impl Drawn {
    /// The largest worst ratio over the cells where `pid` is bounded, and its cell.
    pub fn worst(&self) -> Option<(f64, &crate::robustness::Cell)> {
        self.map
            .cells
            .iter()
            .filter(|c| c.pid.bounded() && c.rnn.bounded())
            .map(|c| (c.worst_ratio(), c))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    }
}

impl flexhil_rt::Outcome for Drawn {
    /// 3 when a cell fails, else 0.
    fn exit_code(&self) -> u8 {
        if self.map.failing().is_empty() {
            0
        } else {
            3
        }
    }
}

impl std::fmt::Display for Drawn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.map.table())?;
        let (n, failing) = (self.map.cells.len(), self.map.failing().len());
        let both = self
            .map
            .cells
            .iter()
            .filter(|c| !c.pid.bounded() && !c.rnn.bounded())
            .count();
        write!(
            f,
            "{n} cells drawn with seed {}, {failing} failing, {both} where both laws diverge",
            self.seed
        )?;
        if let Some((r, c)) = self.worst() {
            write!(f, "; worst rnn/pid {r:.2} ({})", c.conditions.join(", "))?;
        }
        Ok(())
    }
}
