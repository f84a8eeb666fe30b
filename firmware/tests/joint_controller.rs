//! Behaviour of the joint node with small deterministic inputs: start-up, enabling, the
//! watchdog, command rejection, sensor faults, limits, interpolation and the impedance mode.
//! Physics against host-sim's plant: `tests/tests/joint_tier.rs`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Rig, TinyJoint, command, one_link_config};
use firmware::joint::{
    ConfigError, FaultCode, JointCommand, JointController, JointInput, LimitFlags, Mode, NodeState, RejectReason,
    SensorSample,
};

#[test]
fn motor_stays_off_until_seeded_and_enabled_with_a_rising_edge() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 1.0)));
    assert_eq!(out.report.node_state, NodeState::Disabled);
    assert_eq!(out.tau_m_nm, 0.0);
    // Enable held high from power-up never enables.
    let out = rig.run(30, &mut |c| Some(command(c, Mode::Torque, true, 1.0)));
    assert_eq!(out.report.node_state, NodeState::Ready);
    assert_eq!(out.tau_m_nm, 0.0);
    rig.run(3, &mut |c| Some(command(c, Mode::Torque, false, 1.0)));
    let out = rig.run(3, &mut |c| Some(command(c, Mode::Torque, true, 1.0)));
    assert_eq!(out.report.node_state, NodeState::Enabled);
    assert_eq!(out.report.mode, Mode::Torque);
    assert!(out.tau_m_nm > 0.0);
}

#[test]
fn torque_loop_realises_the_inertia_shaping_law() {
    // τ_m = (B/B_θ) u + (1 − B/B_θ) τ − D̄_τ τ̇ (seed 002 eq. 7.3 + 7.76), friction off.
    let mut cfg = one_link_config();
    cfg.friction_coulomb_nm = 0.0;
    cfg.friction_viscous_nms_per_rad = 0.0;
    let ratio = cfg.rotor_inertia_kg_m2 / cfg.apparent_inertia_kg_m2();
    let d_bar = cfg.torque_gains.d_bar_s;
    let mut rig = Rig::new(cfg, TinyJoint::one_link());
    rig.enable(Mode::Torque, 0.0);
    let mut worst: f32 = 0.0;
    for k in 0..600 {
        let u = if k < 300 { 0.8 } else { -0.5 };
        let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, u)));
        let r = out.report;
        let expected = ratio * r.u_nm + (1.0 - ratio) * r.tau_nm - d_bar * r.tau_dot_nm_s;
        worst = worst.max((out.tau_m_nm - expected).abs());
    }
    assert!(worst < 1e-5, "law mismatch {worst}");
    assert!((ratio - 3.0).abs() < 1e-6);
}

#[test]
fn watchdog_holds_within_three_ms_and_stops_after_the_configured_time() {
    let cfg = one_link_config();
    let stop_ticks = (cfg.supervision.stop_delay_s * 3000.0).round() as u32;
    let mut rig = Rig::new(cfg, TinyJoint::one_link());
    rig.enable(Mode::Torque, 2.0);
    // Spin the link up, then the central tier goes silent right after a command.
    rig.run(2999, &mut |c| Some(command(c, Mode::Torque, true, 2.0)));
    while !rig.now.is_multiple_of(3) {
        rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 2.0)));
    }
    rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 2.0)));
    let last_cmd = rig.now - 1;
    assert!(rig.plant.qd > 0.2, "moving: {}", rig.plant.qd);
    let tau_max = rig.ctrl.config().limits.tau_m_max_nm;
    let mut hold_at = None;
    let mut stop_at = None;
    let mut max_tau: f32 = 0.0;
    for _ in 0..60_000 {
        let out = rig.tick(&mut |_| None);
        max_tau = max_tau.max(out.tau_m_nm.abs());
        let t = rig.now - 1;
        if hold_at.is_none() && out.report.node_state == NodeState::Hold {
            hold_at = Some(t);
        }
        if stop_at.is_none() && out.report.stopping {
            stop_at = Some(t);
        }
    }
    let hold_at = hold_at.expect("never held");
    // Commands were due at +3, +6 and +9 ticks: Hold on the tick the third one was missed, 3 ms
    // after the last valid command.
    assert_eq!(hold_at - last_cmd, 9);
    let stop_at = stop_at.expect("never stopped");
    assert_eq!(stop_at - last_cmd, stop_ticks);
    assert_eq!(rig.last.report.watchdog_trips, 1);
    assert!(max_tau <= tau_max, "torque {max_tau} above the limit {tau_max}");
    // The stop ended with the brake closed and the power stage off (T11).
    assert_eq!(rig.plant.thetad, 0.0, "the brake holds the motor");
    assert_eq!(rig.last.report.node_state, NodeState::Ready);
    assert!(rig.last.brake_engaged && !rig.last.amplifier_on && rig.last.tau_m_nm == 0.0);
}

