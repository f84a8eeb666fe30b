//! The Cartesian tick: gravity compensation at rest, the equilibrium motion limits, the safety
//! holds, and the configuration check of Assumption 7.2.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use firmware::cartesian::command::CartesianTarget;
use firmware::cartesian::{
    CartesianCommand, CartesianConfig, CartesianTask, Command, HoldReason, JointFeedback, Mode, NodeState, OuterLoop,
    TaskState,
};
use nalgebra::{SVector, Vector3};
use shared_model::elastic::static_motor_position;
use shared_model::gravity::gravity;
use shared_model::{Workspace, presets};

const Q0: [f32; 7] = [0.1, 0.8, -0.1, 1.2, 0.1, 1.14, 0.1];

fn feedback_at(q: &[f32; 7], health: NodeState) -> [JointFeedback; 7] {
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut ws = Workspace::new();
    let qv = SVector::<f32, 7>::from_column_slice(q);
    let theta = static_motor_position(&model, &mut ws, &qv);
    core::array::from_fn(|i| JointFeedback {
        health,
        theta_rad: theta[i],
        theta_dot_rad_s: 0.0,
        tau_nm: model.elastic[i].stiffness * (theta[i] - qv[i]),
        tau_dot_nm_s: 0.0,
    })
}

fn task_with(cmd: CartesianCommand<7>) -> (CartesianTask<7>, [JointFeedback; 7]) {
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut task = CartesianTask::new(CartesianConfig::from_model(&model)).unwrap();
    let fb = feedback_at(&Q0, NodeState::Ready);
    assert!(!task.tick(&fb).enable, "not enabled before enable()");
    task.command(&Command::Cartesian(cmd)).unwrap();
    task.enable();
    (task, fb)
}

fn g_at(q: &[f32; 7]) -> SVector<f64, 7> {
    let model = presets::lwr2().unwrap();
    let mut ws = Workspace::new();
    *gravity(&model, &mut ws, &SVector::from_fn(|i, _| q[i] as f64))
}

/// At rest in static equilibrium with the set-point "here", both outer loops command exactly the
/// gravity torque: ḡ(θ) = g(q) through the q̄ iteration (eq. 7.25), and no spring or damper force.
#[test]
fn at_rest_both_outer_loops_command_the_gravity_torque() {
    let g = g_at(&Q0);
    for (outer, mode) in [
        (OuterLoop::PassivityBased, Mode::Torque),
        (OuterLoop::SingularPerturbation, Mode::DesiredTorque),
    ] {
        let mut cmd = CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0]);
        cmd.outer_loop = outer;
        cmd.target = CartesianTarget::Joints { q_rad: Q0 };
        let (mut task, fb) = task_with(cmd);
        let out = task.tick(&fb);
        assert!(out.enable);
        assert_eq!(task.status().state, TaskState::Cartesian(outer));
        for (i, s) in out.joints.iter().enumerate() {
            assert_eq!(s.mode, mode);
            // f32 model vs f64 reference; the shoulder carries ~40 N m.
            assert!(
                (s.torque_nm as f64 - g[i]).abs() < 2e-3 * (1.0 + g[i].abs()),
                "{outer:?} joint {i}: {} vs {}",
                s.torque_nm,
                g[i]
            );
            assert!((s.gravity_nm as f64 - g[i]).abs() < 2e-3 * (1.0 + g[i].abs()));
        }
        assert!(task.status().error.norm() < 1e-4, "x̃ = {}", task.status().error);
    }
}

