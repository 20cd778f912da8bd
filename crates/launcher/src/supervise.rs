//! While the run goes: start the children in order (each one's `Ready` before the next), watch
//! them (a live status line; the controller restarted by `[hil.restart]`; a dead process outside
//! the loop only said; a dead one in the loop ends the run), stop them in the reverse order,
//! and collect what they left in the run folder into a [`RunOutcome`].

use crate::events::{EventCounts, Heard, Listener};
use crate::identity::Registry;
use crate::logs::{disk_full, log_said, read_json, reason_of, told_faults, warnings_of};
use crate::outcome::{outside_loop, ChildEnd, Restart, RunOutcome};
use crate::plan::Run;
use crate::spawn::{live_address, spawn, stop_child, what_is, CHILDREN};
use crate::{LaunchError, RunOptions};
use flexhil_rt::run_files as files;
use flexhil_rt::timing::TimingReport;
use flexhil_wire::{service, EventKind, SensorSample, Source};
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc::Service as Ipc;
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The run's children while it goes, and what became of them.
#[derive(Default)]
struct Children {
    /// The started children, in start order.
    list: Vec<(&'static str, Child)>,
    /// Those that ended before they were asked to.
    died_early: Vec<&'static str>,
    /// The recorder's death was said.
    recorder_lost: bool,
    /// The shadow's and the monitor's deaths that were said.
    observers_lost: Vec<&'static str>,
    /// The controller's restarts.
    restarts: Vec<Restart>,
}

/// Run the process set on the claimed domain (the launcher's `node`), and collect what it
/// left. An error: a child could not be started or did not report ready (every child
/// started is stopped first).
pub(crate) fn supervise(run: &Run, node: Node<Ipc>) -> Result<RunOutcome, LaunchError> {
    let ids = Arc::new(Registry::start());
    let mut ears = Listener::new(node, &run.domain, run.policy.shadow, ids.clone())?;
    if run.o.status_line {
        flexhil_rt::errln!(
            "run {}: {} s, folder {}",
            run.domain,
            run.duration_s,
            run.out.display()
        );
    }
    let mut kids = Children::default();
    let (ready_error, live_url) = start_all(run, &ids, &mut ears, &mut kids.list);
    let mut warnings = Vec::new();
    for (name, _) in &kids.list {
        warnings.extend(warnings_of(name, &run.log(name)));
    }
    for w in &warnings {
        flexhil_rt::errln!("warning: {w}");
    }
    if ready_error.is_none() {
        watch(run, &ids, &mut ears, &mut kids);
    }
    let interrupted = run.o.stop.load(Ordering::Relaxed);
    let ends = stop_all(run, std::mem::take(&mut kids.list), &kids.died_early);
    let mut heard = ears.finish();
    if let Some(e) = ready_error {
        return Err(e);
    }
    time_restarts(&mut kids.restarts, &heard.counts);
    for e in &ends {
        let new: Vec<String> = warnings_of(e.name, &run.log(e.name))
            .into_iter()
            .filter(|w| !warnings.contains(w))
            .collect();
        warnings.extend(new);
    }
    let realtime = write_realtime(run, &ends)?;
    let rec = RecordingState::check(&run.out);
    // the recording holds every sample: its ticks say what the launcher's own look missed
    // (`flexhil report` counts from the same samples)
    let readable = rec
        .recovered
        .clone()
        .unwrap_or_else(|| run.out.join(files::RECORDING));
    heard.counts.skipped_from_ticks = heard.counts.skipped_from_ticks.max(skipped_in(&readable));
    let watched = Watched {
        ends,
        heard,
        restarts: kids.restarts,
        warnings,
        live_url,
        interrupted,
    };
    Ok(outcome(run, watched, realtime, rec))
}

/// Start the children in order, each one's `Ready` before the next: the first error (a
/// child that could not be started or did not report ready) stops the starting; and the
/// live view's address, when the monitor reported it.
fn start_all(
    run: &Run,
    ids: &Registry,
    ears: &mut Listener,
    children: &mut Vec<(&'static str, Child)>,
) -> (Option<LaunchError>, Option<String>) {
    let o = run.o;
    let mut live_url = None;
    for (name, source) in CHILDREN {
        if (name == "recorder" && !o.record)
            || (name == "shadow" && !run.policy.shadow)
            || (name == "monitor" && o.live.is_none())
        {
            continue;
        }
        match spawn(run, ids, name, None) {
            Ok(c) => children.push((name, c)),
            Err(e) => return (Some(e), live_url),
        }
        let ready = await_ready(run, ears, name, source, children, &mut live_url);
        if ready {
            // a driver that declared no port is heard by its pid from now on
            ids.ready(name);
        }
        if !ready && !o.stop.load(Ordering::Relaxed) {
            return (Some(not_ready(run, name, children)), live_url);
        }
    }
    (None, live_url)
}

/// The port the monitor bound, from the file it writes as soon as it listens.
fn bound_port(run: &Run) -> Option<f64> {
    let text = std::fs::read_to_string(run.out.join(files::LIVE_PORT)).ok()?;
    text.trim().parse::<u16>().ok().map(f64::from)
}

/// Print the live view's address (the one asked for, with the port bound); the address.
fn print_live(o: &RunOptions, port: f64) -> String {
    let url = live_address(o.live.as_deref(), port);
    flexhil_rt::outln!("live view: {url} (Foxglove: Open connection, Foxglove WebSocket)");
    url
}

/// Wait for a child's `Ready` event (15 s; a monitor told to wait for a viewer reports ready
/// once one has subscribed, so it has that much longer), until it exits or Ctrl-C. The
/// monitor's `Ready` carries the port it bound: the live view's address is printed then.
fn await_ready(
    run: &Run,
    ears: &mut Listener,
    name: &'static str,
    source: Source,
    children: &mut [(&'static str, Child)],
    live_url: &mut Option<String>,
) -> bool {
    let o = run.o;
    let t = Instant::now();
    let mut ready = false;
    let wait = Duration::from_secs(15)
        + match name {
            "monitor" => Duration::from_secs_f64(o.live_wait_s.unwrap_or(0.0)),
            _ => Duration::ZERO,
        };
    while t.elapsed() < wait && !o.stop.load(Ordering::Relaxed) {
        if source == Source::Monitor && live_url.is_none() {
            // printed as soon as the monitor listens, before it waits for a viewer: the user
            // opens it in Foxglove while the run goes (or before it starts, with --live-wait)
            *live_url = bound_port(run).map(|port| print_live(o, port));
        }
        ears.scan();
        while let Some(e) = ears.next_event() {
            if e.source == source as u32 && e.kind == EventKind::Ready as u32 {
                ready = true;
                if source == Source::Monitor && live_url.is_none() {
                    *live_url = Some(print_live(o, e.value));
                }
            }
        }
        if ready
            || children
                .last_mut()
                .is_some_and(|c| c.1.try_wait().ok().flatten().is_some())
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    ready
}

/// The error of a child that did not report ready: it exited first, or the wait passed;
/// with what its log says.
fn not_ready(run: &Run, name: &'static str, children: &mut [(&'static str, Child)]) -> LaunchError {
    let exited = children
        .last_mut()
        .and_then(|c| c.1.try_wait().ok().flatten());
    // give a dying child the moment it needs to finish its log
    std::thread::sleep(Duration::from_millis(50));
    LaunchError::NotReady {
        name: what_is(name, &run.driver),
        how: match exited {
            Some(s) => format!("(it exited first, {s})"),
            None => "within 15 s".to_string(),
        },
        said: log_said(&run.log(name)),
    }
}

/// Print a line above the status line (or plainly, without one).
fn say(bar: &Option<ProgressBar>, msg: &str) {
    match bar {
        Some(b) => b.println(msg),
        None => flexhil_rt::errln!("{msg}"),
    }
}

/// Watch the running set every 50 ms until the run's length, Ctrl-C, or a dead process of
/// the loop: hear the events and samples, note deaths, restart the controller, say what
/// died outside the loop, update the status line.
fn watch(run: &Run, ids: &Registry, ears: &mut Listener, kids: &mut Children) {
    let o = run.o;
    let bar = o.status_line.then(|| {
        let b = ProgressBar::new_spinner();
        b.enable_steady_tick(Duration::from_millis(250));
        b
    });
    let t0 = Instant::now();
    while !o.stop.load(Ordering::Relaxed) && t0.elapsed().as_secs_f64() < run.duration_s {
        std::thread::sleep(Duration::from_millis(50));
        ears.scan();
        ears.drain_events();
        ears.drain_samples();
        for (name, c) in kids.list.iter_mut() {
            if !kids.died_early.contains(name) && c.try_wait().ok().flatten().is_some() {
                kids.died_early.push(name);
            }
        }
        restart_controller(run, ids, kids, t0, &bar);
        say_outside_deaths(kids, t0, &bar);
        if kids.died_early.iter().any(|n| !outside_loop(n)) {
            // let the survivors react as they would without a launcher (the drive's safe
            // action, the controller's watchdog) before they are stopped
            let t = Instant::now();
            while t.elapsed() < run.policy.watchdog + Duration::from_millis(100) {
                ears.drain_events();
                std::thread::sleep(Duration::from_millis(10));
            }
            break;
        }
        if let Some(b) = &bar {
            let (l, c) = (ears.latest, &ears.counts);
            b.set_message(format!(
                "{:6.1} s / {:.0} s   ticks {:>7}   misses {:>4}   safe {:>3}   f_n {:7.3} N   e1 {:+.2e} rad   e2 {:+.2e} rad",
                t0.elapsed().as_secs_f64(),
                run.duration_s,
                l.ticks,
                c.deadline_misses,
                c.safe_actions,
                l.force_n,
                l.e_rad[0],
                l.e_rad[1],
            ));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
}

/// A dead controller, with the restart policy on and restarts left: start a new one, from
/// the weights checkpoint if there is one.
fn restart_controller(
    run: &Run,
    ids: &Registry,
    kids: &mut Children,
    t0: Instant,
    bar: &Option<ProgressBar>,
) {
    let restart = &run.policy.restart;
    if !(kids.died_early.contains(&"controller")
        && restart.controller
        && kids.restarts.len() < restart.max_restarts as usize)
    {
        return;
    }
    let ckpt = run.out.join(flexhil_rt::run_files::CHECKPOINT);
    let extra: Vec<String> = if ckpt.exists() {
        vec!["--load-weights".into(), ckpt.display().to_string()]
    } else {
        Vec::new()
    };
    let started_ns = flexhil_rt::now_ns();
    let Ok(c) = spawn(run, ids, "controller", Some(&extra)) else {
        return;
    };
    if let Some(slot) = kids.list.iter_mut().find(|c| c.0 == "controller") {
        slot.1 = c;
    }
    kids.died_early.retain(|n| *n != "controller");
    kids.restarts.push(Restart {
        died_at_s: t0.elapsed().as_secs_f64(),
        // seen dead just now: the restart follows at once
        died_mono_ns: started_ns,
        from_checkpoint: !extra.is_empty(),
        ready_ms: None,
        back_in_loop_ms: None,
        started_ns,
    });
    say(
        bar,
        &format!(
            "warning: the controller died {:.1} s after the launch: restarted ({} of {}){}",
            t0.elapsed().as_secs_f64(),
            kids.restarts.len(),
            restart.max_restarts,
            if extra.is_empty() {
                ""
            } else {
                " from its weights checkpoint"
            }
        ),
    );
}

/// Say, once each, that a process outside the loop died: the run goes on without the shadow
/// or the monitor, and unrecorded without the recorder.
fn say_outside_deaths(kids: &mut Children, t0: Instant, bar: &Option<ProgressBar>) {
    for n in ["shadow", "monitor"] {
        if kids.died_early.contains(&n) && !kids.observers_lost.contains(&n) {
            kids.observers_lost.push(n);
            say(
                bar,
                &format!(
                    "warning: the {n} died {:.1} s after the launch: the run goes on without it",
                    t0.elapsed().as_secs_f64()
                ),
            );
        }
    }
    if kids.died_early.contains(&"recorder") && !kids.recorder_lost {
        kids.recorder_lost = true;
        say(
            bar,
            &format!(
                "warning: the recorder died {:.1} s after the launch: the run goes on unrecorded",
                t0.elapsed().as_secs_f64()
            ),
        );
    }
}

/// Stop the children in the reverse order: the clock first, then the controller, then the
/// recorder (it drains what is left). A child that failed says why in its log: its last
/// error line goes into the summary.
fn stop_all(
    run: &Run,
    children: Vec<(&'static str, Child)>,
    died_early: &[&'static str],
) -> Vec<ChildEnd> {
    let mut ends = Vec::new();
    for (name, mut c) in children.into_iter().rev() {
        let (status, killed) = stop_child(&mut c, Duration::from_secs(5));
        ends.push(ChildEnd {
            name,
            what: what_is(name, &run.driver),
            status,
            killed,
            died_early: died_early.contains(&name),
            reason: None,
        });
    }
    for e in &mut ends {
        if e.killed || e.died_early || !e.status.is_some_and(|s| s.success()) {
            e.reason = reason_of(&run.log(e.name));
        }
    }
    ends
}

/// Each restart's times to `Ready` and back in closed loop, from the events heard.
fn time_restarts(restarts: &mut [Restart], counts: &EventCounts) {
    for r in restarts {
        let after = |ts: &[u64]| {
            ts.iter()
                .find(|&&t| t > r.started_ns)
                .map(|t| (t - r.started_ns) as f64 * 1e-6)
        };
        r.ready_ms = after(&counts.controller_ready_ns);
        r.back_in_loop_ms = after(&counts.takeover_ns);
    }
}

/// What each process asked of the OS's real-time settings and got, from its log's
/// warnings, written to `realtime.json`.
fn write_realtime(run: &Run, ends: &[ChildEnd]) -> Result<Vec<flexhil_rt::RtStatus>, LaunchError> {
    let realtime: Vec<flexhil_rt::RtStatus> = ends
        .iter()
        .map(|e| {
            match run
                .policy
                .rt
                .iter()
                .find(|(n, _)| *n == e.name)
                .and_then(|r| r.1.as_ref())
            {
                Some(opts) => {
                    let log = std::fs::read_to_string(run.log(e.name)).unwrap_or_default();
                    flexhil_rt::RtStatus::from_log(e.name, opts, &log)
                }
                None => flexhil_rt::RtStatus::unknown(e.name),
            }
        })
        .map(|st| match st.process.as_str() {
            // a driver of any making says what it got in its report (the contract's record)
            "driver" => match driver_rt_record(&run.out) {
                Some(v) => st.with_report(&v),
                None => st,
            },
            _ => st,
        })
        .collect();
    let rt_path = run.out.join(files::REALTIME);
    std::fs::write(
        &rt_path,
        serde_json::to_string_pretty(&realtime).expect("statuses serialise"),
    )
    .map_err(|source| LaunchError::Io {
        path: rt_path,
        source,
    })?;
    Ok(realtime)
}

/// The `realtime` record of the driver's report (`timing-driver.json`), if it has one.
fn driver_rt_record(out: &Path) -> Option<serde_json::Value> {
    let mut v = read_json::<serde_json::Value>(&out.join(files::TIMING_DRIVER))?;
    Some(v.get_mut("realtime")?.take()).filter(|r| !r.is_null())
}

/// The recording, read back after the run; one the recorder did not finish has its
/// readable part saved to `run.recovered.mcap`.
struct RecordingState {
    /// What `run.mcap` (or its saved part) holds (`None`: no file).
    recording: Option<flexhil_runfolder::recording::Integrity>,
    /// Where the readable part of a cut recording was saved.
    recovered: Option<PathBuf>,
    /// Why saving it failed.
    recovery_failed: Option<String>,
}

impl RecordingState {
    /// Inspect the run folder's recording, and save what is readable of a cut one.
    fn check(out: &Path) -> Self {
        let mcap = out.join(files::RECORDING);
        let mut s = RecordingState {
            recording: flexhil_runfolder::recording::inspect(&mcap).ok(),
            recovered: None,
            recovery_failed: None,
        };
        if s.recording.as_ref().is_some_and(|i| !i.complete) {
            let fixed = out.join(files::RECOVERED);
            match flexhil_runfolder::recording::recover(&mcap, &fixed) {
                Ok(i) => {
                    s.recording = Some(i);
                    s.recovered = Some(fixed);
                }
                Err(e) => s.recovery_failed = Some(e.to_string()),
            }
        }
        s
    }
}

/// Ticks skipped as a recording's first and last sensor samples say (0 without one).
fn skipped_in(mcap: &Path) -> u64 {
    match flexhil_runfolder::recording::first_and_last::<SensorSample>(mcap, service::SENSOR) {
        Ok(Some((a, b))) => {
            (b.tick.saturating_sub(a.tick)).saturating_sub(b.seq.saturating_sub(a.seq))
        }
        _ => 0,
    }
}

/// What supervising the run saw of it, for its outcome.
struct Watched {
    /// How each child ended.
    ends: Vec<ChildEnd>,
    /// What the launcher heard.
    heard: Heard,
    /// The controller's restarts.
    restarts: Vec<Restart>,
    /// The children's warnings.
    warnings: Vec<String>,
    /// The live view's address.
    live_url: Option<String>,
    /// Stopped by Ctrl-C, SIGTERM or SIGHUP.
    interrupted: bool,
}

/// The outcome of a run that went: what supervising it saw, the real-time settings got, the
/// recording, and the reports the processes left in the run folder.
fn outcome(
    run: &Run,
    w: Watched,
    realtime: Vec<flexhil_rt::RtStatus>,
    rec: RecordingState,
) -> RunOutcome {
    let out = &run.out;
    let missing_reports: Vec<&'static str> = run
        .policy
        .expected_reports
        .iter()
        .copied()
        .filter(|f| read_json::<serde_json::Value>(&out.join(f)).is_none())
        .collect();
    let mut missing_reports = missing_reports;
    // a report that is there but does not read as what it should be is missing too
    for f in [files::RECORDER, files::FIGURES] {
        let there = read_json::<serde_json::Value>(&out.join(f)).is_some();
        let typed = match f {
            files::RECORDER => {
                read_json::<flexhil_runfolder::recorder_report::RecorderReport>(&out.join(f))
                    .is_some()
            }
            _ => read_json::<flexhil_scenario::figures::Figures>(&out.join(f)).is_some(),
        };
        if there && !typed && !missing_reports.contains(&f) {
            missing_reports.push(f);
        }
    }
    let timing: Vec<TimingReport> = [files::TIMING_DRIVER, files::TIMING_CONTROLLER]
        .iter()
        .filter_map(|f| read_json::<TimingReport>(&out.join(f)))
        .collect();
    RunOutcome {
        domain: run.domain.clone(),
        out: out.clone(),
        children: w.ends,
        timing,
        recorder: read_json(&out.join(files::RECORDER)),
        shadow: read_json(&out.join(flexhil_rt::run_files::SHADOW)),
        live_url: w.live_url,
        figures: read_json(&out.join(files::FIGURES)),
        recorded: run.o.record,
        leftover_files: Vec::new(),
        interrupted: w.interrupted,
        stop_signal: crate::stop_signals::stop_signal(),
        restarts: w.restarts,
        period_s: run.policy.period_s,
        parameter_lines: w.heard.counts.parameter_lines(
            w.heard.counts.t0_mono_ns,
            flexhil_scenario::config::Scenario::load(&out.join(flexhil_rt::run_files::CONFIG))
                .ok()
                .as_ref(),
        ),
        events: w.heard.counts,
        warnings: w.warnings,
        recording: rec.recording,
        recovered: rec.recovered,
        realtime,
        outsiders: w.heard.outsiders,
        operators: w.heard.operators,
        observers: w.heard.observers,
        identity: crate::outcome::Identity {
            strangers: w.heard.strangers,
            by_pid: w.heard.by_pid,
            hidden: w.heard.hidden,
        },
        left_with: Vec::new(),
        recovery_failed: rec.recovery_failed,
        missing_reports,
        disk_full: disk_full(out),
        driver_told_faults: told_faults(&out.join(files::DRIVER_LOG)),
    }
}
