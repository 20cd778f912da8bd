//! The crate's integration tests, in one test binary.
mod bad_sample;
mod clock;
mod encoders;
mod no_alloc;
mod noise_seeds;
mod paper;
mod pinned;
mod speed;