/// A displaced arm is pulled back: the stiffness torque does negative work on the displacement.
#[test]
fn the_stiffness_torque_restores_the_equilibrium() {
    let mut cmd = CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0]);
    cmd.target = CartesianTarget::Joints { q_rad: Q0 };
    let (mut task, fb0) = task_with(cmd);
    // The first running tick starts the equilibrium at the measured pose.
    task.tick(&fb0);
    let mut moved = Q0;
    moved[1] += 0.01;
    moved[3] -= 0.02;
    let fb = feedback_at(&moved, NodeState::Enabled);
    let out = task.tick(&fb);
    let g = g_at(&moved);
    let dq = SVector::<f64, 7>::from_fn(|i, _| (moved[i] - Q0[i]) as f64);
    let spring = SVector::<f64, 7>::from_fn(|i, _| out.joints[i].torque_nm as f64 - g[i]);
    assert!(spring.dot(&dq) < 0.0, "the spring pushes back");
    assert!(spring.norm() > 1.0);
}

/// A far target is approached with bounded speed and acceleration of the virtual equilibrium.
#[test]
fn the_virtual_equilibrium_moves_within_its_limits() {
    let mut cmd = CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0]);
    cmd.target = CartesianTarget::Joints { q_rad: Q0 };
    let (mut task, fb) = task_with(cmd);
    task.tick(&fb);
    let start = task.status().equilibrium.pos;
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut ws = Workspace::new();
    let tool = *shared_model::kinematics::forward_kinematics(&model, &mut ws, &SVector::from_column_slice(&Q0));
    let q = nalgebra::UnitQuaternion::from_matrix(&tool.rot);
    let goal = tool.pos + Vector3::new(0.0, 0.1, -0.05);
    cmd.target = CartesianTarget::Pose {
        position_m: [goal.x, goal.y, goal.z],
        orientation_wxyz: [q.w, q.i, q.j, q.k],
    };
    task.command(&Command::Cartesian(cmd)).unwrap();
    let cfg = *task.config();
    let (v_max, a_max, dt) = (cfg.linear_ramp.v_max, cfg.linear_ramp.a_max, cfg.dt_s);
    // Positions are f32 (~1e-7 m resolution at 0.7 m): differentiate over 5 ticks.
    let mut p = vec![start];
    for _ in 0..2000 {
        task.tick(&fb);
        p.push(task.status().equilibrium.pos);
    }
    let h = 5;
    let v: Vec<Vector3<f32>> = p
        .windows(h + 1)
        .step_by(h)
        .map(|w| (w[h] - w[0]) / (h as f32 * dt))
        .collect();
    for w in v.windows(2) {
        assert!(w[1].norm() <= v_max * 1.002, "speed {}", w[1].norm());
        let a = (w[1] - w[0]).norm() / (h as f32 * dt);
        assert!(a <= a_max * 1.02, "acceleration {a}");
    }
    let last = p[p.len() - 1];
    assert!((last - start).norm() > 0.1, "it moved");
    assert!((last - p[p.len() - 2]).norm() < 1e-6, "and stopped");
}

#[test]
fn bad_feedback_and_joint_faults_hold_the_arm() {
    let mut cmd = CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0]);
    cmd.target = CartesianTarget::Joints { q_rad: Q0 };
    let (mut task, fb) = task_with(cmd);
    let good = task.tick(&fb);
    let mut bad = fb;
    bad[2].theta_rad = f32::NAN;
    let out = task.tick(&bad);
    assert_eq!(task.status().state, TaskState::Hold(HoldReason::BadFeedback));
    for (s, g) in out.joints.iter().zip(good.joints.iter()) {
        assert_eq!(s.mode, Mode::Hold);
        assert!(s.gravity_nm.is_finite());
        assert_eq!(s.gravity_nm, g.gravity_nm, "the hold carries the last gravity torque");
    }
    // Latched: good feedback alone does not resume.
    task.tick(&fb);
    assert_eq!(task.status().state, TaskState::Hold(HoldReason::BadFeedback));
    assert_eq!(task.stats().holds, 1);
    task.enable();
    task.tick(&fb);
    assert!(matches!(task.status().state, TaskState::Cartesian(_)));
    // A faulted joint.
    let mut faulted = fb;
    faulted[5].health = NodeState::Fault;
    let out = task.tick(&faulted);
    assert_eq!(task.status().state, TaskState::Hold(HoldReason::JointFault));
    assert!(out.joints.iter().all(|s| s.mode == Mode::Hold));
}

