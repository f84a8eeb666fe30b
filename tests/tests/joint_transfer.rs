//! Bumpless transfer on the full LWR-II with gravity (host-sim plant, seven firmware joint
//! controllers; docs/control-joint.md §2, "Transfers between laws"). The stand-in central tier
//! runs in Torque mode: u = g(q₀) − K_θ (θ − θ_d) − D θ̇ with θ_d = q₀ + K⁻¹g(q₀), computed
//! centrally from the joints' reports (the joint impedance of seed 000 Thm. 5.1, sent as a torque),
//! and sends g(q₀) in the gravity channel. A constant 20 N push on the tool is balanced by the
//! spring part of u, so u = g + task torque, with a task torque of up to 17.7 N m (joint 2).
//!
//! * Lost for good: every joint is in Hold 9 ticks (3 ms) after the last command, the controlled
//!   stop starts on time, no |Δτ_m| per tick exceeds `STEP_BOUND_NM` (switching at once, as
//!   before, steps by 3 × the task torque), Hold converges to g − D_hold θ̇, standstill, limits
//!   kept.
//! * A glitch (three command frames lost, the next one arrives): the same step bound, and the arm
//!   stays within a few µrad of the uninterrupted run.
//!
//! `cargo test -p system-tests --test joint_transfer -- --nocapture` prints the numbers quoted in
//! docs/control-joint.md.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod joint_support;

use firmware::joint::{JointCommand, JointConfig, JointOutput, Mode, NodeState};
use host_sim::contacts::WrenchSchedule;
use host_sim::plant::PlantConfig;
use joint_support::{Rig, cmd, configs, static_state};
use nalgebra::{SVector, Vector3};
use shared_model::{RobotModel, presets, spatial::Wrench};

const N: usize = 7;

/// The largest per-tick |Δτ_m| allowed on any joint (N m). The switching offset here is up to
/// (1 + K̄_τ) × 17.7 = 53 N m of τ_m; blended over 150 ticks it moves τ_m by 0.36 N m a tick, on
/// top of the law's own change.
const STEP_BOUND_NM: f32 = 0.5;

fn q0() -> SVector<f64, N> {
    SVector::from_column_slice(&[0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])
}

/// The stand-in central tier: joint impedance computed centrally and sent in Torque mode.
struct Central {
    theta_d: [f32; N],
    g: [f32; N],
    k: [f32; N],
    d: [f32; N],
}

impl Central {
    fn new(model: &RobotModel<f64, N>, cfgs: &[JointConfig; N]) -> Self {
        let (theta, g) = static_state(model, &q0());
        Self {
            theta_d: core::array::from_fn(|i| theta[i] as f32),
            g: core::array::from_fn(|i| g[i] as f32),
            k: core::array::from_fn(|i| cfgs[i].stiffness_nm_per_rad),
            d: core::array::from_fn(|i| 0.5 * cfgs[i].acceptance.damping_max_nms_per_rad),
        }
    }

    fn commands(&self, cycle: u16, out: &[JointOutput; N]) -> [Option<JointCommand>; N] {
        core::array::from_fn(|i| {
            let r = out[i].report;
            let u = self.g[i] - self.k[i] * (r.theta_rad - self.theta_d[i]) - self.d[i] * r.theta_dot_rad_s;
            Some(JointCommand {
                gravity_nm: self.g[i],
                ..cmd(cycle, Mode::Torque, u)
            })
        })
    }
}

/// A rig at rest at q₀ under the push, in Torque mode, right after a command tick.
fn loaded(transfer_time_s: Option<f32>) -> (Rig<N>, Central, [JointConfig; N]) {
    let model = presets::lwr2().unwrap();
    let mut cfgs = configs(&model);
    if let Some(t) = transfer_time_s {
        for c in &mut cfgs {
            c.supervision.transfer_time_s = t;
        }
    }
    let central = Central::new(&model, &cfgs);
    let pc = PlantConfig {
        substeps: 2,
        ..PlantConfig::default()
    };
    let mut rig = Rig::new(model, pc, q0(), cfgs);
    rig.start(&mut |c, o| central.commands(c, o));
    rig.plant.set_external_wrench(WrenchSchedule::Constant(Wrench {
        force: Vector3::new(20.0, 0.0, 0.0),
        moment: Vector3::zeros(),
    }));
    rig.run(9000, &mut |c, o| central.commands(c, o));
    while !rig.command_tick() {
        rig.step(&mut |c, o| central.commands(c, o));
    }
    rig.step(&mut |c, o| central.commands(c, o));
    assert!(
        rig.plant.state().qd.amax() < 1e-4,
        "not at rest: {:?}",
        rig.plant.state().qd
    );
    (rig, central, cfgs)
}

/// The largest task torque |u − g| over the joints.
fn task_torque(rig: &Rig<N>, central: &Central) -> f32 {
    (0..N)
        .map(|i| (rig.out[i].report.u_nm - central.g[i]).abs())
        .fold(0.0, f32::max)
}

struct Loss {
    hold_after: [u32; N],
    stop_after: [u32; N],
    max_step: f32,
    /// Largest |u − (g − D_hold θ̇)| over the last 100 ticks before the stop.
    hold_law_error: f32,
}

