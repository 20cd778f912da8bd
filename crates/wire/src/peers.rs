//! Whom a process of a run hears: only the processes the run's launcher started.
//!
//! A domain's services are open to every process of the user; a first-come binding can be
//! won by any of them that answers faster. `flexhil run` therefore tells each child its own
//! pid (`--launcher-pid P`) and gives it an identity link ([`crate::identity`]): a child
//! hears a sample only when its publisher's port was named to it on the link, before the
//! port's owner used it. A process set started by hand (a driver under `flexhil
//! check-driver`) opts out explicitly ([`Hearing::Anyone`], `--standalone`).
//!
//! Without a link (`--launcher-pid` given by hand), the rule falls back to the pid in the
//! publisher's iceoryx2 id: a `UniquePublisherId` is a `UniqueSystemId`, `{seconds,
//! nanoseconds, pid, counter}` as 4 × u32, so the pid is bits 64–95 of the id's value
//! ([`pid_of`]; a test pins it against iceoryx2's own `UniqueNodeId::pid`), and the process
//! must be `P` or descend from it (`/proc/<pid>/stat` up the parent chain, once per
//! publisher). That pid is the process's own claim (a pid namespace or an `LD_PRELOAD` shim
//! forges it): a cross-check, not an identity. The sample's origin comes from the connection
//! it arrived on, not from the payload. No heap allocation either way.

pub use crate::identity::pid_of;

/// Whom to hear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hearing {
    /// Only processes descended from the run's launcher (its pid).
    Run {
        /// The launcher's pid.
        launcher_pid: u32,
    },
    /// Anyone in the domain (a process set started by hand: `--standalone`).
    Anyone,
}

impl Hearing {
    /// From the command line: `--launcher-pid P`, or `--standalone`; exactly one.
    ///
    /// ```
    /// use flexhil_wire::peers::{Hearing, HearingError};
    ///
    /// let run = Hearing::from_args(Some(4242), false).unwrap();
    /// assert_eq!(run, Hearing::Run { launcher_pid: 4242 });
    /// assert_eq!(run.args(), ["--launcher-pid", "4242"], "what a launcher passes its child");
    /// assert_eq!(Hearing::from_args(None, true).unwrap(), Hearing::Anyone);
    /// let e = Hearing::from_args(None, false).unwrap_err();
    /// assert_eq!(e, HearingError::Neither, "a process started by hand says --standalone");
    /// assert!(e.to_string().contains("--standalone"));
    /// ```
    pub fn from_args(launcher_pid: Option<u32>, standalone: bool) -> Result<Self, HearingError> {
        match (launcher_pid, standalone) {
            (Some(_), true) => Err(HearingError::Both),
            (Some(0), false) => Err(HearingError::Pid),
            (Some(p), false) => Ok(Hearing::Run { launcher_pid: p }),
            (None, true) => Ok(Hearing::Anyone),
            (None, false) => Err(HearingError::Neither),
        }
    }

    /// The command-line form, for a launcher that starts a child.
    pub fn args(&self) -> Vec<String> {
        match self {
            Hearing::Run { launcher_pid } => {
                vec!["--launcher-pid".into(), launcher_pid.to_string()]
            }
            Hearing::Anyone => vec!["--standalone".into()],
        }
    }
}

/// Why `--launcher-pid` / `--standalone` were refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HearingError {
    /// Neither was given.
    #[error(
        "say whom to hear: --launcher-pid PID (flexhil run passes its own) or --standalone \
         (a process set started by hand: the first controller to answer is heard)"
    )]
    Neither,
    /// Both were given.
    #[error("--launcher-pid and --standalone: allowed: one of them")]
    Both,
    /// Pid 0.
    #[error("--launcher-pid 0: allowed: the pid of a running flexhil run")]
    Pid,
}

