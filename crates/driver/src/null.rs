//! A drive with no hardware and no physics: zero readings, torques ignored. On the host it
//! is the floor of the architecture (the clock, the services, the deadline gate, the
//! lifecycle and nothing else), which `flexhil bench jitter` measures the rig against.

use crate::{CommandOutcome, Drive, Fault, Measurement};

/// See the module docs.
///
/// ```
/// use flexhil_driver::null::NullDrive;
/// use flexhil_driver::{CommandOutcome, Drive, Measurement};
///
/// let mut d = NullDrive;
/// d.write([5.0, -5.0], CommandOutcome::Applied).unwrap();
/// assert_eq!(d.read().unwrap(), Measurement::default(), "torques change nothing");
/// assert!(d.ground_truth().is_none() && !NullDrive::PUBLISHES_GROUND_TRUTH);
/// ```
#[derive(Debug, Default, Clone, Copy)]
pub struct NullDrive;

impl Drive for NullDrive {
    type Error = std::convert::Infallible;

    fn name(&self) -> &'static str {
        "bare-driver"
    }

    fn activate(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    #[inline]
    fn write(&mut self, _tau_n_m: [f64; 2], _outcome: CommandOutcome) -> Result<(), Fault> {
        Ok(())
    }

    #[inline]
    fn hold(&mut self) {}

    #[inline]
    fn read(&mut self) -> Result<Measurement, Fault> {
        Ok(Measurement::default())
    }

    fn safe_stop(&mut self) {}
}
