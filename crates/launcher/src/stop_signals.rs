//! SIGTERM and SIGHUP stop a run like Ctrl-C, and the summary names the signal.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The signal that asked the launcher to stop, when not Ctrl-C (set by [`note_stop_signals`]).
static STOP_SIGNAL: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);
/// The run's stop flag, for the signal handler.
static STOP_FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();

extern "C" fn on_stop_signal(sig: libc::c_int) {
    // async-signal-safe: two atomic stores
    STOP_SIGNAL.store(sig, Ordering::Relaxed);
    if let Some(s) = STOP_FLAG.get() {
        s.store(true, Ordering::Relaxed);
    }
}

/// The signal that stopped the run (`SIGTERM`, `SIGHUP`; 0: Ctrl-C, or none).
pub(crate) fn stop_signal() -> i32 {
    STOP_SIGNAL.load(Ordering::Relaxed)
}

/// SIGTERM and SIGHUP stop the run like Ctrl-C, and the summary names them: call after the
/// Ctrl-C handler is installed (`ctrlc` then keeps SIGINT).
pub fn note_stop_signals(stop: Arc<AtomicBool>) {
    let _ = STOP_FLAG.set(stop);
    for sig in [libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: installing a handler that only stores to atomics.
        unsafe {
            let mut a: libc::sigaction = std::mem::zeroed();
            a.sa_sigaction = on_stop_signal as extern "C" fn(libc::c_int) as *const () as usize;
            libc::sigemptyset(&mut a.sa_mask);
            libc::sigaction(sig, &a, std::ptr::null_mut());
        }
    }
}