/// The parent of `pid` (`None`: no such process, or unreadable). No heap allocation.
pub fn parent_of(pid: u32) -> Option<u32> {
    // "/proc/<pid>/stat" in a stack buffer
    let mut path = [0u8; 32];
    let mut n = 0;
    for b in b"/proc/" {
        path[n] = *b;
        n += 1;
    }
    n = crate::identity::push_decimal(&mut path, n, pid);
    for b in b"/stat\0" {
        path[n] = *b;
        n += 1;
    }
    let mut buf = [0u8; 512];
    // SAFETY: a NUL-terminated path and a buffer of the given length, both on the stack.
    let len = unsafe {
        let fd = libc::open(path.as_ptr().cast(), libc::O_RDONLY | libc::O_CLOEXEC);
        if fd < 0 {
            return None;
        }
        let r = libc::read(fd, buf.as_mut_ptr().cast(), buf.len());
        libc::close(fd);
        r
    };
    if len <= 0 {
        return None;
    }
    parse_ppid(&buf[..len as usize])
}

/// The 4th field of `/proc/<pid>/stat` ("pid (comm) state ppid …"; `comm` may hold spaces
/// and parentheses, so the fields are counted after the last `)`).
fn parse_ppid(stat: &[u8]) -> Option<u32> {
    let close = stat.iter().rposition(|&b| b == b')')?;
    let mut fields = stat[close + 1..]
        .split(|&b| b == b' ')
        .filter(|f| !f.is_empty());
    let _state = fields.next()?;
    let ppid = fields.next()?;
    let mut v: u32 = 0;
    for &b in ppid {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add((b - b'0') as u32)?;
    }
    Some(v)
}

/// `pid` is `ancestor` or one of its descendants (now). No heap allocation.
pub fn descends_from(pid: u32, ancestor: u32) -> bool {
    let mut p = pid;
    for _ in 0..64 {
        if p == ancestor {
            return true;
        }
        match parent_of(p) {
            Some(q) if q > 0 && q != p => p = q,
            _ => return false,
        }
    }
    false
}

/// The verdicts of a process about the publishers it received from: heard (a process of the
/// run) or not. Fixed size, no heap allocation: the real-time paths call [`Peers::hears`] on
/// every sample.
#[derive(Debug, Clone)]
pub struct Peers {
    hearing: Hearing,
    seen: [(u128, bool); 16],
    len: usize,
    next: usize,
    /// The last publisher heard (the fast path: one comparison per sample).
    last_heard: Option<u128>,
    /// The pid of the last publisher not heard.
    last_outsider_pid: u32,
    /// When the identity link was last read for an unknown publisher, ns.
    last_look_ns: u64,
}

impl Peers {
    /// Verdicts under `hearing`.
    pub fn new(hearing: Hearing) -> Self {
        Peers {
            hearing,
            seen: [(0, false); 16],
            len: 0,
            next: 0,
            last_heard: None,
            last_outsider_pid: 0,
            last_look_ns: 0,
        }
    }

    /// Whom this process hears.
    pub fn hearing(&self) -> Hearing {
        self.hearing
    }

    /// Whether a sample from the publisher `origin` (its unique id's value) is heard. Under
    /// `flexhil run` (an identity link): only a port the launcher named ([`crate::identity`]);
    /// without one, by the pid in the id and `/proc` ancestry (forgeable: a cross-check).
    #[inline]
    pub fn hears(&mut self, origin: u128) -> bool {
        let Hearing::Run { launcher_pid } = self.hearing else {
            return true;
        };
        if self.last_heard == Some(origin) {
            return true;
        }
        let verdict = match crate::identity::link() {
            Some(link) => self.named(link, origin),
            None => self.by_ancestry(origin, launcher_pid),
        };
        if verdict {
            self.last_heard = Some(origin);
        } else {
            self.last_outsider_pid = pid_of(origin);
        }
        verdict
    }

