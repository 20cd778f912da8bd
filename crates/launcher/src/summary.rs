//! The summary `flexhil run` prints: the verdict, the faults in plain words, the warnings, how
//! each process ended, the figures of merit, the timing tables, the recorder's counts. The
//! fault lines are computed by [`RunOutcome::fault_lines`]; `Display` only prints.

use crate::outcome::{Faults, RunOutcome};
use flexhil_rt::timing::TimingReport;
use flexhil_rt::Outcome as _;
use flexhil_wire::service;
use std::fmt::{Formatter, Result};
use std::path::{Path, PathBuf};

/// The counted faults, each with what it is in words (a count of zero is not said).
fn counted(faults: &Faults, driver_told_faults: bool) -> [(u64, &'static str); 9] {
    [
        (
            faults.safe_actions,
            "safe-action engagements (commands late past the hold: zero torque or the last command, per hil.deadline.safe_action)",
        ),
        (
            faults.watchdog,
            "controller watchdog firings (the driver fell silent)",
        ),
        (
            faults.commands_refused,
            "commands refused (NaN or infinite torque)",
        ),
        (
            faults.commands_foreign,
            "commands from a second controller of the run, ignored",
        ),
        (
            faults.version_mismatches,
            "samples of another wire version, dropped",
        ),
        (faults.lost_samples, "samples lost by the recorder"),
        (
            faults.send_failures,
            "iceoryx2 sends failed (events, telemetry, ground truth or doorbell rings lost)",
        ),
        (faults.receive_failures, "iceoryx2 receives failed"),
        (
            faults.drive_faults,
            if driver_told_faults {
                "drive faults (torque off; the driver's account is in driver.log)"
            } else {
                "drive faults (torque off; driver.log says nothing of them: their codes are below and in run.mcap's events)"
            },
        ),
    ]
}

impl RunOutcome {
    /// The faults of the run in plain words, one line each, in the summary's order: a
    /// divergence, the processes that failed, the counted faults, the drive's fault
    /// episodes, the outsiders, the restarts, the shadow's, the recording's.
    pub fn fault_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        if let Some(x) = self.diverged() {
            lines.push(format!("the run diverged: {x}"));
        }
        lines.extend(self.state_fault_lines());
        if let Some(Err(e)) = self.driver_counters() {
            lines.push(e.to_string());
        }
        lines.extend(self.process_fault_lines());
        for (n, what) in counted(&self.faults(), self.driver_told_faults) {
            if n > 0 {
                lines.push(format!("{n} {what}"));
            }
        }
        // the drive's phases from its samples; the events' account when nothing was recorded
        match self.episode_lines() {
            Some(l) => lines.extend(l),
            None => lines.extend(self.events.fault_lines(self.t0_mono_ns())),
        }
        lines.extend(self.drive_fault_lines());
        lines.extend(self.doorbell_line());
        lines.extend(self.outsider_lines());
        lines.extend(self.restart_lines());
        if let Some(s) = &self.shadow {
            lines.extend(s.faults());
        }
        lines.extend(self.shadow_drive_line());
        lines.extend(self.recording_fault_lines());
        lines
    }

    /// A child that ended before it was asked to, or failed as it stopped, with its log's
    /// reason.
    fn process_fault_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for c in &self.children {
            let why = c
                .reason
                .as_deref()
                .map(|r| format!(": {r}"))
                .unwrap_or_default();
            if c.died_early || c.killed {
                lines.push(format!("{} ended before it was asked to stop{why}", c.what));
            } else if let Some(s) = c.status.filter(|s| !s.success()) {
                lines.push(format!("{} failed as it stopped ({s}){why}", c.what));
            }
        }
        lines
    }

    /// Each process the launcher did not start that published, and what of it was ignored.
    fn outsider_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for o in &self.outsiders {
            let on: Vec<&str> = o.published.iter().copied().collect();
            lines.push(format!(
                "a process the run did not start published on {}: {}",
                on.join(", "),
                o.name()
            ));
        }
        for s in &self.identity.strangers {
            lines.push(format!(
                "pid {} ({}) wrote on the {}'s identity link and is not the process the run \
                 started: the ports it declared were refused, and are not the run's",
                s.pid, s.program, s.link_of
            ));
        }
        for (pid, program) in &self.identity.hidden {
            lines.push(format!(
                "pid {pid} ({program}) mapped the run's shared memory and is not a process of \
                 the run (the kernel's account; the pid in its ports' ids may say otherwise)"
            ));
        }
        if !self.outsiders.is_empty() {
            lines.extend(self.ignored_from_outsiders());
        }
        lines
    }

    /// Each restart of the controller: when it died, how fast it was back.
    fn restart_lines(&self) -> Vec<String> {
        let ms = |x: Option<f64>| x.map_or("never".to_string(), |v| format!("{v:.0} ms"));
        self.restarts
            .iter()
            .map(|r| {
                format!(
                    "the controller died at {} and was restarted{}: ready after {}, back in closed loop {} after its start",
                    self.run_t(r.died_mono_ns).unwrap_or_else(|| format!(
                        "{:.1} s after the run's start (before any activation)",
                        r.died_at_s
                    )),
                    if r.from_checkpoint { " from its weights checkpoint" } else { "" },
                    ms(r.ready_ms),
                    ms(r.back_in_loop_ms)
                )
            })
            .collect()
    }

    /// A recording cut short (and where its readable part went), stopped early, or whose
    /// rescue failed; reports missing.
    fn recording_fault_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        if let Some(p) = &self.recovered {
            let i = self.recording.as_ref();
            let last = i
                .and_then(|i| i.last_log_time_ns)
                .map(|t| format!(", the last of {}", flexhil_runfolder::naming::utc_label(t)))
                .unwrap_or_default();
            lines.push(format!(
                "the recording was cut short; its {} readable messages{last} are in {}",
                i.map(|i| i.total()).unwrap_or(0),
                p.display(),
            ));
        }
        if let Some(why) = self
            .recorder
            .as_ref()
            .and_then(|r| r.stopped_recording.as_ref())
        {
            lines.push(format!("recording stopped early: {why}"));
        }
        if let Some(e) = &self.recovery_failed {
            lines.push(format!(
                "the recording was cut short and saving its readable part failed ({e}); \
                 report, replay and export read what is readable of run.mcap"
            ));
        }
        if !self.missing_reports.is_empty() {
            lines.push(format!(
                "reports missing or incomplete: {}{}",
                self.missing_reports.join(", "),
                if self.disk_full {
                    " (the run folder's file system is full)"
                } else {
                    " (see the processes' logs)"
                }
            ));
        }
        lines
    }

    /// `result: clean (exit code 0)`, and how the run was stopped early.
    fn write_verdict(&self, f: &mut Formatter<'_>) -> Result {
        let code = self.exit_code();
        let verdict = match code {
            0 => "clean",
            1 => "a process failed",
            _ => "completed with faults",
        };
        let early = match (self.interrupted, self.stop_signal) {
            (false, _) => "",
            (true, libc::SIGTERM) => ", stopped early by SIGTERM (a request to terminate)",
            (true, libc::SIGHUP) => ", stopped early by SIGHUP (its terminal went away)",
            (true, _) => ", stopped early by Ctrl-C",
        };
        writeln!(f, "result: {verdict} (exit code {code}){early}")
    }

    /// The warnings, the real-time settings got, the operators and the observers.
    fn write_notes(&self, f: &mut Formatter<'_>) -> Result {
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        for (pid, who) in &self.identity.by_pid {
            writeln!(
                f,
                "warning: the {who} (pid {pid}) declared none of its ports on its identity link \
                 ({}): the run heard it by the pid in its ports' ids, which another process can \
                 forge (docs/driver-contract.md, \"Whom a driver hears\")",
                flexhil_wire::identity::ENV
            )?;
        }
        for r in &self.realtime {
            writeln!(f, "real time, {r}")?;
        }
        if let Some(l) = self.drive_measured_line() {
            writeln!(f, "{l}")?;
        }
        for o in &self.operators {
            writeln!(f, "operator: {} sent requests to the driver", o.name())?;
        }
        for o in &self.observers {
            let on: Vec<&str> = o.subscribed.iter().copied().collect();
            writeln!(
                f,
                "observer: {} listened on {} (no effect on the run)",
                o.name(),
                on.join(", ")
            )?;
        }
        Ok(())
    }

    /// The deadline misses and skipped ticks, then how each process ended.
    fn write_ends(&self, f: &mut Formatter<'_>, faults: &Faults) -> Result {
        writeln!(
            f,
            "deadline misses {} (held, not faults by themselves), skipped ticks {}",
            faults.deadline_misses, faults.skipped_ticks
        )?;
        for c in &self.children {
            let how = match (&c.status, c.killed, c.died_early) {
                (_, true, _) => "killed after the stop timeout".to_string(),
                (Some(s), _, true) => format!("ended early: {s}"),
                (Some(s), _, _) => format!("{s}"),
                (None, _, _) => "not reaped".to_string(),
            };
            writeln!(f, "  {:<15} {how}", c.what)?;
        }
        Ok(())
    }

    /// The paper's figures, or why there are none (a driver without ground truth).
    fn write_figures(&self, f: &mut Formatter<'_>) -> Result {
        // the state is judged before the figures: it gives the verdict its first word
        let state = self.recorder.as_ref().and_then(|r| r.state.as_ref());
        match &self.figures {
            Some(fig) => writeln!(f, "{}", fig.judged(state)),
            // the recorder writes none without ground truth (a real drive)
            None if self.recorder.as_ref().is_some_and(|r| {
                r.streams
                    .iter()
                    .any(|s| s.topic == flexhil_wire::service::TRUTH && s.received == 0)
            }) =>
            {
                writeln!(
                    f,
                    "figures of merit: none (the driver published no ground truth, as a real drive does not); its sensor samples are in run.mcap (flexhil report)"
                )
            }
            None => Ok(()),
        }
    }

    /// One process's timing table: every column in µs, one unit per table.
    /// Each series' worst value is said at its time in the run's t, from the recording's
    /// `stamps` (its tick of the process when they are not known).
    fn write_timing(
        &self,
        f: &mut Formatter<'_>,
        t: &TimingReport,
        stamps: Option<&flexhil_runfolder::attribution::recorded::SeriesStamps>,
    ) -> Result {
        writeln!(
            f,
            "{}: {} ticks, {} deadline misses, {} skipped ticks",
            t.process, t.ticks, t.deadline_misses, t.skipped_ticks
        )?;
        if t.series.is_empty() {
            return Ok(());
        }
        writeln!(
            f,
            "  {:<22} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>8}   over budget",
            "µs", "min", "mean", "sd", "p50", "p99", "p99.9", "max"
        )?;
        for s in &t.series {
            let over = match s.budget_ns {
                Some(b) => format!(
                    "{} > {:.0} µs, worst at {}",
                    s.over_budget,
                    b as f64 * 1e-3,
                    match stamps
                        .and_then(|st| st.at(&t.process, s.worst_index))
                        .and_then(|ns| self.run_t(ns))
                    {
                        Some(at) => at,
                        None => format!("value {} of the process", s.worst_index),
                    }
                ),
                None => String::new(),
            };
            let [min, mean, sd, p50, p99, p999, max] = s.row_us();
            let line = format!(
                "  {:<22} {min:>7.1} {mean:>7.1} {sd:>7.1} {p50:>7.1} {p99:>7.1} {p999:>7.1} {max:>8.1}   {over}",
                s.name.trim_end_matches("_ns"),
            );
            writeln!(f, "{}", line.trim_end())?;
        }
        Ok(())
    }

    /// The recorder's counts, the shadow's residuals, the live view's address.
    fn write_observers(&self, f: &mut Formatter<'_>) -> Result {
        if let Some(r) = &self.recorder {
            let n = |t: &str| r.stream(t).map(|s| s.received).unwrap_or(0);
            writeln!(
                f,
                "recorder: {} sensor, {} command, {} truth samples, {} lost; {}",
                n(service::SENSOR),
                n(service::COMMAND),
                n(service::TRUTH),
                r.total_gaps,
                self.out.join(flexhil_rt::run_files::RECORDING).display()
            )?;
        }
        if let Some(s) = &self.shadow {
            write!(f, "{s}")?;
        }
        if let Some(u) = &self.live_url {
            let end = self.children.iter().find(|c| c.name == "monitor");
            for l in crate::live::lines(&self.out, u, end) {
                writeln!(f, "{l}")?;
            }
        }
        Ok(())
    }

    /// The domain's files left after clean-up: kept by an observer still attached (they go
    /// when it leaves), or left behind (a leak: what, where, and how to remove them).
    fn write_leftovers(&self, f: &mut Formatter<'_>) -> Result {
        if self.leftover_files.is_empty() {
            return Ok(());
        }
        if !self.left_with.is_empty() {
            let who: Vec<String> = self.left_with.iter().map(|n| n.to_string()).collect();
            let one = who.len() == 1;
            // iceoryx2 never removes a domain's node counter: a process that is not the
            // rig's leaves it behind, whoever leaves last
            let counter = self
                .leftover_files
                .iter()
                .any(|p| p.to_string_lossy().ends_with(".global_mgmt"));
            let go = match counter {
                true => format!(
                    "all but iceoryx2's node counter (…global_mgmt) go when {}; \
                     `flexhil clean --domain {}` removes that one after",
                    if one { "it leaves" } else { "they leave" },
                    self.domain
                ),
                false => format!(
                    "they go when {} (or `flexhil clean --domain {}` after)",
                    if one { "it leaves" } else { "they leave" },
                    self.domain
                ),
            };
            writeln!(
                f,
                "note: {} files of domain {} stay while {} {}; {go}",
                self.leftover_files.len(),
                self.domain,
                who.join(", "),
                if one { "keeps it open" } else { "keep it open" },
            )
        } else {
            writeln!(
                f,
                "warning: {} shared-memory files of domain {} were left after the run ({}); \
                 remove them with `flexhil clean --domain {}`",
                self.leftover_files.len(),
                self.domain,
                by_folder(&self.leftover_files),
                self.domain
            )
        }
    }
}

