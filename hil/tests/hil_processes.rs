//! `hil run` with real processes (plant, Cartesian node, joint nodes) and real iceoryx2, over the
//! shared-memory CAN bus (this machine's kernel has no CAN; the same checks over vcan0 are in
//! `hil_vcan.rs`, run by `scripts/hil-vcan-test` in a guest kernel). Every test also checks that the
//! run left no process and no iceoryx2 resource behind.
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "support/hil.rs"]
mod support;

use support::{assert_clean, base, fig, run_file, run_text, scenarios};

#[test]
fn lockstep_process_run_reproduces_the_in_process_trajectory_bit_for_bit() {
    for layout in ["single", "per_joint"] {
        let s = run_text(
            &format!("identical_{layout}"),
            &base("identical", 0.3, &format!("[hil]\nlayout = \"{layout}\"\n")),
            "shm",
            |_| {},
        )
        .unwrap();
        assert!(s.passed, "{:?}", s.failures);
        assert_eq!(
            fig(&s, "reference.samples_compared"),
            fig(&s, "reference.samples_in_process")
        );
        assert!(fig(&s, "reference.samples_compared") >= 298.0);
        assert_eq!(fig(&s, "reference.max_q_diff_rad"), 0.0, "{layout}");
        assert_eq!(fig(&s, "reference.max_theta_diff_rad"), 0.0, "{layout}");
        assert_eq!(fig(&s, "reference.bit_identical"), 1.0, "{layout}");
        // The push moved the tool (the comparison is not of a resting arm).
        let trace =
            std::fs::read_to_string(std::path::Path::new(&s.file).parent().unwrap().join("run/trace.csv")).unwrap();
        let x: Vec<f64> = trace
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(15).unwrap().parse().unwrap())
            .collect();
        assert!(
            x.last().unwrap() - x.first().unwrap() > 5e-3,
            "the tool moved {} m",
            x.last().unwrap() - x.first().unwrap()
        );
        assert_clean(&s);
    }
}

#[test]
fn killed_cartesian_node_puts_every_joint_in_hold_within_3_ms_then_stops_within_limits() {
    let s = run_file(&scenarios().join("hil-fault-kill-cartesian.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    let hold = fig(&s, "fault0.hold_latency_ms");
    assert!(hold > 0.0 && hold <= 3.0, "hold after {hold} ms");
    assert_eq!(fig(&s, "fault0.all_stopped"), 1.0);
    assert_eq!(fig(&s, "fault0.limit_violations"), 0.0);
    let cart = s.processes.iter().find(|p| p.name == "cartesian").unwrap();
    assert!(cart.killed_by_supervisor && cart.signal == Some(9), "{cart:?}");
    assert_clean(&s);
}

#[test]
fn ten_percent_frame_loss_stays_stable_within_the_stated_bound() {
    let s = run_file(&scenarios().join("hil-fault-frame-loss.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    let dropped = fig(&s, "bus.fault_dropped");
    let seen = fig(&s, "bus.fault_passed") + dropped;
    assert!((dropped / seen - 0.1).abs() < 0.03, "dropped {dropped} of {seen}");
    assert_eq!(fig(&s, "hil.task_safety_hold"), 0.0);
    assert!(fig(&s, "reference.max_tool_dev_m") < 1e-3);
    assert_clean(&s);
}

#[test]
fn corrupted_frames_are_refused_and_counted() {
    let s = run_file(&scenarios().join("hil-fault-corrupt.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    assert!(fig(&s, "bus.fault_corrupted") > 10.0);
    assert!(fig(&s, "bus.rx_rejected") > 0.0);
    assert_eq!(fig(&s, "fault0.limit_violations"), 0.0);
    assert_clean(&s);
}

#[test]
fn killed_simulator_makes_every_joint_node_fault() {
    let s = run_file(&scenarios().join("hil-fault-kill-plant.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    assert_eq!(fig(&s, "fault0.joints_faulted"), 1.0);
    assert_eq!(fig(&s, "fault0.nodes_detected_loss"), 1.0);
    for r in &s.joints {
        assert!(r.plant_lost_tick.is_some(), "{r:?}");
        for j in &r.joints {
            let (_, code) = j.fault.as_ref().unwrap();
            assert!(code.contains("INVALID"), "joint {} latched {code}", j.joint + 1);
        }
    }
    assert_clean(&s);
}

#[test]
fn killed_joint_node_holds_the_arm_and_cuts_its_power_stage() {
    let s = run_file(&scenarios().join("hil-fault-kill-joint.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    assert!(fig(&s, "fault0.task_hold_latency_ms") <= 5.0);
    assert!(fig(&s, "fault0.power_cut_latency_ms") <= 11.0);
    assert_clean(&s);
}

#[test]
fn interface_down_gives_a_safe_state_and_a_message() {
    let s = run_file(&scenarios().join("hil-fault-link-down.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    assert!(fig(&s, "fault0.hold_latency_ms") <= 5.0);
    let msg = s.joints.iter().find_map(|r| r.bus_down.clone()).unwrap();
    assert!(msg.1.contains("CAN interface unusable"), "{msg:?}");
    assert_clean(&s);
}

#[test]
fn sensor_faults_latch_their_codes() {
    let s = run_file(&scenarios().join("hil-fault-encoder-jump.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    assert_eq!(fig(&s, "fault0.expected_code"), 1.0);
    assert_clean(&s);
    let s = run_file(&scenarios().join("hil-fault-stuck-torque.toml"), "shm", |_| {}).unwrap();
    assert!(s.passed, "{:?}", s.failures);
    assert_eq!(fig(&s, "fault0.expected_code"), 1.0);
    assert_clean(&s);
}

#[test]
fn real_time_mode_completes_and_reports_its_timing() {
    let text = base("rt", 0.3, "[hil]\nlayout = \"single\"\nreference = false\n")
        .replace("duration_s = 0.3", "duration_s = 0.3\nmode = \"real-time\"");
    let s = run_text("realtime", &text, "shm", |_| {}).unwrap();
    // Timing is reported, not judged, on a shared machine.
    assert_eq!(fig(&s, "hil.completed"), 1.0, "{:?}", s.failures);
    for k in [
        "timing.plant_deadline_misses",
        "timing.plant_period_jitter_us",
        "timing.cartesian_deadline_misses",
        "timing.sync_to_state_mean_us",
        "timing.joint_deadline_misses",
        "bus.load_percent",
    ] {
        assert!(fig(&s, k).is_finite(), "{k}");
    }
    assert!(fig(&s, "timing.plant_period_jitter_us") > 0.0);
    assert_clean(&s);
}
