//! The weights checkpoint: what the real-time loop puts is what the writer saves, atomically.

use flexhil_control::hybrid::Networks;
use flexhil_control::rnn::{LearningRates, Weights};
use flexhil_rig::controller::checkpoint::{spawn_writer, Mailbox, FILE};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

#[test]
fn what_is_put_is_taken_intact_and_written_atomically() {
    let rates = LearningRates {
        fraction: 0.5,
        cap: 0.1,
        frozen: false,
    };
    let n = Networks::new(7, 3, 0.5, rates);
    let mb = Arc::new(Mailbox::default());
    assert!(mb.take().is_none());
    mb.put(&n);
    let w = mb.take().unwrap();
    assert_eq!(w, [n.nets[0].weights(), n.nets[1].weights()]);
    let dir = tempfile::tempdir().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let h = spawn_writer(
        mb.clone(),
        dir.path().into(),
        Duration::from_millis(10),
        stop.clone(),
    );
    std::thread::sleep(Duration::from_millis(100));
    stop.store(true, Ordering::Relaxed);
    assert!(h.join().unwrap() >= 1);
    let text = std::fs::read_to_string(dir.path().join(FILE)).unwrap();
    let back: [Weights; 2] = serde_json::from_str(&text).unwrap();
    assert_eq!(back, w);
    assert!(!dir.path().join(format!("{FILE}.tmp")).exists());
}
