//! The vocabulary the drive and the law share, with no IPC: the signal samples, the arm's kinematics and the deadline policy.
#![deny(missing_docs)]
pub mod deadline;
pub mod kinematics;
pub mod signals;
pub mod task;
