//! `report::Recorder`'s memory figures: each stage's peak is observed without resetting the
//! kernel's high-water mark, which outside tools (`time -v`) read too. One test in its own
//! process, so no other test's memory moves the resident set it watches.

use std::hint::black_box;
use std::time::Duration;

use lumatlas::report::{peak_rss_bytes, resident_bytes, Recorder, SAMPLE_INTERVAL};

/// Holds `bytes` of written (so resident) memory for a while, then frees it.
fn hold(bytes: usize) {
    let block = vec![1u8; bytes];
    std::thread::sleep(20 * SAMPLE_INTERVAL.max(Duration::from_millis(1)));
    black_box(&block);
}

#[test]
fn stage_peaks_leave_the_high_water_mark_alone() {
    if resident_bytes().is_none() {
        // No /proc/self/status: nothing to observe.
        return;
    }
    const BIG: usize = 128 << 20;
    let mut record = Recorder::start();
    record.stage("big", || hold(BIG));
    // Below the mark the big stage set: only the sampler sees it.
    record.stage("small", || hold(BIG / 4));
    let (big, small) = (record.peak_rss_bytes["big"], record.peak_rss_bytes["small"]);
    assert!(big >= BIG as u64, "big stage {big} B");
    assert!(
        small >= (BIG / 4) as u64 && small + (BIG / 2) as u64 <= big,
        "small stage {small} B, big {big} B"
    );
    // Resetting the mark per stage (clear_refs) would have left it at the small stage's level.
    assert!(peak_rss_bytes() >= big, "{} B now", peak_rss_bytes());
}
