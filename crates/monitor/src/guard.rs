//! The guard in front of the Foxglove server: it owns the live view's public listener, and
//! every connection passes it before the server sees a byte. The SDK's server (0.30) has no
//! setting for any of this: it takes viewer messages up to tungstenite's 64 MiB (in 16 MiB
//! frames), any number of viewers and of connections still in their handshake, with no
//! handshake timeout, its accept loop ends at the first error (a full fd table ends it for the
//! rest of the run), and it serves whoever connects. The guard
//!
//! - refuses another user's local process (HTTP 403: [`crate::peer`]);
//! - holds at most [`Limits::viewers`] viewers (HTTP 503 beyond) and [`Limits::handshakes`]
//!   connections in their handshake (HTTP 503 beyond), each handshake within
//!   [`Limits::handshake_timeout`] (HTTP 408 after it);
//! - reads every viewer frame's header and closes a viewer whose message would exceed
//!   [`Limits::message_bytes`] (close status 1009, "message too big") before the server
//!   buffers it;
//! - survives an exhausted fd table: it keeps one descriptor in reserve, and when `accept`
//!   fails for want of descriptors it frees it, takes the waiting connection, tells it 503 and
//!   closes it, and listens on; any other persistent failure is reported with its time;
//! - never lets the public listener take the table's last [`FD_MARGIN`] descriptors: a viewer
//!   being admitted needs two more (its connection to the server, and the server's side of
//!   it), and the server's own accept loop ends at its first failure, so a table filled by
//!   strangers would end the live view for the rest of the run.
//!
//! What it costs: one copy of each byte each way, on threads of small stacks at the monitor's
//! niceness; the server's own queue per viewer stays the bound on what a slow viewer holds.

use flexhil_runfolder::monitor_report::{Refusals, StoppedServing};
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The guard's caps.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Viewers served at once.
    pub viewers: usize,
    /// Connections in their handshake at once.
    pub handshakes: usize,
    /// The longest a connection may take to send its whole request.
    pub handshake_timeout: Duration,
    /// The largest message a viewer may send, bytes (a viewer sends subscriptions: a few
    /// hundred bytes each).
    pub message_bytes: u64,
}

/// The live view's caps.
pub const LIMITS: Limits = Limits {
    viewers: 8,
    handshakes: 16,
    handshake_timeout: Duration::from_secs(5),
    message_bytes: 1 << 20,
};

/// Descriptors at the top of the fd table the public listener leaves free, for the viewers it
/// admits (two each: the connection to the server and the server's accepted side).
pub const FD_MARGIN: u64 = 4;

/// The largest request head a viewer may send, bytes.
const MAX_HEAD: usize = 16 * 1024;
/// Each direction's copy buffer, bytes.
const COPY_BUF: usize = 64 * 1024;
/// The stack of each of the guard's threads (they copy bytes and parse frame headers).
const STACK: usize = 256 * 1024;

/// What the guard did, counted as it went.
#[derive(Debug, Default)]
pub struct Stats {
    viewers_now: AtomicUsize,
    handshakes_now: AtomicUsize,
    /// Viewers served, in all.
    pub viewers_served: AtomicU64,
    not_owner: AtomicU64,
    viewers_full: AtomicU64,
    handshakes_full: AtomicU64,
    handshake_timeouts: AtomicU64,
    message_too_big: AtomicU64,
    /// Times `accept` ran out of descriptors.
    pub fd_exhausted: AtomicU64,
    stopped: Mutex<Option<(Instant, String)>>,
}

impl Stats {
    /// The refusals so far.
    pub fn refusals(&self) -> Refusals {
        let n = |a: &AtomicU64| a.load(Ordering::Relaxed);
        Refusals {
            not_owner: n(&self.not_owner),
            viewers_full: n(&self.viewers_full),
            handshakes_full: n(&self.handshakes_full),
            handshake_timeouts: n(&self.handshake_timeouts),
            message_too_big: n(&self.message_too_big),
        }
    }