/// Files named by folder: `in /dev/shm: a, b; in /tmp/iceoryx2: c`.
fn by_folder(files: &[PathBuf]) -> String {
    let mut folders: Vec<(&Path, Vec<String>)> = Vec::new();
    for p in files {
        let dir = p.parent().unwrap_or(Path::new(""));
        let name = p
            .file_name()
            .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into());
        match folders.iter_mut().find(|(d, _)| *d == dir) {
            Some((_, names)) => names.push(name),
            None => folders.push((dir, vec![name])),
        }
    }
    folders
        .iter()
        .map(|(d, names)| format!("in {}: {}", d.display(), names.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

impl std::fmt::Display for RunOutcome {
    fn fmt(&self, f: &mut Formatter<'_>) -> Result {
        // not the launch line again (`run D: 5 s, folder F`, on stderr at the start): where
        // the run's files are now, and what to do with them
        let out = self.out.display();
        match self.recorded {
            true => writeln!(
                f,
                "run {} ended: its files are in {out} (`flexhil report {out}` draws its report)",
                self.domain
            )?,
            false => writeln!(f, "run {} ended: its files are in {out}", self.domain)?,
        }
        self.write_verdict(f)?;
        if let Some(c) = self.clock_line() {
            writeln!(f, "{c}")?;
        }
        let fault_lines = self.fault_lines();
        if !fault_lines.is_empty() {
            writeln!(f, "faults:")?;
            for l in &fault_lines {
                writeln!(f, "  - {l}")?;
            }
        }
        self.write_notes(f)?;
        if !self.parameter_lines.is_empty() {
            writeln!(f, "live parameters:")?;
            for l in &self.parameter_lines {
                writeln!(f, "  {l}")?;
            }
        }
        self.write_ends(f, &self.faults())?;
        write!(
            f,
            "{}",
            flexhil_runfolder::attribution::recorded::summary(&self.out)
        )?;
        self.write_figures(f)?;
        let stamps = flexhil_runfolder::attribution::recorded::SeriesStamps::of_run(&self.out);
        for t in &self.timing {
            self.write_timing(f, t, stamps.as_ref())?;
        }
        self.write_observers(f)?;
        self.write_leftovers(f)
    }
}
