//! The crate's integration tests, in one test binary.
mod bad_sample;
mod clock;
mod no_alloc;
mod paper;
mod pinned;
mod speed;
