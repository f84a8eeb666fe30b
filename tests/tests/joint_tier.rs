//! The joint tier against host-sim's elastic plant (issue 4, "must show"):
//!
//! * the torque step response with the link locked (rise time, overshoot) on `one_link_elastic`
//!   and on joint 1 of `lwr2` (the other six joints held by local joint impedance);
//! * the apparent motor inertia, identified from the response to an external torque, equals
//!   B_θ = B/(1 + K̄_τ) within 5 %;
//! * stability from K = 100 to 15,000 N m/rad with the gains scaled by `JointConfig::from_model`
//!   (seed 002 ch. 8 with erratum 7), with ideal and with realistic sensors and actuators.
//!
//! The numbers are printed; `cargo test -p system-tests --test joint_tier -- --nocapture` shows
//! them (they are the ones quoted in docs/control-joint.md).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod joint_support;

use firmware::joint::{JointCommand, JointConfig, JointOutput, Mode, NodeState};
use host_sim::contacts::{EndStops, WrenchSchedule};
use host_sim::plant::PlantConfig;
use joint_support::{DT, Rig, cmd, configs, hold_at, lstsq, second_order_metrics, static_state, step_metrics};
use nalgebra::{SVector, Vector3};
use shared_model::{RobotModel, Workspace, presets};

/// The result of a locked-link torque step.
#[derive(Debug)]
struct StepResult {
    rise_s: f64,
    overshoot: f64,
    final_error: f64,
    predicted_rise_s: f64,
    predicted_overshoot: f64,
    max_tau_m: f64,
}

/// Locks link `joint` against a stiff end stop at its start position q0 (the plant's limit is moved
/// there; the controller keeps the model's limits) and steps the torque command of that joint from
/// 0 to `step_nm` in `mode`; every other joint is held at q0 by joint impedance.
#[allow(clippy::too_many_arguments)]
fn locked_step<const N: usize>(
    model: RobotModel<f64, N>,
    cfgs: [JointConfig; N],
    plant_cfg: PlantConfig,
    joint: usize,
    q0: SVector<f64, N>,
    step_nm: f32,
    mode: Mode,
    seconds: f64,
) -> StepResult {
    let (_, g0) = static_state(&model, &q0);
    let mut plant_model = model;
    plant_model.joints[joint].limits.q_max = q0[joint];
    let mut pc = plant_cfg;
    pc.end_stops = Some(EndStops {
        stiffness: 1.0e6,
        damping_ratio: 0.2,
    });
    // RK4 with 8 substeps keeps the stiff stop integrable on the light wrist joints too.
    pc.integrator = host_sim::integrators::Integrator::Rk4;
    pc.substeps = pc.substeps.max(8);
    let mut rig = Rig::new(plant_model, pc, q0, cfgs);
    let mut u = 0.0f32;
    let mut central = |c: u16, _: &[JointOutput; N]| -> [Option<JointCommand>; N] {
        core::array::from_fn(|i| {
            Some(if i == joint {
                cmd(c, mode, u)
            } else {
                hold_at(c, &cfgs[i], q0[i], g0[i])
            })
        })
    };
    rig.start(&mut central);
    rig.run(600, &mut central);
    while !rig.command_tick() {
        rig.step(&mut central);
    }
    let tau0 = rig.plant.joint_torques()[joint];
    u = step_nm;
    let mut central = |c: u16, _: &[JointOutput; N]| -> [Option<JointCommand>; N] {
        core::array::from_fn(|i| {
            Some(if i == joint {
                cmd(c, mode, u)
            } else {
                hold_at(c, &cfgs[i], q0[i], g0[i])
            })
        })
    };
    let mut tau = Vec::new();
    let mut max_tau_m: f64 = 0.0;
    for _ in 0..(seconds / DT) as usize {
        let out = rig.step(&mut central);
        tau.push(rig.plant.joint_torques()[joint]);
        max_tau_m = max_tau_m.max(f64::from(out[joint].tau_m_nm.abs()));
        assert_eq!(
            out[joint].report.node_state,
            NodeState::Enabled,
            "{:?}",
            out[joint].report
        );
    }
    // The link must have stayed locked (pressed into the stop).
    assert!(rig.plant.state().qd[joint].abs() < 1e-2);
    let target = f64::from(step_nm);
    let (rise_s, overshoot) = step_metrics(&tau, tau0, target, DT);
    let n = tau.len();
    let tail = &tau[n - n / 10..];
    let final_error = (tail.iter().sum::<f64>() / tail.len() as f64 - target) / (target - tau0);
    let c = &cfgs[joint];
    let gains = if mode == Mode::DesiredTorque {
        c.desired_torque_gains
    } else {
        c.torque_gains
    };
    let (b, k) = (c.rotor_inertia_kg_m2, c.stiffness_nm_per_rad);
    let (predicted_rise_s, predicted_overshoot) = second_order_metrics(
        f64::from(gains.locked_link_frequency(b, k)),
        f64::from(gains.locked_link_damping_ratio(b, k)),
    );
    StepResult {
        rise_s,
        overshoot,
        final_error,
        predicted_rise_s,
        predicted_overshoot,
        max_tau_m,
    }
}

