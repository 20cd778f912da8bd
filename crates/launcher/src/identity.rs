//! The launcher's end of the run's identity links (`flexhil_wire::identity` says why and
//! how): a Unix datagram socket pair per child, declarations taken only from the process
//! the launcher started (the kernel's `SCM_CREDENTIALS`), each declared port named to every
//! other child before its owner is told it may use it.

use flexhil_wire::identity::{Message, MAX_MESSAGE};
use flexhil_wire::peers::pid_of;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

/// A process that wrote on a child's link and is not that child: a helper that inherited
/// it, or anyone else holding it. Its declarations were refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stranger {
    /// Its pid, as the kernel gave it.
    pub pid: u32,
    /// Its program and first arguments.
    pub program: String,
    /// Whose link it wrote on.
    pub link_of: &'static str,
}

/// One child's link.
struct ChildLink {
    name: &'static str,
    pid: u32,
    fd: OwnedFd,
    /// Ports it declared.
    ports: usize,
}

/// What the links carried.
#[derive(Default)]
struct State {
    links: Vec<ChildLink>,
    /// Declared ports, with their owner.
    ports: Vec<(u128, &'static str)>,
    /// The launcher's own ports.
    own: Vec<u128>,
    /// Children heard by their pid (they declared nothing by their `Ready`).
    by_pid: Vec<(u32, &'static str)>,
    strangers: Vec<Stranger>,
    /// Every child ever started: `(pid, name)`.
    started: Vec<(u32, &'static str)>,
}

/// The links of a run, served by a thread of their own.
pub(crate) struct Registry {
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Registry {
    /// Start serving links (none yet).
    pub fn start() -> Self {
        let state = Arc::new(Mutex::new(State::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (s, st) = (state.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("identity".into())
            .spawn(move || serve(&s, &st))
            .ok();
        Registry {
            state,
            stop,
            thread,
        }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A new socket pair: the launcher's end (credentials passed) and the child's (to be
    /// inherited by the child only: both are close-on-exec until the child's `pre_exec`).
    pub fn pair() -> std::io::Result<(OwnedFd, OwnedFd)> {
        let mut fds = [0 as RawFd; 2];
        // SAFETY: socketpair into an array of two descriptors, which we then own.
        let r = unsafe {
            libc::socketpair(
                libc::AF_UNIX,
                libc::SOCK_DGRAM | libc::SOCK_CLOEXEC,
                0,
                fds.as_mut_ptr(),
            )
        };
        if r != 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: the two descriptors socketpair just made.
        let (ours, theirs) =
            unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
        let on: libc::c_int = 1;
        // SAFETY: setsockopt with a c_int on our socket.
        unsafe {
            libc::setsockopt(
                ours.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_PASSCRED,
                (&on as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        Ok((ours, theirs))
    }

    /// Child `name` (pid `pid`) started with the other end of `ours`: it is told every port
    /// declared so far, then served (a restarted child replaces its predecessor's link).
    pub fn attach(&self, name: &'static str, pid: u32, ours: OwnedFd) {
        let mut st = self.lock();
        for (id, _) in &st.ports {
            send(ours.as_raw_fd(), Message::Hear(*id));
        }
        for id in &st.own {
            send(ours.as_raw_fd(), Message::Hear(*id));
        }
        for (p, _) in &st.by_pid {
            send(ours.as_raw_fd(), Message::HearPid(*p));
        }
        st.links.retain(|l| l.name != name);
        st.started.push((pid, name));
        st.links.push(ChildLink {
            name,
            pid,
            fd: ours,
            ports: 0,
        });
    }

    /// A port of the launcher itself (its own subscribers): part of the run.
    pub fn own(&self, id: u128) {
        let mut st = self.lock();
        st.own.push(id);
        for l in &st.links {
            send(l.fd.as_raw_fd(), Message::Hear(id));
        }
    }

    /// Child `name` said it is ready: if it declared no port (a driver written without the
    /// library), it is heard by its pid from now on. Whether it is.
    pub fn ready(&self, name: &'static str) -> bool {
        let mut st = self.lock();
        let Some(pid) = st
            .links
            .iter()
            .find(|l| l.name == name && l.ports == 0)
            .map(|l| l.pid)
        else {
            return false;
        };
        if !st.by_pid.iter().any(|(p, _)| *p == pid) {
            st.by_pid.push((pid, name));
            for l in st.links.iter().filter(|l| l.pid != pid) {
                send(l.fd.as_raw_fd(), Message::HearPid(pid));
            }
        }
        true
    }

    /// Whether port `origin` is the run's: declared by a child, the launcher's own, or of a
    /// child heard by its pid (or of a child that has declared nothing yet: its `Ready` must
    /// be heard to know that it never will).
    pub fn hears(&self, origin: u128) -> bool {
        let st = self.lock();
        let pid = pid_of(origin);
        st.ports.iter().any(|(id, _)| *id == origin)
            || st.own.contains(&origin)
            || st.by_pid.iter().any(|(p, _)| *p == pid)
            || st.links.iter().any(|l| l.ports == 0 && l.pid == pid)
    }

    /// The children heard by their pid.
    pub fn by_pid(&self) -> Vec<(u32, &'static str)> {
        self.lock().by_pid.clone()
    }

    /// The processes that wrote on a child's link and were refused.
    pub fn strangers(&self) -> Vec<Stranger> {
        self.lock().strangers.clone()
    }

    /// Which process of the run `pid` is (or was): `"launcher"` or a child's name.
    pub fn who(&self, pid: u32) -> Option<&'static str> {
        if pid == std::process::id() {
            return Some("launcher");
        }
        let st = self.lock();
        st.started.iter().find(|(p, _)| *p == pid).map(|(_, n)| *n)
    }
}

impl Drop for Registry {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The program of `pid` and its first arguments, at most 60 characters (`""`: unreadable).
pub fn program_of(pid: u32) -> String {
    let Ok(raw) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
        return String::new();
    };
    let mut words = raw
        .split(|b| *b == 0)
        .filter(|w| !w.is_empty())
        .map(|w| String::from_utf8_lossy(w).into_owned());
    let mut s = words
        .next()
        .map(|p| p.rsplit('/').next().unwrap_or(&p).to_string())
        .unwrap_or_default();
    for w in words {
        if s.len() + w.len() > 60 {
            s.push_str(" …");
            break;
        }
        s.push(' ');
        s.push_str(&w);
    }
    s
}

/// Send one message (without blocking: a child that does not read its link loses it).
fn send(fd: RawFd, m: Message) {
    let mut buf = [0u8; MAX_MESSAGE];
    let b = m.encode(&mut buf);
    // SAFETY: send of a buffer of the given length on a socket we hold.
    unsafe { libc::send(fd, b.as_ptr().cast(), b.len(), libc::MSG_DONTWAIT) };
}

/// Serve the links until told to stop: wait for a datagram on any of them, handle it.
fn serve(state: &Mutex<State>, stop: &AtomicBool) {
    while !stop.load(Ordering::Relaxed) {
        let mut polls: Vec<libc::pollfd> = {
            let st = state.lock().unwrap_or_else(|e| e.into_inner());
            st.links
                .iter()
                .map(|l| libc::pollfd {
                    fd: l.fd.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                })
                .collect()
        };
        if polls.is_empty() {
            std::thread::sleep(std::time::Duration::from_millis(5));
            continue;
        }
        // SAFETY: poll on our array of pollfds.
        let n = unsafe { libc::poll(polls.as_mut_ptr(), polls.len() as libc::nfds_t, 20) };
        if n <= 0 {
            continue;
        }
        let mut st = state.lock().unwrap_or_else(|e| e.into_inner());
        for p in polls.iter().filter(|p| p.revents & libc::POLLIN != 0) {
            while let Some((pid, m)) = receive(p.fd) {
                handle(&mut st, p.fd, pid, m);
            }
        }
    }
}

/// A declaration from the sender `pid` on link `fd`: taken from the child itself (named to
/// the others, then acknowledged), refused from anyone else (who is kept, named).
fn handle(st: &mut State, fd: RawFd, pid: u32, m: Option<Message>) {
    let Some(i) = st.links.iter().position(|l| l.fd.as_raw_fd() == fd) else {
        return;
    };
    let (name, child_pid) = (st.links[i].name, st.links[i].pid);
    if pid != child_pid {
        if !st.strangers.iter().any(|s| s.pid == pid) {
            st.strangers.push(Stranger {
                pid,
                program: program_of(pid),
                link_of: name,
            });
        }
        return;
    }
    let Some(Message::Port(id)) = m else {
        return;
    };
    st.links[i].ports += 1;
    if !st.ports.iter().any(|(p, _)| *p == id) {
        st.ports.push((id, name));
    }
    for l in st.links.iter().filter(|l| l.fd.as_raw_fd() != fd) {
        send(l.fd.as_raw_fd(), Message::Hear(id));
    }
    send(fd, Message::Ack(id));
}

/// One datagram waiting on `fd`, with its sender's pid as the kernel gives it (`None`:
/// nothing waiting). The message is `None` when it is not one of the link's.
fn receive(fd: RawFd) -> Option<(u32, Option<Message>)> {
    let mut buf = [0u8; 256];
    let mut iov = libc::iovec {
        iov_base: buf.as_mut_ptr().cast(),
        iov_len: buf.len(),
    };
    // aligned room for one ucred control message
    let mut control = [0u64; 8];
    // SAFETY: a zeroed msghdr is a valid empty one; its pointers are set to our buffers.
    let mut msg: libc::msghdr = unsafe { std::mem::zeroed() };
    msg.msg_iov = &mut iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.as_mut_ptr().cast();
    msg.msg_controllen = std::mem::size_of_val(&control);
    // SAFETY: recvmsg into the buffers msg points to, without blocking.
    let n = unsafe { libc::recvmsg(fd, &mut msg, libc::MSG_DONTWAIT) };
    if n < 0 {
        return None;
    }
    let mut pid = 0u32;
    // SAFETY: the control messages recvmsg wrote, walked with the libc macros.
    unsafe {
        let mut c = libc::CMSG_FIRSTHDR(&msg);
        while !c.is_null() {
            if (*c).cmsg_level == libc::SOL_SOCKET && (*c).cmsg_type == libc::SCM_CREDENTIALS {
                let cred: libc::ucred = std::ptr::read_unaligned(libc::CMSG_DATA(c).cast());
                pid = cred.pid as u32;
            }
            c = libc::CMSG_NXTHDR(&msg, c);
        }
    }
    Some((pid, Message::decode(&buf[..n as usize])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexhil_wire::identity::Message;

    fn recv_all(fd: RawFd) -> Vec<Message> {
        let mut out = Vec::new();
        let mut buf = [0u8; 64];
        loop {
            // SAFETY: recv into a stack buffer without blocking.
            let n = unsafe { libc::recv(fd, buf.as_mut_ptr().cast(), 64, libc::MSG_DONTWAIT) };
            if n <= 0 {
                return out;
            }
            out.extend(Message::decode(&buf[..n as usize]));
        }
    }

    fn send_port(fd: RawFd, id: u128) {
        let mut b = [0u8; MAX_MESSAGE];
        let m = Message::Port(id).encode(&mut b);
        // SAFETY: send on a socket we hold.
        unsafe { libc::send(fd, m.as_ptr().cast(), m.len(), 0) };
    }

    /// A port declared by the child is named to the other child before the declarer's
    /// acknowledgement; a child started later is told it at once; the same port declared
    /// by another process on the child's link is refused and its writer kept.
    #[test]
    fn a_declared_port_is_named_to_every_other_child_before_it_is_acknowledged() {
        let r = Registry::start();
        let me = std::process::id();
        let (a_ours, a_theirs) = Registry::pair().unwrap();
        let (b_ours, b_theirs) = Registry::pair().unwrap();
        r.attach("controller", me, a_ours);
        r.attach("driver", me + 1_000_000, b_ours);
        let id = ((me as u128) << 64) | 42;
        send_port(a_theirs.as_raw_fd(), id);
        let t = std::time::Instant::now();
        let mut acked = Vec::new();
        while acked.is_empty() && t.elapsed().as_secs() < 5 {
            std::thread::sleep(std::time::Duration::from_millis(5));
            acked = recv_all(a_theirs.as_raw_fd());
        }
        assert_eq!(acked, [Message::Ack(id)]);
        assert_eq!(recv_all(b_theirs.as_raw_fd()), [Message::Hear(id)]);
        assert!(r.hears(id));
        assert!(!r.hears(id + 1), "another port of the same pid");
        // the "driver" link's child is pid me+1e6: our declaration on it is a stranger's
        send_port(b_theirs.as_raw_fd(), id + 7);
        let t = std::time::Instant::now();
        while r.strangers().is_empty() && t.elapsed().as_secs() < 5 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let s = r.strangers();
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].pid, s[0].link_of), (me, "driver"));
        assert!(!r.hears(id + 7));
        // a child started now learns every port so far
        let (c_ours, c_theirs) = Registry::pair().unwrap();
        r.attach("recorder", me + 2_000_000, c_ours);
        assert_eq!(recv_all(c_theirs.as_raw_fd()), [Message::Hear(id)]);
        // the driver declared nothing: at its Ready it is heard by pid, and others are told
        assert!(r.ready("driver"));
        assert!(!r.ready("controller"), "it declared a port");
        assert!(r.hears(((me as u128 + 1_000_000) << 64) | 9));
        assert_eq!(
            recv_all(a_theirs.as_raw_fd()),
            [Message::HearPid(me + 1_000_000)]
        );
    }
}