    /// When (after `since`) and why the listener stopped, if it did.
    pub fn stopped(&self, since: Instant) -> Option<StoppedServing> {
        let g = self.stopped.lock().unwrap_or_else(|e| e.into_inner());
        g.as_ref().map(|(t, reason)| StoppedServing {
            after_s: t.saturating_duration_since(since).as_secs_f64(),
            reason: reason.clone(),
        })
    }
}

/// The guard: the public listener, where the server listens, whose processes it serves.
pub struct Guard {
    /// The public listener.
    pub listener: TcpListener,
    /// The Foxglove server's address (in the monitor's own network when it could make one).
    pub inner: SocketAddr,
    /// The owner's user id.
    pub owner_uid: u32,
    /// The caps.
    pub limits: Limits,
    /// What it did.
    pub stats: Arc<Stats>,
}

/// A count held while a connection is in one state, released when it leaves it.
struct Held<'a>(&'a AtomicUsize);
impl Drop for Held<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// Take one of `cap` places of `n`, if one is free.
fn take(n: &AtomicUsize, cap: usize) -> Option<Held<'_>> {
    n.fetch_update(Ordering::Relaxed, Ordering::Relaxed, |v| {
        (v < cap).then_some(v + 1)
    })
    .ok()
    .map(|_| Held(n))
}

