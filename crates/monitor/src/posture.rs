//! How the monitor keeps off the loop's processes: the default scheduler at nice 10 (a
//! viewer's work never preempts the loop, which runs `SCHED_FIFO`, or with `--no-rt` at nice
//! 0 with ten times the monitor's weight), the CPUs the scenario does not pin the loop to, at
//! most two malloc arenas and an address-space limit (its own caps keep it far below; the
//! limit is the backstop: the monitor fails alone, the loop never pages for it). Each setting
//! the OS refuses is a warning and the monitor goes on without it.

use flexhil_scenario::config::Scenario;

/// The monitor's niceness: the loop's processes at nice 0 weigh ten times as much.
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

/// Apply every setting to every thread of the process: `SCHED_OTHER`, nice [`NICE`], the CPUs
/// beside `loop_cpus`, two malloc arenas, [`ADDRESS_SPACE_LIMIT`].
pub fn keep_off_the_loop(loop_cpus: &[usize]) -> Posture {
    let mut p = Posture::default();
    let tids = threads();
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscalls on this process's own threads, with valid pointers.
    let rc = tids.iter().fold(0, |rc, &t| {
        rc | unsafe { libc::sched_setscheduler(t, libc::SCHED_OTHER, &param) }
    });
    p.note("the default scheduler (SCHED_OTHER)".into(), rc);
    let rc = tids.iter().fold(0, |rc, &t| {
        // SAFETY: as above.
        rc | unsafe { libc::setpriority(libc::PRIO_PROCESS, t as libc::id_t, NICE) }
    });
    p.note(format!("nice {NICE}"), rc);
    pin_beside(loop_cpus, &tids, &mut p);
    // SAFETY: mallopt takes two integers.
    let ok = unsafe { libc::mallopt(libc::M_ARENA_MAX, 2) };
    p.note("two malloc arenas".into(), if ok == 1 { 0 } else { -1 });
    let lim = libc::rlimit {
        rlim_cur: ADDRESS_SPACE_LIMIT,
        rlim_max: libc::RLIM_INFINITY,
    };
    // SAFETY: a valid pointer to a local rlimit.
    let rc = unsafe { libc::setrlimit(libc::RLIMIT_AS, &lim) };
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
            "warning: no CPU is left beside the loop's {loop_cpus:?}: the live view shares them, \
             at nice {NICE}"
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
