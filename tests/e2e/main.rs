//! End-to-end tests of the real binaries, in one test binary (one link, not one per file).
//! `cargo test` builds the four binaries of this package for them; each test runs in its own
//! iceoryx2 domain and cleans its shared memory, so they run in parallel.

mod attribution;
mod bench_jitter;
mod c_drivers;
mod certificate;
mod cli;
mod common;
mod deps;
mod docs;
mod drive_faults;
mod driver_contract;
mod faults;
mod fuzz;
mod hardening;
mod hil_lifecycle;
mod hil_parallel;
mod hil_run;
mod hil_signals;
mod house;
mod house_one_home;
mod identify;
mod joins;
mod live;
mod live_limits;
mod live_parameters;
mod live_parameters_stranger;
mod reports;
mod reproduction;
mod robustness;
mod rogues;
mod shadow;
mod sim_cli;
mod stranger;
mod sweep;
mod verdict;
