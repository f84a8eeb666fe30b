//! Builds the world of a scenario: the plant (model, friction, sensors, end stops, contact,
//! external wrench), the joint tiers (gain design from the scenario) and the Cartesian task, and
//! turns the scenario's controller section into task commands.

use std::sync::Arc;

use firmware::cartesian::command::{
    CartesianCommand, CartesianTarget, Command, DampingSpec, JointImpedanceCommand, NullspaceCommand, OuterLoop,
};
use firmware::cartesian::trajectory::{RampLimits, rotation_from_vector};
use firmware::cartesian::{CartesianConfig, CartesianTask, NullspaceLaw, StiffnessFrame};
use firmware::joint::{JointConfig, JointController, TorqueLoopGains};
use firmware::node::{JointNode, JointNodeConfig, MasterNode, MasterNodeConfig};
use host_sim::contacts::{ContactPlane, EndStops, WrenchSchedule};
use host_sim::integrators::Integrator;
use host_sim::plant::{Plant, PlantConfig, PlantState};
use nalgebra::{SVector, UnitQuaternion, Vector3};
use shared_model::kinematics::forward_kinematics;
use shared_model::{Pose, RobotModel, Workspace, Wrench, presets};

use super::world::{ActiveFault, FaultWindow, World, WorldBus};
use crate::bus::model::{BusConfig, ControllerConfig};
use crate::scenario::validate::expand_or_zero;
use crate::scenario::{
    ControllerKind, Equilibrium, FaultKind, FrameChoice, IntegratorChoice, NullspaceLawChoice, OuterLoopChoice,
    Scenario, SensorChoice, StuffingChoice, Target, TimedCommand, TorqueDerivative,
};

/// The master node's configuration of a scenario (the same in-process and in a process run).
pub fn master_config(s: &Scenario) -> MasterNodeConfig {
    MasterNodeConfig {
        max_state_age_cycles: u16::try_from(s.hil.max_missed_states).unwrap_or(u16::MAX),
        ..MasterNodeConfig::protocol()
    }
}

/// The in-process bus of a scenario.
pub fn world_bus(s: &Scenario) -> WorldBus {
    let b = &s.bus;
    WorldBus {
        bus: BusConfig {
            stuffing: match b.stuffing {
                StuffingChoice::Exact => crate::bus::model::Stuffing::Exact,
                StuffingChoice::WorstCase => crate::bus::model::Stuffing::WorstCase,
            },
            ..BusConfig::ARM
        },
        controller: ControllerConfig {
            auto_retransmit: b.auto_retransmit,
            tx_buffers: b.tx_buffers.max(1),
            ..ControllerConfig::BOARD
        },
        timeline_cycles: b.timeline_cycles,
    }
}

/// Everything about a built scenario the run and the measurements need.
#[derive(Clone, Debug)]
pub struct Setup<const N: usize> {
    /// The plant's model (f64, limits overridden).
    pub model: RobotModel<f64, N>,
    /// The initial link configuration.
    pub q0: SVector<f64, N>,
    /// The initial link-side tool pose.
    pub tool0: Pose<f64>,
    /// The apparent motor inertia B_θ of each joint's Torque mode (kg m²).
    pub b_theta: SVector<f64, N>,
    /// The contact plane, if any.
    pub contact: Option<ContactPlane>,
    /// The external wrench schedule.
    pub wrench: WrenchSchedule,
    /// The controller's current command (the scenario's controller section with the applied
    /// timeline changes).
    pub command: Command<N>,
}

/// A scenario that cannot be built (e.g. the plant refuses its step size).
#[derive(Debug)]
pub struct BuildError(pub String);

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BuildError {}

fn preset<const N: usize>(name: &str) -> Result<RobotModel<f64, N>, BuildError> {
    let err = |e| BuildError(format!("preset {name}: {e:?}"));
    let any: Box<dyn std::any::Any> = match name {
        "lwr2" => Box::new(presets::lwr2().map_err(err)?),
        "one_link_elastic" => Box::new(presets::one_link_elastic().map_err(err)?),
        "two_link_elastic" => Box::new(presets::two_link_elastic().map_err(err)?),
        "planar_2r_elastic" => Box::new(presets::planar_2r_elastic().map_err(err)?),
        _ => return Err(BuildError(format!("unknown preset {name}"))),
    };
    any.downcast::<RobotModel<f64, N>>()
        .map(|b| *b)
        .map_err(|_| BuildError(format!("preset {name} does not have {N} joints")))
}

fn frame(f: FrameChoice) -> StiffnessFrame {
    match f {
        FrameChoice::Base => StiffnessFrame::Base,
        FrameChoice::Desired => StiffnessFrame::Desired,
        FrameChoice::Tool => StiffnessFrame::Tool,
    }
}

