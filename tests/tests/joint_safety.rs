//! The joint tier's local safety on the full LWR-II with gravity (host-sim plant, seven firmware
//! joint controllers, a stand-in central tier that runs joint impedance with the gravity torque of
//! seed 000 Thm. 5.1):
//!
//! * when the commands stop, every joint is in Hold within 3 ms, stops under control after the
//!   configured delay, the arm does not sag, and no motor torque exceeds its limit;
//! * NaN commands are rejected and counted, change nothing, and the motor torque stays bounded; a
//!   burst of them is a lost central tier (Hold), and valid commands resume the motion.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod joint_support;

use firmware::joint::{JointCommand, JointConfig, JointOutput, NodeState, RejectReason};
use host_sim::plant::PlantConfig;
use joint_support::{Rig, configs, hold_at, static_state};
use nalgebra::SVector;
use shared_model::{RobotModel, presets};

const N: usize = 7;

fn q0() -> SVector<f64, N> {
    SVector::from_column_slice(&[0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])
}

/// The set-point at time t: joint 1 swings at 0.4 rad/s, joint 4 (gravity-loaded) at 0.25 rad/s.
fn q_d(t: f64) -> SVector<f64, N> {
    let mut q = q0();
    q[0] += 0.4 * t;
    q[3] += 0.25 * t;
    q
}

fn central(model: &RobotModel<f64, N>, cfgs: &[JointConfig; N], cycle: u16) -> [Option<JointCommand>; N] {
    let t = f64::from(cycle) * 1e-3;
    let q = q_d(t);
    let (_, g) = static_state(model, &q);
    core::array::from_fn(|i| Some(hold_at(cycle, &cfgs[i], q[i], g[i])))
}

fn rig() -> (Rig<N>, RobotModel<f64, N>, [JointConfig; N]) {
    let model = presets::lwr2().unwrap();
    let cfgs = configs(&model);
    let pc = PlantConfig {
        substeps: 2,
        ..PlantConfig::default()
    };
    (Rig::new(model, pc, q0(), cfgs), model, cfgs)
}

#[test]
fn lost_commands_hold_within_3_ms_then_stop_under_control_without_sagging() {
    let (mut rig, model, cfgs) = rig();
    let tau_max: [f32; N] = core::array::from_fn(|i| cfgs[i].limits.tau_m_max_nm);
    let stop_ticks = (cfgs[0].supervision.stop_delay_s * 3000.0).round() as u32;
    rig.start(&mut |c, _| central(&model, &cfgs, c));
    // Track the moving set-point for 0.5 s, ending right after a command tick.
    rig.run(1500, &mut |c, _| central(&model, &cfgs, c));
    while !rig.command_tick() {
        rig.step(&mut |c, _| central(&model, &cfgs, c));
    }
    rig.step(&mut |c, _| central(&model, &cfgs, c));
    let last_cmd = rig.now - 1;
    let qd_at_loss = rig.plant.state().qd;
    assert!(qd_at_loss[0] > 0.3 && qd_at_loss[3] > 0.15, "moving: {qd_at_loss:?}");
    let mut hold_at_tick = [None; N];
    let mut stop_at_tick = [None; N];
    let mut q_stop_start = SVector::<f64, N>::zeros();
    let mut speed_after_stop: f64 = 0.0;
    for _ in 0..(1.5 * 3000.0) as usize {
        let out: [JointOutput; N] = rig.tick(None);
        let t = rig.now - 1;
        for i in 0..N {
            let r = out[i].report;
            assert!(
                out[i].tau_m_nm.abs() <= tau_max[i],
                "joint {i}: {} N m",
                out[i].tau_m_nm
            );
            assert_ne!(r.node_state, NodeState::Fault, "joint {i}: {r:?}");
            if hold_at_tick[i].is_none() && r.node_state == NodeState::Hold {
                hold_at_tick[i] = Some(t - last_cmd);
            }
            if stop_at_tick[i].is_none() && r.stopping {
                stop_at_tick[i] = Some(t - last_cmd);
                q_stop_start[i] = rig.plant.state().q[i];
            }
        }
        if stop_at_tick.iter().all(Option::is_some) {
            speed_after_stop = speed_after_stop.max(rig.plant.state().qd.amax());
        }
    }
    for i in 0..N {
        let h = hold_at_tick[i].unwrap();
        // Commands were due at +3, +6, +9 ticks: Hold on the tick the third one was missed,
        // 3 ms after the last valid command.
        assert_eq!(h, 9, "joint {i}: Hold {h} ticks after the last command");
        assert_eq!(stop_at_tick[i], Some(stop_ticks), "joint {i}");
    }
    let s = rig.plant.state();
    println!(
        "watchdog: Hold {:?} ticks after the last command, stop at {stop_ticks} ticks; \
         max link speed after the stop began {speed_after_stop:.3} rad/s (at loss {:.3}); \
         final |q̇| {:.2e}, |θ̇| {:.2e} rad/s",
        hold_at_tick.map(|h| h.unwrap()),
        qd_at_loss.amax(),
        s.qd.amax(),
        s.thetad.amax()
    );
    // Standstill, and the arm neither fell nor ran away after the stop began.
    assert!(s.qd.amax() < 1e-3 && s.thetad.amax() < 1e-3, "not at standstill");
    assert!(speed_after_stop <= qd_at_loss.amax() + 1e-3);
    let drift = (s.q - q_stop_start).amax();
    assert!(drift < 0.1, "moved {drift} rad after the stop began");
    for (i, o) in rig.out.iter().enumerate() {
        // The stop ended at standstill with the brake closed and the power stage off (T11).
        assert_eq!(o.report.node_state, NodeState::Ready, "joint {i}");
        assert!(o.brake_engaged && !o.amplifier_on, "joint {i}");
        assert_eq!(o.report.watchdog_trips, 1);
    }
}

