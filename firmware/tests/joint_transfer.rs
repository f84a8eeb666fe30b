//! Bumpless transfer between the joint's motor-on laws (docs/control-joint.md §2, "Transfers
//! between laws"), on the one-link joint of `common` under a constant load:
//!
//! * a watchdog trip from Torque mode, the controlled stop after it and the resumption after a
//!   glitch move τ_m by at most `STEP_BOUND_NM` per tick (the old switch at once, reproduced with
//!   `transfer_time_s = 0`, steps by 3 × the dropped task torque and fails the same check);
//! * the state still changes on time (Hold 9 ticks = 3 ms after the last command) and Hold
//!   converges to the last gravity torque plus damping, not to the last u;
//! * faults still cut at once (the torque limit is asserted in every run, and after every switch
//!   in `joint_controller::garbage_inputs_never_panic_and_the_torque_stays_bounded`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Rig, TinyJoint, command, one_link_config};
use firmware::joint::{JointCommand, JointConfig, JointOutput, Mode, NodeState, SensorSample};

/// The load on the link (N m): a "weight" the central tier calls gravity plus a push it balances
/// with its task terms.
const GRAVITY_NM: f32 = 1.0;
const PUSH_NM: f32 = 0.8;
/// The largest per-tick change of τ_m allowed at a switch (N m), 1.3 % of the 3.75 N m limit. The
/// switching offset here is 3 × 0.8 = 2.4 N m of τ_m; blended over 150 ticks it moves 0.016 N m a
/// tick.
const STEP_BOUND_NM: f32 = 0.05;

/// Stiffness of the central stand-in's PD (N m/rad).
const K_C: f32 = 20.0;

/// The stand-in central tier in Torque mode: u = g + K_c (0 − q) − D_c θ̇ (a link-side PD computed
/// centrally, from the last report), gravity channel g. At rest under the load u = g + push.
fn torque_cmd(c: u16, last: &JointOutput) -> JointCommand {
    let r = last.report;
    let u = GRAVITY_NM - K_C * r.q_rad - 20.0 * r.theta_dot_rad_s;
    JointCommand {
        gravity_nm: GRAVITY_NM,
        ..command(c, Mode::Torque, true, u)
    }
}

/// A rig at rest under the load in Torque mode, right after a command tick.
fn loaded_rig(cfg: JointConfig) -> Rig {
    let mut plant = TinyJoint::one_link();
    let load = f64::from(GRAVITY_NM + PUSH_NM);
    plant.tau_ext = -load;
    // Start at the equilibrium: g − K_c q = load, the spring carrying the load.
    plant.q = -f64::from(PUSH_NM / K_C);
    plant.theta = plant.q + load / plant.k;
    let mut rig = Rig::new(cfg, plant);
    rig.enable(Mode::Torque, GRAVITY_NM);
    for _ in 0..6000 {
        let last = rig.last;
        rig.tick(&mut |c| Some(torque_cmd(c, &last)));
    }
    while !rig.now.is_multiple_of(3) {
        let last = rig.last;
        rig.tick(&mut |c| Some(torque_cmd(c, &last)));
    }
    let last = rig.last;
    rig.tick(&mut |c| Some(torque_cmd(c, &last)));
    let u = rig.last.report.u_nm;
    assert!(
        (u - GRAVITY_NM - PUSH_NM).abs() < 0.01 && rig.plant.qd.abs() < 1e-4,
        "not at rest under the load: u = {u}, q̇ = {}",
        rig.plant.qd
    );
    rig
}

fn blended() -> JointConfig {
    one_link_config()
}

/// The previous behaviour: every switch at once.
fn unblended() -> JointConfig {
    let mut cfg = one_link_config();
    cfg.supervision.transfer_time_s = 0.0;
    cfg
}

/// What happens when the commands stop for good under the load.
struct Loss {
    hold_after: u32,
    stop_after: u32,
    /// Largest |Δτ_m| per tick from the last command to the stop (exclusive).
    step_to_stop: f32,
    /// Largest |Δτ_m| per tick from the stop on.
    step_from_stop: f32,
    max_tau_m: f32,
    /// Largest |u − (g − D_hold θ̇)| over the last 100 ticks before the stop.
    hold_law_error: f32,
}

