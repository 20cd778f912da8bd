//! The offline speed benchmark (`flexhil bench`): the scenario's real-time factor beside the
//! same scenario with a trivial controller (`pd-hold`), alternating in one invocation, so that
//! the controller's share of a tick is a ratio measured in one window of a noisy machine.

use crate::{SimError, Simulation};
use flexhil_scenario::config::{ControllerKind, Scenario};

/// The speed the offline simulator aims at on the default scenario.
pub mod targets {
    /// Real-time factor of the scenario over the trivial controller's, at least.
    pub const RATIO_TO_TRIVIAL: f64 = 0.85;
    /// Real-time factor, at least.
    pub const REAL_TIME_FACTOR: f64 = 2500.0;
}

/// Real-time factors of one measurement, sorted ascending.
#[derive(Debug, Clone, PartialEq)]
pub struct Factors(pub Vec<f64>);

impl Factors {
    /// Best (largest).
    pub fn best(&self) -> f64 {
        self.0.last().copied().unwrap_or(f64::NAN)
    }
    /// Median (the upper one of an even count).
    pub fn median(&self) -> f64 {
        self.0.get(self.0.len() / 2).copied().unwrap_or(f64::NAN)
    }
    /// Worst (smallest).
    pub fn worst(&self) -> f64 {
        self.0.first().copied().unwrap_or(f64::NAN)
    }
}

/// What `flexhil bench` measured.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedReport {
    /// The scenario's controller.
    pub controller: ControllerKind,
    /// Simulated seconds per repetition.
    pub duration_s: f64,
    /// The scenario as configured.
    pub scenario: Factors,
    /// The same scenario with `controller.kind = "pd-hold"`; `None` if the scenario's own
    /// controller is trivial already.
    pub trivial: Option<Factors>,
    /// Per round, the scenario's factor over the trivial controller's (same round).
    pub ratios: Vec<f64>,
}

/// The repetitions `flexhil bench --repeat` allows.
pub const REPEAT: std::ops::RangeInclusive<usize> = 1..=1000;

/// Why a speed measurement could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SpeedError {
    /// `--duration` is not a run length (exit code 2).
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
    /// `--repeat` out of [`REPEAT`] (exit code 2).
    #[error("--repeat {0}: allowed: {start} to {end}", start = REPEAT.start(), end = REPEAT.end())]
    Repeat(usize),
    /// The scenario was refused (exit code 2).
    #[error(transparent)]
    Config(#[from] flexhil_scenario::config::ConfigError),
    /// A simulation could not be built (exit code 1).
    #[error(transparent)]
    Sim(#[from] SimError),
}

impl SpeedError {
    /// 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            SpeedError::Duration(_) | SpeedError::Repeat(_) | SpeedError::Config(_) => 2,
            SpeedError::Sim(_) => 1,
        }
    }
}

/// How many runs [`measure`] makes: `repeat` of the scenario, and as many of its trivial
/// variant unless the scenario's controller is trivial already (for a progress bar).
pub fn runs(s: &Scenario, repeat: usize) -> usize {
    if s.controller.kind == ControllerKind::PdHold {
        repeat
    } else {
        2 * repeat
    }
}

/// `flexhil bench`: the scenario file `config` (default: `config/default.toml`) measured as
/// [`measure`] does; `progress(done, total)` after each run.
pub fn bench(
    config: Option<&std::path::Path>,
    duration_s: f64,
    repeat: usize,
    mut progress: impl FnMut(usize, usize),
) -> Result<SpeedReport, SpeedError> {
    let s = Scenario::load_or_default(config)?;
    let total = runs(&s, repeat);
    let mut done = 0;
    measure(&s, duration_s, repeat, || {
        done += 1;
        progress(done, total)
    })
}

/// Run the scenario (and the trivial-controller variant) `repeat` times each, alternating;
/// `progress` is called after each run.
pub fn measure(
    s: &Scenario,
    duration_s: f64,
    repeat: usize,
    mut progress: impl FnMut(),
) -> Result<SpeedReport, SpeedError> {
    flexhil_rt::check_run_s("--duration", duration_s)?;
    if !REPEAT.contains(&repeat) {
        return Err(SpeedError::Repeat(repeat));
    }
    let trivial = (s.controller.kind != ControllerKind::PdHold).then(|| {
        let mut t = s.clone();
        t.controller.kind = ControllerKind::PdHold;
        t
    });
    let once = |s: &Scenario| -> Result<f64, SimError> {
        let mut sim = Simulation::new(s)?;
        Ok(sim.run(duration_s, |_| {}).real_time_factor())
    };
    let (mut own, mut triv, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeat {
        let a = once(s)?;
        progress();
        own.push(a);
        if let Some(t) = &trivial {
            let b = once(t)?;
            progress();
            triv.push(b);
            ratios.push(a / b);
        }
    }
    own.sort_by(f64::total_cmp);
    triv.sort_by(f64::total_cmp);
    Ok(SpeedReport {
        controller: s.controller.kind,
        duration_s,
        scenario: Factors(own),
        trivial: trivial.map(|_| Factors(triv)),
        ratios,
    })
}

impl SpeedReport {
    /// Median of the per-round ratios.
    pub fn median_ratio(&self) -> Option<f64> {
        let mut r = self.ratios.clone();
        r.sort_by(f64::total_cmp);
        r.get(r.len() / 2).copied()
    }
}

/// Its `Display` on stdout, exit code 0.
impl flexhil_rt::Outcome for SpeedReport {}

impl std::fmt::Display for SpeedReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let line = |f: &mut std::fmt::Formatter<'_>, what: &str, x: &Factors| {
            writeln!(
                f,
                "{what}: real-time factor best {:.0}, median {:.0}, worst {:.0}",
                x.best(),
                x.median(),
                x.worst()
            )
        };
        writeln!(
            f,
            "offline simulator, {} s simulated x {} runs each, single thread, alternating:",
            self.duration_s,
            self.scenario.0.len()
        )?;
        line(
            f,
            &format!("  scenario ({})", self.controller.name()),
            &self.scenario,
        )?;
        if let Some(t) = &self.trivial {
            line(f, "  same with pd-hold", t)?;
            let r: Vec<String> = self.ratios.iter().map(|r| format!("{r:.2}")).collect();
            let m = self.median_ratio().unwrap_or(f64::NAN);
            writeln!(
                f,
                "  ratio per round {}; median {m:.2} (the aim: ≥ {}; {})",
                r.join(", "),
                targets::RATIO_TO_TRIVIAL,
                if m >= targets::RATIO_TO_TRIVIAL {
                    "met"
                } else {
                    "not met on this machine"
                }
            )?;
        }
        let m = self.scenario.median();
        write!(
            f,
            "  median {m:.0}x real time (the aim: ≥ {}x; {})",
            targets::REAL_TIME_FACTOR,
            if m >= targets::REAL_TIME_FACTOR {
                "met"
            } else {
                "not met on this machine"
            }
        )
    }
}