fn check_step(name: &str, r: &StepResult, tau_max: f64) {
    println!(
        "{name}: rise {:.2} ms (2nd-order prediction {:.2} ms), overshoot {:.2} % (prediction {:.2} %), \
         final error {:.3} %, max |τ_m| {:.2} N m",
        1e3 * r.rise_s,
        1e3 * r.predicted_rise_s,
        1e2 * r.overshoot,
        1e2 * r.predicted_overshoot,
        1e2 * r.final_error,
        r.max_tau_m
    );
    assert!(
        (r.rise_s / r.predicted_rise_s - 1.0).abs() < 0.15,
        "{name}: rise time off the design"
    );
    assert!(r.overshoot < 0.10, "{name}: overshoot {}", r.overshoot);
    assert!(
        (r.overshoot - r.predicted_overshoot).abs() < 0.04,
        "{name}: overshoot off the design"
    );
    assert!(r.final_error.abs() < 0.005, "{name}: static error {}", r.final_error);
    assert!(r.max_tau_m <= tau_max + 1e-9);
}

fn one_link() -> RobotModel<f64, 1> {
    presets::one_link_elastic().unwrap()
}

fn lwr2() -> RobotModel<f64, 7> {
    presets::lwr2().unwrap()
}

/// An LWR-II pose with the arm bent, so joint 1 moves a sizeable link inertia and the others carry
/// gravity.
fn lwr_q0() -> SVector<f64, 7> {
    SVector::from_column_slice(&[0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])
}

#[test]
fn torque_step_with_the_link_locked_one_link_elastic() {
    let model = one_link();
    let tau_max = model.joints[0].limits.tau_max;
    for mode in [Mode::Torque, Mode::DesiredTorque] {
        let r = locked_step(
            model,
            configs(&model),
            PlantConfig::default(),
            0,
            SVector::zeros(),
            1.0,
            mode,
            0.6,
        );
        check_step(&format!("one_link_elastic {mode:?}"), &r, tau_max);
    }
}

#[test]
fn torque_step_with_the_link_locked_lwr2_joint_1() {
    let model = lwr2();
    let r = locked_step(
        model,
        configs(&model),
        PlantConfig::default(),
        0,
        lwr_q0(),
        20.0,
        Mode::Torque,
        0.3,
    );
    check_step("lwr2 joint 1", &r, model.joints[0].limits.tau_max);
}

/// Identifies the closed-loop motor dynamics B_θ θ̈ + d τ̇ = u − τ of joint `joint` from the response
/// to an external push at the tool (raised cosine of `duration`, u = 0, link free), by least squares
/// over period averages of the plant's true θ̇ and τ (plus the shapes of the friction the
/// compensation leaves, when the joint has friction). Returns (identified B_θ, designed B_θ).
fn apparent_inertia<const N: usize>(
    model: RobotModel<f64, N>,
    joint: usize,
    q0: SVector<f64, N>,
    push: Vector3<f64>,
    duration: f64,
) -> (f64, f64) {
    let cfgs = configs(&model);
    let (_, g0) = static_state(&model, &q0);
    let has_friction = model.elastic[joint].friction_coulomb > 0.0 || model.elastic[joint].friction_viscous > 0.0;
    let pc = PlantConfig {
        substeps: 2,
        end_stops: None,
        ..PlantConfig::default()
    };
    let mut rig = Rig::new(model, pc, q0, cfgs);
    let mut central = |c: u16, _: &[JointOutput; N]| -> [Option<JointCommand>; N] {
        core::array::from_fn(|i| {
            Some(if i == joint {
                cmd(c, Mode::Torque, 0.0)
            } else {
                hold_at(c, &cfgs[i], q0[i], g0[i])
            })
        })
    };
    rig.start(&mut central);
    rig.run(300, &mut central);
    let t0 = rig.plant.time() + 0.05;
    rig.plant.set_external_wrench(WrenchSchedule::Push {
        peak: push,
        start: t0,
        duration,
    });
    let ticks = ((duration + 0.4) / DT) as usize;
    let mut thetad = vec![rig.plant.state().thetad[joint]];
    let mut tau = vec![rig.plant.joint_torques()[joint]];
    let mut u = Vec::new();
    for _ in 0..ticks {
        let out = rig.step(&mut central);
        assert_eq!(out[joint].report.node_state, NodeState::Enabled);
        u.push(f64::from(out[joint].report.u_nm));
        thetad.push(rig.plant.state().thetad[joint]);
        tau.push(rig.plant.joint_torques()[joint]);
    }
    let acc: Vec<f64> = thetad.windows(2).map(|w| (w[1] - w[0]) / DT).collect();
    let tau_dot: Vec<f64> = tau.windows(2).map(|w| (w[1] - w[0]) / DT).collect();
    let rhs: Vec<f64> = (0..ticks).map(|k| u[k] - 0.5 * (tau[k] + tau[k + 1])).collect();
    let peak_acc = acc.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    assert!(peak_acc > 0.1, "the push barely moved the motor");
    let mut xs = vec![acc, tau_dot];
    if has_friction {
        // Plant friction: viscous + tanh(θ̇/v_s) (host_sim::friction); compensation: viscous +
        // sat(θ̇/v_z) (firmware::blocks::friction). What is left is a combination of these shapes.
        let zone = f64::from(cfgs[joint].friction_zone_rad_s);
        let smoothing = rig.plant.config().coulomb_smoothing;
        let v: Vec<f64> = (0..ticks).map(|k| 0.5 * (thetad[k] + thetad[k + 1])).collect();
        xs.push(v.iter().map(|x| (x / smoothing).tanh()).collect());
        xs.push(v.iter().map(|x| (x / zone).clamp(-1.0, 1.0)).collect());
        xs.push(v);
    }
    (lstsq(&xs, &rhs)[0], f64::from(cfgs[joint].apparent_inertia_kg_m2()))
}

