//! Command validation of the Cartesian task: every kind of bad command is rejected with its reason,
//! and the last valid command stays active (and keeps driving the same output).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use firmware::cartesian::command::{CartesianTarget, DampingSpec, JointImpedanceCommand};
use firmware::cartesian::joint_impedance::GainError;
use firmware::cartesian::validation::{Active, Field};
use firmware::cartesian::{
    CartesianCommand, CartesianConfig, CartesianTask, Command, JointFeedback, NodeState, NullspaceLaw, Reject,
};
use nalgebra::SVector;
use shared_model::elastic::static_motor_position;
use shared_model::{Workspace, presets};

const Q0: [f32; 7] = [0.1, 0.8, -0.1, 1.2, 0.1, 1.14, 0.1];

/// Joint reports of the arm at rest in static equilibrium at `q`.
fn feedback_at(q: &[f32; 7]) -> [JointFeedback; 7] {
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut ws = Workspace::new();
    let qv = SVector::<f32, 7>::from_column_slice(q);
    let theta = static_motor_position(&model, &mut ws, &qv);
    core::array::from_fn(|i| JointFeedback {
        health: NodeState::Ready,
        theta_rad: theta[i],
        theta_dot_rad_s: 0.0,
        tau_nm: model.elastic[i].stiffness * (theta[i] - qv[i]),
        tau_dot_nm_s: 0.0,
    })
}

/// A task that has seen the arm and runs a valid Table 8.6 command.
fn running_task() -> (CartesianTask<7>, [JointFeedback; 7]) {
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut task = CartesianTask::new(CartesianConfig::from_model(&model)).unwrap();
    let fb = feedback_at(&Q0);
    task.tick(&fb);
    task.command(&Command::Cartesian(CartesianCommand::diagonal([
        800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0,
    ])))
    .unwrap();
    task.enable();
    task.tick(&fb);
    (task, fb)
}

fn base() -> CartesianCommand<7> {
    CartesianCommand::diagonal([800.0, 5000.0, 5000.0, 300.0, 300.0, 300.0])
}

fn pose(position_m: [f32; 3], orientation_wxyz: [f32; 4]) -> CartesianTarget<7> {
    CartesianTarget::Pose {
        position_m,
        orientation_wxyz,
    }
}

/// Rejects `cmd` with a reason matching `expect`, and checks that nothing changed.
fn assert_rejected(
    task: &mut CartesianTask<7>,
    fb: &[JointFeedback; 7],
    cmd: CartesianCommand<7>,
    expect: fn(&Reject) -> bool,
) {
    let before = *task.active();
    let out_before = task.tick(fb);
    let rejected = task.stats().rejected_commands;
    let r = task.command(&Command::Cartesian(cmd)).unwrap_err();
    assert!(expect(&r), "unexpected reason {r:?}");
    assert_eq!(*task.active(), before, "the last valid command must stay active");
    assert_eq!(task.stats().rejected_commands, rejected + 1);
    assert_eq!(task.stats().last_reject, Some(r));
    let out_after = task.tick(fb);
    assert_eq!(out_after, out_before, "a rejected command must not change the output");
}

#[test]
fn non_finite_values_are_rejected_by_field() {
    let (mut task, fb) = running_task();
    let mut c = base();
    c.target = pose([f32::NAN, 0.0, 0.5], [1.0, 0.0, 0.0, 0.0]);
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(r, Reject::NonFinite { field: Field::Position })
    });
    let mut c = base();
    c.target = pose([0.6, 0.0, 0.5], [f32::INFINITY, 0.0, 0.0, 0.0]);
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::NonFinite {
                field: Field::Orientation
            }
        )
    });
    let mut c = base();
    c.stiffness[2][2] = f32::NAN;
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::NonFinite {
                field: Field::Stiffness
            }
        )
    });
    let mut c = base();
    c.damping = DampingSpec::Ratio([0.7, 0.7, f32::NAN, 0.7, 0.7, 0.7]);
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(r, Reject::NonFinite { field: Field::Damping })
    });
    let mut c = base();
    c.nullspace.law = NullspaceLaw::DynamicP3;
    c.nullspace.equilibrium_rad[3] = f32::NAN;
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::NonFinite {
                field: Field::Nullspace
            }
        )
    });
}

#[test]
fn a_non_unit_quaternion_is_rejected() {
    let (mut task, fb) = running_task();
    let mut c = base();
    c.target = pose([0.6, 0.05, 0.3], [0.9, 0.0, 0.0, 0.0]);
    assert_rejected(
        &mut task,
        &fb,
        c,
        |r| matches!(r, Reject::NonUnitQuaternion { norm } if (*norm - 0.9).abs() < 1e-6),
    );
}

#[test]
fn a_pose_out_of_reach_is_rejected() {
    let (mut task, fb) = running_task();
    // 2 m away: beyond the arm (1.24 m long).
    let mut c = base();
    c.target = pose([2.0, 0.0, 0.5], [0.0, 0.0, 1.0, 0.0]);
    assert_rejected(&mut task, &fb, c, |r| matches!(r, Reject::Unreachable(_)));
    // With a configured region the check is immediate.
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut cfg = CartesianConfig::from_model(&model);
    cfg.region.radius_max_m = 1.2;
    cfg.region.z_min_m = 0.05;
    let mut t2 = CartesianTask::new(cfg).unwrap();
    t2.tick(&fb);
    let mut c = base();
    c.target = pose([0.6, 0.0, -0.1], [0.0, 0.0, 1.0, 0.0]);
    assert!(matches!(
        t2.command(&Command::Cartesian(c)),
        Err(Reject::OutsideRegion { .. })
    ));
}

