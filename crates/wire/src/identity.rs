//! The run's identities, vouched for by the kernel: whom a process of `flexhil run` hears is
//! the exact iceoryx2 ports the launcher names to it, over a socket only the two of them hold.
//!
//! A port's id (`{seconds, nanoseconds, pid, counter}`) is written by the process that made
//! it, so its pid proves nothing: a process in its own pid namespace, or under an
//! `LD_PRELOAD` shim, can carry any pid. What the kernel does vouch for is a file descriptor
//! that a process inherited from its parent, and the pid of whoever writes on a Unix socket
//! (`SCM_CREDENTIALS`). So the launcher gives each child one end of a Unix datagram socket
//! pair (its number in [`ENV`]), and:
//! 1. the child *declares* every port it makes, one datagram each (`port <id>`), and waits
//!    for the launcher's `ack <id>` before it uses the port;
//! 2. the launcher takes a declaration only from the very process it started (the sender's
//!    pid from the kernel; a helper that inherited the socket is refused and named), sends
//!    `hear <id>` to every other child, then the `ack`; a child started later gets every
//!    `hear` before it runs;
//! 3. a child hears a sample, command or event only when its publisher's id was named to it
//!    ([`Link::named`]); whatever was not named is an outsider, whatever its pid says.
//!
//! Because a port is announced to everyone before its owner uses it, a child that meets an
//! unknown publisher reads its socket once ([`Link::drain`]) and then knows. A driver that
//! declares nothing (one written against the contract without the library) is heard by its
//! pid (`hear-pid <pid>`, sent when its `Ready` came): forgeable, and the run's summary says
//! so.
//!
//! The threat model, plainly: other users are kept out by file ownership (the domain's
//! files are owner-only). Processes of the same user are kept out by this link, unless they
//! read or write the run's shared memory itself, as with any shared-memory middleware.

use std::os::fd::RawFd;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// The environment variable that carries the number of the child's end of its link.
pub const ENV: &str = "FLEXHIL_IDENTITY_FD";
/// Ports a process can be told to hear (the run's processes make about 30).
pub const MAX_PORTS: usize = 128;
/// Processes heard by their pid (drivers that declared nothing).
pub const MAX_PIDS: usize = 4;
/// How long a declaration waits for the launcher's acknowledgement.
pub const ACK_TIMEOUT: Duration = Duration::from_secs(5);
/// The longest message, bytes.
pub const MAX_MESSAGE: usize = 48;

/// One datagram of the link, in either direction (ASCII, one line without its newline).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// Child → launcher: "I made this port" (`port <32 hex digits>`).
    Port(u128),
    /// Launcher → child: "hear this port" (`hear <32 hex digits>`).
    Hear(u128),
    /// Launcher → child: "hear every port whose id says this pid" (`hear-pid <decimal>`): a
    /// driver that declared nothing.
    HearPid(u32),
    /// Launcher → child: "your port is announced to every process of the run"
    /// (`ack <32 hex digits>`).
    Ack(u128),
}