fn lose_commands(cfg: JointConfig) -> Loss {
    let mut rig = loaded_rig(cfg);
    let d_hold = cfg.supervision.hold_damping_nms_per_rad;
    let last_cmd = rig.now - 1;
    let mut prev = rig.last.tau_m_nm;
    let (mut hold_after, mut stop_after) = (None, None);
    let (mut step_to_stop, mut step_from_stop, mut max_tau_m, mut hold_law_error) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for _ in 0..30_000 {
        let out = rig.tick(&mut |_| None);
        let t = rig.now - 1 - last_cmd;
        let r = out.report;
        let step = (out.tau_m_nm - prev).abs();
        prev = out.tau_m_nm;
        max_tau_m = max_tau_m.max(out.tau_m_nm.abs());
        assert_ne!(r.node_state, NodeState::Fault, "{r:?}");
        if hold_after.is_none() && r.node_state == NodeState::Hold {
            hold_after = Some(t);
        }
        if stop_after.is_none() && r.stopping {
            stop_after = Some(t);
        }
        if !out.amplifier_on {
            // Parked: the brake holds the load, the power stage is off (the step to zero is the
            // brake taking over, not a switch between laws).
        } else if stop_after.is_none() {
            step_to_stop = step_to_stop.max(step);
            if (200..300).contains(&t) {
                hold_law_error = hold_law_error.max((r.u_nm - (GRAVITY_NM - d_hold * r.theta_dot_rad_s)).abs());
            }
        } else {
            step_from_stop = step_from_stop.max(step);
        }
    }
    // The stop ended with the brake holding the motor and the power stage off; the soft link
    // (0.6 Hz on its spring) braked at the settling bound, still swinging by a few mrad/s.
    assert!(rig.last.brake_engaged && !rig.last.amplifier_on, "not parked");
    assert!(
        rig.plant.qd.abs() < 0.02 && rig.plant.thetad == 0.0,
        "not at standstill: q̇ {}, θ̇ {}",
        rig.plant.qd,
        rig.plant.thetad
    );
    Loss {
        hold_after: hold_after.unwrap(),
        stop_after: stop_after.unwrap(),
        step_to_stop,
        step_from_stop,
        max_tau_m,
        hold_law_error,
    }
}

#[test]
fn a_watchdog_trip_under_load_is_bumpless_and_hold_converges_to_gravity_plus_damping() {
    let cfg = blended();
    let tau_max = cfg.limits.tau_m_max_nm;
    let stop_ticks = (cfg.supervision.stop_delay_s * 3000.0).round() as u32;
    let new = lose_commands(cfg);
    let old = lose_commands(unblended());
    println!(
        "watchdog trip under {PUSH_NM} N m of task torque: largest |Δτ_m| per tick {:.4} N m to the stop, \
         {:.4} N m from it (switching at once: {:.3} / {:.3} N m)",
        new.step_to_stop, new.step_from_stop, old.step_to_stop, old.step_from_stop
    );
    // The state changes on time; only the torque blends.
    assert_eq!(new.hold_after, 9);
    assert_eq!(new.stop_after, stop_ticks);
    assert!(new.step_to_stop <= STEP_BOUND_NM, "step {} N m", new.step_to_stop);
    assert!(new.step_from_stop <= STEP_BOUND_NM, "step {} N m", new.step_from_stop);
    assert!(new.max_tau_m <= tau_max);
    // Hold has converged to the last gravity torque plus damping: the task part of u (the push
    // balance) is gone, not frozen.
    assert!(
        new.hold_law_error < 1e-4,
        "u off the Hold law by {}",
        new.hold_law_error
    );
    // The same check fails on the old behaviour (3 × 0.8 N m in one tick).
    assert_eq!(old.hold_after, 9);
    assert!(old.step_to_stop > 40.0 * STEP_BOUND_NM, "old step {}", old.step_to_stop);
}

/// Largest |Δτ_m| per tick and largest |τ_m − τ_m,reference| over `ticks` ticks, where the
/// commands of the ticks in `lost` (counted from the start) are dropped; the reference run gets
/// them all.
fn glitch(cfg: JointConfig, lost: core::ops::Range<u32>, ticks: u32) -> (f32, f32, u32) {
    let mut rig = loaded_rig(cfg);
    let mut reference = loaded_rig(cfg);
    let mut prev = rig.last.tau_m_nm;
    let (mut step, mut dev) = (0.0f32, 0.0f32);
    for k in 0..ticks {
        let (last, last_ref) = (rig.last, reference.last);
        let out = rig.tick(&mut |c| (!lost.contains(&k)).then(|| torque_cmd(c, &last)));
        let out_ref = reference.tick(&mut |c| Some(torque_cmd(c, &last_ref)));
        step = step.max((out.tau_m_nm - prev).abs());
        prev = out.tau_m_nm;
        dev = dev.max((out.tau_m_nm - out_ref.tau_m_nm).abs());
        assert_eq!(out_ref.report.node_state, NodeState::Enabled);
    }
    assert_eq!(rig.last.report.node_state, NodeState::Enabled, "resumed");
    (step, dev, rig.last.report.watchdog_trips)
}