#[test]
fn a_command_on_the_last_due_tick_keeps_the_joint_enabled() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 0.5);
    while !rig.now.is_multiple_of(3) {
        rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 0.5)));
    }
    rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 0.5)));
    // Two cycles lost, the third arrives on its tick (+9): still Enabled, flagged late before.
    for k in 1..9 {
        let out = rig.tick_with(rig.plant.sample(), None);
        assert_eq!(out.report.node_state, NodeState::Enabled);
        assert_eq!(out.report.limits.contains(LimitFlags::COMMAND_LATE), k >= 3, "tick {k}");
    }
    rig.cycle = rig.cycle.wrapping_add(3);
    let out = rig.tick_with(rig.plant.sample(), Some(command(rig.cycle, Mode::Torque, true, 0.5)));
    assert_eq!(out.report.node_state, NodeState::Enabled);
    assert_eq!(out.report.watchdog_trips, 0);
}

#[test]
fn nan_command_is_rejected_counted_and_changes_nothing() {
    let mut a = Rig::new(one_link_config(), TinyJoint::one_link());
    let mut b = Rig::new(one_link_config(), TinyJoint::one_link());
    a.enable(Mode::Torque, 1.0);
    b.enable(Mode::Torque, 1.0);
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    for (i, x) in bad.iter().enumerate() {
        // a: a non-finite command in the cycle; b: no command at all. Same output.
        a.run(3, &mut |c| Some(command(c, Mode::Torque, true, 1.0)));
        b.run(3, &mut |c| Some(command(c, Mode::Torque, true, 1.0)));
        while !a.now.is_multiple_of(3) {
            a.tick(&mut |_| None);
            b.tick(&mut |_| None);
        }
        let oa = a.tick(&mut |c| Some(command(c, Mode::Torque, true, *x)));
        let ob = b.tick(&mut |_| None);
        assert_eq!(oa.tau_m_nm, ob.tau_m_nm);
        assert_eq!(oa.report.rejected_commands, i as u32 + 1);
        assert_eq!(oa.report.last_reject, RejectReason::NonFinite);
        assert_eq!(oa.report.node_state, NodeState::Enabled);
    }
    // A stream of NaN commands is a lost central tier: Hold, motor torque bounded.
    let tau_max = a.ctrl.config().limits.tau_m_max_nm;
    for _ in 0..300 {
        let o = a.tick(&mut |c| {
            Some(JointCommand {
                gravity_nm: f32::NAN,
                ..command(c, Mode::Torque, true, 1.0)
            })
        });
        assert!(o.tau_m_nm.abs() <= tau_max);
    }
    assert_eq!(a.last.report.node_state, NodeState::Hold);
    assert_eq!(a.last.report.rejected_commands, 3 + 100);
}

