//! Who is at the other end of a TCP connection, by what the kernel says: a connection from a
//! process of this host (in this network namespace) has its own socket in `/proc/net/tcp` or
//! `/proc/net/tcp6`, with the local and remote addresses swapped, and the user id that made
//! it. No process can write that line; none can make a socket of another user's id.

use std::net::{IpAddr, SocketAddr};

/// The user id of the local process at the other end of the connection `ours` ↔ `peer`
/// (`ours`: this end's address); `None` when no socket of this host is that end (another
/// host's process, or one that has closed it already).
///
/// The tables read are the main thread's network's (`/proc/PID/net`: the thread group
/// leader's), where the public listener was made, also when the calling thread is in the
/// monitor's own network ([`crate::private_net`]).
pub fn local_uid(ours: SocketAddr, peer: SocketAddr) -> Option<u32> {
    let want = [
        (hex(peer, false), hex(ours, false)),
        (hex(peer, true), hex(ours, true)),
    ];
    let pid = std::process::id();
    for table in ["tcp", "tcp6"] {
        let Ok(text) = std::fs::read_to_string(format!("/proc/{pid}/net/{table}")) else {
            continue;
        };
        if let Some(uid) = find(&text, &want) {
            return Some(uid);
        }
    }
    None
}

/// The uid of the line whose local and remote addresses are one of `want`.
fn find(table: &str, want: &[(String, String); 2]) -> Option<u32> {
    table.lines().skip(1).find_map(|l| {
        let f: Vec<&str> = l.split_whitespace().collect();
        let (local, remote, uid) = (f.get(1)?, f.get(2)?, f.get(7)?);
        want.iter()
            .any(|(l, r)| l == local && r == remote)
            .then(|| uid.parse().ok())
            .flatten()
    })
}

/// An address as `/proc/net/tcp{,6}` prints it: each 32-bit word of the address in the
/// kernel's byte order as `%08X`, a colon, the port as `%04X`; `v6`: the table of IPv6
/// sockets (an IPv4 address there is `::ffff:a.b.c.d`).
fn hex(a: SocketAddr, v6: bool) -> String {
    let bytes: Vec<u8> = match (a.ip(), v6) {
        (IpAddr::V4(ip), false) => ip.octets().to_vec(),
        (IpAddr::V4(ip), true) => ip.to_ipv6_mapped().octets().to_vec(),
        (IpAddr::V6(ip), true) => ip.octets().to_vec(),
        (IpAddr::V6(ip), false) => match ip.to_ipv4_mapped() {
            Some(v4) => v4.octets().to_vec(),
            None => return String::new(),
        },
    };
    let mut s: String = bytes
        .chunks(4)
        .map(|w| format!("{:08X}", u32::from_ne_bytes([w[0], w[1], w[2], w[3]])))
        .collect();
    s.push_str(&format!(":{:04X}", a.port()));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_connection_of_this_process_is_found_with_this_processs_uid() {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let c = std::net::TcpStream::connect(l.local_addr().unwrap()).unwrap();
        let (s, peer) = l.accept().unwrap();
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        assert_eq!(local_uid(s.local_addr().unwrap(), peer), Some(me));
        drop(c);
        // the other end closed: no socket of this host is that end any more (or it lingers
        // in TIME_WAIT with uid 0, never as another user's)
        let other: SocketAddr = "127.0.0.1:1".parse().unwrap();
        assert_eq!(local_uid(s.local_addr().unwrap(), other), None);
    }

    #[test]
    fn addresses_read_as_the_kernel_prints_them() {
        let a: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        if cfg!(target_endian = "little") {
            assert_eq!(hex(a, false), "0100007F:1F90");
            assert_eq!(hex(a, true), "0000000000000000FFFF00000100007F:1F90");
        }
        let t = "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode\n   \
                 0: 0100007F:1F90 0100007F:D431 01 00000000:00000000 00:00000000 00000000  1000        0 12345 1";
        let want = [
            ("0100007F:1F90".to_string(), "0100007F:D431".to_string()),
            (String::new(), String::new()),
        ];
        assert_eq!(find(t, &want), Some(1000));
    }
}
