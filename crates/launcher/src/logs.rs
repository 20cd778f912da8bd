//! What the children's logs and reports say, read after the fact: why one failed, its
//! warnings, whether the driver wrote of a fault.

use std::path::Path;

/// A report of the run folder, `None` when missing or not whole.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(p: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
}

/// Why a failed child failed: the last line of its log that says `error` (else its last
/// line), at most 300 characters; `None` for an empty log (then the run folder's file system
/// being full is said, when it is).
pub(crate) fn reason_of(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let line = text
        .lines()
        .rev()
        .find(|l| l.contains("error"))
        .or_else(|| text.lines().rev().find(|l| !l.trim().is_empty()))
        .map(|l| l.trim().chars().take(300).collect::<String>());
    match line {
        Some(l) => Some(l),
        None if log.parent().is_some_and(disk_full) => Some(format!(
            "its log {} is empty: the run folder's file system is full",
            log.display()
        )),
        None => None,
    }
}

/// The file system holding `dir` has no space left for an unprivileged writer.
pub(crate) fn disk_full(dir: &Path) -> bool {
    flexhil_rt::free_bytes(dir) == Some(0)
}

/// What a log says, for a message: its last non-empty line, or that it is empty.
pub(crate) fn log_said(log: &Path) -> String {
    let last = std::fs::read_to_string(log).ok().and_then(|t| {
        t.lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(String::from)
    });
    match last {
        Some(l) => format!("last line of {}: {l:?}", log.display()),
        None => format!("its log {} is empty: it wrote nothing", log.display()),
    }
}

/// The warnings in a child's log, prefixed with its name.
pub(crate) fn warnings_of(name: &str, log: &Path) -> Vec<String> {
    std::fs::read_to_string(log)
        .map(|t| {
            t.lines()
                .filter(|l| l.contains("warning"))
                .map(|l| {
                    let l = l.trim();
                    let l = l.strip_prefix(&format!("{name}: ")).unwrap_or(l);
                    format!("{name}: {}", l.strip_prefix("warning: ").unwrap_or(l))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// A log with a line naming a fault.
pub(crate) fn told_faults(log: &Path) -> bool {
    std::fs::read_to_string(log)
        .is_ok_and(|t| t.lines().any(|l| l.to_ascii_lowercase().contains("fault")))
}