fn law(l: NullspaceLawChoice) -> NullspaceLaw {
    match l {
        NullspaceLawChoice::Off => NullspaceLaw::Off,
        NullspaceLawChoice::P1 => NullspaceLaw::StaticP1,
        NullspaceLawChoice::P2 => NullspaceLaw::DynamicP2,
        NullspaceLawChoice::P3 => NullspaceLaw::DynamicP3,
        NullspaceLawChoice::Proposed => NullspaceLaw::Proposed,
    }
}

fn outer(o: OuterLoopChoice) -> OuterLoop {
    match o {
        OuterLoopChoice::PassivityBased => OuterLoop::PassivityBased,
        OuterLoopChoice::SingularPerturbation => OuterLoop::SingularPerturbation,
    }
}

fn arr<const N: usize>(v: &[f64]) -> [f32; N] {
    core::array::from_fn(|i| v.get(i).copied().unwrap_or(f64::NAN) as f32)
}

fn mat6(rows: &[Vec<f64>]) -> [[f32; 6]; 6] {
    core::array::from_fn(|r| {
        core::array::from_fn(|c| rows.get(r).and_then(|x| x.get(c)).copied().unwrap_or(f64::NAN) as f32)
    })
}

fn diag6(v: &[f64]) -> [[f32; 6]; 6] {
    core::array::from_fn(|r| {
        core::array::from_fn(|c| {
            if r == c {
                v.get(r).copied().unwrap_or(f64::NAN) as f32
            } else {
                0.0
            }
        })
    })
}

/// The task command of the scenario's controller section.
pub fn initial_command<const N: usize>(s: &Scenario, q0: &SVector<f64, N>) -> Command<N> {
    let c = &s.controller;
    match c.kind {
        ControllerKind::Joint => Command::Joint(JointImpedanceCommand {
            q_rad: arr(q0.as_slice()),
            stiffness_nm_per_rad: arr(&c.stiffness),
            damping_nms_per_rad: arr(&c
                .joint_damping
                .as_ref()
                .map(|d| expand_or_zero(d, N))
                .unwrap_or_default()),
            compensate_joint_elasticity: c.compensate_joint_elasticity,
        }),
        ControllerKind::Cartesian => {
            let stiffness = match &c.stiffness_matrix {
                Some(m) => mat6(m),
                None => diag6(&c.stiffness),
            };
            let damping = match &c.damping_matrix {
                Some(m) => DampingSpec::Matrix(mat6(m)),
                None => DampingSpec::Ratio(arr(&expand_or_zero(&c.damping_ratio, 6))),
            };
            let nullspace = match &c.nullspace {
                None => NullspaceCommand::default(),
                Some(ns) => NullspaceCommand {
                    law: law(ns.law),
                    stiffness_nm_per_rad: arr(&expand_or_zero(&ns.stiffness, N)),
                    damping_nms_per_rad: ns.damping as f32,
                    equilibrium_rad: match &ns.equilibrium {
                        Equilibrium::Explicit(v) => arr(v),
                        Equilibrium::Named(_) => arr(q0.as_slice()),
                    },
                },
            };
            Command::Cartesian(CartesianCommand {
                outer_loop: outer(c.outer_loop),
                target: CartesianTarget::Joints {
                    q_rad: arr(q0.as_slice()),
                },
                frame: frame(c.frame),
                stiffness,
                compensate_joint_elasticity: c.compensate_joint_elasticity,
                damping,
                nullspace,
                singularity: c.singularity.map(|sg| (sg.gain as f32, sg.threshold as f32)),
            })
        }
    }
}

fn target_pose(t: &Target, tool0: &Pose<f64>) -> Pose<f64> {
    let pos = match (t.position_m, t.offset_m) {
        (Some(p), _) => Vector3::from(p),
        (None, Some(o)) => tool0.pos + Vector3::from(o),
        (None, None) => tool0.pos,
    };
    let rot = match (t.orientation_wxyz, t.rotation_rad) {
        (Some([w, x, y, z]), _) => UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
            .to_rotation_matrix()
            .into_inner(),
        (None, Some(r)) => rotation_from_vector(&Vector3::from(r)) * tool0.rot,
        (None, None) => tool0.rot,
    };
    Pose::new(rot, pos)
}