#[test]
fn out_of_range_and_stale_commands_are_rejected_duplicates_ignored() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 0.0);
    let max = rig.ctrl.config().acceptance.torque_max_nm;
    let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 1.01 * max)));
    assert_eq!(out.report.last_reject, RejectReason::TorqueRange);
    assert_eq!(out.report.rejected_commands, 1);
    let s = rig.plant.sample();
    let cycle = rig.last.report.cycle;
    // The same cycle again: silently ignored.
    let out = rig.tick_with(s, Some(command(cycle, Mode::Torque, true, 0.5)));
    assert_eq!(out.report.rejected_commands, 1);
    // An older cycle: stale.
    let out = rig.tick_with(s, Some(command(cycle.wrapping_sub(2), Mode::Torque, true, 0.5)));
    assert_eq!(out.report.rejected_commands, 2);
    assert_eq!(out.report.last_reject, RejectReason::StaleCycle);
    // An impedance set-point far from the joint: rejected, not a jump.
    let s = rig.plant.sample();
    let far = JointCommand {
        theta_d_rad: s.theta_rad + 1.0,
        stiffness_nm_per_rad: 10.0,
        ..command(cycle.wrapping_add(1), Mode::Impedance, true, 0.0)
    };
    let out = rig.tick_with(s, Some(far));
    assert_eq!(out.report.last_reject, RejectReason::PositionError);
    assert_eq!(out.report.mode, Mode::Torque);
}

#[test]
fn commands_are_ramp_interpolated_to_the_tick_rate() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 0.0);
    while !rig.now.is_multiple_of(3) {
        rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 0.0)));
    }
    // A 1 kHz ramp of 0.3 N m per cycle: the 3 kHz u must be the linear interpolation, 2 ticks late.
    let mut n = 0.0f32;
    let mut us = Vec::new();
    for _ in 0..30 {
        let out = rig.tick(&mut |c| {
            n += 1.0;
            Some(command(c, Mode::Torque, true, 0.3 * n))
        });
        us.push(out.report.u_nm);
    }
    for (j, u) in us.iter().enumerate().skip(3) {
        let expected = 0.3 * ((j as f32 + 3.0) / 3.0 - 2.0 / 3.0);
        assert!((u - expected).abs() < 1e-4, "tick {j}: {u} vs {expected}");
    }
}

#[test]
fn encoder_jump_latches_a_fault_with_the_motor_off_until_cleared() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 1.0);
    let mut s = rig.plant.sample();
    s.theta_rad += 0.05;
    let out = rig.tick_with(s, None);
    assert_eq!(out.report.node_state, NodeState::Fault);
    assert_eq!(out.report.fault, FaultCode::ENCODER_JUMP);
    assert_eq!(out.tau_m_nm, 0.0);
    assert_eq!(out.report.fault_count, 1);
    // Latched: good samples and commands do not clear it.
    let out = rig.run(30, &mut |c| Some(command(c, Mode::Torque, true, 1.0)));
    assert_eq!(out.report.fault, FaultCode::ENCODER_JUMP);
    // A clear-fault edge does: back to Disabled, then Ready after seeding.
    let mut clr = command(0, Mode::Disabled, false, 0.0);
    clr.control |= firmware::joint::ControlWord::CLEAR_FAULT;
    let out = rig.run(3, &mut |c| Some(JointCommand { cycle: c, ..clr }));
    assert!(matches!(out.report.node_state, NodeState::Disabled | NodeState::Ready));
    let out = rig.run(12, &mut |c| Some(command(c, Mode::Disabled, false, 0.0)));
    assert_eq!(out.report.node_state, NodeState::Ready);
    assert_eq!(out.report.fault, FaultCode::NONE);
    assert_eq!(out.report.fault_count, 1);
}

