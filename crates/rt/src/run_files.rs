//! The files of a run folder, by name: the one table the processes that write them (the
//! recorder, the controller, a driver's host, the launcher, the offline commands) and the
//! commands that read them (the launcher, `flexhil report`, `sweep`, `replay`, `bench jitter`)
//! use. [`ALL`] says what each holds and which runs write it; the run folder's crate
//! (`flexhil_runfolder`) shows it as a table, which a test holds to [`ALL`].
//!
//! Files a command writes elsewhere are not here: a sweep's own folder (`sweep.toml`,
//! `summary.csv`, `summary.md`: `flexhil sweep`), a benchmark's (`jitter.md`, `jitter.json`,
//! `cyclictest.log`: `flexhil bench jitter`), the robustness map's and the reproduction's,
//! `flexhil export`'s CSV folder, and the machine's receipt (`crate::receipt`).

/// The shadow's report (HIL with `[shadow]`: its residuals and the model-valid verdict).
pub const SHADOW: &str = "shadow.json";
/// The controller's last checkpoint of the weights (HIL, written every few seconds, so a
/// restarted controller goes on learning where it stopped).
pub const CHECKPOINT: &str = "weights.checkpoint.json";
/// The scenario as run.
pub const CONFIG: &str = "config.toml";
/// The recording.
pub const RECORDING: &str = "run.mcap";
/// What `flexhil recover` (or the launcher, after a dead recorder) saved of a cut recording.
pub const RECOVERED: &str = "run.recovered.mcap";
/// The paper's figures of merit.
pub const FIGURES: &str = "figures.json";
/// The RNN weights the run started from.
pub const WEIGHTS_INITIAL: &str = "weights.initial.json";
/// The RNN weights at the end.
pub const WEIGHTS: &str = "weights.json";
/// The driver's timing (HIL).
pub const TIMING_DRIVER: &str = "timing-driver.json";
/// The controller's timing (HIL).
pub const TIMING_CONTROLLER: &str = "timing-controller.json";
/// The offline run's summary.
pub const SIM_SUMMARY: &str = "sim.json";
/// The recorder's report (HIL: what it recorded, what it lost).
pub const RECORDER: &str = "recorder.json";
/// The real-time settings each process of the run asked for and got (HIL, the launcher).
pub const REALTIME: &str = "realtime.json";
/// The live view's report (HIL with `--live`: where it listened, what it served).
pub const MONITOR: &str = "monitor.json";
/// The port the live view bound, written by the monitor as soon as it listens (before it waits
/// for a viewer), so that the launcher can print the address a viewer must open in time.
pub const LIVE_PORT: &str = "live.port";
/// The driver's stderr (HIL, the launcher).
pub const DRIVER_LOG: &str = "driver.log";
/// The controller's stderr.
pub const CONTROLLER_LOG: &str = "controller.log";
/// The recorder's stderr.
pub const RECORDER_LOG: &str = "recorder.log";
/// The shadow plant's stderr.
pub const SHADOW_LOG: &str = "shadow.log";
/// The live view's stderr.
pub const MONITOR_LOG: &str = "monitor.log";
/// A sentinel's gaps (`[Gap]` as JSON), written by `flexhil bench jitter` beside each run it
/// measures.
pub const SENTINEL: &str = "sentinel.json";
/// `flexhil run`'s stdout and stderr, as `flexhil bench jitter` saw them.
pub const RUN_LOG: &str = "run.log";
/// A sweep point's result (its overrides and figures), in the point's run folder.
pub const POINT: &str = "point.json";
/// `flexhil report`'s report.
pub const REPORT: &str = "report.md";
/// `flexhil identify`'s scenario with the estimates (its default place).
pub const IDENTIFIED: &str = "identified.toml";
/// The report's control panels: `panels.png`, `panels.svg`.
pub const PANELS: &str = "panels";
/// The report's networks of the paper's law: outputs, learning errors, learning rates (a run of
/// the `rnn` law with telemetry).
pub const NETWORKS: &str = "networks";
/// The report's frequency view: the spectra of the force error and the tip deflection.
pub const SPECTRUM: &str = "spectrum";
/// The report's timing histograms (HIL).
pub const TIMING_HISTOGRAMS: &str = "timing-histograms";
/// The report's timing along the run (HIL).
pub const TIMING_ALONG_RUN: &str = "timing-along-run";
/// The report's worst ticks, stage by stage (HIL, when a tick missed or woke late).
pub const TIMING_WORST_TICKS: &str = "timing-worst-ticks";
/// The report's measured-against-the-model panels (a run with the shadow, or replayed
/// through it).
pub const SHADOW_PICTURE: &str = "shadow";

/// The log of a process the launcher starts, by its name (`None`: no such process).
pub fn log_of(process: &str) -> Option<&'static str> {
    match process {
        "driver" => Some(DRIVER_LOG),
        "controller" => Some(CONTROLLER_LOG),
        "recorder" => Some(RECORDER_LOG),
        "shadow" => Some(SHADOW_LOG),
        "monitor" => Some(MONITOR_LOG),
        _ => None,
    }
}

/// One file of a run folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunFile {
    /// Its name (a picture: the stem of its `.png` and `.svg`).
    pub name: &'static str,
    /// A picture, written as `<name>.png` and `<name>.svg`.
    pub picture: bool,
    /// When a HIL run's folder holds it (`–`: never).
    pub hil: &'static str,
    /// When an offline run's folder (`flexhil sim --out`) holds it.
    pub offline: &'static str,
    /// What it holds.
    pub what: &'static str,
}

