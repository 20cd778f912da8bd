//! The processes beside the drive: the controller, the recorder and the shadow's process loop, with the plumbing they share.
#![deny(missing_docs)]
pub mod controller;
pub mod process;
pub mod recorder;
pub mod shadow;