#[test]
fn a_model_whose_joints_cannot_carry_it_is_refused() {
    // Assumption 7.2 (α_g < 1): with 100× softer joints the q̄ iteration is not a contraction.
    let mut model = presets::lwr2().unwrap().cast::<f32>();
    for e in model.elastic.iter_mut() {
        e.stiffness /= 100.0;
    }
    let err = CartesianTask::new(CartesianConfig::from_model(&model)).unwrap_err();
    assert!(err.field.contains("alpha_g"), "{err:?}");
    assert!(err.value >= 1.0);
}

#[test]
fn the_tick_is_a_pure_function_of_its_inputs() {
    let mut cmd = CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0]);
    cmd.target = CartesianTarget::Joints { q_rad: Q0 };
    let (mut a, fb) = task_with(cmd);
    let mut b = a.clone();
    let mut moved = Q0;
    moved[4] += 0.05;
    let fb2 = feedback_at(&moved, NodeState::Enabled);
    for f in [&fb, &fb2, &fb2, &fb] {
        assert_eq!(a.tick(f), b.tick(f));
    }
}

/// Near a singularity the avoidance potential (seed 002 §3.4) adds a torque that raises the
/// manipulability; far from it (m_kin > m₀) the output is unchanged.
#[test]
fn singularity_avoidance_pushes_away_from_the_singular_pose() {
    // Nearly stretched (q = 0 is the straight-up singular pose).
    let q_near = [0.1, 0.15, -0.1, -0.25, 0.2, 0.2, 0.1];
    let model64 = presets::lwr2().unwrap();
    let mut ws = Workspace::new();
    let m_of = |ws: &mut Workspace<f64, 7>, q: &SVector<f64, 7>| {
        shared_model::jacobian::manipulability(shared_model::jacobian::jacobian(&model64, ws, q))
    };
    let q64 = SVector::<f64, 7>::from_fn(|i, _| q_near[i] as f64);
    let m0 = m_of(&mut ws, &q64);
    let run = |avoid: Option<(f32, f32)>| {
        let model = presets::lwr2().unwrap().cast::<f32>();
        let mut task = CartesianTask::new(CartesianConfig::from_model(&model)).unwrap();
        let fb = feedback_at(&q_near, NodeState::Ready);
        task.tick(&fb);
        let mut cmd = CartesianCommand::diagonal([800.0, 800.0, 800.0, 100.0, 100.0, 100.0]);
        cmd.compensate_joint_elasticity = false;
        cmd.target = CartesianTarget::Joints { q_rad: q_near };
        cmd.singularity = avoid;
        task.command(&Command::Cartesian(cmd)).unwrap();
        task.enable();
        let out = task.tick(&fb);
        (
            SVector::<f64, 7>::from_fn(|i, _| out.joints[i].torque_nm as f64),
            task.status().manipulability as f64,
        )
    };
    let (plain, _) = run(None);
    let (far, _) = run(Some((1e4, 0.5 * m0 as f32)));
    assert_eq!(plain, far, "inactive above the threshold");
    let (near, m_reported) = run(Some((1e4, 3.0 * m0 as f32)));
    assert!(
        (m_reported - m0).abs() < 1e-3 * m0.max(1e-6) + 1e-6,
        "status m_kin {m_reported} vs {m0}"
    );
    let push = near - plain;
    assert!(push.norm() > 1e-3, "an avoidance torque appears");
    let h = 1e-6;
    let grad = SVector::<f64, 7>::from_fn(|i, _| {
        let mut qp = q64;
        qp[i] += h;
        let mut qm = q64;
        qm[i] -= h;
        (m_of(&mut ws, &qp) - m_of(&mut ws, &qm)) / (2.0 * h)
    });
    assert!(grad.dot(&push) > 0.0, "the torque raises m_kin to first order");
}
