//! Before the first process starts: the scenario and the options checked, the run folder
//! made, the domain claimed, the scenario written; what they fix is the [`Run`].

use crate::{LaunchError, RunOptions};
use flexhil_rt::run_files as files;
use flexhil_scenario::config::Scenario;
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc::Service as Ipc;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// One run's settings, fixed before its first process starts: what starting, supervising and
/// stopping its processes need.
pub(crate) struct Run<'a> {
    /// The options of the command line.
    pub o: &'a RunOptions,
    /// The driver's command (empty: the emulator).
    pub driver: Vec<String>,
    /// The iceoryx2 domain.
    pub domain: String,
    /// The run folder's `config.toml`, which every process reads.
    pub cfg: PathBuf,
    /// The run folder.
    pub out: PathBuf,
    /// The run's length, s.
    pub duration_s: f64,
    /// What the supervisor does about faults.
    pub policy: Policy,
}

impl Run<'_> {
    /// The children's dead-man's limit, s: a child never outlives a lost launcher by long. It
    /// counts the wait for a live viewer (`--live-wait`), which comes before the loop starts:
    /// without it the recorder, started first, would end by itself before the run did.
    pub fn limit_s(&self) -> f64 {
        let wait_s = match self.o.live {
            Some(_) => self.o.live_wait_s.unwrap_or(0.0),
            None => 0.0,
        };
        self.duration_s + 30.0 + wait_s
    }

    /// A child's log in the run folder: the table's (`run_files::log_of`; a name it lacks,
    /// which no child of the launcher has, gets `<name>.log`).
    pub fn log(&self, name: &str) -> PathBuf {
        match files::log_of(name) {
            Some(f) => self.out.join(f),
            None => self.out.join(format!("{name}.log")),
        }
    }
}

/// What the supervisor does about faults.
pub(crate) struct Policy {
    /// The shadow plant runs.
    pub shadow: bool,
    /// The control period, s.
    pub period_s: f64,
    /// The controller's watchdog period.
    pub watchdog: Duration,
    /// `[hil.restart]`.
    pub restart: flexhil_scenario::config::RestartSection,
    /// The real-time options each child was started with (`None`: a driver of its own
    /// making, which reads them or not).
    pub rt: Vec<(&'static str, Option<flexhil_rt::RtOptions>)>,
    /// The reports the run's processes write at the end (a missing one is said).
    pub expected_reports: Vec<&'static str>,
}

impl Policy {
    /// The policy of a scenario (with `--shadow` applied), for the run's driver.
    fn of(o: &RunOptions, scenario: &Scenario, driver: &[String]) -> Self {
        let rt = |r: &flexhil_rt::RtOptions| {
            if o.no_rt {
                flexhil_rt::RtOptions::default()
            } else {
                r.clone()
            }
        };
        Policy {
            shadow: scenario.shadow.enabled,
            period_s: scenario.timing.control_period_s,
            watchdog: Duration::from_millis(scenario.hil.watchdog_ms),
            restart: scenario.hil.restart.clone(),
            rt: vec![
                (
                    "driver",
                    driver.is_empty().then(|| rt(&scenario.hil.plant_rt)),
                ),
                ("controller", Some(rt(&scenario.hil.controller_rt))),
                ("recorder", Some(rt(&scenario.hil.recorder_rt))),
                // the model and the live view run on the default scheduler, asking for nothing
                ("shadow", Some(flexhil_rt::RtOptions::default())),
                ("monitor", Some(flexhil_rt::RtOptions::default())),
            ],
            expected_reports: [
                (files::TIMING_CONTROLLER, true),
                (files::TIMING_DRIVER, driver.is_empty()),
                (
                    files::WEIGHTS,
                    scenario.controller.kind == flexhil_scenario::config::ControllerKind::Rnn,
                ),
                (files::RECORDER, o.record),
            ]
            .into_iter()
            .filter_map(|(f, expected)| expected.then_some(f))
            .collect(),
        }
    }
}

/// Check the options and the scenario, make the run folder, claim the domain and write the
/// scenario into the folder: the run, and the launcher's node that holds the domain. A
/// refused run leaves nothing behind.
pub(crate) fn prepare(o: &RunOptions) -> Result<(Run<'_>, Node<Ipc>), LaunchError> {
    let mut scenario = Scenario::load_or_default(o.config.as_deref())?;
    let duration_s = o.duration_s.unwrap_or(scenario.run.duration_s);
    let domain = o.domain.clone().unwrap_or_else(fresh_domain);
    flexhil_wire::domain_prefix(&domain)?;
    if let Some(out) = &o.out {
        if out.join(files::CONFIG).exists() {
            return Err(LaunchError::RunFolderUsed(out.clone()));
        }
    }
    let driver = driver_of(o, &scenario)?;
    let (out, created) = make_run_folder(o)?;
    let node = claim_domain(&domain).inspect_err(|_| {
        // a refused run leaves nothing: the folder it made, what its own node left
        if let Some(top) = &created {
            let _ = std::fs::remove_dir_all(top);
        }
        let _ = flexhil_wire::domain::clean(&domain);
    })?;
    // --shadow is the scenario's key: every process of the run (and the run folder) sees it
    scenario.shadow.enabled |= o.shadow;
    let cfg = out.join(files::CONFIG);
    std::fs::write(&cfg, scenario.to_toml()).map_err(|source| LaunchError::Io {
        path: cfg.clone(),
        source,
    })?;
    let policy = Policy::of(o, &scenario, &driver);
    let run = Run {
        o,
        driver,
        domain,
        cfg,
        out,
        duration_s,
        policy,
    };
    Ok((run, node))
}

/// A domain of its own for a run not given one: from the pid and the clock.
fn fresh_domain() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("run{}x{:x}", std::process::id(), nanos & 0xffffff)
}