impl RunFile {
    /// The file names: one, or a picture's two.
    pub fn names(&self) -> Vec<String> {
        match self.picture {
            true => vec![format!("{}.png", self.name), format!("{}.svg", self.name)],
            false => vec![self.name.to_string()],
        }
    }
}

const fn file(
    name: &'static str,
    hil: &'static str,
    offline: &'static str,
    what: &'static str,
) -> RunFile {
    RunFile {
        name,
        picture: false,
        hil,
        offline,
        what,
    }
}

const fn picture(
    name: &'static str,
    hil: &'static str,
    offline: &'static str,
    what: &'static str,
) -> RunFile {
    RunFile {
        picture: true,
        ..file(name, hil, offline, what)
    }
}

const NO: &str = "–";
const RNN: &str = "RNN law";
const BY_REPORT: &str = "`flexhil report`";

/// Every file a run folder can hold, in the order the run folder's table shows them.
pub const ALL: [RunFile; 32] = [
    file(CONFIG, "yes", "yes", "the scenario as run"),
    file(RECORDING, "yes", "yes", "every sample: the channels of the contract's table (sensor, command, telemetry, truth; HIL: events, and the shadow's with `[shadow]`)"),
    file(RECOVERED, "after a dead recorder, `flexhil recover`", "`flexhil recover`", "what was readable of a cut recording, as a complete one"),
    file(FIGURES, "yes", "yes", "the paper's figures of merit and the verdict, from the ground truth, or from the sensor samples when the driver published none (a real drive: `\"measured\": true`)"),
    file(WEIGHTS_INITIAL, RNN, RNN, "the weights at the start"),
    file(WEIGHTS, RNN, RNN, "the weights at the end"),
    file(CHECKPOINT, RNN, NO, "the controller's last checkpoint of the weights, every few seconds (a restarted controller goes on from it)"),
    file(TIMING_DRIVER, "yes", NO, "the driver's per-tick timing histograms"),
    file(TIMING_CONTROLLER, "yes", NO, "the controller's per-tick timing histograms"),
    file(RECORDER, "yes", NO, "the recorder's report: what it recorded, what it lost, the drive's state and timing"),
    file(REALTIME, "yes", NO, "the real-time settings each process asked for and got"),
    file(SIM_SUMMARY, NO, "yes", "the offline run's summary"),
    file(SHADOW, "with `[shadow]`", NO, "the shadow plant's residuals and the model-valid verdict"),
    file(MONITOR, "with `--live`", NO, "the live view's report: where it listened, what it served, the most viewers at once, whom it refused, the samples it lost, its peak memory, who could connect"),
    file(LIVE_PORT, "with `--live`", NO, "the port the live view bound, written as soon as it listens"),
    file(DRIVER_LOG, "yes", NO, "the driver's stderr (a line starting `warning:` is listed in the summary)"),
    file(CONTROLLER_LOG, "yes", NO, "the controller's stderr"),
    file(RECORDER_LOG, "yes", NO, "the recorder's stderr"),
    file(SHADOW_LOG, "with `[shadow]`", NO, "the shadow plant's stderr"),
    file(MONITOR_LOG, "with `--live`", NO, "the live view's stderr"),
    file(SENTINEL, "`flexhil bench jitter`", NO, "the gaps of the sentinel the benchmark ran beside the run"),
    file(RUN_LOG, "`flexhil bench jitter`", NO, "`flexhil run`'s stdout and stderr, as the benchmark saw them"),
    file(POINT, "a sweep's point", "a sweep's point", "the point's overrides and figures (`flexhil sweep`)"),
    file(REPORT, BY_REPORT, BY_REPORT, "the report: verdict, figures, timing, pictures"),
    picture(PANELS, BY_REPORT, BY_REPORT, "the control panels"),
    picture(NETWORKS, "`flexhil report`, the `rnn` law", "`flexhil report`, the `rnn` law", "the networks' outputs, learning errors and learning rates"),
    picture(SPECTRUM, BY_REPORT, BY_REPORT, "the spectra of the force error and the tip deflection, the link's modes marked"),
    picture(TIMING_HISTOGRAMS, BY_REPORT, NO, "the timing histograms"),
    picture(TIMING_ALONG_RUN, BY_REPORT, NO, "the timing along the run"),
    picture(TIMING_WORST_TICKS, "`flexhil report`, when a tick missed or woke late", NO, "the worst ticks, stage by stage"),
    picture(SHADOW_PICTURE, BY_REPORT, NO, "measured against the shadow's model, and the residual (recorded, or replayed through the model)"),
    file(IDENTIFIED, "`flexhil identify`", "`flexhil identify`", "the scenario with the plant's estimates"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_file_name_is_one_row_and_each_log_is_a_row() {
        let names: Vec<String> = ALL.iter().flat_map(RunFile::names).collect();
        for (i, n) in names.iter().enumerate() {
            assert!(!names[i + 1..].contains(n), "{n} twice");
        }
        for p in ["driver", "controller", "recorder", "shadow", "monitor"] {
            let log = log_of(p).unwrap();
            assert!(names.iter().any(|n| n == log), "{log}");
        }
        assert_eq!(log_of("plant"), None);
    }
}
