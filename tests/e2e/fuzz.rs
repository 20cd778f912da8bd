//! A bounded, seeded fuzz suite of the command line (it runs with every `cargo test`, so in
//! CI): scenario files mutated (numbers to ±1e308, NaN, ∞, strings, tables; keys deleted or
//! repeated; truncation; stray bytes) through `flexhil sim` and `flexhil run` — no panic, no
//! hang, exit 0, 2 or 3 only; run folders damaged (empty, truncated, bit flips, garbage; the
//! recording, the scenario, the reports, the weights) through `report`, `replay`, `export`
//! and `recover` — no panic, no abort, exit 0, 1 or 2, and a failure names the file.
//! Each test prints its counts of cases and exit codes.

use crate::common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// xorshift64*: the same cases on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values a key is set to: extremes, non-numbers, other types.
const VALUES: [&str; 22] = [
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "1e-308",
    "5e-324",
    "12345678901234567890",
    "-9223372036854775808",
    "\"a string\"",
    "\"\"",
    "true",
    "{ a = 1 }",
    "[1, 2, 3]",
    "[]",
    "[[1.0, 2.0], [3.0]]",
    "[nan, inf]",
    "1e20",
    "0.5",
    "\"rnn\"",
];

/// One mutation of the scenario `base`: its bytes and what was done.
fn mutate(base: &str, rng: &mut Rng) -> (Vec<u8>, String) {
    let lines: Vec<&str> = base.lines().collect();
    let keys: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].trim_start();
            !l.starts_with('#') && !l.starts_with('[') && l.contains('=')
        })
        .collect();
    let tables: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].trim_start().starts_with('['))
        .collect();
    let join = |v: Vec<String>| v.join("\n").into_bytes();
    let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    match rng.below(7) {
        0 | 1 => {
            // one value, or three, replaced
            let mut v = own(&lines);
            let mut what = Vec::new();
            for _ in 0..(1 + 2 * rng.below(2)) {
                let i = keys[rng.below(keys.len())];
                let key = v[i].split('=').next().unwrap_or("").trim().to_string();
                let val = VALUES[rng.below(VALUES.len())];
                v[i] = format!("{key} = {val}");
                what.push(format!("{key} = {val}"));
            }
            (join(v), format!("set {}", what.join(", ")))
        }
        2 => {
            let i = keys[rng.below(keys.len())];
            let mut v = own(&lines);
            let what = format!("deleted {}", v[i].trim());
            v.remove(i);
            (join(v), what)
        }
        3 => {
            let i = keys[rng.below(keys.len())];
            let mut v = own(&lines);
            v.insert(i + 1, v[i].clone());
            (join(v), format!("repeated {}", lines[i].trim()))
        }
        4 => {
            let at = rng.below(base.len());
            (
                base.as_bytes()[..at].to_vec(),
                format!("truncated at byte {at}"),
            )
        }
        5 => {
            let mut b = base.as_bytes().to_vec();
            let at = rng.below(b.len());
            let n = 1 + rng.below(8);
            let stray: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            b.splice(at..at, stray.iter().copied());
            (b, format!("{n} stray bytes at {at}: {stray:02x?}"))
        }
        _ => {
            // a table repeated, or a key moved under another table
            let mut v = own(&lines);
            let t = tables[rng.below(tables.len())];
            if rng.below(2) == 0 {
                v.push(lines[t].to_string());
                (join(v), format!("repeated table {}", lines[t].trim()))
            } else {
                let k = keys[rng.below(keys.len())];
                v.push(lines[t].to_string());
                v.push(lines[k].to_string());
                (
                    join(v),
                    format!("{} under {}", lines[k].trim(), lines[t].trim()),
                )
            }
        }
    }
}