/// Slow pushes (0.3 s) measure the inertia below the spring mode; short ones (0.1 s) excite the
/// spring mode, where the lag of the τ̇ path (filter, backward difference, hold) takes a few percent
/// off (docs/control-joint.md, "apparent inertia").
const PUSHES_S: [f64; 2] = [0.3, 0.1];

#[test]
fn apparent_motor_inertia_equals_b_theta_one_link_elastic() {
    let b = one_link().elastic[0].rotor_inertia;
    for duration in PUSHES_S {
        // A 2 N push on the 1 m link.
        let (measured, designed) =
            apparent_inertia(one_link(), 0, SVector::zeros(), Vector3::new(0.0, 2.0, 0.0), duration);
        println!(
            "one_link_elastic, {duration} s push: apparent motor inertia {measured:.5} kg m² vs B_θ = {designed:.5} \
             (B = {b}), ratio {:.4}",
            measured / designed
        );
        assert!((measured / designed - 1.0).abs() < 0.05);
    }
}

#[test]
fn apparent_motor_inertia_equals_b_theta_lwr2_joint_1() {
    let model = lwr2();
    let q0 = lwr_q0();
    // Push the tool tangentially to joint 1's rotation (axis z through the base).
    let mut ws = Workspace::<f64, 7>::new();
    let p = shared_model::kinematics::forward_kinematics(&model, &mut ws, &q0).pos;
    let tangent = Vector3::z().cross(&p).normalize();
    for duration in PUSHES_S {
        let (measured, designed) = apparent_inertia(model, 0, q0, 60.0 * tangent, duration);
        println!(
            "lwr2 joint 1, {duration} s push: apparent motor inertia {measured:.4} kg m² vs B_θ = {designed:.4} \
             (B = {}), ratio {:.4}",
            model.elastic[0].rotor_inertia,
            measured / designed
        );
        assert!((measured / designed - 1.0).abs() < 0.05);
    }
}

