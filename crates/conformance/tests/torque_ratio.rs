//! The torque probe against drives of the scenario's plant (the emulator's arm on the Rust
//! host, in process): the honest one's response fits the model at a ratio of 1, one that
//! applies half of what it reports fails at about 0.5.

use flexhil_conformance::{check, CheckOptions, Report, Verdict};
use flexhil_driver::cli::DriverSettings;
use flexhil_driver::{run_driver, CommandOutcome, Drive, DriverOptions, Fault, Measurement};
use flexhil_emulator::EmulatedArm;
use flexhil_wire::peers::Hearing;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The emulated arm; with `scale` < 1 it applies only that share of the torque it reports.
struct Scaled {
    arm: EmulatedArm,
    scale: f64,
}

impl Drive for Scaled {
    type Error = std::convert::Infallible;
    const SCENARIO_PLANT: bool = true;
    fn name(&self) -> &'static str {
        "scaled-emulator"
    }
    fn wait_next_cycle(&mut self, deadline_ns: u64) -> u64 {
        self.arm.wait_next_cycle(deadline_ns)
    }
    fn activate(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
    fn write(&mut self, tau: [f64; 2], outcome: CommandOutcome) -> Result<(), Fault> {
        self.arm.write(tau.map(|t| t * self.scale), outcome)
    }
    fn hold(&mut self) {
        self.arm.hold()
    }
    fn read(&mut self) -> Result<Measurement, Fault> {
        self.arm.read()
    }
    fn safe_stop(&mut self) {}
}

fn run(tag: &str, scale: f64) -> Report {
    let domain = format!("ratio{tag}{}", std::process::id());
    let stop = Arc::new(AtomicBool::new(false));
    let o = DriverOptions {
        domain: domain.clone(),
        period_ns: 1_000_000,
        policy: flexhil_core::deadline::DeadlinePolicy::default(),
        activation_ticks: 20,
        duration_s: Some(30.0),
        out: None,
        stop: stop.clone(),
        test_faults: true,
        hearing: Hearing::Anyone,
        rt_refused_errno: Vec::new(),
        rt_granted: None,
    };
    let d = std::thread::spawn(move || {
        let s = flexhil_scenario::config::Scenario::default();
        let mut drive = Scaled {
            arm: EmulatedArm::from_scenario(&s).unwrap(),
            scale,
        };
        run_driver(&o, &mut drive).unwrap();
    });
    std::thread::sleep(std::time::Duration::from_millis(200));
    let r = check(&CheckOptions {
        domain: domain.clone(),
        settings: DriverSettings::default(),
        seconds: 1.0,
        probe: true,
        max_p99_periods: 100.0,
        no_rt: true,
        delay_probes_ns: 0,
        scenario: Some(flexhil_scenario::config::Scenario::default()),
    })
    .unwrap();
    stop.store(true, Ordering::Relaxed);
    d.join().unwrap();
    let _ = flexhil_wire::domain::clean(&domain);
    eprintln!("scale {scale}:\n{r}");
    r
}

fn ratio(r: &Report) -> f64 {
    let c = r.get("small torque: applied = reported").unwrap();
    c.measured
        .strip_prefix("ratio ")
        .and_then(|m| m.split(' ').next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("{r}"))
}

#[test]
fn a_drive_that_applies_half_its_reported_torque_fails_and_the_honest_one_passes() {
    let honest = run("one", 1.0);
    let c = honest.get("small torque: applied = reported").unwrap();
    assert_eq!(c.verdict, Verdict::Pass, "{honest}");
    assert!((ratio(&honest) - 1.0).abs() < 0.02, "{honest}");
    let half = run("half", 0.5);
    let c = half.get("small torque: applied = reported").unwrap();
    assert_eq!(c.verdict, Verdict::Fail, "{half}");
    assert!((ratio(&half) - 0.5).abs() < 0.05, "{half}");
}