impl Message {
    /// The datagram's bytes, written into `buf`. No heap allocation.
    ///
    /// ```
    /// use flexhil_wire::identity::Message;
    /// let mut b = [0u8; 48];
    /// let m = Message::Hear(0xAB << 64);
    /// let bytes = m.encode(&mut b);
    /// assert_eq!(&bytes[..5], b"hear ");
    /// assert_eq!(bytes.len(), 5 + 32, "the id in 32 hex digits");
    /// assert_eq!(Message::decode(bytes), Some(m));
    /// assert_eq!(Message::decode(b"hear-pid 42"), Some(Message::HearPid(42)));
    /// assert_eq!(Message::decode(b"hear xyz"), None);
    /// ```
    pub fn encode<'a>(&self, buf: &'a mut [u8; MAX_MESSAGE]) -> &'a [u8] {
        let (word, id): (&[u8], Option<u128>) = match self {
            Message::Port(id) => (b"port ", Some(*id)),
            Message::Hear(id) => (b"hear ", Some(*id)),
            Message::Ack(id) => (b"ack ", Some(*id)),
            Message::HearPid(_) => (b"hear-pid ", None),
        };
        buf[..word.len()].copy_from_slice(word);
        let mut n = word.len();
        match (id, self) {
            (Some(id), _) => {
                for i in (0..32).rev() {
                    let d = ((id >> (i * 4)) & 0xF) as u8;
                    buf[n] = if d < 10 { b'0' + d } else { b'a' + d - 10 };
                    n += 1;
                }
            }
            (None, Message::HearPid(pid)) => n = push_decimal(buf, n, *pid),
            _ => {}
        }
        &buf[..n]
    }

    /// The message in a datagram (`None`: not one of the link's). No heap allocation.
    pub fn decode(b: &[u8]) -> Option<Message> {
        let b = b.strip_suffix(b"\n").unwrap_or(b);
        if let Some(d) = b.strip_prefix(b"hear-pid ") {
            return decimal(d).map(Message::HearPid);
        }
        let (word, hex) = b.split_at(b.iter().position(|&c| c == b' ')?);
        let id = hex32(&hex[1..])?;
        match word {
            b"port" => Some(Message::Port(id)),
            b"hear" => Some(Message::Hear(id)),
            b"ack" => Some(Message::Ack(id)),
            _ => None,
        }
    }
}

fn hex32(h: &[u8]) -> Option<u128> {
    if h.len() != 32 {
        return None;
    }
    let mut v: u128 = 0;
    for &c in h {
        let d = match c {
            b'0'..=b'9' => c - b'0',
            b'a'..=b'f' => c - b'a' + 10,
            b'A'..=b'F' => c - b'A' + 10,
            _ => return None,
        };
        v = (v << 4) | d as u128;
    }
    Some(v)
}

fn decimal(d: &[u8]) -> Option<u32> {
    if d.is_empty() {
        return None;
    }
    let mut v: u32 = 0;
    for &c in d {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add((c - b'0') as u32)?;
    }
    Some(v)
}

/// The process that created an iceoryx2 port (publisher, notifier, subscriber, listener) or
/// node, from its unique id's value.
#[inline]
pub fn pid_of(id_value: u128) -> u32 {
    (id_value >> 64) as u32
}

/// Write `v` in decimal into `buf` from `at`; the index after it. No heap allocation (`buf`
/// must have room for 10 digits).
pub(crate) fn push_decimal(buf: &mut [u8], at: usize, v: u32) -> usize {
    let mut digits = [0u8; 10];
    let (mut d, mut p) = (0, v);
    loop {
        digits[d] = b'0' + (p % 10) as u8;
        d += 1;
        p /= 10;
        if p == 0 {
            break;
        }
    }
    let mut n = at;
    while d > 0 {
        d -= 1;
        buf[n] = digits[d];
        n += 1;
    }
    n
}

/// The ports (and pids) a process was told to hear: append-only, lock-free, fixed size, so
/// the real-time paths may read it while another thread adds to it.
pub struct Named {
    hi: [AtomicU64; MAX_PORTS],
    lo: [AtomicU64; MAX_PORTS],
    ready: [AtomicBool; MAX_PORTS],
    reserved: AtomicUsize,
    pids: [AtomicU32; MAX_PIDS],
    acked_hi: [AtomicU64; 8],
    acked_lo: [AtomicU64; 8],
    acked_next: AtomicUsize,
}

impl Default for Named {
    fn default() -> Self {
        Named {
            hi: std::array::from_fn(|_| AtomicU64::new(0)),
            lo: std::array::from_fn(|_| AtomicU64::new(0)),
            ready: std::array::from_fn(|_| AtomicBool::new(false)),
            reserved: AtomicUsize::new(0),
            pids: std::array::from_fn(|_| AtomicU32::new(0)),
            acked_hi: std::array::from_fn(|_| AtomicU64::new(0)),
            acked_lo: std::array::from_fn(|_| AtomicU64::new(0)),
            acked_next: AtomicUsize::new(0),
        }
    }
}