#[test]
fn stiffness_that_is_not_spd_or_beyond_bounds_is_rejected() {
    let (mut task, fb) = running_task();
    let mut c = base();
    c.stiffness[0][1] = 3000.0;
    c.stiffness[1][0] = 3000.0; // 800·5000 < 3000²: indefinite
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::NotPositiveDefinite {
                field: Field::Stiffness
            }
        )
    });
    let mut c = base();
    c.stiffness[0][1] = 100.0; // asymmetric
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::NotPositiveDefinite {
                field: Field::Stiffness
            }
        )
    });
    let mut c = base();
    c.stiffness[1][1] = 20_000.0;
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::OutOfBounds {
                field: Field::Stiffness,
                index: 1,
                ..
            }
        )
    });
    let mut c = base();
    c.stiffness[4][4] = -5.0;
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::NotPositiveDefinite {
                field: Field::Stiffness
            }
        )
    });
}

#[test]
fn a_stiffness_the_joints_cannot_carry_is_rejected() {
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut cfg = CartesianConfig::from_model(&model);
    cfg.bounds.stiffness_translation_max = 1e6;
    let mut task = CartesianTask::new(cfg).unwrap();
    let fb = feedback_at(&Q0);
    task.tick(&fb);
    // The joints alone give about 15 kN/m in y at this pose: 50 kN/m cannot be realised.
    let c = CartesianCommand::diagonal([800.0, 50_000.0, 5000.0, 300.0, 300.0, 300.0]);
    assert!(matches!(
        task.command(&Command::Cartesian(c)),
        Err(Reject::StifferThanJoints { .. })
    ));
    // Without the compensation the same command is accepted (the tool then sees the series stiffness).
    let mut c = c;
    c.compensate_joint_elasticity = false;
    task.command(&Command::Cartesian(c)).unwrap();
}

#[test]
fn damping_that_is_not_spd_or_beyond_bounds_is_rejected() {
    let (mut task, fb) = running_task();
    let mut c = base();
    c.damping = DampingSpec::Ratio([0.7, 0.7, 0.7, 0.7, 2.5, 0.7]);
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::OutOfBounds {
                field: Field::Damping,
                index: 4,
                ..
            }
        )
    });
    let mut c = base();
    c.damping = DampingSpec::Ratio([0.7, -0.1, 0.7, 0.7, 0.7, 0.7]);
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::OutOfBounds {
                field: Field::Damping,
                index: 1,
                ..
            }
        )
    });
    let mut d = [[0.0f32; 6]; 6];
    for (i, row) in d.iter_mut().enumerate() {
        row[i] = if i < 3 { 100.0 } else { 10.0 };
    }
    d[0][1] = 200.0;
    d[1][0] = 200.0;
    let mut c = base();
    c.damping = DampingSpec::Matrix(d);
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(r, Reject::NotPositiveDefinite { field: Field::Damping })
    });
    // A valid matrix is accepted.
    d[0][1] = 20.0;
    d[1][0] = 20.0;
    let mut c = base();
    c.damping = DampingSpec::Matrix(d);
    task.command(&Command::Cartesian(c)).unwrap();
}

#[test]
fn negative_nullspace_damping_needs_the_configured_bound() {
    let (mut task, fb) = running_task();
    let mut c = base();
    c.nullspace.law = NullspaceLaw::StaticP1;
    c.nullspace.stiffness_nm_per_rad = [50.0; 7];
    c.nullspace.damping_nms_per_rad = -3.54;
    assert_rejected(&mut task, &fb, c, |r| {
        matches!(
            r,
            Reject::OutOfBounds {
                field: Field::Nullspace,
                ..
            }
        )
    });
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut cfg = CartesianConfig::from_model(&model);
    cfg.bounds.nullspace_damping_min = -5.0;
    let mut t2 = CartesianTask::new(cfg).unwrap();
    t2.tick(&fb);
    t2.command(&Command::Cartesian(c)).unwrap();
}

#[test]
fn joint_impedance_gains_are_checked_against_theorem_5_1() {
    let (mut task, _) = running_task();
    let alpha = task.constants().alpha;
    let before = *task.active();
    // Below the bound α(2k − α)/(k − α) ≈ 2α on every joint.
    let weak = JointImpedanceCommand {
        q_rad: Q0,
        stiffness_nm_per_rad: [alpha; 7],
        damping_nms_per_rad: [20.0; 7],
        compensate_joint_elasticity: false,
    };
    let r = task.command(&Command::Joint(weak)).unwrap_err();
    assert!(
        matches!(r, Reject::JointGains(GainError::StiffnessBelowBound { joint: 0, .. })),
        "{r:?}"
    );
    assert_eq!(*task.active(), before);
    let ok = JointImpedanceCommand {
        stiffness_nm_per_rad: [3.0 * alpha; 7],
        ..weak
    };
    task.command(&Command::Joint(ok)).unwrap();
    assert!(matches!(task.active(), Active::Joint(_)));
    // A set-point outside the joint limits.
    let mut out = ok;
    out.q_rad[1] = 3.0;
    assert!(matches!(
        task.command(&Command::Joint(out)),
        Err(Reject::JointLimit { joint: 1 })
    ));
}

#[test]
fn no_command_is_accepted_before_the_configuration_is_known() {
    let model = presets::lwr2().unwrap().cast::<f32>();
    let mut task = CartesianTask::new(CartesianConfig::from_model(&model)).unwrap();
    assert_eq!(task.command(&Command::Cartesian(base())), Err(Reject::NoFeedback));
    // Reports of joints that are still off do not count.
    let mut fb = feedback_at(&Q0);
    for f in fb.iter_mut() {
        f.health = NodeState::Disabled;
    }
    task.tick(&fb);
    assert_eq!(task.command(&Command::Cartesian(base())), Err(Reject::NoFeedback));
}