fn fault_after(mut corrupt: impl FnMut(u32, &mut SensorSample), ticks: u32) -> (FaultCode, u32, f32) {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 1.0);
    let mut max_tau: f32 = 0.0;
    for k in 0..ticks {
        let mut s = rig.plant.sample();
        corrupt(k, &mut s);
        let cmd = (rig.now.is_multiple_of(3)).then(|| {
            rig.cycle = rig.cycle.wrapping_add(1);
            command(rig.cycle, Mode::Torque, true, 1.0)
        });
        let out = rig.tick_with(s, cmd);
        max_tau = max_tau.max(out.tau_m_nm.abs());
        if out.report.node_state == NodeState::Fault {
            return (out.report.fault, k, max_tau);
        }
    }
    (FaultCode::NONE, ticks, max_tau)
}

#[test]
fn torque_sensor_faults_are_detected() {
    let full = one_link_config().sensors.tau_full_scale_nm;
    assert_eq!(
        fault_after(|_, s| s.tau_valid = false, 5).0,
        FaultCode::TORQUE_SENSOR_INVALID
    );
    assert_eq!(
        fault_after(|_, s| s.tau_nm = f32::NAN, 5).0,
        FaultCode::TORQUE_SENSOR_INVALID
    );
    assert_eq!(
        fault_after(|_, s| s.tau_nm = full, 5).0,
        FaultCode::TORQUE_SENSOR_SATURATED
    );
    assert_eq!(
        fault_after(
            |k, s| if k == 50 {
                s.tau_nm += 1.0
            },
            100
        )
        .0,
        FaultCode::TORQUE_SENSOR_JUMP
    );
    // Stuck at the reading of tick 0 while the loop pushes: detected after `stuck_ticks`.
    let mut stuck = None;
    let (code, k, _) = fault_after(
        |_, s| {
            let v = *stuck.get_or_insert(s.tau_nm - 0.3);
            s.tau_nm = v;
        },
        1000,
    );
    assert_eq!(code, FaultCode::TORQUE_SENSOR_STUCK);
    let stuck_ticks = u32::from(one_link_config().sensors.stuck_ticks);
    assert!(k + 1 >= stuck_ticks && k < stuck_ticks + 5, "after {k} ticks");
    // A slowly growing offset (drift) that no jump check sees: the momentum residual does.
    let (code, k, max_tau) = fault_after(|k, s| s.tau_nm -= 2e-4 * k as f32, 6000);
    assert_eq!(code, FaultCode::TORQUE_SENSOR_IMPLAUSIBLE, "after {k} ticks");
    assert!(max_tau <= one_link_config().limits.tau_m_max_nm);
}

#[test]
fn an_external_link_torque_is_not_a_sensor_fault() {
    // The residual watches the motor equation, which a link-side load does not enter.
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 0.0);
    let mut worst: f32 = 0.0;
    for k in 0..6000 {
        rig.plant.tau_ext = if (1000..3000).contains(&k) { -3.0 } else { 0.0 };
        let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 0.0)));
        worst = worst.max(out.report.residual_nm.abs());
    }
    assert_eq!(rig.last.report.node_state, NodeState::Enabled);
    assert!(worst < 0.05, "residual {worst}");
    assert!(rig.plant.qd.abs() > 0.1, "the push moved the link");
}

#[test]
fn encoder_and_link_encoder_faults_are_detected() {
    assert_eq!(
        fault_after(|_, s| s.theta_valid = false, 5).0,
        FaultCode::ENCODER_INVALID
    );
    assert_eq!(
        fault_after(|_, s| s.theta_rad = f32::INFINITY, 5).0,
        FaultCode::ENCODER_INVALID
    );
    // A consistent link encoder is fine; an inconsistent one is a fault.
    let ok = fault_after(|_, s| s.q_link_rad = Some(s.theta_rad - s.tau_nm / 100.0), 300);
    assert_eq!(ok.0, FaultCode::NONE);
    let bad = fault_after(|_, s| s.q_link_rad = Some(s.theta_rad - s.tau_nm / 100.0 + 0.1), 10);
    assert_eq!(bad.0, FaultCode::LINK_ENCODER_MISMATCH);
}

