//! The spinning controller's wake-up plan (`[hil.controller_wait] mode = "spin"`).

use flexhil_rig::controller::spin_from_ns;

#[test]
fn a_spinning_controller_polls_a_window_before_the_next_sample() {
    // stamp 1 000 µs, period 1 ms, window 50 µs: poll from 1 950 µs
    assert_eq!(
        spin_from_ns(1_000_000, 1_020_000, 1_000_000, 50_000),
        1_950_000
    );
    // a late answer: the time is past already (no sleep)
    assert_eq!(
        spin_from_ns(1_000_000, 2_500_000, 1_000_000, 50_000),
        1_950_000
    );
}

#[test]
fn a_stamp_from_another_clock_cannot_put_it_to_sleep_beyond_a_period() {
    let now = 5_000_000;
    assert_eq!(
        spin_from_ns(u64::MAX, now, 1_000_000, 50_000),
        now + 1_000_000
    );
    assert_eq!(
        spin_from_ns(now * 1000, now, 100_000, 50_000),
        now + 100_000
    );
    // a stamp of zero: poll at once
    assert_eq!(spin_from_ns(0, now, 1_000_000, 50_000), 950_000);
}