/// Applies a timed command to the current command (only the given fields change).
pub fn apply<const N: usize>(current: &Command<N>, tc: &TimedCommand, tool0: &Pose<f64>) -> Command<N> {
    if tc.hold {
        return Command::Hold;
    }
    let mut next = *current;
    match &mut next {
        Command::Cartesian(c) => {
            if let Some(t) = &tc.target {
                c.target = match &t.q_rad {
                    Some(q) => CartesianTarget::Joints { q_rad: arr(q) },
                    None => {
                        let p = target_pose(t, tool0);
                        let q = UnitQuaternion::from_matrix(&p.rot);
                        CartesianTarget::Pose {
                            position_m: [p.pos.x as f32, p.pos.y as f32, p.pos.z as f32],
                            orientation_wxyz: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
                        }
                    }
                };
            }
            if let Some(k) = &tc.stiffness {
                c.stiffness = diag6(k);
            }
            if let Some(l) = tc.nullspace_law {
                c.nullspace.law = law(l);
            }
            if let Some(q) = &tc.nullspace_equilibrium {
                c.nullspace.equilibrium_rad = arr(q);
            }
            if let Some(o) = tc.outer_loop {
                c.outer_loop = outer(o);
            }
        }
        Command::Joint(j) => {
            if let Some(q) = tc.target.as_ref().and_then(|t| t.q_rad.as_ref()) {
                j.q_rad = arr(q);
            }
            if let Some(k) = &tc.stiffness {
                j.stiffness_nm_per_rad = arr(k);
            }
        }
        Command::Hold => {}
    }
    next
}

fn joint_config<const N: usize>(
    s: &Scenario,
    model32: &RobotModel<f32, N>,
    i: usize,
) -> Result<JointConfig, BuildError> {
    let mut cfg = JointConfig::from_model(model32, i, s.rates.joint_hz as f32)
        .map_err(|e| BuildError(format!("joint {}: {e:?}", i + 1)))?;
    let e = &model32.elastic[i];
    let (b, k) = (e.rotor_inertia, e.stiffness);
    let mut gains =
        TorqueLoopGains::from_inertia_ratio(s.joint.inertia_ratio as f32, s.joint.torque_damping_ratio as f32, b, k);
    gains.d_bar_s = match s.joint.torque_derivative {
        TorqueDerivative::Default => gains.d_bar_s,
        TorqueDerivative::Off => 0.0,
        TorqueDerivative::JointDamping => {
            let d = if s.plant.joint_damping { e.damping } else { 0.0 };
            gains.k_bar * d / k
        }
    };
    cfg.torque_gains = gains;
    cfg.desired_torque_gains = gains;
    cfg.friction_fraction = if s.plant.friction {
        s.joint.friction_compensation as f32
    } else {
        0.0
    };
    if let Some(z) = s.joint.friction_zone_rad_s {
        cfg.friction_zone_rad_s = z as f32;
    }
    cfg.interpolate_commands = s.rates.interpolate;
    Ok(cfg)
}

