//! The files of a run folder, by name: the one table the processes that write them (the
//! recorder, the controller, a driver's host, the offline commands) and the commands that read
//! them (the launcher, `flexhil report`, `sweep`, `replay`, `bench jitter`) use. What each holds:
//! `flexhil_runfolder`'s table.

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
