//! The live view's lines of the summary, from the monitor's report (`monitor.json`) and how
//! the monitor ended: "served" only when it served to the end; when it stopped, when and why;
//! whom it refused; what it lost of its own intake; how it kept off the loop; and a warning
//! naming what beyond its owner could reach the run's streams.

use crate::outcome::ChildEnd;
use flexhil_runfolder::monitor_report::MonitorReport;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;

/// The summary's lines on the live view at `url`, from the run folder `out`'s report and the
/// monitor's end (`None`: it did not run).
pub(crate) fn lines(out: &Path, url: &str, end: Option<&ChildEnd>) -> Vec<String> {
    let path = out.join(flexhil_rt::run_files::MONITOR);
    let report = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<MonitorReport>(&t).ok());
    let Some(r) = report else {
        return vec![format!(
            "live view on {url}: not served to the end: {} and left no report",
            how_it_ended(end)
        )];
    };
    let mut v = vec![match &r.stopped_serving {
        None => format!(
            "live view was served on {url} to the end: at most {} at once, {} in all",
            viewers(r.viewers_max),
            r.viewers_served
        ),
        Some(s) => format!(
            "live view on {url} stopped serving {:.1} s after it was ready: {}",
            s.after_s, s.reason
        ),
    }];
    v.extend(refused(&r));
    v.push(format!(
        "live view: the monitor lost {} samples of its own intake (the recording is not \
         affected); peak memory {:.1} MiB; {}",
        r.samples_lost,
        r.peak_rss_kib as f64 / 1024.0,
        if r.posture.is_empty() {
            "no setting kept it off the loop".to_string()
        } else {
            r.posture.join(", ")
        }
    ));
    for p in &r.posture_refused {
        v.push(format!("warning: the live view runs without {p}"));
    }
    match &r.access.exposure {
        Some(e) => v.push(format!(
            "warning: the live view is not its owner's alone: {e}"
        )),
        None => v.push(format!(
            "live view: only processes of user id {} on this host could connect",
            r.access.owner_uid
        )),
    }
    v
}

/// `1 viewer`, `2 viewers`.
fn viewers(n: u64) -> String {
    format!("{n} viewer{}", if n == 1 { "" } else { "s" })
}

/// The refusals, each with the status the viewer was told; none: no line.
fn refused(r: &MonitorReport) -> Option<String> {
    let f = &r.refused;
    let parts: Vec<String> = [
        (f.not_owner, "of another user (HTTP 403)"),
        (f.viewers_full, "over the viewer cap (HTTP 503)"),
        (
            f.handshakes_full,
            "while its handshakes were full (HTTP 503)",
        ),
        (
            f.handshake_timeouts,
            "that sent no whole request in time (HTTP 408/431)",
        ),
        (
            f.message_too_big,
            "closed for a message over the cap (1009)",
        ),
        (
            r.fd_exhausted,
            "taken and closed when out of file descriptors (HTTP 503)",
        ),
    ]
    .iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{n} {what}"))
    .collect();
    (!parts.is_empty()).then(|| format!("live view refused connections: {}", parts.join(", ")))
}

/// How the monitor ended, in words.
fn how_it_ended(end: Option<&ChildEnd>) -> String {
    let Some(e) = end else {
        return "the monitor did not run".into();
    };
    match e.status {
        Some(s) if s.signal().is_some() => {
            let sig = s.signal().unwrap_or(0);
            let name = match sig {
                9 => " (SIGKILL)",
                15 => " (SIGTERM)",
                6 => " (SIGABRT)",
                11 => " (SIGSEGV)",
                _ => "",
            };
            format!("the monitor was killed by signal {sig}{name}")
        }
        Some(s) => format!("the monitor exited with {s}"),
        None => "the monitor could not be reaped".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn served_is_said_only_with_a_report_that_served_to_the_end() {
        let dir = tempfile::tempdir().unwrap();
        let killed = ChildEnd {
            name: "monitor",
            what: "monitor".into(),
            status: Some(std::process::ExitStatus::from_raw(9)),
            killed: false,
            died_early: true,
            reason: None,
        };
        let l = lines(dir.path(), "ws://127.0.0.1:1", Some(&killed));
        assert_eq!(l.len(), 1);
        assert!(l[0].contains("not served to the end"), "{l:?}");
        assert!(l[0].contains("SIGKILL"), "{l:?}");
        let mut r = MonitorReport {
            served_to_end: true,
            ..MonitorReport::default()
        };
        r.refused.viewers_full = 192;
        let write = |r: &MonitorReport| {
            std::fs::write(
                dir.path().join(flexhil_rt::run_files::MONITOR),
                serde_json::to_string(r).unwrap(),
            )
            .unwrap()
        };
        write(&r);
        let l = lines(dir.path(), "ws://127.0.0.1:1", None).join("\n");
        assert!(
            l.contains("was served on ws://127.0.0.1:1 to the end"),
            "{l}"
        );
        assert!(l.contains("192 over the viewer cap (HTTP 503)"), "{l}");
        r.stopped_serving = Some(flexhil_runfolder::monitor_report::StoppedServing {
            after_s: 2.0,
            reason: "accepting a connection failed".into(),
        });
        r.access.exposure = Some("it listens on 0.0.0.0:1".into());
        write(&r);
        let l = lines(dir.path(), "ws://127.0.0.1:1", None).join("\n");
        assert!(!l.contains("served on"), "{l}");
        assert!(l.contains("stopped serving 2.0 s after"), "{l}");
        assert!(
            l.contains("warning: the live view is not its owner's alone"),
            "{l}"
        );
    }
}