#[test]
fn sensor_fault_reaction_is_gravity_plus_damping_and_bounded() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 2.0);
    rig.run(3000, &mut |c| Some(command(c, Mode::Torque, true, 2.0)));
    let d = rig.ctrl.config().supervision.fault_damping_nms_per_rad;
    let v0 = rig.plant.thetad;
    let mut s = rig.plant.sample();
    s.tau_valid = false;
    let out = rig.tick_with(s, None);
    assert_eq!(out.report.fault, FaultCode::TORQUE_SENSOR_INVALID);
    // No gravity command was given (0): pure motor damping on the filtered θ̇, within the limit.
    let max = rig.ctrl.config().limits.tau_m_max_nm;
    let expected = (-d * out.report.theta_dot_rad_s).clamp(-max, max);
    assert!((out.tau_m_nm - expected).abs() < 1e-5);
    assert!(out.tau_m_nm < 0.0 && v0 > 0.0);
}

#[test]
fn position_wall_stops_the_joint_before_the_limit() {
    let mut cfg = one_link_config();
    cfg.limits.q_max_rad = 0.3;
    let zone = cfg.limits.position_zone_rad;
    let mut rig = Rig::new(cfg, TinyJoint::one_link());
    rig.enable(Mode::Torque, 0.5);
    let mut q_max = f64::MIN;
    let mut walled = false;
    for _ in 0..30_000 {
        let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 0.5)));
        q_max = q_max.max(rig.plant.q);
        walled |= out.report.limits.contains(LimitFlags::POSITION);
        assert_ne!(out.report.node_state, NodeState::Fault);
    }
    assert!(walled);
    assert!(q_max < 0.3, "q reached {q_max}");
    assert!(q_max > 0.3 - f64::from(zone), "never entered the zone");
    assert!(
        rig.plant.qd.abs() < 1e-2,
        "comes to rest against the wall: {}",
        rig.plant.qd
    );
}

#[test]
fn overspeed_is_damped_then_a_fault() {
    let mut cfg = one_link_config();
    cfg.limits.qd_max_rad_s = 0.5;
    cfg.limits.overspeed_damping_nms_per_rad = 30.0;
    let mut rig = Rig::new(cfg, TinyJoint::one_link());
    rig.enable(Mode::Torque, 1.0);
    let mut damped = false;
    let mut fault = FaultCode::NONE;
    for _ in 0..18_000 {
        let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 1.0)));
        damped |= out.report.limits.contains(LimitFlags::VELOCITY);
        if out.report.node_state == NodeState::Fault {
            fault = out.report.fault;
            break;
        }
    }
    assert!(damped);
    // 1 N m against the 30 N m s/rad over-speed damper settles at 0.5 + 1/30 rad/s: no fault...
    assert_eq!(fault, FaultCode::NONE);
    assert!(
        (rig.plant.thetad - (0.5 + 1.0 / 30.0)).abs() < 0.01,
        "θ̇ = {}",
        rig.plant.thetad
    );
    // ...but an outside push beyond it is.
    rig.plant.tau_ext = 30.0;
    let out = rig.run(30_000, &mut |c| Some(command(c, Mode::Torque, true, 1.0)));
    assert_eq!(out.report.fault, FaultCode::OVER_VELOCITY);
}

#[test]
fn torque_limit_clamps_and_flags() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.plant.locked = true;
    let max = rig.ctrl.config().limits.tau_m_max_nm;
    rig.enable(Mode::Torque, 0.0);
    let out = rig.run(3, &mut |c| Some(command(c, Mode::Torque, true, 1.2 * max)));
    assert_eq!(out.tau_m_nm, max);
    assert!(out.report.limits.contains(LimitFlags::MOTOR_TORQUE));
}

