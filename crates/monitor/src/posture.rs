//! How the monitor keeps off the loop's processes: the default scheduler (never ahead of the
//! loop, which runs `SCHED_FIFO`), the threads that serve viewers at nice 10 (what a viewer
//! makes the monitor do: with `--no-rt` the loop's processes at nice 0 weigh ten times as
//! much), the CPUs the scenario does not pin the loop to, at most two malloc arenas and an
//! address-space limit (its own caps keep it far below; the limit is the backstop: the monitor
//! fails alone, the loop never pages for it). Its intake of the run's samples stays at the
//! default nice, as the recorder's: only the loop's rate sets its cost (a few per cent of a
//! CPU), and at nice 10 on a machine busy with other work it fell seconds behind and lost a
//! third of the samples (docs/performance.md). Each setting the OS refuses is a warning and
//! the monitor goes on without it.

use flexhil_scenario::config::Scenario;

/// The niceness of the threads that serve viewers: the loop's processes at nice 0 weigh ten
/// times as much.
pub const NICE: i32 = 10;

/// The monitor's address-space limit, bytes: its own caps keep it below 100 MiB resident,
/// and its threads, libraries and the run's shared memory take about 250 MiB of addresses.
pub const ADDRESS_SPACE_LIMIT: u64 = 1 << 30;

/// What was asked and what the OS said.
#[derive(Debug, Default, Clone)]
pub struct Posture {
    /// Settings granted, in plain words.
    pub granted: Vec<String>,
    /// Settings refused, with why.
    pub refused: Vec<String>,
}

impl Posture {
    /// A setting made elsewhere (another thread): granted, or refused with why.
    pub fn add(&mut self, setting: String, r: Result<(), String>) {
        match r {
            Ok(()) => self.granted.push(setting),
            Err(e) => {
                flexhil_rt::errln!(
                    "warning: {setting} refused: {e} (the live view goes on without it)"
                );
                self.refused.push(format!("{setting}: {e}"));
            }
        }
    }

    fn note(&mut self, setting: String, rc: i32) {
        if rc == 0 {
            self.granted.push(setting);
        } else {
            let e = std::io::Error::last_os_error();
            flexhil_rt::errln!(
                "warning: {setting} refused: {e} (the live view goes on without it)"
            );
            self.refused.push(format!("{setting}: {e}"));
        }
    }
}

/// The CPUs the scenario pins the loop's processes to (none with `--no-rt`, which pins none).
pub fn loop_cpus(s: &Scenario, no_rt: bool) -> Vec<usize> {
    if no_rt {
        return Vec::new();
    }
    let mut v: Vec<usize> = [&s.hil.plant_rt, &s.hil.controller_rt]
        .iter()
        .filter_map(|o| o.cpu)
        .filter(|&c| c < flexhil_rt::MAX_CPUS)
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Every thread of this process (nice and affinity are per thread on Linux; threads made
/// later inherit them from their maker).
fn threads() -> Vec<i32> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return vec![0];
    };
    dir.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
        .collect()
}

/// The setting [`nice_this_thread`] makes, in plain words.
pub const NICE_SETTING: &str = "nice 10 for the threads that serve viewers";

/// Lower the calling thread, and the threads it starts from now on, to nice [`NICE`] (on
/// Linux a thread's niceness is its own): the threads that serve viewers.
pub fn nice_this_thread() -> Result<(), String> {
    // SAFETY: setpriority of the calling thread (who = 0).
    let rc = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, NICE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

/// Apply every setting but the niceness to every thread of the process: `SCHED_OTHER`, the
/// CPUs beside `loop_cpus`, two malloc arenas, [`ADDRESS_SPACE_LIMIT`].
pub fn keep_off_the_loop(loop_cpus: &[usize]) -> Posture {
    let mut p = Posture::default();
    let tids = threads();
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscalls on this process's own threads, with valid pointers.
    let rc = tids.iter().fold(0, |rc, &t| {
        rc | unsafe { libc::sched_setscheduler(t, libc::SCHED_OTHER, &param) }
    });
    p.note("the default scheduler (SCHED_OTHER)".into(), rc);
    pin_beside(loop_cpus, &tids, &mut p);
    // SAFETY: mallopt takes two integers.
    let ok = unsafe { libc::mallopt(libc::M_ARENA_MAX, 2) };
    p.note("two malloc arenas".into(), if ok == 1 { 0 } else { -1 });
    // the soft limit only, under the hard one (which an unprivileged process cannot raise)
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: valid pointers to a local rlimit.
    let rc = unsafe {
        libc::getrlimit(libc::RLIMIT_AS, &mut lim);
        lim.rlim_cur = ADDRESS_SPACE_LIMIT.min(lim.rlim_max);
        libc::setrlimit(libc::RLIMIT_AS, &lim)
    };
    p.note(
        format!("address space at most {} MiB", ADDRESS_SPACE_LIMIT >> 20),
        rc,
    );
    p
}

/// Pin every thread to the CPUs it may use, less the loop's; none left: said, not pinned.
fn pin_beside(loop_cpus: &[usize], tids: &[i32], p: &mut Posture) {
    if loop_cpus.is_empty() {
        return;
    }
    // SAFETY: cpu_set_t is plain data; CPU_ISSET/CPU_CLR stay inside it (cpu < CPU_SETSIZE).
    let (set, left) = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set);
        for &c in loop_cpus {
            libc::CPU_CLR(c, &mut set);
        }
        let left: Vec<usize> = (0..flexhil_rt::MAX_CPUS)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect();
        (set, left)
    };
    let setting = format!("CPUs {left:?}, beside the loop's {loop_cpus:?}");
    if left.is_empty() {
        flexhil_rt::errln!(
            "warning: no CPU is left beside the loop's {loop_cpus:?}: the live view shares them"
        );
        p.refused
            .push(format!("CPUs beside the loop's {loop_cpus:?}: none left"));
        return;
    }
    let rc = tids.iter().fold(0, |rc, &t| {
        // SAFETY: a valid pointer to a local cpu_set_t.
        rc | unsafe { libc::sched_setaffinity(t, std::mem::size_of::<libc::cpu_set_t>(), &set) }
    });
    p.note(setting, rc);
}

/// This process's peak resident memory, KiB.
pub fn peak_rss_kib() -> u64 {
    // SAFETY: getrusage fills a local rusage.
    let ru = unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut ru);
        ru
    };
    ru.ru_maxrss.max(0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loops_cpus_are_the_pinned_ones_and_none_without_rt() {
        let mut s = Scenario::default();
        s.hil.plant_rt.cpu = Some(1);
        s.hil.controller_rt.cpu = Some(1);
        assert_eq!(loop_cpus(&s, false), [1]);
        assert!(loop_cpus(&s, true).is_empty());
    }
}
