//! What a process was granted of the real-time settings, measured once it is set up: the
//! record every driver may put in its report (`timing-driver.json`'s `realtime`, the
//! contract's "Real-time options"), whatever language it is written in. It says what is in
//! effect (the scheduler, its priority and the CPUs as the kernel reports them), not what was
//! asked: a drive whose own set-up changed them is reported as it left them.

use serde::{Deserialize, Serialize};

/// The scheduling policies a record may name (`sched_getscheduler`'s, by their C names).
pub const SCHEDULERS: [&str; 6] = [
    "SCHED_OTHER",
    "SCHED_FIFO",
    "SCHED_RR",
    "SCHED_BATCH",
    "SCHED_IDLE",
    "SCHED_DEADLINE",
];

/// The real-time settings one process has, once set up.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtGranted {
    /// The scheduling policy in effect, one of [`SCHEDULERS`].
    pub scheduler: String,
    /// Its priority (`sched_priority`: 1–99 for SCHED_FIFO and SCHED_RR, 0 for the others).
    pub priority: i32,
    /// The CPUs it may run on (its affinity), ascending.
    pub cpus: Vec<usize>,
    /// Its memory is locked (`mlockall` of current and future pages succeeded).
    pub mlockall: bool,
    /// The value it holds `/dev/cpu_dma_latency` at, µs (`None`: not held).
    pub dma_latency_us: Option<u32>,
    /// What it asked for and was refused, each with the OS's reason
    /// (`mlockall: Operation not permitted`).
    #[serde(default)]
    pub refused: Vec<String>,
}

/// A record that does not say what the contract's record says.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BadRtRecord(pub String);

impl RtGranted {
    /// The scheduler, priority and CPUs of the calling thread as the kernel has them now,
    /// with what the caller knows of its memory lock, DMA latency and refusals.
    pub fn measure(mlockall: bool, dma_latency_us: Option<u32>, refused: Vec<String>) -> Self {
        // SAFETY: plain queries of the calling thread into locals.
        let (policy, priority, cpus) = unsafe {
            let policy = libc::sched_getscheduler(0);
            let mut param = libc::sched_param { sched_priority: 0 };
            let priority = match libc::sched_getparam(0, &mut param) {
                0 => param.sched_priority,
                _ => 0,
            };
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            let size = std::mem::size_of::<libc::cpu_set_t>();
            let cpus: Vec<usize> = match libc::sched_getaffinity(0, size, &mut set) {
                0 => (0..crate::MAX_CPUS)
                    .filter(|&c| libc::CPU_ISSET(c, &set))
                    .collect(),
                _ => Vec::new(),
            };
            (policy, priority, cpus)
        };
        let scheduler = match policy & !libc::SCHED_RESET_ON_FORK {
            libc::SCHED_FIFO => "SCHED_FIFO",
            libc::SCHED_RR => "SCHED_RR",
            libc::SCHED_BATCH => "SCHED_BATCH",
            libc::SCHED_IDLE => "SCHED_IDLE",
            6 => "SCHED_DEADLINE",
            _ => "SCHED_OTHER",
        };
        RtGranted {
            scheduler: scheduler.to_string(),
            priority,
            cpus,
            mlockall,
            dma_latency_us,
            refused,
        }
    }

    /// The record as a report carries it (`timing-driver.json`'s `realtime`), checked: a
    /// named scheduler, a priority its policy allows, at least one CPU.
    pub fn from_value(v: &serde_json::Value) -> Result<Self, BadRtRecord> {
        let r: RtGranted = serde_json::from_value(v.clone()).map_err(|e| {
            BadRtRecord(format!(
                "{e} (its fields: scheduler, priority, cpus, mlockall, dma_latency_us, refused)"
            ))
        })?;
        if !SCHEDULERS.contains(&r.scheduler.as_str()) {
            return Err(BadRtRecord(format!(
                "scheduler {:?}: allowed: {}",
                r.scheduler,
                SCHEDULERS.join(", ")
            )));
        }
        let rt = matches!(r.scheduler.as_str(), "SCHED_FIFO" | "SCHED_RR");
        if rt && !(1..=99).contains(&r.priority) || !rt && r.priority != 0 {
            return Err(BadRtRecord(format!(
                "priority {} under {}: allowed: {}",
                r.priority,
                r.scheduler,
                if rt { "1 to 99" } else { "0" }
            )));
        }
        if r.cpus.is_empty() {
            return Err(BadRtRecord(
                "cpus is empty: allowed: the CPU numbers it may run on".into(),
            ));
        }
        Ok(r)
    }
}

/// CPUs as ranges: `0-3, 6`.
fn cpu_list(cpus: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < cpus.len() {
        let mut j = i;
        while j + 1 < cpus.len() && cpus[j + 1] == cpus[j] + 1 {
            j += 1;
        }
        parts.push(match j > i {
            true => format!("{}-{}", cpus[i], cpus[j]),
            false => cpus[i].to_string(),
        });
        i = j + 1;
    }
    parts.join(", ")
}