#[test]
fn nan_commands_are_rejected_counted_and_change_nothing() {
    let (mut clean, model, cfgs) = rig();
    let (mut dirty, _, _) = rig();
    let tau_max = cfgs[1].limits.tau_m_max_nm;
    clean.start(&mut |c, _| central(&model, &cfgs, c));
    dirty.start(&mut |c, _| central(&model, &cfgs, c));
    // Every 10th cycle joint 2's command carries a NaN (in a different field each time); the clean
    // rig gets no command for joint 2 in that cycle instead.
    let fields = 5;
    let mut injected = 0u32;
    let mut worst = 0.0f64;
    for _ in 0..3000 {
        let nan_cycle = dirty.command_tick() && dirty.cycle.wrapping_add(1) % 10 == 0;
        if nan_cycle {
            injected += 1;
        }
        let k = injected;
        clean.step(&mut |c, _| {
            let mut cmds = central(&model, &cfgs, c);
            if nan_cycle {
                cmds[1] = None;
            }
            cmds
        });
        let out = dirty.step(&mut |c, _| {
            let mut cmds = central(&model, &cfgs, c);
            if nan_cycle && let Some(x) = cmds[1].as_mut() {
                match k % fields {
                    0 => x.torque_nm = f32::NAN,
                    1 => x.theta_d_rad = f32::NAN,
                    2 => x.gravity_nm = f32::INFINITY,
                    3 => x.stiffness_nm_per_rad = f32::NAN,
                    _ => x.damping_nms_per_rad = f32::NEG_INFINITY,
                }
            }
            cmds
        });
        assert!(out[1].tau_m_nm.abs() <= tau_max);
        assert_eq!(out[1].report.node_state, NodeState::Enabled);
        worst = worst.max((dirty.plant.state().q - clean.plant.state().q).amax());
    }
    let r = dirty.out[1].report;
    println!(
        "NaN: {injected} injected, {} rejected ({:?}); largest state difference {worst:.2e} rad",
        r.rejected_commands, r.last_reject
    );
    assert_eq!(r.rejected_commands, injected);
    assert_eq!(r.last_reject, RejectReason::NonFinite);
    assert!(worst < 1e-9, "a rejected command changed the motion by {worst} rad");
    for (i, o) in dirty.out.iter().enumerate() {
        if i != 1 {
            assert_eq!(o.report.rejected_commands, 0);
        }
    }

    // A burst of NaNs (5 cycles) is a lost central tier: Hold; valid commands resume the motion.
    for _ in 0..15 {
        let out = dirty.step(&mut |c, _| {
            let mut cmds = central(&model, &cfgs, c);
            if let Some(x) = cmds[1].as_mut() {
                x.torque_nm = f32::NAN;
            }
            cmds
        });
        assert!(out[1].tau_m_nm.abs() <= tau_max);
    }
    assert_eq!(dirty.out[1].report.node_state, NodeState::Hold);
    assert_eq!(dirty.out[1].report.rejected_commands, injected + 5);
    dirty.run(30, &mut |c, _| central(&model, &cfgs, c));
    assert_eq!(dirty.out[1].report.node_state, NodeState::Enabled);
}
