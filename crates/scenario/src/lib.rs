//! The scenario: one TOML file for the plant, the contact, the sensors, the law, the reference and the run, validated on load; the arm built from it, its samples on the wire and its figures of merit.
#![deny(missing_docs)]
pub mod arm;
pub mod config;
pub mod figures;
pub mod model_wire;
