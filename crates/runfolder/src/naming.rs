//! Names of run folders: by the local date and time of the run's start, so that runs sort
//! by when they ran and never collide (`runs/2025-03-14_09-26-53`, then `…-2`, `…-3` for
//! runs started within the same second).

use std::path::{Path, PathBuf};

/// The local date and time of `unix_s` as `YYYY-MM-DD_HH-MM-SS`.
pub fn local_stamp(unix_s: i64) -> String {
    // SAFETY: localtime_r writes the broken-down time into the zeroed `tm` we own.
    let tm = unsafe {
        let mut tm: libc::tm = std::mem::zeroed();
        let t = unix_s as libc::time_t;
        libc::localtime_r(&t, &mut tm);
        tm
    };
    format!(
        "{:04}-{:02}-{:02}_{:02}-{:02}-{:02}",
        tm.tm_year + 1900,
        tm.tm_mon + 1,
        tm.tm_mday,
        tm.tm_hour,
        tm.tm_min,
        tm.tm_sec
    )
}

/// A wall-clock time (ns since 1970) as `YYYY-MM-DD HH:MM:SS.mmm UTC`.
pub fn utc_label(unix_ns: u64) -> String {
    let s = (unix_ns / 1_000_000_000) as i64;
    let ms = (unix_ns / 1_000_000) % 1000;
    let (y, m, d) = flexhil_rt::receipt::civil_date(s.div_euclid(86_400));
    let secs = s.rem_euclid(86_400);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{ms:03} UTC",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// Make a new folder, owner-only, under `parent` (made, owner-only, if missing) named by the
/// local date and time now (with `-2`, `-3` … when that name is taken) and return it.
pub fn new_dated_dir(parent: &Path) -> std::io::Result<PathBuf> {
    use std::os::unix::fs::DirBuilderExt;
    flexhil_rt::make_private_dir(parent)?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let stem = local_stamp(now);
    for n in 1.. {
        let name = if n == 1 {
            stem.clone()
        } else {
            format!("{stem}-{n}")
        };
        let dir = parent.join(name);
        match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    unreachable!("an unbounded range")
}
