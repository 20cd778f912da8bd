//! The plant's and the controller's per-tick paths: our code does no heap allocation (physics,
//! deadline policy, control step, receive, notify, a live parameter change taken and applied),
//! counted with a counting global allocator over 2000 ticks. The one exception is inside iceoryx2 0.10: `loan_uninit()` boxes one small
//! shared state per loaned sample; the test pins that count exactly, so anything new fails it.

use flexhil_driver::{DriveState, DriverOptions, Host, HostPorts};
use flexhil_emulator::EmulatedArm;
use flexhil_rig::controller::{answer, ParameterIntake};
use flexhil_rig::process::ports;
use flexhil_scenario::config::Scenario;
use flexhil_wire::{
    parameter, service, ParameterSample, SensorSample, Source, TorqueCommandSample,
};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
#[global_allocator]
static A: flexhil_testkit::Counting = flexhil_testkit::Counting;

use flexhil_testkit::allocations as allocs;

#[test]
fn driver_host_and_controller_cycles_with_ipc_do_not_allocate() {
    let domain = format!("noalloc{}", std::process::id());
    let s = Scenario::default();
    let (arm, hold) = flexhil_scenario::arm::build_arm(&s).unwrap();
    let mut controller = flexhil_assembly::controller(&s, Some(arm.truth().theta_rad), hold);
    let mut drive = EmulatedArm::new(arm);
    let period_ns = 1_000_000;
    let o = DriverOptions {
        domain: domain.clone(),
        period_ns,
        policy: s.hil.deadline,
        activation_ticks: s.hil.activation_ticks,
        duration_s: None,
        out: None,
        stop: Arc::new(AtomicBool::new(false)),
        test_faults: false,
        // the binding's classification of a new publisher (/proc reads) runs in the cycle too
        hearing: flexhil_wire::peers::Hearing::Run {
            launcher_pid: std::process::id(),
        },
        rt_refused_errno: Vec::new(),
        rt_granted: None,
    };
    {
        let mut host = Host::new(&o);
        let mut hp = HostPorts::open(&domain, "plant-emulator", true).unwrap();
        let node = ports::node(&domain, "test").unwrap();
        let sensor_sub = ports::subscriber::<SensorSample>(&node, service::SENSOR, 16).unwrap();
        let command_pub = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap();
        let listener = ports::listener(&node, service::SENSOR_READY).unwrap();
        // the live view's side (not the loop's: outside the count) and the controller's intake
        let hearing = o.hearing;
        let monitor = ports::publisher::<ParameterSample>(&node, service::PARAMETERS).unwrap();
        let mut intake = ParameterIntake::open(&node, hearing).unwrap();
        let mut events = ports::Events::new(&node, Source::Controller).unwrap();

        let mut per = [0usize; 4];
        let t0 = flexhil_rt::now_ns();
        let mut last = SensorSample::default();
        let mut cycle = |k: u64, per: &mut [usize; 4], last: &mut SensorSample| {
            // every 100th tick a viewer's change arrives: the force set-point, 10 N and 10.5 N
            // in turn
            if k % 100 == 50 {
                let value = if k % 200 == 50 { 10.5 } else { 10.0 };
                let p = ParameterSample {
                    version: flexhil_wire::WIRE_VERSION,
                    parameter: parameter::FORCE_SETPOINT,
                    seq: k,
                    t_mono_ns: 0,
                    value,
                };
                let a = allocs();
                ports::send(&monitor, p).unwrap();
                per[3] += allocs() - a;
            }
            let mut a0 = allocs();
            let mut mark = |i: usize, per: &mut [usize; 4]| {
                let a = allocs();
                per[i] += a - a0;
                a0 = a;
            };
            // driver: the host's whole cycle (command, lifecycle, physics, samples, doorbell)
            let wake = t0 + k * period_ns;
            drive.set_wake_ns(wake);
            *last = host.cycle(&mut drive, &mut hp, wake, wake).unwrap();
            mark(0, per);
            // controller: doorbell, newest sample, the changes waiting applied, step
            listener.try_wait(|_| {}).unwrap();
            let mut got = None;
            while let Ok(Some(x)) = sensor_sub.receive() {
                got = Some(*x);
            }
            let sample = got.unwrap();
            intake.apply(&mut controller, &mut events, sample.t_mono_ns);
            let (cmd, tel) = answer(&mut controller, &sample, k, wake);
            mark(1, per);
            if k % 100 == 50 {
                let want = if k % 200 == 50 { 10.5 } else { 10.0 };
                assert_eq!(tel.force_desired_n, want, "applied from this tick");
            }
            ports::send(&command_pub, cmd).unwrap();
            mark(2, per);
        };
        // warm-up outside the count: first use of the ports, and the activation
        for k in 0..40 {
            cycle(k, &mut per, &mut last);
        }
        assert_eq!(last.drive_state, DriveState::Active as u32, "{last:?}");
        // the warm-up saw no change (the first comes at tick 50)
        per = [0; 4];
        let before = allocs();
        for k in 40..2040 {
            cycle(k, &mut per, &mut last);
        }
        let n = allocs() - before;
        eprintln!("allocations per stage: {per:?}");
        // our code: none (receive, lifecycle, deadline gate, physics, control step, notify);
        // iceoryx2 0.10's loan_uninit() boxes one small shared state per loaned sample
        // (port/details/chunk_mut_shared_state.rs, ArcThreadSafetyPolicy::new): exactly one per
        // published sample; nothing more may appear
        assert_eq!(per[0], 2 * 2000, "driver cycle: sensor + truth loans only");
        // each change applied is told as a `ParameterSet` event: one loan of iceoryx2's each
        let changes = intake.applied;
        assert_eq!(changes, 20, "every change heard and applied");
        assert_eq!(
            per[1], changes as usize,
            "controller: try_wait, receive, parameter intake, step (its events' loans only)"
        );
        assert_eq!(per[2], 2000, "command publish");
        // the live view's sends (per[3]) are not the loop's: its process is off the real-time
        // path (a first send to a new subscriber connects it, and allocates)
        assert_eq!(n - per[3], 3 * 2000 + changes as usize);
        let r = host.report("plant-emulator");
        assert_eq!(r.deadline_misses, 0, "every command answered in time");
    }
    flexhil_wire::remove_domain_files(&domain).unwrap();
    assert!(flexhil_wire::domain_files(&domain).is_empty());
}

#[test]
fn only_the_iceoryx2_loan_allocates() {
    let domain = format!("noallocb{}", std::process::id());
    {
        let node = ports::node(&domain, "test").unwrap();
        let p = ports::publisher::<SensorSample>(&node, service::SENSOR).unwrap();
        let sub = ports::subscriber::<SensorSample>(&node, service::SENSOR, 16).unwrap();
        for _ in 0..10 {
            ports::send(&p, SensorSample::default()).unwrap();
            while let Ok(Some(_)) = sub.receive() {}
        }
        let (mut a, mut b, mut c) = (0, 0, 0);
        for _ in 0..100 {
            let t0 = allocs();
            let l = p.loan_uninit().unwrap();
            let t1 = allocs();
            let w = l.write_payload(SensorSample::default());
            let t2 = allocs();
            w.send().unwrap();
            let t3 = allocs();
            a += t1 - t0;
            b += t2 - t1;
            c += t3 - t2;
            while let Ok(Some(_)) = sub.receive() {}
        }
        eprintln!("loan {a} write {b} send {c}");
        assert_eq!((a, b, c), (100, 0, 0), "only iceoryx2's loan allocates");
    }
    flexhil_wire::remove_domain_files(&domain).unwrap();
}
