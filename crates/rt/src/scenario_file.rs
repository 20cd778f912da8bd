//! Which scenario a process reads when it is given none: `config/default.toml` of the working
//! directory if there is one, else the copy built into the program. Every process of the rig
//! (the launcher, the drivers, the controller, the recorder, the offline commands) follows this
//! one rule, so that a run's processes read the same file.

use std::path::Path;

/// Where the default scenario lives relative to the repository root (and the working
/// directory a process looks in).
pub const DEFAULT_PATH: &str = "config/default.toml";

/// `config/default.toml`, built in so that every command works from any directory.
pub const DEFAULT_TOML: &str = include_str!("../../../config/default.toml");

/// The file a process without `--config` reads: [`DEFAULT_PATH`] if the working directory
/// has it, else `None` (then: [`DEFAULT_TOML`]).
pub fn default_file() -> Option<&'static Path> {
    Some(Path::new(DEFAULT_PATH)).filter(|p| p.is_file())
}