    /// A port the launcher named. A port is named to every process before its owner uses
    /// it, so an unknown one needs one look at the link; the look is repeated at most once
    /// a millisecond (a driver heard by its pid is named only once its `Ready` came).
    #[inline]
    fn named(&mut self, link: &crate::identity::Link, origin: u128) -> bool {
        if link.named(origin) {
            return true;
        }
        let now = flexhil_rt::now_ns();
        if now.saturating_sub(self.last_look_ns) < 1_000_000 {
            return false;
        }
        self.last_look_ns = now;
        link.drain();
        link.named(origin)
    }

    /// By the pid in the id and the `/proc` parent chain, each verdict cached.
    fn by_ancestry(&mut self, origin: u128, launcher_pid: u32) -> bool {
        match self.seen[..self.len].iter().find(|(id, _)| *id == origin) {
            Some((_, v)) => *v,
            None => {
                let v = descends_from(pid_of(origin), launcher_pid);
                // a full table forgets its oldest verdict (at most 4 publishers per service
                // are alive at once; old ones are dead ports)
                self.seen[self.next] = (origin, v);
                self.next = (self.next + 1) % self.seen.len();
                self.len = (self.len + 1).min(self.seen.len());
                v
            }
        }
    }

    /// The pid of the last publisher that was not heard (0: none yet).
    pub fn last_outsider_pid(&self) -> u32 {
        self.last_outsider_pid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pid_is_read_from_an_iceoryx2_id_as_iceoryx2_itself_reads_it() {
        let d = format!("pe{}", std::process::id());
        let node = crate::ports::node(&d, "peers").unwrap();
        let p =
            crate::ports::publisher::<crate::EventSample>(&node, crate::service::EVENTS).unwrap();
        let me = std::process::id();
        assert_eq!(pid_of(p.id().value()), me);
        let official = node
            .id()
            .pid::<iceoryx2::prelude::ipc::Service>()
            .unwrap()
            .value() as u32;
        assert_eq!(pid_of(node.id().value()), official);
        assert_eq!(official, me);
        drop((p, node));
        crate::domain::clean(&d).unwrap();
    }

    #[test]
    fn a_process_descends_from_its_ancestors_only() {
        let me = std::process::id();
        let parent = parent_of(me).unwrap();
        assert_eq!(parent, std::os::unix::process::parent_id());
        assert!(descends_from(me, me));
        assert!(descends_from(me, parent));
        assert!(descends_from(me, 1), "every process descends from init");
        let child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        assert!(descends_from(child.id(), me));
        assert!(
            !descends_from(me, child.id()),
            "a parent is no child of its child"
        );
        let mut child = child;
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(!descends_from(child.id(), me), "a reaped process is gone");
        assert_eq!(parse_ppid(b"12 (a) b) c) S 34 12 12"), Some(34));
        assert_eq!(parse_ppid(b"12 (x"), None);
    }

    #[test]
    fn peers_hear_the_run_and_remember_their_verdicts() {
        let me = std::process::id();
        let id = |pid: u32, c: u32| ((c as u128) << 96) | ((pid as u128) << 64) | 7;
        let mut p = Peers::new(Hearing::Run {
            launcher_pid: std::os::unix::process::parent_id(),
        });
        assert!(p.hears(id(me, 1)));
        assert!(p.hears(id(me, 1)));
        // pid 1 is no descendant of our parent (unless the parent is init itself)
        if std::os::unix::process::parent_id() != 1 {
            assert!(!p.hears(id(1, 2)));
            assert_eq!(p.last_outsider_pid(), 1);
        }
        for c in 0..40 {
            p.hears(id(me, 100 + c));
        }
        assert!(p.hears(id(me, 1)));
        let mut any = Peers::new(Hearing::Anyone);
        assert!(any.hears(id(1, 2)));
        assert_eq!(Hearing::from_args(None, false), Err(HearingError::Neither));
        assert_eq!(
            Hearing::from_args(Some(5), false).unwrap().args(),
            ["--launcher-pid", "5"]
        );
        assert_eq!(Hearing::from_args(None, true), Ok(Hearing::Anyone));
        assert!(Hearing::from_args(Some(5), true).is_err());
    }
}
