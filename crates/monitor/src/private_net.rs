//! A network of the monitor's own for the Foxglove server behind the guard: the calling
//! thread moves into a new network namespace (`unshare(CLONE_NEWNET)`) with its loopback up.
//! Sockets made there (the server's listener, the guard's connections to it) are reachable
//! from no other process; sockets made before (the guard's public listener) stay where they
//! were made. The threads this thread starts (the server's runtime, the guard's) inherit it;
//! the process's other threads (the iceoryx2 ports) do not.
//!
//! It takes `CAP_SYS_ADMIN` (root): without it the server listens on the host's loopback and
//! the report names the exposure.

/// Move the calling thread into a network namespace of its own and bring its loopback up;
/// why not, as the OS said it.
pub fn enter() -> Result<(), String> {
    // SAFETY: unshare changes the calling thread's namespaces only.
    if unsafe { libc::unshare(libc::CLONE_NEWNET) } != 0 {
        return Err(format!(
            "a network namespace of its own for the server: {}",
            std::io::Error::last_os_error()
        ));
    }
    loopback_up().map_err(|e| format!("the private loopback: {e}"))
}

/// `ip link set lo up`, as an ioctl on a socket of the new namespace.
fn loopback_up() -> std::io::Result<()> {
    // SAFETY: a socket, two ioctls on a zeroed ifreq naming "lo", and the socket closed.
    unsafe {
        let fd = libc::socket(libc::AF_INET, libc::SOCK_DGRAM | libc::SOCK_CLOEXEC, 0);
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        let mut req: libc::ifreq = std::mem::zeroed();
        for (i, b) in b"lo".iter().enumerate() {
            req.ifr_name[i] = *b as libc::c_char;
        }
        let mut rc = libc::ioctl(fd, libc::SIOCGIFFLAGS, &mut req);
        if rc == 0 {
            req.ifr_ifru.ifru_flags |= libc::IFF_UP as libc::c_short;
            rc = libc::ioctl(fd, libc::SIOCSIFFLAGS, &req);
        }
        let e = std::io::Error::last_os_error();
        libc::close(fd);
        if rc == 0 {
            Ok(())
        } else {
            Err(e)
        }
    }
}