impl Named {
    /// Whether port `id` was named (or its pid, for a driver heard by pid).
    #[inline]
    pub fn contains(&self, id: u128) -> bool {
        let n = self.reserved.load(Ordering::Acquire).min(MAX_PORTS);
        let (h, l) = ((id >> 64) as u64, id as u64);
        for i in 0..n {
            if self.ready[i].load(Ordering::Acquire)
                && self.lo[i].load(Ordering::Relaxed) == l
                && self.hi[i].load(Ordering::Relaxed) == h
            {
                return true;
            }
        }
        let pid = pid_of(id);
        pid != 0 && self.pids.iter().any(|p| p.load(Ordering::Acquire) == pid)
    }

    /// Name port `id` (a full list drops it: counted by the caller as not heard).
    pub fn add(&self, id: u128) {
        if self.contains(id) {
            return;
        }
        let i = self.reserved.fetch_add(1, Ordering::AcqRel);
        if i >= MAX_PORTS {
            return;
        }
        self.hi[i].store((id >> 64) as u64, Ordering::Relaxed);
        self.lo[i].store(id as u64, Ordering::Relaxed);
        self.ready[i].store(true, Ordering::Release);
    }

    /// Hear every port whose id says `pid`.
    pub fn add_pid(&self, pid: u32) {
        for p in &self.pids {
            if p.load(Ordering::Acquire) == pid
                || p.compare_exchange(0, pid, Ordering::AcqRel, Ordering::Acquire)
                    .is_ok()
            {
                return;
            }
        }
    }

    fn acked(&self, id: u128) {
        let i = self.acked_next.fetch_add(1, Ordering::AcqRel) % 8;
        self.acked_hi[i].store((id >> 64) as u64, Ordering::Relaxed);
        self.acked_lo[i].store(id as u64, Ordering::Release);
    }

    fn was_acked(&self, id: u128) -> bool {
        (0..8).any(|i| {
            self.acked_lo[i].load(Ordering::Acquire) == id as u64
                && self.acked_hi[i].load(Ordering::Relaxed) == (id >> 64) as u64
        })
    }
}

/// Why a port could not be declared.
#[derive(Debug, thiserror::Error)]
pub enum DeclareError {
    /// The datagram could not be sent.
    #[error("the identity link to flexhil run ({ENV}) refused the declaration: {0}")]
    Send(std::io::Error),
    /// No acknowledgement came.
    #[error(
        "flexhil run did not acknowledge this process's port within {} s on its identity link \
         ({ENV}): the launcher takes declarations only from the process it started",
        ACK_TIMEOUT.as_secs()
    )]
    NoAck,
}

/// This process's end of its link to the launcher.
pub struct Link {
    fd: RawFd,
    named: Named,
    /// Declarations are made one at a time (set-up only).
    declaring: Mutex<()>,
}

static LINK: OnceLock<Option<Link>> = OnceLock::new();

/// This process's link to `flexhil run`, if it was started by one ([`ENV`] names a Unix
/// datagram socket). Taken once: the descriptor is then closed on exec, so a program this
/// process starts does not inherit it.
pub fn link() -> Option<&'static Link> {
    LINK.get_or_init(|| {
        let fd: RawFd = std::env::var(ENV).ok()?.trim().parse().ok()?;
        is_datagram_socket(fd).then(|| {
            // SAFETY: fcntl on a descriptor this process holds.
            unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
            Link {
                fd,
                named: Named::default(),
                declaring: Mutex::new(()),
            }
        })
    })
    .as_ref()
}

fn is_datagram_socket(fd: RawFd) -> bool {
    let mut ty: libc::c_int = 0;
    let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: getsockopt into a c_int of the given length.
    let r = unsafe {
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_TYPE,
            (&mut ty as *mut libc::c_int).cast(),
            &mut len,
        )
    };
    r == 0 && ty == libc::SOCK_DGRAM
}