impl Guard {
    /// Accept connections until the process ends (or a failure that does not pass, which is
    /// recorded with its time).
    pub fn serve(self: Arc<Self>) {
        let mut reserve = std::fs::File::open("/dev/null").ok();
        let mut failing = 0u32;
        loop {
            match self.listener.accept() {
                Ok((s, _)) => {
                    failing = 0;
                    if near_fd_limit(&s) {
                        self.stats.fd_exhausted.fetch_add(1, Ordering::Relaxed);
                        refuse(&s, 503, "the live view is out of file descriptors");
                    } else {
                        self.clone().admit(s);
                    }
                }
                Err(e) if matches!(e.raw_os_error(), Some(libc::EMFILE | libc::ENFILE)) => {
                    self.stats.fd_exhausted.fetch_add(1, Ordering::Relaxed);
                    // free the reserve to take the waiting connection, tell it, close it
                    reserve.take();
                    let refused = self.listener.accept().map(|(s, _)| {
                        refuse(&s, 503, "the live view is out of file descriptors");
                    });
                    reserve = std::fs::File::open("/dev/null").ok();
                    // a backlog of waiting connections drains at once, one refusal each; only
                    // with nothing to refuse is there time to wait for a descriptor to free
                    if refused.is_err() {
                        std::thread::sleep(Duration::from_millis(10));
                    }
                }
                Err(e) => {
                    failing += 1;
                    // ECONNABORTED, EINTR, EPROTO, ENOBUFS, …: pass; a failure that stays
                    // for a second does not
                    if failing > 100 {
                        let mut g = self.stats.stopped.lock().unwrap_or_else(|e| e.into_inner());
                        *g = Some((
                            Instant::now(),
                            format!("accepting a connection failed: {e}"),
                        ));
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
        }
    }

    /// A new connection: its handshake on a thread of its own, if a place is free.
    fn admit(self: Arc<Self>, s: TcpStream) {
        let Some(held) = take(&self.stats.handshakes_now, self.limits.handshakes) else {
            self.stats.handshakes_full.fetch_add(1, Ordering::Relaxed);
            refuse(
                &s,
                503,
                "too many connections in their handshake; try again",
            );
            return;
        };
        std::mem::forget(held); // released by the thread
        let me = self.clone();
        let spawned = std::thread::Builder::new()
            .name("live-viewer".into())
            .stack_size(STACK)
            .spawn(move || {
                let held = Held(&me.stats.handshakes_now);
                me.handle(s, held);
            });
        if spawned.is_err() {
            self.stats.handshakes_now.fetch_sub(1, Ordering::Relaxed);
            self.stats.handshakes_full.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// One connection: its request within the handshake time, its user checked, a viewer's
    /// place taken, then its bytes both ways to and from the server.
    fn handle(&self, mut s: TcpStream, handshake: Held<'_>) {
        let Some((head, rest)) = self.read_head(&mut s) else {
            return;
        };
        if let Err(why) = self.check_user(&s) {
            self.stats.not_owner.fetch_add(1, Ordering::Relaxed);
            refuse(&s, 403, &why);
            return;
        }
        let Some(_viewer) = take(&self.stats.viewers_now, self.limits.viewers) else {
            self.stats.viewers_full.fetch_add(1, Ordering::Relaxed);
            let why = format!(
                "the live view serves at most {} viewers at once",
                self.limits.viewers
            );
            refuse(&s, 503, &why);
            return;
        };
        drop(handshake);
        let _ = s.set_read_timeout(None);
        let Ok(inner) = TcpStream::connect_timeout(&self.inner, Duration::from_secs(2)) else {
            refuse(&s, 503, "the live view's server did not answer");
            return;
        };
        self.stats.viewers_served.fetch_add(1, Ordering::Relaxed);
        self.relay(s, inner, &head, &rest);
    }

    /// The request head (to its blank line) and what came after it; `None`: refused (told
    /// why) or gone.
    fn read_head(&self, s: &mut TcpStream) -> Option<(Vec<u8>, Vec<u8>)> {
        let until = Instant::now() + self.limits.handshake_timeout;
        let mut buf = Vec::with_capacity(1024);
        let mut chunk = [0u8; 2048];
        loop {
            if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                let rest = buf.split_off(end + 4);
                return Some((buf, rest));
            }
            if buf.len() > MAX_HEAD {
                self.stats
                    .handshake_timeouts
                    .fetch_add(1, Ordering::Relaxed);
                refuse(s, 431, "the request head is over 16 KiB");
                return None;
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() || s.set_read_timeout(Some(left)).is_err() {
                self.stats
                    .handshake_timeouts
                    .fetch_add(1, Ordering::Relaxed);
                refuse(s, 408, "no whole request within the handshake time");
                return None;
            }
            match s.read(&mut chunk) {
                Ok(0) => return None,
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => {
                    self.stats
                        .handshake_timeouts
                        .fetch_add(1, Ordering::Relaxed);
                    refuse(s, 408, "no whole request within the handshake time");
                    return None;
                }
            }
        }
    }

    /// The owner's own local process, or a process of another host; refused: why.
    fn check_user(&self, s: &TcpStream) -> Result<(), String> {
        let (Ok(ours), Ok(peer)) = (s.local_addr(), s.peer_addr()) else {
            return Err("the connection's addresses could not be read".into());
        };
        match crate::peer::local_uid(ours, peer) {
            Some(uid) if uid == self.owner_uid => Ok(()),
            Some(uid) => Err(format!(
                "this live view serves its owner's processes only (user id {}); yours is {uid}",
                self.owner_uid
            )),
            // a loopback connection is always a local process's: one not found is refused
            None if peer.ip().is_loopback() => {
                Err("the connecting process's user could not be told".into())
            }
            None => Ok(()),
        }
    }

    /// Copy the server's bytes to the viewer on a thread, and the viewer's to the server
    /// here, each frame header checked against the message cap. Both threads share the two
    /// sockets (no clones: a clone is a descriptor, and a viewer must cost the fd table as
    /// little as it can).
    fn relay(&self, viewer: TcpStream, inner: TcpStream, head: &[u8], rest: &[u8]) {
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        std::thread::scope(|scope| {
            let copier = std::thread::Builder::new()
                .name("live-down".into())
                .stack_size(STACK)
                .spawn_scoped(scope, || {
                    down(&inner, &viewer);
                    let _ = done_tx.send(());
                });
            if copier.is_err() {
                return;
            }
            let mut frames = Frames::new(self.limits.message_bytes);
            let too_big = up(&viewer, &inner, head, rest, &mut frames);
            let _ = inner.shutdown(Shutdown::Both);
            if let Some(size) = too_big {
                self.stats.message_too_big.fetch_add(1, Ordering::Relaxed);
                // the server's last bytes out first, so that the close frame starts a frame
                let _ = done_rx.recv_timeout(Duration::from_secs(1));
                let why = format!(
                    "message of {} bytes or more: at most {} taken",
                    size, self.limits.message_bytes
                );
                let _ = (&viewer).write_all(&close_frame(1009, &why));
            }
            let _ = viewer.shutdown(Shutdown::Both);
        });
    }
}

/// The server's bytes to the viewer, until the server closes; a server that closes before
/// its answer is stopping at the run's end, and the viewer is told so.
fn down(mut from_inner: &TcpStream, mut to_viewer: &TcpStream) {
    let mut buf = vec![0u8; COPY_BUF];
    let mut answered = false;
    while let Ok(n) = from_inner.read(&mut buf) {
        if n == 0 || to_viewer.write_all(&buf[..n]).is_err() {
            break;
        }
        answered = true;
    }
    if !answered {
        refuse(to_viewer, 503, "the live view is stopping: the run ended");
    }
    // the server closed: the viewer's side ends too (still writable, for a close)
    let _ = to_viewer.shutdown(Shutdown::Read);
}

/// Whether a descriptor just taken sits in the table's last [`FD_MARGIN`] places (the
/// lowest free number is always the one given, so its number is the table's fill).
fn near_fd_limit(s: &TcpStream) -> bool {
    use std::os::fd::AsRawFd;
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct it is given.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) } != 0 {
        return false;
    }
    (s.as_raw_fd() as u64).saturating_add(FD_MARGIN) >= lim.rlim_cur
}

/// The viewer's bytes to the server (the head, what came after it, then its stream), until
/// either end closes; `Some(size)`: a message over the cap began (not forwarded).
fn up(
    mut viewer: &TcpStream,
    mut inner: &TcpStream,
    head: &[u8],
    rest: &[u8],
    frames: &mut Frames,
) -> Option<u64> {
    if inner.write_all(head).is_err() {
        return None;
    }
    if let Err(size) = frames.feed(rest) {
        return Some(size);
    }
    if inner.write_all(rest).is_err() {
        return None;
    }
    let mut buf = vec![0u8; COPY_BUF];
    loop {
        let n = match viewer.read(&mut buf) {
            Ok(0) | Err(_) => return None,
            Ok(n) => n,
        };
        if let Err(size) = frames.feed(&buf[..n]) {
            return Some(size);
        }
        if inner.write_all(&buf[..n]).is_err() {
            return None;
        }
    }
}

/// An HTTP answer with `why` as its body, and the connection closed.
fn refuse(mut s: &TcpStream, code: u16, why: &str) {
    let text = match code {
        403 => "Forbidden",
        408 => "Request Timeout",
        431 => "Request Header Fields Too Large",
        _ => "Service Unavailable",
    };
    let body = format!("{why}\n");
    let answer = format!(
        "HTTP/1.1 {code} {text}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n\
         Connection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = s.set_write_timeout(Some(Duration::from_millis(200)));
    // one write: the answer whole in one segment, for a client that reads once
    let _ = s.write_all(answer.as_bytes());
    let _ = s.shutdown(Shutdown::Both);
}

/// A server's close frame (unmasked) with a status and its reason (at most 123 bytes).
fn close_frame(code: u16, why: &str) -> Vec<u8> {
    let why = &why.as_bytes()[..why.len().min(123)];
    let mut f = vec![0x88, (2 + why.len()) as u8];
    f.extend_from_slice(&code.to_be_bytes());
    f.extend_from_slice(why);
    f
}

/// The frame headers of a viewer's WebSocket stream, read as the bytes pass: each message's
/// size (its frames' lengths summed, continuations included) against a cap, before its
/// payload arrives.
#[derive(Debug)]
pub struct Frames {
    cap: u64,
    head: [u8; 14],
    have: usize,
    payload_left: u64,
    message: u64,
}

impl Frames {
    /// Messages up to `cap` bytes.
    pub fn new(cap: u64) -> Self {
        Frames {
            cap,
            head: [0; 14],
            have: 0,
            payload_left: 0,
            message: 0,
        }
    }

    /// The header's length once its first two bytes are in: 2, the extended length, the mask.
    fn head_len(&self) -> usize {
        let ext = match self.head[1] & 0x7F {
            126 => 2,
            127 => 8,
            _ => 0,
        };
        let mask = if self.head[1] & 0x80 != 0 { 4 } else { 0 };
        2 + ext + mask
    }

    /// The next bytes of the stream; `Err(size)`: a message (or a control frame, over 125
    /// bytes) is `size` bytes long or more, over the cap.
    pub fn feed(&mut self, mut b: &[u8]) -> Result<(), u64> {
        while !b.is_empty() {
            if self.payload_left > 0 {
                let k = self.payload_left.min(b.len() as u64);
                self.payload_left -= k;
                b = &b[k as usize..];
                continue;
            }
            let need = if self.have < 2 { 2 } else { self.head_len() };
            let k = (need - self.have).min(b.len());
            self.head[self.have..self.have + k].copy_from_slice(&b[..k]);
            self.have += k;
            b = &b[k..];
            if self.have >= 2 && self.have == self.head_len() {
                self.frame_done()?;
            }
        }
        Ok(())
    }

    /// A whole header: its payload's length counted on the message it belongs to.
    fn frame_done(&mut self) -> Result<(), u64> {
        let h = &self.head;
        let len = match h[1] & 0x7F {
            126 => u16::from_be_bytes([h[2], h[3]]) as u64,
            127 => u64::from_be_bytes([h[2], h[3], h[4], h[5], h[6], h[7], h[8], h[9]]),
            n => n as u64,
        };
        let opcode = h[0] & 0x0F;
        self.have = 0;
        self.payload_left = len;
        if opcode >= 8 {
            // a control frame: 125 bytes at most, by the protocol; not part of a message
            return if len > 125 { Err(len) } else { Ok(()) };
        }
        self.message = if opcode == 0 {
            self.message.saturating_add(len)
        } else {
            len
        };
        if self.message > self.cap {
            Err(self.message)
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(fin: bool, opcode: u8, len: u64) -> Vec<u8> {
        let mut h = vec![(if fin { 0x80 } else { 0 }) | opcode];
        match len {
            0..=125 => h.push(0x80 | len as u8),
            126..=0xFFFF => {
                h.push(0x80 | 126);
                h.extend_from_slice(&(len as u16).to_be_bytes());
            }
            _ => {
                h.push(0x80 | 127);
                h.extend_from_slice(&len.to_be_bytes());
            }
        }
        h.extend_from_slice(&[1, 2, 3, 4]);
        h
    }

    #[test]
    fn messages_under_the_cap_pass_byte_by_byte_and_in_one_piece() {
        let mut stream = Vec::new();
        for len in [5u64, 300, 70_000] {
            stream.extend(header(true, 1, len));
            stream.extend(std::iter::repeat_n(b'x', len as usize));
        }
        stream.extend(header(true, 9, 4)); // a ping between messages
        stream.extend([0; 4]);
        let mut whole = Frames::new(1 << 20);
        assert_eq!(whole.feed(&stream), Ok(()));
        let mut bytes = Frames::new(1 << 20);
        for b in &stream {
            assert_eq!(bytes.feed(std::slice::from_ref(b)), Ok(()));
        }
    }

    #[test]
    fn a_message_over_the_cap_is_found_at_its_header_and_in_fragments() {
        let mut f = Frames::new(1 << 20);
        assert_eq!(f.feed(&header(true, 1, 48 << 20)), Err(48 << 20));
        // 48 MiB in 8 MiB fragments: refused at the first header past the cap
        let mut f = Frames::new(1 << 20);
        let mut g = header(false, 1, 512 << 10);
        g.extend(vec![0; 512 << 10]);
        assert_eq!(f.feed(&g), Ok(()));
        assert_eq!(
            f.feed(&header(false, 0, 8 << 20)),
            Err((8 << 20) + (512 << 10))
        );
        // an oversized control frame
        let mut f = Frames::new(1 << 20);
        assert_eq!(f.feed(&header(true, 8, 200)), Err(200));
    }

    #[test]
    fn a_close_frame_carries_its_status_and_a_short_reason() {
        let f = close_frame(1009, &"x".repeat(500));
        assert_eq!(&f[..4], &[0x88, 125, 0x03, 0xF1]);
        assert_eq!(f.len(), 127);
    }
}
