//! An unlucky user's runs: domain names that are prefixes of each other, run folders and the
//! files in them, a closed pipe, absurd durations, a failing child's reason, a missing
//! driver program, a spinning controller with no driver, a full disk.

use crate::common::*;
use std::os::unix::fs::PermissionsExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_domain_beside_a_live_domain_it_prefixes_is_cleaned_and_run_without_touching_it() {
    let dir = tempfile::tempdir().unwrap();
    let a = domain("pfx");
    let a_b = format!("{a}_b");
    let live = spawn_run(
        &["--duration", "4", "--no-rt"],
        &a_b,
        &dir.path().join("ab"),
    );
    let t = Instant::now();
    while shm_files(&a_b).len() < 20 && t.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    let before = shm_files(&a_b);
    assert!(before.len() >= 20, "{before:?}");
    // `clean` of the shorter name, and a whole run in it, beside the live one
    let c = flexhil(&["clean", "--domain", &a]);
    assert_eq!(c.status.code(), Some(0), "{}", stderr(&c));
    assert!(stdout(&c).contains("0 files removed"), "{}", stdout(&c));
    let r = flexhil_run(&[
        "--duration",
        "1",
        "--no-rt",
        "--domain",
        &a,
        "--out",
        dir.path().join("a").to_str().unwrap(),
    ]);
    assert_completed(&r);
    let after = shm_files(&a_b);
    let gone: Vec<_> = before.iter().filter(|f| !after.contains(f)).collect();
    assert!(gone.is_empty(), "files of the live {a_b} removed: {gone:?}");
    let o = live.wait_with_output().unwrap();
    assert_completed(&o);
    assert!(shm_files(&a).is_empty() && shm_files(&a_b).is_empty());
}

#[test]
fn a_run_piped_into_a_closed_reader_exits_with_the_runs_code() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(bin("flexhil"))
        .args([
            "run",
            "--duration",
            "1",
            "--no-rt",
            "--domain",
            &domain("pipe"),
        ])
        .arg("--out")
        .arg(dir.path().join("run"))
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // `flexhil run … | true`: the reader is gone before the summary is written
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    let code = o.status.code();
    assert!(
        matches!(code, Some(0) | Some(3)),
        "the run's code, not a panic's: {code:?}\n{err}"
    );
}