impl Link {
    /// Declare port `id` and wait for the launcher's acknowledgement (set-up only: it blocks
    /// up to [`ACK_TIMEOUT`]).
    pub fn declare(&self, id: u128) -> Result<(), DeclareError> {
        let _one = self.declaring.lock().unwrap_or_else(|e| e.into_inner());
        let mut buf = [0u8; MAX_MESSAGE];
        let m = Message::Port(id).encode(&mut buf);
        // SAFETY: send of a buffer of the given length on our socket.
        let r = unsafe { libc::send(self.fd, m.as_ptr().cast(), m.len(), 0) };
        if r < 0 {
            return Err(DeclareError::Send(std::io::Error::last_os_error()));
        }
        let t = Instant::now();
        while t.elapsed() < ACK_TIMEOUT {
            self.drain();
            if self.named.was_acked(id) {
                // a process hears its own ports too (its own events, recorded or shown)
                self.named.add(id);
                return Ok(());
            }
            let mut p = libc::pollfd {
                fd: self.fd,
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: poll on one pollfd.
            unsafe { libc::poll(&mut p, 1, 20) };
        }
        Err(DeclareError::NoAck)
    }

    /// Read every message waiting (non-blocking; no heap allocation): the ports named to
    /// this process, and the acknowledgements.
    pub fn drain(&self) {
        let mut buf = [0u8; MAX_MESSAGE];
        loop {
            // SAFETY: recv into a stack buffer of the given length, without blocking.
            let n = unsafe {
                libc::recv(
                    self.fd,
                    buf.as_mut_ptr().cast(),
                    buf.len(),
                    libc::MSG_DONTWAIT,
                )
            };
            if n <= 0 {
                return;
            }
            match Message::decode(&buf[..n as usize]) {
                Some(Message::Hear(id)) => self.named.add(id),
                Some(Message::HearPid(pid)) => self.named.add_pid(pid),
                Some(Message::Ack(id)) => self.named.acked(id),
                _ => {}
            }
        }
    }

    /// Whether the publisher `origin` was named to this process (no system call).
    #[inline]
    pub fn named(&self, origin: u128) -> bool {
        self.named.contains(origin)
    }
}

/// Declare a port this process made, when it runs under `flexhil run` (else nothing).
pub fn declare(id: u128) -> Result<(), DeclareError> {
    match link() {
        Some(l) => l.declare(id),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_reads_back_as_written() {
        let mut b = [0u8; MAX_MESSAGE];
        for m in [
            Message::Port(0),
            Message::Port(u128::MAX),
            Message::Hear(0x0123_4567_89ab_cdef_0011_2233_4455_6677),
            Message::Ack(7 << 64),
            Message::HearPid(0),
            Message::HearPid(u32::MAX),
        ] {
            let bytes = m.encode(&mut b).to_vec();
            assert!(bytes.len() <= MAX_MESSAGE);
            assert_eq!(Message::decode(&bytes), Some(m), "{bytes:?}");
        }
        assert_eq!(
            Message::decode(b"hear 0123456789abcdef0011223344556677\n"),
            Some(Message::Hear(0x0123_4567_89ab_cdef_0011_2233_4455_6677))
        );
        for bad in [
            &b"hear"[..],
            b"hear 12",
            b"port 0123456789abcdef0011223344556677ff",
            b"yell 0123456789abcdef0011223344556677",
            b"hear-pid -1",
            b"hear-pid 99999999999",
            b"",
        ] {
            assert_eq!(Message::decode(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn a_named_port_is_heard_and_no_other() {
        let n = Named::default();
        let id = |pid: u32, c: u32| ((c as u128) << 96) | ((pid as u128) << 64) | 7;
        assert!(!n.contains(id(10, 1)));
        n.add(id(10, 1));
        n.add(id(10, 1));
        assert!(n.contains(id(10, 1)));
        assert!(!n.contains(id(10, 2)), "the same pid, another port");
        n.add_pid(11);
        assert!(n.contains(id(11, 5)), "heard by pid");
        assert!(!n.contains(id(12, 5)));
        assert!(!n.contains(id(0, 5)), "pid 0 is nobody");
        for c in 0..(MAX_PORTS as u32 + 10) {
            n.add(id(20, c));
        }
        assert!(n.contains(id(20, 0)));
        assert!(
            !n.contains(id(20, MAX_PORTS as u32 + 5)),
            "a full list adds nothing"
        );
    }
}