#[test]
fn joint_impedance_gives_the_series_stiffness_of_seed_002_eq_7_7() {
    // Static link stiffness of the motor PD in series with the spring: (K_θ⁻¹ + K⁻¹)⁻¹ (§7.5.1);
    // with K_θ from `motor_stiffness_for` it is the requested one.
    let cfg = one_link_config();
    let k_ext = 40.0;
    let k_theta = cfg.motor_stiffness_for(k_ext).unwrap();
    let d_theta = 0.5 * cfg.acceptance.damping_max_nms_per_rad;
    let mut rig = Rig::new(cfg, TinyJoint::one_link());
    let imp = move |c: u16| {
        Some(JointCommand {
            stiffness_nm_per_rad: k_theta,
            damping_nms_per_rad: d_theta,
            theta_d_rad: 0.0,
            ..command(c, Mode::Impedance, true, 0.0)
        })
    };
    rig.run(12, &mut |c| Some(command(c, Mode::Impedance, false, 0.0)));
    rig.run(30, &mut { imp });
    assert_eq!(rig.last.report.mode, Mode::Impedance);
    rig.plant.tau_ext = 1.2;
    rig.run(60_000, &mut { imp });
    let stiffness = rig.plant.tau_ext / rig.plant.q;
    assert!(
        (stiffness / f64::from(k_ext) - 1.0).abs() < 0.01,
        "link stiffness {stiffness} vs {k_ext}"
    );
    assert!(rig.plant.qd.abs() < 1e-4);
}

/// The link's kinetic energy plus the spring's, about the motor position (J).
fn link_energy(p: &TinyJoint) -> f64 {
    0.5 * p.m * p.qd * p.qd + 0.5 * p.k * (p.theta - p.q).powi(2)
}

#[test]
fn quick_stop_brings_the_joint_to_standstill_and_needs_re_enabling() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.enable(Mode::Torque, 2.0);
    rig.run(3000, &mut |c| Some(command(c, Mode::Torque, true, 2.0)));
    let mut qs = command(0, Mode::Torque, true, 2.0);
    qs.control |= firmware::joint::ControlWord::QUICK_STOP;
    let out = rig.run(3, &mut |c| Some(JointCommand { cycle: c, ..qs }));
    assert_eq!(out.report.node_state, NodeState::Hold);
    assert!(out.report.stopping);
    let max = rig.ctrl.config().limits.tau_m_max_nm;
    let mut parked_at = None;
    let mut park_energy = 0.0;
    for i in 0..60_000u32 {
        let out = rig.tick(&mut |c| Some(command(c, Mode::Torque, true, 2.0)));
        assert!(out.tau_m_nm.abs() <= max);
        match out.report.node_state {
            NodeState::Hold => assert!(parked_at.is_none(), "back in Hold after parking"),
            NodeState::Ready => {
                if parked_at.is_none() {
                    parked_at = Some(i);
                    park_energy = link_energy(&rig.plant);
                }
                // Parked: the brake holds the motor, the power stage is off; the link may only
                // swing on its spring with the energy it had (no torque feeds it).
                assert!(out.brake_engaged && !out.amplifier_on && out.tau_m_nm == 0.0);
                assert_eq!(rig.plant.thetad, 0.0);
                assert!(link_energy(&rig.plant) <= park_energy * 1.001 + 1e-12);
            }
            s => panic!("{s:?} during the stop"),
        }
    }
    // Stopped, braked, power stage off: the enable held high does not restart it.
    let parked_at = parked_at.expect("the stop never ended with the brake");
    // The soft link (0.6 Hz on its spring) does not balance within the settling bound: the stop
    // brakes after the ramp plus the bound (`stop_settle_max_s`) whatever the swing.
    let bound = rig.ctrl.config().supervision.stop_settle_max_s + 0.5;
    assert!(
        f64::from(parked_at) < f64::from(bound) * 3000.0,
        "parked after {parked_at} ticks"
    );
    rig.run(3, &mut |c| Some(command(c, Mode::Torque, false, 0.0)));
    let out = rig.run(3, &mut |c| Some(command(c, Mode::Torque, true, 0.0)));
    assert_eq!(out.report.node_state, NodeState::Enabled);
}

