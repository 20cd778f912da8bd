//! `mlockall` as the rig's real-time processes take it (`RtOptions::mlockall`): what is
//! mapped before is resident and locked; what is mapped later — a peer's shared memory, which
//! iceoryx2 maps inside the receive or send that first sees the peer, on the real-time
//! thread — is not faulted in whole when it is mapped, only page by page as it is touched;
//! and `lock_mapped_memory` faults in and locks what the process has mapped by then (its own
//! ports, before its loop). A process of its own: the lock is the whole process's.

use flexhil_rt::{apply, lock_mapped_memory, RtOptions};

const LEN: usize = 4 << 20;

fn page() -> usize {
    // SAFETY: sysconf has no preconditions.
    unsafe { libc::sysconf(libc::_SC_PAGESIZE) as usize }
}

/// A shared anonymous mapping (shared memory, as iceoryx2's segments are), untouched.
fn map() -> *mut u8 {
    // SAFETY: a fresh mapping of LEN bytes, checked below.
    let p = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            LEN,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    assert_ne!(
        p,
        libc::MAP_FAILED,
        "mmap: {}",
        std::io::Error::last_os_error()
    );
    p.cast()
}

/// Pages of the mapping resident in memory now.
fn resident(p: *mut u8) -> usize {
    let mut v = vec![0u8; LEN / page()];
    // SAFETY: p is a mapping of LEN bytes; v has one byte per page of it.
    let rc = unsafe { libc::mincore(p.cast(), LEN, v.as_mut_ptr()) };
    assert_eq!(rc, 0, "mincore: {}", std::io::Error::last_os_error());
    v.iter().filter(|&&b| b & 1 == 1).count()
}

#[test]
fn later_mappings_are_locked_as_touched_never_faulted_in_whole_when_mapped() {
    let pages = LEN / page();
    let before = map();
    let g = apply(&RtOptions {
        mlockall: true,
        ..RtOptions::default()
    })
    .unwrap();
    if !g.refused.is_empty() {
        eprintln!("mlockall refused here ({}): nothing to check", g.refused[0]);
        return;
    }
    assert_eq!(resident(before), pages, "mapped before the lock: resident");
    let later = map();
    assert_eq!(
        resident(later),
        0,
        "mapped after the lock: not faulted in whole"
    );
    // SAFETY: inside the mapping.
    unsafe { later.add(5 * page()).write_volatile(1) };
    assert_eq!(resident(later), 1, "the page touched, and only it");
    let own = map();
    lock_mapped_memory();
    assert_eq!(
        resident(own),
        pages,
        "lock_mapped_memory faults in what is mapped"
    );
    let after = map();
    assert_eq!(
        resident(after),
        0,
        "and later mappings are still locked only as touched"
    );
    for p in [before, later, own, after] {
        // SAFETY: each a mapping of LEN bytes made above.
        unsafe { libc::munmap(p.cast(), LEN) };
    }
}