#[test]
fn run_folders_and_their_files_are_the_owners_alone() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = flexhil_run(&[
        "--duration",
        "1",
        "--no-rt",
        "--domain",
        &domain("perm"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_completed(&o);
    let sim = dir.path().join("sim");
    let s = flexhil(&["sim", "--duration", "0.2", "--out", sim.to_str().unwrap()]);
    assert!(s.status.success(), "{}", stderr(&s));
    for folder in [&out, &sim] {
        let mode = std::fs::metadata(folder).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700, "{} is mode {mode:o}", folder.display());
        let mut n = 0;
        for e in std::fs::read_dir(folder).unwrap().flatten() {
            let mode = e.metadata().unwrap().permissions().mode() & 0o777;
            assert_eq!(mode & 0o077, 0, "{} is mode {mode:o}", e.path().display());
            n += 1;
        }
        assert!(n >= 4, "{n} files in {}", folder.display());
    }
}

#[test]
fn a_bad_out_is_refused_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let d = domain("badout");
    let o = flexhil_run(&[
        "--duration",
        "1",
        "--no-rt",
        "--domain",
        &d,
        "--out",
        file.join("run").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot make the run folder"),
        "{}",
        stderr(&o)
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn an_iceoryx2_root_folder_made_by_another_user_is_refused() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIPPED: needs root (a private mount namespace, a folder of another user)");
        return;
    }
    // in a private mount namespace, an empty folder of another user (nobody, 65534) mounted
    // over /tmp/iceoryx2: the machine's own iceoryx2 folder is not touched, and nothing else
    // of /tmp is hidden (the repository, and so the binary, may live under /tmp)
    std::fs::create_dir_all("/tmp/iceoryx2").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let d = domain("root");
    let script = format!(
        "mount -t tmpfs -o mode=0755,uid=65534,gid=65534 none /tmp/iceoryx2 \
         && exec {} run --duration 1 --no-rt --domain {d} --out {}",
        bin("flexhil").display(),
        dir.path().join("run").display()
    );
    let o = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "sh", "-c", &script])
        .current_dir(root())
        .output()
        .unwrap();
    let err = stderr(&o);
    if err.contains("unshare failed") || err.contains("Operation not permitted") {
        eprintln!("SKIPPED: no private mount namespace here: {err}");
        return;
    }
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/tmp/iceoryx2 belongs to uid 65534, not to you"),
        "{err}"
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn an_absurd_scenario_duration_is_refused_by_sim_and_run_like_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("config/default.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("duration_s"))
        .expect("run.duration_s in the default scenario");
    let cfg = default_scenario_with(dir.path(), &[(line, "duration_s = 1e20")]);
    // the flag's own refusal, whose words the key's must repeat
    let flag = stderr(&flexhil(&["sim", "--duration", "1e20"]));
    let allowed = flag
        .split("allowed: ")
        .nth(1)
        .unwrap_or_else(|| panic!("--duration 1e20 names what is allowed: {flag}"))
        .trim();
    assert!(allowed.contains("3.2e7"), "{flag}");
    let t = Instant::now();
    for cmd in ["sim", "run"] {
        let o = flexhil(&[cmd, "--config", cfg.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("run.duration_s = 1e20") && err.contains(allowed),
            "{cmd}: {err}"
        );
    }
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
}

#[test]
fn a_diverged_network_is_a_named_fault_and_a_failing_child_gets_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    // kd = 1e20: the networks diverge, their weights are (rightly) not saved; the run says so
    let cfg = default_scenario_with(
        dir.path(),
        &[("kd_n_m_s_per_rad = 20.0", "kd_n_m_s_per_rad = 1e20")],
    );
    // with the paper's learning rule: the bounds of the default law keep its weights finite
    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace(
            "max_gain = [[1.0, 0.01, 0.003], [1.0, 0.01, 0.001]]",
            "max_gain = [[1e300, 1e300, 1e300], [1e300, 1e300, 1e300]]",
        )
        .replace("max_output_n_m = 2.0 ", "max_output_n_m = 1e300 ");
    std::fs::write(&cfg, text).unwrap();
    let o = flexhil_run(&[
        "--config",
        cfg.to_str().unwrap(),
        "--duration",
        "1",
        "--no-rt",
        "--domain",
        &domain("reason"),
        "--out",
        dir.path().join("run").to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{out}");
    assert!(
        out.contains("reports missing or incomplete: weights.json"),
        "{out}"
    );
    assert!(
        out.contains("warning: controller: weights.json not saved:")
            && out.contains("beyond the bound"),
        "{out}"
    );
    // a child that fails as it stops (its report cannot be written): its last error line
    let out_dir = dir.path().join("run2");
    std::fs::create_dir_all(out_dir.join("timing-controller.json")).unwrap();
    let o = flexhil_run(&[
        "--duration",
        "1",
        "--no-rt",
        "--domain",
        &domain("reason2"),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let line = out
        .lines()
        .find(|l| l.contains("controller failed as it stopped (exit status: 1)"))
        .unwrap_or_else(|| panic!("no reason for the controller's failure:\n{out}"));
    assert!(
        line.contains("controller: error: writing") && line.contains("timing-controller.json"),
        "{line}"
    );
}

#[test]
fn sigterm_and_sighup_are_named_for_what_they_are() {
    for (sig, words) in [
        (libc::SIGTERM, "stopped early by SIGTERM"),
        (libc::SIGHUP, "stopped early by SIGHUP"),
        (libc::SIGINT, "stopped early by Ctrl-C"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let d = domain(&format!("sig{sig}"));
        let run = spawn_run(
            &["--duration", "20", "--no-rt"],
            &d,
            &dir.path().join("run"),
        );
        let t = Instant::now();
        while !dir.path().join("run/driver.log").exists() && t.elapsed() < Duration::from_secs(20) {
            std::thread::sleep(Duration::from_millis(50));
        }
        std::thread::sleep(Duration::from_millis(700));
        signal(run.id() as i32, sig);
        let o = run.wait_with_output().unwrap();
        let out = stdout(&o);
        assert!(out.contains(words), "{sig}: {out}\n{}", stderr(&o));
        assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
    }
}

#[test]
fn a_missing_driver_program_is_bad_input_and_starts_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(
        dir.path(),
        &[(
            "driver = []",
            "driver = [\"/nonexistent/motor-driver\", \"--bus\", \"can0\"]",
        )],
    );
    let d = domain("nodrv");
    let out = dir.path().join("run");
    let o = run_in(
        &["--config", cfg.to_str().unwrap(), "--duration", "1"],
        &d,
        &out,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("hil.driver = \"/nonexistent/motor-driver\": not found"),
        "{err}"
    );
    assert!(!out.exists(), "a refused run made its folder");
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
    let o = flexhil_run(&["--driver", "no-such-driver-program", "--duration", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--driver = \"no-such-driver-program\": not found"));
}

/// CPU seconds (user + system) `pid` has used.
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let f: Vec<&str> = stat[stat.rfind(')').unwrap() + 2..].split(' ').collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    // SAFETY: sysconf has no preconditions.
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

#[test]
fn a_spinning_controller_with_no_driver_backs_off() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_scenario_with(dir.path(), &[("mode = \"auto\"", "mode = \"spin\"")]);
    let d = domain("spinidle");
    let mut c = Command::new(bin("controller"))
        .args(["--domain", &d, "--standalone", "--no-rt", "--duration", "3"])
        .arg("--config")
        .arg(&cfg)
        .current_dir(root())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let (c0, t0) = (cpu_s(c.id()), Instant::now());
    std::thread::sleep(Duration::from_millis(1500));
    let share = (cpu_s(c.id()) - c0) / t0.elapsed().as_secs_f64();
    signal(c.id() as i32, libc::SIGINT);
    assert!(c.wait().unwrap().success());
    flexhil_wire::domain::clean(&d).unwrap();
    eprintln!(
        "a spinning controller without a driver used {:.1} % of a core",
        share * 100.0
    );
    assert!(
        share < 0.2,
        "{:.0} % of a core with nothing to answer",
        share * 100.0
    );
}

#[test]
fn a_full_disk_loses_no_report_and_no_process_panics() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIPPED: needs root (a private mount namespace with a 3 MiB tmpfs)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let run = mnt.join("run");
    let f = bin("flexhil");
    let d = domain("full");
    // an 8 s run whose recording fills a 3 MiB file system; then, on the full disk, a cut
    // recording whose recovery cannot be written, and the readers after it
    let script = format!(
        "set -u; mount -t tmpfs -o size=3m none {mnt} || exit 99
         {f} run --duration 8 --no-rt --domain {d} --out {run}; echo RUN_EXIT=$?
         for r in timing-driver.json timing-controller.json weights.json recorder.json figures.json; do
           test -s {run}/$r && echo HAVE=$r; done
         find {run} -size 0 -printf 'EMPTY=%f\\n'
         grep -l panicked {run}/*.log | sed 's/^/PANIC=/'
         dd if=/dev/zero of={mnt}/filler bs=64k 2>/dev/null
         truncate -s -3000 {run}/run.mcap
         {f} recover {run}/run.mcap; echo RECOVER_EXIT=$?
         test -e {run}/run.recovered.mcap && echo RECOVERED_FILE
         {f} export {run} --csv {dir}/csv; echo EXPORT_EXIT=$?",
        mnt = mnt.display(),
        f = f.display(),
        run = run.display(),
        dir = dir.path().display(),
    );
    let o = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "sh", "-c", &script])
        .current_dir(root())
        .output()
        .unwrap();
    let (out, err) = (stdout(&o), stderr(&o));
    if o.status.code() == Some(99) || err.contains("unshare failed") {
        eprintln!("SKIPPED: no private mount namespace here: {err}");
        return;
    }
    eprintln!("{out}\n{err}");
    assert!(
        out.contains("RUN_EXIT=3"),
        "completed with faults, not failed:\n{out}"
    );
    assert!(
        !out.contains("PANIC=") && !err.contains("panicked"),
        "{out}\n{err}"
    );
    for r in [
        "timing-driver.json",
        "timing-controller.json",
        "weights.json",
        "recorder.json",
        "figures.json",
    ] {
        assert!(out.contains(&format!("HAVE={r}")), "{r} lost:\n{out}");
    }
    assert!(!out.contains("EMPTY="), "a 0-byte file was left:\n{out}");
    assert!(
        out.contains("recording stopped early: the run folder's file system had"),
        "{out}"
    );
    assert!(out.contains("samples lost by the recorder"), "{out}");
    // the recovery could not be written: it says so and leaves nothing
    assert!(out.contains("RECOVER_EXIT=1"), "{out}");
    assert!(!out.contains("RECOVERED_FILE"), "{out}");
    assert!(
        err.contains("its file system is full (nothing was left there)"),
        "{err}"
    );
    // and the readers use what is readable of run.mcap, saying so
    assert!(out.contains("EXPORT_EXIT=0"), "{out}\n{err}");
    assert!(err.contains("run.mcap: cut short"), "{err}");
    let ticks = std::fs::read_to_string(dir.path().join("csv/ticks.csv")).unwrap();
    assert!(
        ticks.lines().count() > 3000,
        "{} rows",
        ticks.lines().count()
    );
    assert!(shm_files(&d).is_empty(), "left: {:?}", shm_files(&d));
}

#[test]
fn a_stiff_beam_is_integrated_accurately_not_only_stably() {
    // the default arm with 4 modes and EI = 5 N·m² (ω_max = 3.9e3 rad/s), free motion from a
    // perturbed state, open-loop torque pulses; the configured 1 ms step against a converged
    // 10 µs one over 2 s (stability alone, ω·h = 1, was 7e-5 rad and 3e-4 rad off)
    let dir = tempfile::tempdir().unwrap();
    let scenario = |h: &str| {
        let p = dir.path().join(format!("stiff{h}.toml"));
        std::fs::write(
            &p,
            format!(
                "[plant]\nmodes = 4\nei_n_m2 = 5.0\n[contact]\nmodel = \"none\"\n\
                 [initial]\nkind = \"free\"\ntheta_rad = [0.4, 1.0]\ndtheta_rad_per_s = [0.3, -0.5]\n\
                 q_m = [0.0005, -0.0001, 0.00002, -0.000005]\ndq_m_per_s = [0.0, 0.0, 0.0, 0.0]\n\
                 [controller]\nkind = \"open-loop\"\n[controller.open_loop]\nschedule = [\
                 {{ t_s = 0.0, tau_n_m = [0.2, -0.1] }}, {{ t_s = 0.1, tau_n_m = [0.0, 0.0] }}, \
                 {{ t_s = 0.5, tau_n_m = [-0.3, 0.2] }}, {{ t_s = 0.6, tau_n_m = [0.0, 0.0] }}, \
                 {{ t_s = 1.2, tau_n_m = [0.1, 0.1] }}, {{ t_s = 1.25, tau_n_m = [0.0, 0.0] }}]\n\
                 [timing]\nmax_step_s = {h}\n[run]\nduration_s = 2.0\n"
            ),
        )
        .unwrap();
        let csv = dir.path().join(format!("stiff{h}.csv"));
        let o = flexhil(&[
            "sim",
            "--config",
            p.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let mut r = csv::Reader::from_path(&csv).unwrap();
        let h = r.headers().unwrap().clone();
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        let (a, b) = (col("theta1"), col("theta2"));
        r.records()
            .map(|x| {
                let x = x.unwrap();
                [x[a].parse::<f64>().unwrap(), x[b].parse::<f64>().unwrap()]
            })
            .collect::<Vec<_>>()
    };
    let (coarse, fine) = (scenario("1e-3"), scenario("1e-5"));
    assert_eq!(coarse.len(), 2000);
    let mut err = [0.0f64; 2];
    for (c, f) in coarse.iter().zip(&fine) {
        for j in 0..2 {
            err[j] = err[j].max((c[j] - f[j]).abs());
        }
    }
    eprintln!(
        "stiff beam, 1 ms configured vs 10 µs: θ1 {:.2e} rad, θ2 {:.2e} rad",
        err[0], err[1]
    );
    assert!(err[0] < 1e-6 && err[1] < 2e-6, "{err:?}");
}
