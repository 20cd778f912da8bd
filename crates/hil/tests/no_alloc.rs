//! The plant's and the controller's per-tick paths: our code does no heap allocation (physics,
//! deadline policy, control step, receive, notify), counted with a counting global allocator
//! over 2000 ticks. The one exception is inside iceoryx2 0.10: `loan_uninit()` boxes one small
//! shared state per loaned sample; the test pins that count exactly, so anything new fails it.

use flexhil_config::Scenario;
use flexhil_deadline::CommandGate;
use flexhil_hil::controller::answer;
use flexhil_hil::plant::PlantTick;
use flexhil_hil::ports;
use flexhil_wire::{service, GroundTruthSample, SensorSample, TorqueCommandSample};
#[global_allocator]
static A: flexhil_testkit::Counting = flexhil_testkit::Counting;

use flexhil_testkit::allocations as allocs;

#[test]
fn plant_and_controller_ticks_with_ipc_do_not_allocate() {
    let domain = format!("noalloc{}", std::process::id());
    let s = Scenario::default();
    let (arm, hold) = flexhil_sim::build_arm(&s).unwrap();
    let mut controller = s.controller(arm.truth().theta_rad, hold);
    let mut plant = PlantTick {
        arm,
        gate: CommandGate::new(s.hil.deadline),
    };
    {
        let node = ports::node(&domain, "test").unwrap();
        let sensor_pub = ports::publisher::<SensorSample>(&node, service::SENSOR).unwrap();
        let truth_pub = ports::publisher::<GroundTruthSample>(&node, service::TRUTH).unwrap();
        let sensor_sub = ports::subscriber::<SensorSample>(&node, service::SENSOR, 16).unwrap();
        let command_pub = ports::publisher::<TorqueCommandSample>(&node, service::COMMAND).unwrap();
        let command_sub =
            ports::subscriber::<TorqueCommandSample>(&node, service::COMMAND, 16).unwrap();
        let ev = ports::event_service(&node, service::SENSOR_READY).unwrap();
        let notifier = ev.notifier_builder().create().unwrap();
        let listener = ev.listener_builder().create().unwrap();

        let mut per = [0usize; 8];
        let mut tick = |k: u64, expected: Option<u64>, per: &mut [usize; 8]| {
            let mut a0 = allocs();
            let mut mark = |i: usize, per: &mut [usize; 8]| {
                let a = allocs();
                per[i] += a - a0;
                a0 = a;
            };
            // plant: newest command, policy, physics, samples, doorbell
            let mut newest = None;
            while let Ok(Some(c)) = command_sub.receive() {
                newest = Some(*c);
            }
            mark(0, per);
            let t = flexhil_rt::now_ns();
            let (sample, truth) = plant.step(newest.as_ref(), expected, 1e-3, k, k, t);
            mark(1, per);
            ports::send(&sensor_pub, sample).unwrap();
            ports::send(&truth_pub, truth).unwrap();
            mark(2, per);
            notifier.notify().unwrap();
            mark(3, per);
            // controller: doorbell, newest sample, step, command
            listener.try_wait(|_| {}).unwrap();
            mark(4, per);
            let mut got = None;
            while let Ok(Some(x)) = sensor_sub.receive() {
                got = Some(*x);
            }
            mark(5, per);
            let (cmd, _tel) = answer(&mut controller, &got.unwrap(), k, t);
            mark(6, per);
            ports::send(&command_pub, cmd).unwrap();
            mark(7, per);
        };
        // warm-up outside the count: first-use set-up of the ports is not the per-tick path
        for k in 0..10 {
            tick(k, k.checked_sub(1), &mut per);
        }
        per = [0; 8];
        let before = allocs();
        for k in 10..2010 {
            tick(k, Some(k - 1), &mut per);
        }
        let n = allocs() - before;
        eprintln!("allocations per stage: {per:?}");
        // our code: none at all (receive, policy, physics, control step, notify, try_wait)
        for (i, stage) in [
            "receive commands",
            "plant step",
            "",
            "notify",
            "try_wait",
            "receive samples",
            "controller step",
            "",
        ]
        .iter()
        .enumerate()
        {
            if !stage.is_empty() {
                assert_eq!(per[i], 0, "{stage}: {} allocations in 2000 ticks", per[i]);
            }
        }
        // iceoryx2 0.10's loan_uninit() boxes one small shared state per loaned sample
        // (port/details/chunk_mut_shared_state.rs, ArcThreadSafetyPolicy::new): exactly one per
        // published sample, reused from the allocator's thread cache; nothing more may appear
        assert_eq!(per[2], 2 * 2000, "sensor + truth publish");
        assert_eq!(per[7], 2000, "command publish");
        assert_eq!(n, 3 * 2000);
        assert_eq!(plant.gate.misses(), 0, "every command answered in time");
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
