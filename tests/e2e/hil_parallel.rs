//! Two HIL runs at once, each in its own domain, do not see each other.

use crate::common::*;

#[test]
fn two_runs_in_parallel_do_not_interfere() {
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<_> = ["p1", "p2"]
        .iter()
        .map(|tag| {
            let out = dir.path().join(tag);
            let d = domain(tag);
            let o2 = out.clone();
            let d2 = d.clone();
            let h = std::thread::spawn(move || run_in(&["--duration", "2", "--no-rt"], &d2, &o2));
            (d, out, h)
        })
        .collect();
    for (d, out, h) in runs {
        let o = h.join().unwrap();
        assert_completed(&o);
        let plant = report(&out, "timing-driver.json");
        let rec = report(&out, "recorder.json");
        let published = counter(&plant, "samples_published");
        let recorded = rec["streams"][0]["received"].as_u64().unwrap();
        // each recorder saw exactly its own plant's samples, not the other run's
        assert_eq!(recorded, published, "{d}");
        // the plant ticks until the launcher stops it, a little after the 2 s: a generous bound
        assert!(published > 1000 && published <= 2300, "{d}: {published}");
        assert_eq!(rec["total_gaps"], 0);
        assert!(shm_files(&d).is_empty());
    }
}
