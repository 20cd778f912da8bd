//! One TOML file describes a whole scenario. Every section and field has a default (the
//! paper's set-up), unknown keys and wrong types are refused by the parser, and
//! [`Scenario::validate`] refuses out-of-range values with the key, the value and what is
//! allowed. Units are in the field names.
#![deny(missing_docs)]

pub mod limits;
pub mod live;
mod schema;
mod validate;

pub use limits::Violation;
pub use schema::*;

use std::path::{Path, PathBuf};

/// Why a scenario was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key or a wrong type (the parser names the key and line).
    #[error("{origin}: {message}")]
    Parse {
        /// The file or other origin of the text.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of its allowed range.
    #[error("{origin}: {key} = {value}: {allowed}")]
    Invalid {
        /// The file or other origin of the text.
        origin: String,
        /// Dotted key, e.g. `plant.modes`.
        key: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl Scenario {
    /// Parse and validate a scenario from TOML text; `origin` names it in messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        s.validate().map_err(|v| ConfigError::Invalid {
            origin: origin.to_string(),
            key: v.key,
            value: v.value,
            allowed: v.allowed,
        })?;
        Ok(s)
    }

    /// Read, parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The scenario as TOML (every field, defaults included): what a run folder keeps.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a scenario always serialises")
    }
}

/// `config/default.toml`, built in, and where it lives: one definition for every process
/// (`flexhil_rt::scenario_file`, which the drivers see too).
pub use flexhil_rt::scenario_file::{DEFAULT_PATH, DEFAULT_TOML};

impl Scenario {
    /// `path` if given; otherwise `./config/default.toml` if present, else the built-in copy.
    pub fn load_or_default(path: Option<&Path>) -> Result<Self, ConfigError> {
        match path {
            Some(p) => Self::load(p),
            None => match flexhil_rt::scenario_file::default_file() {
                Some(p) => Self::load(p),
                None => Self::from_toml_str(DEFAULT_TOML, "config/default.toml (built in)"),
            },
        }
    }
}

impl Scenario {
    /// This scenario with `KEY=VALUE` settings applied (`plant.m2_kg=0.27`: a dotted key and a
    /// TOML value), validated; `origin` names them in messages.
    pub fn with_settings(&self, settings: &[String], origin: &str) -> Result<Self, ConfigError> {
        let mut table: toml::Table =
            toml::from_str(&self.to_toml()).expect("a scenario's TOML parses");
        for kv in settings {
            let bad = |message: String| ConfigError::Parse {
                origin: format!("{origin} {kv}"),
                message,
            };
            let (key, value) = kv
                .split_once('=')
                .ok_or_else(|| bad("allowed: KEY=VALUE, e.g. plant.m2_kg=0.27".into()))?;
            let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
                .map_err(|e| bad(format!("the value is not TOML: {e}")))?
                .remove("v")
                .expect("the key just written");
            let parts: Vec<&str> = key.trim().split('.').collect();
            let mut t = &mut table;
            for p in &parts[..parts.len() - 1] {
                t = t
                    .get_mut(*p)
                    .and_then(toml::Value::as_table_mut)
                    .ok_or_else(|| bad(format!("{p} is not a section of the scenario")))?;
            }
            t.insert(parts[parts.len() - 1].to_string(), value);
        }
        Self::from_toml_str(
            &toml::to_string(&table).expect("a table serialises"),
            origin,
        )
    }
}
