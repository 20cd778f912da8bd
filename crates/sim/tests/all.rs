//! The crate's integration tests, in one test binary.
mod no_alloc;
mod paper;