impl std::fmt::Display for RtGranted {
    /// `SCHED_FIFO priority 80, on CPU 1, memory locked (mlockall), /dev/cpu_dma_latency held
    /// at 0 µs`, then `; refused: …` when something was.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.priority {
            0 => write!(f, "{} (not real time)", self.scheduler)?,
            p => write!(f, "{} priority {p}", self.scheduler)?,
        }
        let s = if self.cpus.len() == 1 { "" } else { "s" };
        write!(f, ", on CPU{s} {}", cpu_list(&self.cpus))?;
        match self.mlockall {
            true => write!(f, ", memory locked (mlockall)")?,
            false => write!(f, ", memory not locked")?,
        }
        match self.dma_latency_us {
            Some(us) => write!(f, ", /dev/cpu_dma_latency held at {us} µs")?,
            None => write!(f, ", /dev/cpu_dma_latency not held")?,
        }
        if !self.refused.is_empty() {
            write!(f, "; refused: {}", self.refused.join(", "))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_calling_threads_scheduler_and_cpus_are_measured() {
        let g = RtGranted::measure(false, None, Vec::new());
        // a test thread runs under the default scheduler, on at least one CPU
        assert!(SCHEDULERS.contains(&g.scheduler.as_str()), "{g:?}");
        assert!(!g.cpus.is_empty(), "{g:?}");
        let back = RtGranted::from_value(&serde_json::to_value(&g).unwrap()).unwrap();
        assert_eq!(back, g);
    }

    #[test]
    fn a_record_reads_in_plain_words() {
        let g = RtGranted {
            scheduler: "SCHED_FIFO".into(),
            priority: 80,
            cpus: vec![0, 1, 2, 5],
            mlockall: true,
            dma_latency_us: Some(0),
            refused: Vec::new(),
        };
        assert_eq!(
            g.to_string(),
            "SCHED_FIFO priority 80, on CPUs 0-2, 5, memory locked (mlockall), \
             /dev/cpu_dma_latency held at 0 µs"
        );
        let none = RtGranted {
            scheduler: "SCHED_OTHER".into(),
            priority: 0,
            cpus: vec![1],
            mlockall: false,
            dma_latency_us: None,
            refused: vec!["mlockall: Operation not permitted".into()],
        };
        assert_eq!(
            none.to_string(),
            "SCHED_OTHER (not real time), on CPU 1, memory not locked, /dev/cpu_dma_latency \
             not held; refused: mlockall: Operation not permitted"
        );
    }

    #[test]
    fn a_record_that_says_something_else_is_refused_naming_what_is_allowed() {
        let bad = |v: serde_json::Value| RtGranted::from_value(&v).unwrap_err().to_string();
        let ok = serde_json::json!({"scheduler": "SCHED_FIFO", "priority": 80, "cpus": [0],
            "mlockall": true, "dma_latency_us": 0});
        assert!(RtGranted::from_value(&ok).is_ok());
        let mut v = ok.clone();
        v["scheduler"] = "FIFO".into();
        assert!(bad(v).contains("allowed: SCHED_OTHER, SCHED_FIFO"));
        let mut v = ok.clone();
        v["priority"] = 0.into();
        assert!(bad(v).contains("priority 0 under SCHED_FIFO: allowed: 1 to 99"));
        let mut v = ok.clone();
        v["cpus"] = serde_json::json!([]);
        assert!(bad(v).contains("cpus is empty"));
        let mut v = ok;
        v["prio"] = 3.into();
        assert!(bad(v).contains("unknown field `prio`"));
    }
}

#[cfg(test)]
mod status_tests {
    use crate::RtStatus;

    #[test]
    fn a_driver_is_not_known_only_when_it_says_nothing() {
        let silent = RtStatus::unknown("driver");
        assert!(
            silent.to_string().starts_with("driver: not known"),
            "{silent}"
        );
        let v = serde_json::json!({"scheduler": "SCHED_FIFO", "priority": 80, "cpus": [0, 1],
            "mlockall": true, "dma_latency_us": 0, "refused": []});
        let told = RtStatus::unknown("driver").with_report(&v);
        assert_eq!(
            told.to_string(),
            "driver: SCHED_FIFO priority 80, on CPUs 0-1, memory locked (mlockall), \
             /dev/cpu_dma_latency held at 0 µs (as it reports)"
        );
        let bad = RtStatus::unknown("driver").with_report(&serde_json::json!({"sched": 1}));
        let s = bad.to_string();
        assert!(
            s.contains("its report's real-time record does not read"),
            "{s}"
        );
        assert!(s.contains("unknown field `sched`"), "{s}");
    }
}