/// Run `flexhil ARGS` with a time limit: (exit code, or None if killed by a signal; stdout;
/// stderr). A process still running at the limit is a hang: killed, and the case fails.
fn run_bounded(args: &[&str], limit: Duration, what: &str) -> (Option<i32>, String, String) {
    let mut c = Command::new(bin("flexhil"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("flexhil starts");
    // read the pipes on threads (a full pipe must not look like a hang)
    let mut so = c.stdout.take().unwrap();
    let mut se = c.stderr.take().unwrap();
    let ho = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut so, &mut s);
        s
    });
    let he = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut se, &mut s);
        s
    });
    let t = Instant::now();
    let status = loop {
        if let Some(s) = c.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > limit {
            let _ = c.kill();
            let _ = c.wait();
            panic!("hang: flexhil {args:?} still running after {limit:?} ({what})");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (status.code(), ho.join().unwrap(), he.join().unwrap())
}

fn tally(counts: &mut BTreeMap<String, u64>, cmd: &str, code: Option<i32>) {
    let k = format!(
        "{cmd} exit {}",
        code.map_or("signal".into(), |c| c.to_string())
    );
    *counts.entry(k).or_insert(0) += 1;
}

#[test]
fn mutated_scenarios_through_sim_and_run_never_panic_hang_or_fail() {
    let base = std::fs::read_to_string(root().join("config/default.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x5eed_0018);
    let mut counts = BTreeMap::new();
    const SIM_CASES: usize = 600;
    const RUN_CASES: usize = 16;
    for case in 0..SIM_CASES + RUN_CASES {
        let (bytes, what) = mutate(&base, &mut rng);
        let cfg = dir.path().join(format!("case{case}.toml"));
        std::fs::write(&cfg, &bytes).unwrap();
        let cfg_s = cfg.to_str().unwrap().to_string();
        let (cmd, code, out, err) = if case < SIM_CASES {
            // a third with the scenario's own duration (a mutated run.duration_s counts)
            let mut args = vec!["sim", "--config", &cfg_s];
            if case % 3 != 0 {
                args.extend(["--duration", "0.5"]);
            }
            let (code, out, err) = run_bounded(&args, Duration::from_secs(120), &what);
            ("sim", code, out, err)
        } else {
            let d = domain(&format!("fz{case}"));
            let run_dir = dir.path().join(format!("run{case}"));
            let args = [
                "run",
                "--config",
                &cfg_s,
                "--duration",
                "0.3",
                "--no-rt",
                "--domain",
                &d,
                "--out",
                run_dir.to_str().unwrap(),
            ];
            let (code, out, err) = run_bounded(&args, Duration::from_secs(120), &what);
            assert!(shm_files(&d).is_empty(), "{what}: left {:?}", shm_files(&d));
            ("run", code, out, err)
        };
        tally(&mut counts, cmd, code);
        assert!(
            !err.contains("panicked") && !out.contains("panicked"),
            "{cmd} panicked on a scenario with {what}:\n{err}"
        );
        assert!(
            matches!(code, Some(0) | Some(2) | Some(3)),
            "{cmd} exit {code:?} on a scenario with {what}:\n{out}\n{err}"
        );
        if code == Some(2) {
            assert!(
                err.contains("error"),
                "{cmd}: refused without saying why ({what}):\n{err}"
            );
        }
    }
    eprintln!(
        "fuzz (seed 0x5eed0018): {SIM_CASES} scenarios through sim, {RUN_CASES} through run: {counts:?}"
    );
    assert!(counts.keys().any(|k| k == "sim exit 0") && counts.keys().any(|k| k == "sim exit 2"));
}

/// Damage kinds of one file.
fn damage(bytes: &[u8], rng: &mut Rng) -> (Vec<u8>, String) {
    let mut b = bytes.to_vec();
    match rng.below(6) {
        0 => (Vec::new(), "emptied".into()),
        1 | 2 => {
            let at = rng.below(b.len().max(1));
            b.truncate(at);
            (b, format!("truncated at byte {at}"))
        }
        3 | 4 => {
            let n = 1 + rng.below(16);
            for _ in 0..n {
                let i = rng.below(b.len().max(1));
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.below(8);
                }
            }
            (b, format!("{n} bits flipped"))
        }
        _ => {
            let n = 1 + rng.below(4096);
            (
                (0..n).map(|_| rng.next() as u8).collect(),
                format!("{n} bytes of garbage"),
            )
        }
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn damaged_run_folders_through_report_replay_export_and_recover_never_abort() {
    let dir = tempfile::tempdir().unwrap();
    // the two kinds of run folder: a HIL run and an offline one
    let hil = dir.path().join("hil");
    let o = flexhil_run(&[
        "--duration",
        "1",
        "--no-rt",
        "--domain",
        &domain("fzbase"),
        "--out",
        hil.to_str().unwrap(),
    ]);
    assert_completed(&o);
    let offline = dir.path().join("offline");
    let o = flexhil(&["sim", "--duration", "1", "--out", offline.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut rng = Rng(0xda4a_9e18);
    let mut counts = BTreeMap::new();
    const FOLDERS: usize = 60;
    for case in 0..FOLDERS {
        let base = if case % 4 == 3 { &offline } else { &hil };
        let run = dir.path().join(format!("case{case}"));
        copy_dir(base, &run);
        // mostly the recording; sometimes a report, the weights, the scenario
        let files: Vec<PathBuf> = std::fs::read_dir(&run)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_none_or(|e| e != "log"))
            .collect();
        let target = if rng.below(3) != 0 {
            run.join("run.mcap")
        } else {
            files[rng.below(files.len())].clone()
        };
        let (bytes, how) = damage(&std::fs::read(&target).unwrap(), &mut rng);
        std::fs::write(&target, bytes).unwrap();
        let what = format!("{} {how}", target.file_name().unwrap().to_string_lossy());
        let run_s = run.to_str().unwrap().to_string();
        let csv = run.join("csv");
        let rep = run.join("report");
        let mcap = run.join("run.mcap");
        let fixed = run.join("fixed.mcap");
        let cases: [(&str, Vec<&str>); 4] = [
            (
                "report",
                vec!["report", &run_s, "--out", rep.to_str().unwrap()],
            ),
            ("replay", vec!["replay", &run_s]),
            (
                "export",
                vec!["export", &run_s, "--csv", csv.to_str().unwrap()],
            ),
            (
                "recover",
                vec![
                    "recover",
                    mcap.to_str().unwrap(),
                    "--out",
                    fixed.to_str().unwrap(),
                ],
            ),
        ];
        for (cmd, args) in cases {
            let (code, out, err) = run_bounded(&args, Duration::from_secs(120), &what);
            tally(&mut counts, cmd, code);
            assert!(
                !err.contains("panicked") && code.is_some(),
                "{cmd} died ({code:?}) on a folder with {what}:\n{err}"
            );
            assert!(
                matches!(code, Some(0) | Some(1) | Some(2)),
                "{cmd} exit {code:?} on a folder with {what}:\n{out}\n{err}"
            );
            if code != Some(0) {
                // a failure names the file (or the folder) it is about
                assert!(
                    err.contains(&run_s) || out.contains(&run_s),
                    "{cmd} exit {code:?} without naming the file ({what}):\n{out}\n{err}"
                );
            }
            if cmd == "recover" {
                // a failed recovery leaves no file behind
                if code != Some(0) {
                    assert!(!fixed.exists(), "{what}: {} left", fixed.display());
                }
            }
        }
        let _ = std::fs::remove_dir_all(&run);
    }
    eprintln!("fuzz (seed 0xda4a9e18): {FOLDERS} damaged folders × 4 commands: {counts:?}");
}
