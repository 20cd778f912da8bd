//! The crate's integration tests, in one test binary.
mod law;
mod pd_hold;
mod rnn;