#[test]
fn resuming_after_a_glitch_is_bumpless() {
    // Three lost command frames in a row (the one on tick 0 is the first): the watchdog trips on
    // tick 8 and the command of tick 9 resumes Enabled.
    let (step, dev, trips) = glitch(blended(), 0..9, 600);
    let (old_step, old_dev, old_trips) = glitch(unblended(), 0..9, 600);
    println!(
        "one-cycle Hold under load: largest |Δτ_m| per tick {step:.4} N m, largest deviation from the \
         uninterrupted run {dev:.4} N m (switching at once: {old_step:.3} / {old_dev:.3} N m)"
    );
    assert_eq!((trips, old_trips), (1, 1));
    assert!(step <= STEP_BOUND_NM, "step {step} N m");
    // One tick of Hold at 2.4/150 N m a tick, then the blend back.
    assert!(dev < 0.1, "deviation {dev} N m");
    assert!(old_step > 20.0 * STEP_BOUND_NM);
}

#[test]
fn leaving_a_commanded_hold_is_bumpless() {
    for (name, cfg) in [("blended", blended()), ("at once", unblended())] {
        let mut rig = loaded_rig(cfg);
        let mut prev = rig.last.tau_m_nm;
        let mut step = 0.0f32;
        let mut step_exit = 0.0f32;
        // 20 ms of commanded Hold (the central tier keeps sending g), then Torque again.
        for k in 0..900u32 {
            let last = rig.last;
            let out = rig.tick(&mut |c| {
                Some(if k < 60 {
                    JointCommand {
                        gravity_nm: GRAVITY_NM,
                        ..command(c, Mode::Hold, true, 0.0)
                    }
                } else {
                    torque_cmd(c, &last)
                })
            });
            if (3..60).contains(&k) {
                assert_eq!(out.report.node_state, NodeState::Hold, "tick {k}");
            }
            let s = (out.tau_m_nm - prev).abs();
            prev = out.tau_m_nm;
            step = step.max(s);
            if k >= 60 {
                step_exit = step_exit.max(s);
            }
        }
        assert_eq!(rig.last.report.node_state, NodeState::Enabled);
        println!(
            "commanded Hold for 20 ms and back ({name}): largest |Δτ_m| per tick {step:.4} N m, {step_exit:.4} after the exit"
        );
        if name == "blended" {
            assert!(step <= STEP_BOUND_NM, "step {step} N m");
        } else {
            assert!(step_exit > 10.0 * STEP_BOUND_NM, "the old exit steps: {step_exit}");
        }
    }
}

#[test]
fn a_mode_change_is_bumpless() {
    // Torque → Impedance holding the current position with the gravity torque: the push balance
    // moves from the bus torque into the motor spring without a step.
    let mut rig = loaded_rig(blended());
    let theta_d = rig.last.report.theta_rad;
    let mut prev = rig.last.tau_m_nm;
    let mut step = 0.0f32;
    for _ in 0..3000 {
        let out = rig.tick(&mut |c| {
            Some(JointCommand {
                theta_d_rad: theta_d,
                gravity_nm: GRAVITY_NM,
                stiffness_nm_per_rad: 50.0,
                damping_nms_per_rad: 5.0,
                ..command(c, Mode::Impedance, true, 0.0)
            })
        });
        step = step.max((out.tau_m_nm - prev).abs());
        prev = out.tau_m_nm;
    }
    println!("Torque → Impedance under the load: largest |Δτ_m| per tick {step:.4} N m");
    assert_eq!(rig.last.report.mode, Mode::Impedance);
    assert!(step <= STEP_BOUND_NM, "step {step} N m");
}

#[test]
fn faults_cut_at_once_during_a_transfer() {
    // Encoder fault 10 ticks into the Hold blend: torque off on that very tick.
    let mut rig = loaded_rig(blended());
    for _ in 0..19 {
        rig.tick(&mut |_| None);
    }
    assert_eq!(rig.last.report.node_state, NodeState::Hold);
    assert!(rig.last.tau_m_nm.abs() > 1.0, "blend still carrying the load");
    let mut s = rig.plant.sample();
    s.theta_valid = false;
    let out = rig.tick_with(s, None);
    assert_eq!(out.report.node_state, NodeState::Fault);
    assert_eq!(out.tau_m_nm, 0.0);

    // Torque-sensor fault: the fault reaction (gravity minus damping, no blend) on that tick.
    let mut rig = loaded_rig(blended());
    for _ in 0..19 {
        rig.tick(&mut |_| None);
    }
    let d = rig.ctrl.config().supervision.fault_damping_nms_per_rad;
    let s = SensorSample {
        tau_valid: false,
        ..rig.plant.sample()
    };
    let out = rig.tick_with(s, None);
    assert_eq!(out.report.node_state, NodeState::Fault);
    let expected = GRAVITY_NM - d * out.report.theta_dot_rad_s;
    assert!((out.tau_m_nm - expected).abs() < 1e-5, "{} vs {expected}", out.tau_m_nm);
}
