//! Periodic checkpoints of the RNN weights, taken from the real-time loop without allocating
//! or locking: the loop copies the weights into a seqlock of atomics ([`Mailbox::put`], about
//! 300 relaxed stores once per checkpoint period); a background thread copies them out
//! ([`Mailbox::take`]) and writes `weights.checkpoint.json` atomically. A restarted
//! controller resumes from that file (`[hil.restart]`).

use flexhil_control::hybrid::Networks;
use flexhil_control::rnn::{Weights, INPUTS, MAX_HIDDEN};
use std::path::PathBuf;
use std::sync::atomic::{fence, AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The checkpoint file in the run folder.
pub const FILE: &str = flexhil_rt::run_files::CHECKPOINT;

const PER_NET: usize = MAX_HIDDEN * (INPUTS + 2);

/// The weights of both networks, written by one thread and read by another, lock-free.
pub struct Mailbox {
    seq: AtomicU64,
    hidden: [AtomicUsize; 2],
    values: [[AtomicU64; PER_NET]; 2],
}

impl Default for Mailbox {
    fn default() -> Self {
        Mailbox {
            seq: AtomicU64::new(0),
            hidden: [AtomicUsize::new(0), AtomicUsize::new(0)],
            values: std::array::from_fn(|_| std::array::from_fn(|_| AtomicU64::new(0))),
        }
    }
}

impl Mailbox {
    /// Copy the networks' weights in (the writer: the real-time loop). No allocation.
    #[inline]
    pub fn put(&self, n: &Networks) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (i, net) in n.nets.iter().enumerate() {
            self.hidden[i].store(net.hidden_units(), Ordering::Relaxed);
            let mut k = 0;
            net.for_each_weight(|x| {
                self.values[i][k].store(x.to_bits(), Ordering::Relaxed);
                k += 1;
            });
        }
        fence(Ordering::Release);
        self.seq.store(s.wrapping_add(2), Ordering::Relaxed);
    }

    /// A consistent copy of the last weights put, `None` before the first (the reader).
    pub fn take(&self) -> Option<[Weights; 2]> {
        loop {
            let s0 = self.seq.load(Ordering::Acquire);
            if s0 == 0 {
                return None;
            }
            if s0 % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let w: [Weights; 2] = std::array::from_fn(|i| {
                let h = self.hidden[i].load(Ordering::Relaxed).min(MAX_HIDDEN);
                let v = |k: usize| f64::from_bits(self.values[i][k].load(Ordering::Relaxed));
                Weights {
                    w1: (0..h)
                        .map(|j| std::array::from_fn(|m| v(j * INPUTS + m)))
                        .collect(),
                    w2: (0..h).map(|j| v(h * INPUTS + j)).collect(),
                    w3: (0..h).map(|j| v(h * (INPUTS + 1) + j)).collect(),
                }
            });
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s0 {
                return Some(w);
            }
        }
    }
}

/// The background writer: every `period`, the newest weights to `<dir>/weights.checkpoint.json`
/// (and once more when `stop` is set).
pub fn spawn_writer(
    mailbox: Arc<Mailbox>,
    dir: PathBuf,
    period: Duration,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        let path = dir.join(FILE);
        let mut written = 0u64;
        let mut last_seq = 0;
        loop {
            let stopping = stop.load(Ordering::Relaxed);
            let seq = mailbox.seq.load(Ordering::Acquire);
            if seq != last_seq {
                if let Some(w) = mailbox.take() {
                    // a diverged network is not checkpointed (save_weights refuses it)
                    if flexhil_control::weights::save_weights(&w, &path).is_ok() {
                        written += 1;
                    } else {
                        // a full disk: no half-written temporary left behind
                        let _ = std::fs::remove_file(dir.join(format!("{FILE}.tmp")));
                    }
                }
                last_seq = seq;
            }
            if stopping {
                return written;
            }
            // short sleeps: the writer notices `stop` quickly
            let mut slept = Duration::ZERO;
            while slept < period && !stop.load(Ordering::Relaxed) {
                let d = Duration::from_millis(20).min(period - slept);
                std::thread::sleep(d);
                slept += d;
            }
        }
    })
}
