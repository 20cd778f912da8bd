//! What a map's cells are, in words, for the head of its `robustness.md`: one text per shipped
//! spec (`config/sweeps/robustness.toml`, `config/sweeps/encoders.toml`), and how a cell is
//! judged.

use std::path::Path;

/// How a cell is judged (every map).
pub const JUDGED: &str = "A law is *bounded* when its run stays within the plant model's range \
and the scenario's `[limits]` (`limits.force_error_n`, `limits.joint_error_rad`); its figures \
are the largest force error and joint errors after 1 s (the physical scenario: after its 4 s \
force ramp). *worst rnn/pid* is the largest ratio of `rnn`'s three figures to `pid`'s; a cell \
*holds* when `rnn` is bounded and each of its figures is at most 2 × `pid`'s plus 0.02 N (the \
force) or 1e-5 rad (the joint errors). Where `pid` diverges too, the cell says *both diverge*: \
the law's shared structure failed there, not its learning (`docs/control.md`, \"Where both laws \
diverge\"). A diverged run's figures are not figures of merit and are not shown.";

/// The robustness map's cells.
const ROBUSTNESS: &str = "The sweep `config/sweeps/robustness.toml`, 60 s per run, every core; \
`--corners` runs the map's corner cells only, as the test `tests/e2e/robustness.rs` does. Each \
cell runs one set of conditions with both laws: the scenario (`config/default.toml`, the paper's \
force model, or `config/physical.toml`); the sensors (ideal; velocity noise 1e-4 rad/s; a real \
drive: encoders quantised at 2^-17 rev with a 1e-4 rad bias, velocity noise 1e-3 rad/s with a \
1e-4 rad/s bias, force noise 0.1 N with a 0.05 N bias); the surface (rigid, or a compliant wall \
of stiffness / damping in N/m / N·s/m, integrated with a 0.1 ms substep); one tick of extra \
loop delay or none.";

/// The encoder map's cells.
const ENCODERS: &str = "The sweep `config/sweeps/encoders.toml`, 30 s per run on a rigid \
surface, every core; `--corners` runs the map's corner cells only, as the test \
`tests/e2e/robustness.rs` does. Each cell runs one set of conditions with both laws: the \
scenario (`config/default.toml`, the paper's force model, or `config/physical.toml`); the joint \
encoders (12, 14, 17 or 20 bits per revolution: quantum 2π/2^bits rad); the joint velocities \
(a velocity sensor, ideal, or differenced from the quantised angles over 1, 2, 4 or 16 ticks: \
then the law's rates come from its tracking observer, `rate_estimator = \"auto\"`, \
`docs/control.md`, \"Rates for quantised angles\"); 0 to 3 ticks of extra command delay; the \
force sensor (ideal, or 0.1 N of noise quantised at 0.01 N).";

/// The words for the map of `spec` (by its file name; another spec gets the judging only).
pub fn about(spec: &Path) -> &'static str {
    match spec.file_stem().and_then(|s| s.to_str()) {
        Some("robustness") => ROBUSTNESS,
        Some("encoders") => ENCODERS,
        _ => "",
    }
}