/// The stiffness sweep: the same preset with joint `joint`'s K replaced and the gains re-derived by
/// `from_model`; the locked-link step must keep its design (rise time within `rise_tol` of the
/// second-order prediction, overshoot below 12 %) and settle. The static error is bounded by what
/// motor Coulomb friction F_c can hold at standstill through the torque loop, F_c / (1 + K̄_τ).
fn sweep<const N: usize>(
    name: &str,
    base: RobotModel<f64, N>,
    joint: usize,
    q0: SVector<f64, N>,
    step_nm: f32,
    plant_cfg: &PlantConfig,
    rise_tol: f64,
) {
    for k in [100.0, 300.0, 1000.0, 3000.0, 8000.0, 15000.0] {
        let mut model = base;
        model.elastic[joint].stiffness = k;
        // Keep the preset's 1 % joint damping ratio for the new stiffness.
        let b = model.elastic[joint].rotor_inertia;
        let ratio = base.elastic[joint].damping / (2.0 * (base.elastic[joint].stiffness * b).sqrt());
        model.elastic[joint].damping = ratio * 2.0 * (k * b).sqrt();
        let cfgs = configs(&model);
        let seconds = (40.0 / f64::from(cfgs[joint].torque_gains.locked_link_frequency(b as f32, k as f32))).max(0.15);
        let r = locked_step(
            model,
            cfgs,
            plant_cfg.clone(),
            joint,
            q0,
            step_nm,
            Mode::Torque,
            seconds,
        );
        let c = &cfgs[joint];
        println!(
            "{name} K = {k:>6}: D̄_τ = {:.4} s, τ̇ cut-off {:.0} Hz, ω_τ = {:.1} rad/s: rise {:.2} ms (pred. {:.2}), \
             overshoot {:.2} % (pred. {:.2}), final error {:.3} %",
            c.torque_gains.d_bar_s,
            c.tau_dot_cutoff_hz,
            c.torque_gains.locked_link_frequency(b as f32, k as f32),
            1e3 * r.rise_s,
            1e3 * r.predicted_rise_s,
            1e2 * r.overshoot,
            1e2 * r.predicted_overshoot,
            1e2 * r.final_error
        );
        assert!(r.overshoot < 0.12, "{name} K = {k}: overshoot {}", r.overshoot);
        assert!(
            (r.rise_s / r.predicted_rise_s - 1.0).abs() < rise_tol,
            "{name} K = {k}: rise {r:?}"
        );
        let friction_bound =
            model.elastic[joint].friction_coulomb / (1.0 + f64::from(c.torque_gains.k_bar)) / f64::from(step_nm);
        assert!(r.final_error.abs() < 0.005 + friction_bound, "{name} K = {k}: {r:?}");
    }
}

#[test]
fn stable_from_100_to_15000_nm_per_rad_one_link_elastic() {
    sweep(
        "one_link_elastic",
        one_link(),
        0,
        SVector::zeros(),
        1.0,
        &PlantConfig::default(),
        0.15,
    );
}

#[test]
fn stable_from_100_to_15000_nm_per_rad_with_realistic_sensors_one_link_elastic() {
    // PlantConfig::realistic: 1 kHz current loop, 2^14-count motor encoder, one period of sample
    // delay, and torque-sensor noise and resolution, which `realistic` sizes for a ~100 N m DLR
    // joint (0.02 / 0.01 N m); scaled here to the 3.75 N m range of this joint.
    let mut pc = PlantConfig::realistic(7);
    let scale = one_link().joints[0].limits.tau_max / 100.0;
    pc.sensors.torque.noise_std *= scale;
    pc.sensors.torque.resolution *= scale;
    // The sample delay and the current loop speed the rise up at high stiffness (ω_τ T = 0.1 at
    // K = 15,000 N m/rad), hence the wider rise-time band.
    sweep(
        "one_link_elastic realistic",
        one_link(),
        0,
        SVector::zeros(),
        1.0,
        &pc,
        0.3,
    );
}

#[test]
fn torque_step_with_realistic_sensors_lwr2_joint_1() {
    let model = lwr2();
    let r = locked_step(
        model,
        configs(&model),
        PlantConfig::realistic(11),
        0,
        lwr_q0(),
        20.0,
        Mode::Torque,
        0.3,
    );
    check_step("lwr2 joint 1 realistic", &r, model.joints[0].limits.tau_max);
}

#[test]
fn stable_from_100_to_15000_nm_per_rad_lwr2_joint_1() {
    sweep("lwr2 joint 1", lwr2(), 0, lwr_q0(), 20.0, &PlantConfig::default(), 0.15);
}

#[test]
fn free_link_push_settles_for_every_stiffness() {
    // Link free, u = 0: a push on the link must leave a decaying torque oscillation (the spring mode
    // damped by the τ̇ feedback), for K from 100 to 15,000 N m/rad.
    for k in [100.0, 1000.0, 15000.0] {
        let mut model = one_link();
        model.elastic[0].stiffness = k;
        let cfgs = configs(&model);
        let pc = PlantConfig {
            end_stops: None,
            ..PlantConfig::default()
        };
        let mut rig = Rig::new(model, pc, SVector::zeros(), cfgs);
        let mut central = |c: u16, _: &[JointOutput; 1]| [Some(cmd(c, Mode::Torque, 0.0))];
        rig.start(&mut central);
        rig.plant.set_external_wrench(WrenchSchedule::Push {
            peak: Vector3::new(0.0, 10.0, 0.0),
            start: rig.plant.time(),
            duration: 0.05,
        });
        let mut tau = Vec::new();
        for _ in 0..3000 {
            rig.step(&mut central);
            tau.push(rig.plant.joint_torques()[0].abs());
        }
        let peak = tau.iter().cloned().fold(0.0, f64::max);
        let tail = tau[2400..].iter().cloned().fold(0.0, f64::max);
        println!("free link K = {k}: peak |τ| {peak:.4} N m, last 0.2 s {tail:.2e} N m");
        assert!(peak > 0.02);
        assert!(tail < 0.01 * peak, "K = {k}: torque oscillation not decaying");
    }
}
