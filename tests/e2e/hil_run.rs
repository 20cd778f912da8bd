//! `flexhil run` end to end: the real binaries, a 3 s run on the default config.

use crate::common::*;

#[test]
fn a_three_second_run_answers_every_sample_and_records_all_of_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let d = domain("a");
    let o = run_in(&["--duration", "3"], &d, &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_completed(&o);
    for word in [
        "max |e1|",
        "deadline misses",
        "p99.9",
        "wake_lateness ",
        "sensor_to_command ",
        "over budget",
    ] {
        assert!(stdout.contains(word), "summary lacks {word}: {stdout}");
    }

    let plant = report(&out, "timing-driver.json");
    let ctl = report(&out, "timing-controller.json");
    let rec = report(&out, "recorder.json");
    let published = counter(&plant, "samples_published");
    let skipped = plant["skipped_ticks"].as_u64().unwrap();
    let misses = plant["deadline_misses"].as_u64().unwrap();
    let answered = ctl["ticks"].as_u64().unwrap();
    eprintln!("published {published}, skipped {skipped}, misses {misses}, answered {answered}");
    // this VM stalls for milliseconds now and then: skipped ticks are counted
    assert!(
        published >= 2900,
        "{published} samples in 3 s ({skipped} ticks skipped)"
    );
    // the plant ticks until it is stopped, a little after the 3 s
    assert!(published + skipped >= 2990 && published + skipped <= 3200);
    // every sample after activation answered or counted as a miss (the last one may be cut by
    // the stop); before it an unanswered sample only delays the activation
    let activated = counter(&plant, "activated_at_seq");
    assert!(
        (20..200).contains(&activated),
        "activated at sample {activated}"
    );
    assert!(
        answered + misses + activated >= published - 1 && answered <= published,
        "{answered} + {misses} vs {published}, activated at {activated}"
    );
    // the default wait: every answered sample was found on the doorbell's wake-up (or, for a
    // wake-up the doorbell lost, on its deadline two periods later: rare), none by polling
    let lost = counter(&ctl, "answered_after_lost_doorbell");
    assert!(lost * 100 <= answered, "{ctl}");
    assert_eq!(
        counter(&ctl, "answered_after_doorbell") + lost,
        answered,
        "{ctl}"
    );
    assert_eq!(counter(&ctl, "answered_by_polling"), 0, "{ctl}");

    // the recorder lost nothing and its file holds every sample
    assert_eq!(rec["total_gaps"], 0, "{rec}");
    let counts = flexhil_runfolder::recording::count_messages(&out.join("run.mcap")).unwrap();
    // the recording and the recorder's report hold exactly the channels of the table a run
    // without the shadow carries
    let table: Vec<&str> = flexhil_wire::channels::of_run(true, false)
        .map(|c| c.topic)
        .collect();
    let streams: Vec<&str> = rec["streams"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["topic"].as_str().unwrap())
        .collect();
    assert_eq!(streams, table, "{rec}");
    // with messages: every channel but the live parameters' (no viewer changed one)
    let mut sorted: Vec<&str> = table
        .iter()
        .copied()
        .filter(|t| *t != flexhil_wire::service::PARAMETERS)
        .collect();
    sorted.sort();
    // and the channel of misses the recorder derives (messages only when there were any)
    let misses = flexhil_runfolder::attribution::channel::TOPIC;
    let recorded: Vec<&str> = counts
        .keys()
        .map(|k| k.as_str())
        .filter(|k| *k != misses)
        .collect();
    assert_eq!(recorded, sorted, "{counts:?}");
    assert_eq!(counts["flexhil/sensor"], published, "{counts:?}");
    assert_eq!(counts["flexhil/truth"], published);
    assert_eq!(counts["flexhil/command"], answered);
    assert_eq!(counts["flexhil/telemetry"], answered);
    assert!(
        counts["flexhil/events"] >= 6,
        "Ready and Stopping of each: {counts:?}"
    );
    let sensor =
        flexhil_runfolder::recording::messages(&out.join("run.mcap"), "flexhil/sensor").unwrap();
    assert_eq!(sensor[0]["version"], 3);
    assert_eq!(
        sensor.last().unwrap()["seq"].as_u64().unwrap(),
        published - 1
    );

    // the recording explains itself: who, where, on what, with which scenario, dated
    let mcap = out.join("run.mcap");
    let meta = flexhil_runfolder::recording::metadata(&mcap).unwrap();
    let fx = &meta["flexhil"];
    assert_eq!(fx["domain"], d);
    assert!(!fx["kernel"].is_empty() && !fx["cpus"].is_empty(), "{fx:?}");
    assert!(fx["clocks"].contains("CLOCK_REALTIME"), "{fx:?}");
    assert_eq!(meta["scenario"]["control_period_s"], "0.001");
    let att = flexhil_runfolder::recording::attachments(&mcap).unwrap();
    let (_, media, toml) = att.iter().find(|a| a.0 == "config.toml").unwrap();
    assert_eq!(media, "application/toml");
    assert_eq!(
        String::from_utf8_lossy(toml),
        std::fs::read_to_string(out.join("config.toml")).unwrap()
    );
    let now_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let log_times = flexhil_runfolder::recording::log_times(&mcap, "flexhil/sensor").unwrap();
    let first = log_times[0];
    assert!(
        first < now_ns && now_ns - first < 600_000_000_000,
        "log_time {first} is not the wall clock (now {now_ns})"
    );
    // and the monotonic stamp stays inside the message, at the same offset for every sample
    let offset = first - sensor[0]["t_mono_ns"].as_u64().unwrap();
    let last = log_times.len() - 1;
    assert_eq!(
        log_times[last] - sensor[last]["t_mono_ns"].as_u64().unwrap(),
        offset
    );
    // publish_time is set too (PlotJuggler reads it): the publisher's stamp, on every channel
    for topic in [
        "flexhil/sensor",
        "flexhil/command",
        "flexhil/telemetry",
        "flexhil/truth",
    ] {
        assert_eq!(
            flexhil_runfolder::recording::publish_times(&mcap, topic).unwrap(),
            flexhil_runfolder::recording::log_times(&mcap, topic).unwrap(),
            "{topic}"
        );
    }
    let publish = flexhil_runfolder::recording::publish_times(&mcap, "flexhil/sensor").unwrap();
    assert_eq!(
        publish[last] - sensor[last]["t_mono_ns"].as_u64().unwrap(),
        offset
    );

    // tracking close to the offline simulator's for the same config
    let fig = report(&out, "figures.json");
    let csv = dir.path().join("sim.csv");
    let sim = flexhil(&[
        "sim",
        "--duration",
        "3",
        "--config",
        out.join("config.toml").to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(sim.status.success());
    let text = String::from_utf8_lossy(&sim.stdout);
    let sim_e1: f64 = text
        .lines()
        .find(|l| l.contains("max |e1|"))
        .and_then(|l| l.split_whitespace().nth(2))
        .unwrap()
        .parse()
        .unwrap();
    let hil_e1 = fig["max_abs_e1_rad"].as_f64().unwrap();
    let band = &fig["force_error_band_n"];
    let (lo, hi) = (band[0].as_f64().unwrap(), band[1].as_f64().unwrap());
    let safe = counter(&plant, "safe_action_engagements");
    eprintln!("max |e1|: HIL {hil_e1:e}, offline {sim_e1:e}; force error [{lo}, {hi}]; safe actions {safe}");
    if safe == 0 {
        // a run without a fault: the same physics and law, within a tick's jitter of timing
        assert!(
            hil_e1 < 1e-4 && (hil_e1 - sim_e1).abs() < 2e-5,
            "HIL {hil_e1} vs offline {sim_e1}"
        );
        assert!(lo > -0.2 && hi < 0.2, "{fig}");
    } else {
        // a VM stall long enough to engage the safe action (zero torque) perturbs the run;
        // it must still recover and stay on the surface
        assert!(
            hil_e1 < 1e-2,
            "HIL {hil_e1} after {safe} safe-action engagements"
        );
    }

    // the run folder holds the config used and the histograms; no shared memory is left
    assert!(out.join("config.toml").is_file());
    assert!(plant["series"][0]["histogram"].as_array().unwrap().len() > 3);
    assert!(shm_files(&d).is_empty(), "{:?}", shm_files(&d));
    assert!(processes_with(&d).is_empty());
}

#[test]
fn a_bad_config_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[plant]\nmodes = 7\n").unwrap();
    let d = domain("bad");
    let o = flexhil_run(&[
        "--config",
        bad.to_str().unwrap(),
        "--domain",
        &d,
        "--out",
        dir.path().join("r").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("plant.modes"));
    assert!(processes_with(&d).is_empty());
}

#[test]
fn a_hil_run_with_the_pid_law_exits_cleanly_and_saves_no_weights() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("pid.toml");
    std::fs::write(&cfg, "[controller]\nkind = \"pid\"\n").unwrap();
    let out = dir.path().join("run");
    let d = domain("pid");
    let o = run_in(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--duration",
            "1.5",
            "--no-rt",
        ],
        &d,
        &out,
    );
    assert_completed(&o);
    assert!(
        !out.join("weights.json").exists(),
        "the pid law has no networks"
    );
    assert!(shm_files(&d).is_empty());
}