#[test]
fn bad_configurations_are_refused_with_the_field_name() {
    let mut cfg = one_link_config();
    cfg.tau_dot_cutoff_hz = 2000.0;
    assert!(matches!(
        JointController::new(cfg),
        Err(ConfigError::Invalid {
            field: "tau_dot_cutoff_hz",
            ..
        })
    ));
    let mut cfg = one_link_config();
    cfg.stiffness_nm_per_rad = f32::NAN;
    assert!(matches!(
        JointController::new(cfg),
        Err(ConfigError::Invalid {
            field: "stiffness_nm_per_rad",
            ..
        })
    ));
    let mut cfg = one_link_config();
    cfg.torque_gains.d_bar_s = 10.0;
    assert!(matches!(
        JointController::new(cfg),
        Err(ConfigError::Invalid {
            field: "torque_gains.d_bar_s",
            ..
        })
    ));
    let mut cfg = one_link_config();
    cfg.supervision.stop_delay_s = 1e-3;
    assert!(matches!(
        JointController::new(cfg),
        Err(ConfigError::Invalid {
            field: "supervision.stop_delay_s",
            ..
        })
    ));
    let model = shared_model::presets::one_link_elastic().unwrap().cast::<f32>();
    assert!(matches!(
        firmware::joint::JointConfig::from_model(&model, 1, 3000.0),
        Err(ConfigError::JointIndex { index: 1, joints: 1 })
    ));
}

#[test]
fn a_tick_counter_wrap_does_not_trip_the_watchdog() {
    let mut rig = Rig::new(one_link_config(), TinyJoint::one_link());
    rig.now = u32::MAX - 100;
    rig.enable(Mode::Torque, 0.5);
    let out = rig.run(600, &mut |c| Some(command(c, Mode::Torque, true, 0.5)));
    assert_eq!(out.report.node_state, NodeState::Enabled);
    assert!(rig.now < 1000);
}

#[test]
fn garbage_inputs_never_panic_and_the_torque_stays_bounded() {
    // A deterministic pseudo-random walk over samples and commands, including NaN/Inf.
    let mut ctrl = JointController::new(one_link_config()).unwrap();
    let max = one_link_config().limits.tau_m_max_nm;
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let pick = |r: u64| match r % 8 {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => -1e30,
        _ => ((r >> 8) % 2000) as f32 * 0.01 - 10.0,
    };
    for now in 0..200_000u32 {
        let r = next();
        let sample = SensorSample {
            theta_rad: pick(r),
            tau_nm: pick(r >> 3),
            q_link_rad: (r & 0x100 != 0).then(|| pick(r >> 5)),
            theta_valid: r & 0x200 != 0,
            tau_valid: r & 0x400 != 0,
        };
        let command = (r & 0x800 != 0).then(|| JointCommand {
            cycle: (r >> 16) as u16,
            mode: Mode::try_from(((r >> 32) % 5) as u8).unwrap(),
            control: (if r & 0x1000 != 0 {
                firmware::joint::ControlWord::ENABLE
            } else {
                firmware::joint::ControlWord::empty()
            }) | (if r & 0x2000 != 0 {
                firmware::joint::ControlWord::CLEAR_FAULT
            } else {
                firmware::joint::ControlWord::empty()
            }) | (if r & 0x4000 == 0x4000 && r & 0x8000 != 0 {
                firmware::joint::ControlWord::QUICK_STOP
            } else {
                firmware::joint::ControlWord::empty()
            }),
            torque_nm: pick(r >> 20),
            theta_d_rad: pick(r >> 24),
            gravity_nm: pick(r >> 28),
            stiffness_nm_per_rad: pick(r >> 36).abs(),
            damping_nms_per_rad: pick(r >> 40).abs(),
        });
        let out = ctrl.tick(&JointInput { now, sample, command });
        assert!(out.tau_m_nm.is_finite() && out.tau_m_nm.abs() <= max);
    }
}
