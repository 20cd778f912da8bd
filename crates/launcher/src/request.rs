//! The flags of `flexhil run` as the user typed them, checked into [`RunOptions`]: each flag
//! this crate owns is refused here with what is allowed, before anything starts.

use crate::RunOptions;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The longest `--live-wait`, s: the monitor's bound too (one constant, in `flexhil_rt`).
pub use flexhil_rt::limits::MAX_LIVE_WAIT_S;

/// `flexhil run`'s flags (the meaning of each: `flexhil run --help`).
#[derive(Debug, Clone, Default)]
pub struct RunFlags {
    /// `--config`.
    pub config: Option<PathBuf>,
    /// `--duration`, s.
    pub duration_s: Option<f64>,
    /// `--out`.
    pub out: Option<PathBuf>,
    /// `--domain`.
    pub domain: Option<String>,
    /// `--no-rt`.
    pub no_rt: bool,
    /// `--driver`, as typed.
    pub driver: Option<String>,
    /// `--no-record`.
    pub no_record: bool,
    /// `--shadow`.
    pub shadow: bool,
    /// `--live [ADDR:PORT]`.
    pub live: Option<String>,
    /// `--live-wait`, s.
    pub live_wait_s: Option<f64>,
}

/// A flag of `flexhil run` refused before the run starts (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum RunFlagError {
    /// `--live-wait` out of range.
    #[error("--live-wait {0}: allowed: 0 to {MAX_LIVE_WAIT_S} s")]
    LiveWait(f64),
    /// `--live` not an address the live view can listen on.
    #[error(
        "--live {addr}: {why}; allowed: ADDR:PORT, ADDR an IP address of this host or \
         localhost, PORT 0 to 65535 (0: any free one), e.g. 127.0.0.1:8765"
    )]
    Live {
        /// As typed.
        addr: String,
        /// What is wrong with it.
        why: String,
    },
    /// `--driver` without a program.
    #[error(transparent)]
    Driver(#[from] crate::driver_command::EmptyDriverCommand),
    /// `--duration` not a run length.
    #[error(transparent)]
    Duration(#[from] flexhil_rt::BadRunLength),
}

impl RunFlagError {
    /// 2: bad input.
    pub fn exit_code(&self) -> u8 {
        2
    }
}

impl RunFlags {
    /// The run's options: the flags checked, the processes found in `bin_dir`, the status
    /// line on, `stop` set by the caller's Ctrl-C handler.
    pub fn into_options(
        self,
        bin_dir: PathBuf,
        stop: Arc<AtomicBool>,
    ) -> Result<RunOptions, RunFlagError> {
        if let Some(w) = self
            .live_wait_s
            .filter(|w| !(w.is_finite() && (0.0..=MAX_LIVE_WAIT_S).contains(w)))
        {
            return Err(RunFlagError::LiveWait(w));
        }
        if let Some(a) = &self.live {
            check_live(a)?;
        }
        let driver = self
            .driver
            .as_deref()
            .map(crate::driver_command::split)
            .transpose()?;
        if let Some(d) = self.duration_s {
            flexhil_rt::check_run_s("--duration", d)?;
        }
        Ok(RunOptions {
            config: self.config,
            duration_s: self.duration_s,
            out: self.out,
            domain: self.domain,
            no_rt: self.no_rt,
            driver,
            bin_dir,
            status_line: true,
            record: !self.no_record,
            shadow: self.shadow,
            live: self.live,
            live_wait_s: self.live_wait_s,
            stop,
        })
    }
}

/// `--live ADDR:PORT` is an address of this host the live view can listen on: refused before
/// the run folder or the domain is made. The port is tried (bound and let go at once): one in
/// use is refused here too; the monitor binds it a moment later.
fn check_live(addr: &str) -> Result<(), RunFlagError> {
    let bad = |why: &str| RunFlagError::Live {
        addr: addr.to_string(),
        why: why.to_string(),
    };
    let (h, p) = addr.rsplit_once(':').ok_or_else(|| bad("no port"))?;
    let port: u16 = p
        .parse()
        .map_err(|_| bad("the port is not a number of 0 to 65535"))?;
    let host = h.trim_start_matches('[').trim_end_matches(']');
    if host != "localhost" && host.parse::<std::net::IpAddr>().is_err() {
        return Err(bad("the address is not an IP address"));
    }
    match std::net::TcpListener::bind((host, port)) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => {
            Err(bad("the port is in use by another program"))
        }
        Err(e) if e.kind() == std::io::ErrorKind::AddrNotAvailable => {
            Err(bad("the address is not one of this host's"))
        }
        Err(e) => Err(bad(&format!("it cannot be listened on ({e})"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_address_is_an_ip_address_of_this_host_with_a_free_port() {
        for bad in [
            "nonsense",
            "127.0.0.1",
            "127.0.0.1:99999",
            "999.1.1.1:80",
            ":80",
            "192.0.2.7:8765",
        ] {
            let e = check_live(bad).unwrap_err();
            assert!(e.to_string().contains("allowed: ADDR:PORT"), "{e}");
            assert_eq!(e.exit_code(), 2);
        }
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = taken.local_addr().unwrap().port();
        let e = check_live(&format!("127.0.0.1:{port}")).unwrap_err();
        assert!(e.to_string().contains("in use"), "{e}");
        for good in ["127.0.0.1:0", "localhost:0", "[::1]:0", "0.0.0.0:0"] {
            check_live(good).unwrap_or_else(|e| panic!("{good}: {e}"));
        }
    }

    fn options(f: RunFlags) -> Result<RunOptions, RunFlagError> {
        f.into_options(PathBuf::new(), Arc::new(AtomicBool::new(false)))
    }

    #[test]
    fn each_flag_the_launcher_owns_is_refused_with_what_is_allowed() {
        let bad = [
            RunFlags {
                live_wait_s: Some(-1.0),
                ..RunFlags::default()
            },
            RunFlags {
                driver: Some("  ".into()),
                ..RunFlags::default()
            },
            RunFlags {
                duration_s: Some(f64::NAN),
                ..RunFlags::default()
            },
        ];
        for f in bad {
            let e = options(f).unwrap_err();
            assert!(e.to_string().contains("allowed"), "{e}");
            assert_eq!(e.exit_code(), 2);
        }
        let o = options(RunFlags {
            driver: Some("python3 drive.py".into()),
            live_wait_s: Some(5.0),
            ..RunFlags::default()
        })
        .unwrap();
        assert_eq!(o.driver.unwrap(), ["python3", "drive.py"]);
        assert!(o.record && o.status_line);
    }
}

/// Why `flexhil run` ended in error: a flag refused (exit code 2), or the run not done (its
/// [`crate::LaunchError`]'s code).
#[derive(Debug, thiserror::Error)]
pub enum RunCommandError {
    /// A flag refused.
    #[error(transparent)]
    Flag(#[from] RunFlagError),
    /// The run could not be done.
    #[error(transparent)]
    Launch(#[from] crate::LaunchError),
}

impl RunCommandError {
    /// The refused flag's code, or the launch error's.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunCommandError::Flag(e) => e.exit_code(),
            RunCommandError::Launch(e) => e.exit_code(),
        }
    }
}

/// `flexhil run` as typed: SIGTERM and SIGHUP set `stop` too (the caller's Ctrl-C handler
/// sets it), the flags checked, the processes of `bin_dir` run and supervised.
pub fn run(
    flags: RunFlags,
    bin_dir: PathBuf,
    stop: Arc<AtomicBool>,
) -> Result<crate::RunOutcome, RunCommandError> {
    crate::note_stop_signals(stop.clone());
    let options = flags.into_options(bin_dir, stop)?;
    Ok(crate::run(&options)?)
}
