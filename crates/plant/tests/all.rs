//! The crate's integration tests, in one test binary.
mod anchor;
mod common;
mod convergence;
mod dynamics;
mod modes;
