//! The vocabulary the drive and the law share, with no IPC: the signal samples ([`signals`]),
//! the arm's kinematics ([`kinematics`]), the deadline policy ([`deadline`]) and the task
//! ([`task`]: the reference, the hybrid law's gains, the law's fixed sizes).
#![deny(missing_docs)]
pub mod deadline;
pub mod kinematics;
pub mod signals;
pub mod task;