#[test]
fn a_spinning_controller_answers_within_microseconds_and_stops_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("spin.toml");
    std::fs::write(
        &cfg,
        "[hil.controller_wait]\nmode = \"spin\"\nspin_window_us = 100\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    let d = domain("spin");
    let o = run_in(
        &["--config", cfg.to_str().unwrap(), "--duration", "2"],
        &d,
        &out,
    );
    assert_completed(&o);
    let plant = report(&out, "timing-driver.json");
    let ctl = report(&out, "timing-controller.json");
    let published = counter(&plant, "samples_published");
    let misses = plant["deadline_misses"].as_u64().unwrap();
    let answered = ctl["ticks"].as_u64().unwrap();
    let activated = counter(&plant, "activated_at_seq");
    eprintln!("published {published}, misses {misses}, answered {answered}");
    // every sample after activation answered or counted as a miss, as with the doorbell
    assert!(published >= 1900, "{published}");
    assert!(
        answered + misses + activated >= published - 1 && answered <= published,
        "{answered} + {misses} vs {published}, activated at {activated}"
    );
    // polling hands the sample over without an event wake-up: sensor → command p50 is the
    // two steps' compute and a publish, far inside the 1 ms budget (generous bound)
    let s2c = entry(&ctl["series"], "name", "sensor_to_command_ns");
    let p50 = s2c["p50_ns"].as_u64().unwrap();
    assert!(p50 < 500_000, "sensor → command p50 {p50} ns");
    // the law's step is timed on its own, inside the compute (receive + step) of each answer
    let step = entry(&ctl["series"], "name", "step_ns");
    let compute = entry(&ctl["series"], "name", "compute_ns");
    assert_eq!(step["count"], compute["count"], "{ctl}");
    for q in ["p50_ns", "p99_ns", "max_ns"] {
        let (s, c) = (step[q].as_u64().unwrap(), compute[q].as_u64().unwrap());
        assert!(0 < s && s <= c, "step {q} {s} ns against compute {c} ns");
    }
    // a bound on the latency alone cannot tell a spinning controller from one that fell back
    // to waiting on the doorbell (~30 µs p50 against ~5 µs): how it found each sample can
    assert_eq!(counter(&ctl, "answered_by_polling"), answered, "{ctl}");
    assert_eq!(counter(&ctl, "answered_after_doorbell"), 0, "{ctl}");
    assert_eq!(counter(&ctl, "watchdog_fired"), 0, "{ctl}");
    assert!(shm_files(&d).is_empty(), "{:?}", shm_files(&d));
    assert!(processes_with(&d).is_empty());
}