fn lose_commands(transfer_time_s: Option<f32>) -> Loss {
    let (mut rig, central, cfgs) = loaded(transfer_time_s);
    let task = task_torque(&rig, &central);
    assert!(task > 5.0, "the push must load the joints: {task} N m");
    println!("largest task torque |u − g| at the loss: {task:.2} N m");
    let last_cmd = rig.now - 1;
    let mut prev: [f32; N] = core::array::from_fn(|i| rig.out[i].tau_m_nm);
    let mut hold_after = [u32::MAX; N];
    let mut stop_after = [u32::MAX; N];
    let (mut max_step, mut hold_law_error) = (0.0f32, 0.0f32);
    for _ in 0..4500 {
        let out = rig.tick(None);
        let t = rig.now - 1 - last_cmd;
        for i in 0..N {
            let r = out[i].report;
            assert_ne!(r.node_state, NodeState::Fault, "joint {i}: {r:?}");
            assert!(out[i].tau_m_nm.abs() <= cfgs[i].limits.tau_m_max_nm);
            // Once parked (brake closed, power stage off) the brake carries the load: the drop
            // to zero torque is not a switch between laws.
            if out[i].amplifier_on {
                max_step = max_step.max((out[i].tau_m_nm - prev[i]).abs());
            }
            prev[i] = out[i].tau_m_nm;
            if hold_after[i] == u32::MAX && r.node_state == NodeState::Hold {
                hold_after[i] = t;
            }
            if stop_after[i] == u32::MAX && r.stopping {
                stop_after[i] = t;
            }
            if (200..300).contains(&t) {
                let d = cfgs[i].supervision.hold_damping_nms_per_rad;
                let hold_law = central.g[i] - d * r.theta_dot_rad_s;
                hold_law_error = hold_law_error.max((r.u_nm - hold_law).abs());
            }
        }
    }
    let s = rig.plant.state();
    assert!(s.qd.amax() < 1e-3 && s.thetad.amax() < 1e-3, "not at standstill");
    Loss {
        hold_after,
        stop_after,
        max_step,
        hold_law_error,
    }
}

#[test]
fn lost_commands_under_load_hold_on_time_without_a_torque_step() {
    let new = lose_commands(None);
    let old = lose_commands(Some(0.0));
    println!(
        "lwr2, 20 N push, commands lost for good: Hold after {:?} ticks, stop after {:?} ticks; largest \
         |Δτ_m| per tick {:.3} N m (switching at once: {:.2} N m); Hold law reached to {:.1e} N m",
        new.hold_after, new.stop_after[0], new.max_step, old.max_step, new.hold_law_error
    );
    for i in 0..N {
        assert_eq!(new.hold_after[i], 9, "joint {i}");
        assert_eq!(new.stop_after[i], 300, "joint {i}");
    }
    assert!(new.max_step <= STEP_BOUND_NM, "step {} N m", new.max_step);
    // Hold converged to the last gravity torque plus damping (the task torque has faded out).
    assert!(new.hold_law_error < 1e-3, "{}", new.hold_law_error);
    // The check fails on switching at once.
    assert!(old.max_step > 10.0 * STEP_BOUND_NM, "old step {}", old.max_step);
}

/// Largest per-tick |Δτ_m| and largest |q − q_reference| when the commands of three cycles in a
/// row are lost and the fourth arrives.
fn glitch(transfer_time_s: Option<f32>) -> (f32, f64, u32) {
    let (mut rig, central, _) = loaded(transfer_time_s);
    let (mut reference, _, _) = loaded(transfer_time_s);
    let mut prev: [f32; N] = core::array::from_fn(|i| rig.out[i].tau_m_nm);
    let (mut max_step, mut dev) = (0.0f32, 0.0f64);
    for k in 0..1500u32 {
        let out = rig.step(&mut |c, o| {
            if k < 9 { [None; N] } else { central.commands(c, o) }
        });
        reference.step(&mut |c, o| central.commands(c, o));
        for i in 0..N {
            // Once parked (brake closed, power stage off) the brake carries the load: the drop
            // to zero torque is not a switch between laws.
            if out[i].amplifier_on {
                max_step = max_step.max((out[i].tau_m_nm - prev[i]).abs());
            }
            prev[i] = out[i].tau_m_nm;
        }
        dev = dev.max((rig.plant.state().q - reference.plant.state().q).amax());
    }
    for (i, o) in rig.out.iter().enumerate() {
        assert_eq!(o.report.node_state, NodeState::Enabled, "joint {i}");
    }
    (max_step, dev, rig.out[1].report.watchdog_trips)
}

#[test]
fn a_three_frame_glitch_under_load_is_bumpless() {
    let (step, dev, trips) = glitch(None);
    let (old_step, old_dev, old_trips) = glitch(Some(0.0));
    println!(
        "lwr2, 20 N push, three command frames lost: largest |Δτ_m| per tick {step:.3} N m, largest link \
         deviation from the uninterrupted run {:.2} µrad (switching at once: {old_step:.2} N m, {:.2} µrad)",
        dev * 1e6,
        old_dev * 1e6
    );
    assert_eq!((trips, old_trips), (1, 1));
    assert!(step <= STEP_BOUND_NM, "step {step} N m");
    assert!(dev < old_dev, "the blend must not make the glitch worse");
    assert!(old_step > 10.0 * STEP_BOUND_NM, "old step {old_step}");
}