/// The driver's command (`--driver`, else the scenario's `hil.driver`; empty: the emulator),
/// its program checked.
fn driver_of(o: &RunOptions, scenario: &Scenario) -> Result<Vec<String>, LaunchError> {
    let driver = o
        .driver
        .clone()
        .unwrap_or_else(|| scenario.hil.driver.clone());
    if let Some(program) = driver.first() {
        let key = if o.driver.is_some() {
            "--driver"
        } else {
            "hil.driver"
        };
        check_program(key, program)?;
    }
    Ok(driver)
}

/// The run folder, owner-only: `--out`, or by default a new folder named by the date and
/// time (runs never collide). Made first: a bad `--out` creates nothing, not even the
/// domain's files. The folder, and the top folder this made (to remove on a refusal).
fn make_run_folder(o: &RunOptions) -> Result<(PathBuf, Option<PathBuf>), LaunchError> {
    let made = match &o.out {
        Some(out) => flexhil_rt::make_private_dir(out).map(|c| (out.clone(), c)),
        None => flexhil_runfolder::naming::new_dated_dir(Path::new("runs"))
            .map(|d| (d.clone(), Some(d))),
    };
    made.map_err(|source| LaunchError::OutDir {
        path: o.out.clone().unwrap_or_else(|| PathBuf::from("runs")),
        source,
    })
}

/// Refuse a domain with live processes (before anything of the run is created); remove what
/// dead ones left; then hold the domain with the launcher's own node and look again, so that
/// of two launchers starting together on one domain neither proceeds unseen.
fn claim_domain(domain: &str) -> Result<Node<Ipc>, LaunchError> {
    let in_use = |nodes: Vec<flexhil_wire::domain::LiveNode>| LaunchError::DomainInUse {
        domain: domain.to_string(),
        nodes,
    };
    // another user's shared memory or iceoryx2 folder: refused before anything is touched
    flexhil_wire::domain::check_owner(domain)?;
    let live = flexhil_wire::domain::live_nodes(domain)?;
    if !live.is_empty() {
        return Err(in_use(live));
    }
    flexhil_wire::domain::clean(domain)?;
    let node = flexhil_wire::ports::node(domain, "launcher")?;
    let live = flexhil_wire::domain::live_nodes(domain)?;
    if !live.is_empty() {
        return Err(in_use(live));
    }
    Ok(node)
}

/// Refuse a driver program that cannot be started: not found (on `PATH`, for a bare name),
/// or not an executable file.
pub(crate) fn check_program(key: &'static str, program: &str) -> Result<(), LaunchError> {
    use std::os::unix::fs::PermissionsExt;
    let candidates: Vec<PathBuf> = if program.contains('/') {
        vec![PathBuf::from(program)]
    } else {
        std::env::var_os("PATH")
            .map(|p| std::env::split_paths(&p).map(|d| d.join(program)).collect())
            .unwrap_or_default()
    };
    let err = |why| LaunchError::DriverProgram {
        key,
        program: program.to_string(),
        why,
    };
    let found = candidates
        .iter()
        .find(|p| p.is_file())
        .ok_or(err("not found"))?;
    let mode = std::fs::metadata(found)
        .map(|m| m.permissions().mode())
        .unwrap_or(0);
    if mode & 0o111 == 0 {
        return Err(err("not executable"));
    }
    Ok(())
}