/// Builds the world and its setup.
pub fn build<const N: usize>(s: &Scenario) -> Result<(World<N>, Setup<N>), BuildError> {
    let mut model = preset::<N>(&s.preset)?;
    // The firmware knows the preset's limits; `plant.joint_limits` moves only the mechanical end
    // stops of the plant (an obstacle inside the software limits, as in seed 002 §8.2.1).
    let firmware_model = model;
    for l in &s.plant.joint_limits {
        if let Some(j) = model.joints.get_mut(l.joint - 1) {
            j.limits.q_min = l.min_rad;
            j.limits.q_max = l.max_rad;
        }
    }
    let q0 = SVector::<f64, N>::from_column_slice(&s.initial.q_rad);
    let mut ws = Workspace::<f64, N>::new();
    let tool0 = *forward_kinematics(&model, &mut ws, &q0);
    let g0 = *shared_model::gravity::gravity(&model, &mut ws, &q0);
    let mut initial = PlantState::at_rest(q0);
    initial.theta = SVector::from_fn(|i, _| q0[i] + g0[i] / model.elastic[i].stiffness);
    let mut pc = match s.plant.sensors {
        SensorChoice::Ideal => PlantConfig::default(),
        SensorChoice::Realistic => PlantConfig::realistic(s.seed),
    };
    pc.sensors.seed = s.seed;
    pc.control_period = 1.0 / s.rates.joint_hz;
    pc.integrator = match s.plant.integrator {
        IntegratorChoice::Rk4 => Integrator::Rk4,
        IntegratorChoice::SemiImplicitEuler => Integrator::SemiImplicitEuler,
    };
    pc.substeps = s.plant.substeps;
    pc.friction = s.plant.friction;
    pc.joint_damping = s.plant.joint_damping;
    pc.end_stops = s.plant.end_stops.then_some(EndStops {
        stiffness: s.plant.end_stop_stiffness,
        damping_ratio: s.plant.end_stop_damping_ratio,
    });
    let contact = s.contact.map(|c| {
        let n = Vector3::from(c.normal);
        ContactPlane {
            point: tool0.pos + n * c.offset_m,
            normal: n,
            stiffness: c.stiffness,
            damping: c.damping,
        }
    });
    pc.contact = contact;
    let wrench = if s.forces.is_empty() {
        WrenchSchedule::None
    } else {
        WrenchSchedule::Table(Arc::new(
            s.forces
                .iter()
                .map(|f| {
                    (
                        f.t_s,
                        Wrench {
                            force: Vector3::from(f.force_n),
                            moment: Vector3::from(f.moment_nm),
                        },
                    )
                })
                .collect(),
        ))
    };
    pc.external_wrench = wrench.clone();
    let plant = Plant::new(model, pc, initial).map_err(|e| BuildError(format!("plant: {e}")))?;
    let mut firmware_model = firmware_model;
    if let Some(m) = plant.model() {
        // Payload and damping switches as the plant has them; the limits stay the preset's.
        let limits = firmware_model.joints;
        firmware_model = *m;
        for (j, l) in firmware_model.joints.iter_mut().zip(limits.iter()) {
            j.limits = l.limits;
        }
    }
    let model32 = firmware_model.cast::<f32>();
    let mut joints = Vec::with_capacity(N);
    let mut b_theta = SVector::<f64, N>::zeros();
    let mut cfgs = Vec::with_capacity(N);
    for i in 0..N {
        let cfg = joint_config(s, &model32, i)?;
        b_theta[i] = cfg.apparent_inertia_kg_m2() as f64;
        cfgs.push(cfg);
        let ctl = JointController::new(cfg).map_err(|e| BuildError(format!("joint {}: {e:?}", i + 1)))?;
        let node_cfg = JointNodeConfig::protocol(u8::try_from(i + 1).unwrap_or(0));
        joints.push(JointNode::new(node_cfg, ctl).map_err(|e| BuildError(format!("joint {} node: {e:?}", i + 1)))?);
    }
    let mut cc = CartesianConfig::from_model(&model32);
    cc.dt_s = (1.0 / s.rates.cartesian_hz) as f32;
    cc.gravity_iterations = s.controller.gravity_iterations;
    for (i, jc) in cfgs.iter().enumerate() {
        cc.inertia_ratio_torque[i] = 1.0 + jc.torque_gains.k_bar;
        cc.inertia_ratio_desired_torque[i] = 1.0 + jc.desired_torque_gains.k_bar;
        cc.bounds.joint_damping_max[i] = jc.acceptance.damping_max_nms_per_rad;
        cc.bounds.joint_stiffness_max[i] = jc.acceptance.stiffness_max_nm_per_rad;
        cc.torque_max_nm[i] = 0.999 * jc.acceptance.torque_max_nm;
    }
    let rp = &s.controller.ramp;
    cc.linear_ramp = RampLimits {
        v_max: rp.linear_speed as f32,
        a_max: rp.linear_accel as f32,
    };
    cc.angular_ramp = RampLimits {
        v_max: rp.angular_speed as f32,
        a_max: rp.angular_accel as f32,
    };
    cc.joint_ramp = RampLimits {
        v_max: rp.joint_speed as f32,
        a_max: rp.joint_accel as f32,
    };
    let bo = &s.controller.bounds;
    if let Some(d) = bo.nullspace_damping_min {
        cc.bounds.nullspace_damping_min = d as f32;
    }
    if let Some(k) = bo.stiffness_translation_max {
        cc.bounds.stiffness_translation_max = k as f32;
    }
    if let Some(k) = bo.stiffness_rotation_max {
        cc.bounds.stiffness_rotation_max = k as f32;
    }
    let task = CartesianTask::new(cc)
        .map_err(|e| BuildError(format!("Cartesian configuration: {} = {}", e.field, e.value)))?;
    if s.rates.joint_hz != 3000.0 || s.rates.cartesian_hz != 1000.0 {
        return Err(BuildError(format!(
            "rates: the bus protocol runs the joints at 3000 Hz and the cycle at 1000 Hz (got {} / {} Hz)",
            s.rates.joint_hz, s.rates.cartesian_hz
        )));
    }
    let ratio = (s.rates.joint_hz / s.rates.cartesian_hz).round() as u64;
    let master = MasterNode::new(master_config(s), task);
    let mut world = World::new(plant, joints, master, ratio, world_bus(s));
    world.faults = s
        .faults
        .iter()
        .map(|f| FaultWindow {
            fault: match f.kind {
                FaultKind::SensorDropout => ActiveFault::SensorDropout {
                    joint: f.joint.unwrap_or(1).saturating_sub(1),
                },
                FaultKind::DropCommands => ActiveFault::DropCommands,
            },
            from_s: f.t_s,
            to_s: f.t_s + f.duration_s,
        })
        .collect();
    let model = *world
        .plant
        .model()
        .ok_or_else(|| BuildError("plant has no chain model".into()))?;
    let setup = Setup {
        model,
        q0,
        tool0,
        b_theta,
        contact,
        wrench,
        command: initial_command(s, &q0),
    };
    Ok((world, setup))
}
