//! The 1 kHz Cartesian task: joint reports in, joint set-points out, one bounded pure step per tick.
//!
//! ```text
//!  joint reports (θ, θ̇, τ, τ̇) ──▶ model update at θ (PB) or q = θ − K⁻¹τ (SP): FK, J, M, g
//!                                  ├─ q̄(θ) iteration, ḡ = g(q̄)            (PB, §7.3)
//!                                  ├─ equilibrium ramp → x_θ,d(t), v_t     (trajectory)
//!                                  ├─ x̃, J_x                               (§3.5)
//!                                  ├─ Λ⁻¹ = J_x (M + B_θ)⁻¹ J_xᵀ, D_d      (§3.3)
//!                                  ├─ −J_xᵀ(K_d x̃ + D_d ẋ̃) + ḡ              (7.36 / 5.32)
//!                                  ├─ + nullspace (ch. 4) + singularity avoidance (§3.4)
//!                                  ▼
//!                      u (Torque) or τ_d (DesiredTorque), ḡ, per joint
//! ```
//!
//! Commands arrive between ticks through [`CartesianTask::command`]; they are validated there
//! (never in the tick) and a rejected command leaves the last valid one active. The virtual
//! equilibrium always moves smoothly (bounded velocity and acceleration) from wherever it is to the
//! new target; when the outer loop changes, it restarts at the measured tool pose.
//!
//! Safety reactions (latched until [`CartesianTask::enable`] is called again): a non-finite or
//! missing joint report, a faulted joint, a gravity iteration that does not contract, or a
//! non-finite result put every joint into Hold (motor damping plus the last gravity torque).

use nalgebra::{Matrix6, SVector, Vector6};
use shared_model::coriolis::coriolis_from_kinematics;
use shared_model::crba::crba_from_kinematics;
use shared_model::gravity::gravity_from_kinematics;
use shared_model::jacobian::jacobian_from_kinematics;
use shared_model::kinematics::{forward_kinematics, link_inertias};
use shared_model::{Pose, Workspace};

use super::command::{Command, JointFeedback, JointSetpoint, Mode, NodeState, OuterLoop};
use super::config::{CartesianConfig, ConfigError, ModelConstants};
use super::damping::{DampingDesign, mobility};
use super::gravity_comp::{link_estimate, motor_setpoint};
use super::impedance::impedance_torque;
use super::jacobian_rates::jacobian_dot;
use super::nullspace::{
    NullspaceLaw, ProposedInputs, cofactor_nullspace, cofactor_nullspace_rate, joint_impedance, normalize_with_rate,
    project, proposed_terms,
};
use super::pose_error::ErrorMap;
use super::trajectory::{PoseRamp, VectorRamp};
use super::validation::{Active, ActiveCartesian, ActiveDamping, ActiveJoint, Context, Reject, prepare};

/// Why the task holds the arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldReason {
    /// A joint report was non-finite or the joint was off.
    BadFeedback,
    /// A joint latched a fault.
    JointFault,
    /// The q̄(θ) iteration did not contract (Assumption 7.2 violated in practice).
    GravityIteration,
    /// A computed command was not finite.
    NonFiniteOutput,
    /// A Hold command.
    Commanded,
}

/// What the task is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TaskState {
    /// Not enabled (joints off).
    #[default]
    Disabled,
    /// Cartesian impedance with the given outer loop.
    Cartesian(OuterLoop),
    /// Joint impedance.
    Joint,
    /// Holding.
    Hold(HoldReason),
}

/// Telemetry of the last tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Status {
    /// State.
    pub state: TaskState,
    /// Cartesian error x̃ (m; 2ε).
    pub error: Vector6<f32>,
    /// Cartesian force K_d x̃ + D_d ẋ̃ in error coordinates.
    pub force: Vector6<f32>,
    /// The virtual equilibrium (θ side for the passivity-based loop).
    pub equilibrium: Pose<f32>,
    /// The controller stiffness K_d in use.
    pub k_d: Matrix6<f32>,
    /// The damping D_d in use.
    pub damping: Matrix6<f32>,
    /// Modal damping ratios of the design.
    pub modal_ratios: Vector6<f32>,
    /// Jacobi sweeps of the last damping design.
    pub damping_sweeps: u32,
    /// Observed contraction ratio of the q̄ iteration.
    pub gravity_ratio: f32,
    /// A-posteriori bound of ‖q̂ − q̄‖_K.
    pub gravity_residual: f32,
    /// m_kin = √det(J Jᵀ) (when singularity avoidance or a nullspace law is on).
    pub manipulability: f32,
    /// Nullspace velocity v_n (proposed controller).
    pub nullspace_velocity: f32,
    /// Largest |command| / limit of the tick (saturated if ≥ 1).
    pub torque_use: f32,
}

impl Default for Status {
    fn default() -> Self {
        Self {
            state: TaskState::Disabled,
            error: Vector6::zeros(),
            force: Vector6::zeros(),
            equilibrium: Pose::identity(),
            k_d: Matrix6::zeros(),
            damping: Matrix6::zeros(),
            modal_ratios: Vector6::zeros(),
            damping_sweeps: 0,
            gravity_ratio: 0.0,
            gravity_residual: 0.0,
            manipulability: 0.0,
            nullspace_velocity: 0.0,
            torque_use: 0.0,
        }
    }
}

/// Counters, bumped and never reset (sent in telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Ticks run.
    pub ticks: u64,
    /// Commands accepted.
    pub accepted_commands: u32,
    /// Commands rejected.
    pub rejected_commands: u32,
    /// The last rejection.
    pub last_reject: Option<Reject>,
    /// Ticks with a bad joint report.
    pub bad_feedback: u32,
    /// Damping designs that failed (the previous D_d was kept).
    pub damping_fallbacks: u32,
    /// Ticks whose command was clamped to the torque limit.
    pub saturated: u32,
    /// Times the task entered a safety hold.
    pub holds: u32,
}

/// The per-tick output: the enable bit and one set-point per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianOutput<const N: usize> {
    /// Operation enabled (the joints need a rising edge, so this stays false until the task runs).
    pub enable: bool,
    /// The set-points.
    pub joints: [JointSetpoint; N],
}

/// Which state the equilibrium ramp belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RampSide {
    Cartesian(OuterLoop),
    Joint,
}

/// The Cartesian task of an N-joint arm.
#[derive(Clone, Debug)]
pub struct CartesianTask<const N: usize> {
    cfg: CartesianConfig<N>,
    consts: ModelConstants<N>,
    ws: Workspace<f32, N>,
    active: Active<N>,
    pose_ramp: PoseRamp<f32>,
    joint_ramp: VectorRamp<f32, N>,
    ramp_side: Option<RampSide>,
    design: DampingDesign<f32>,
    last_damping: Matrix6<f32>,
    last_gravity: SVector<f32, N>,
    last_q: Option<SVector<f32, N>>,
    enable_requested: bool,
    running: bool,
    hold: Option<HoldReason>,
    status: Status,
    stats: Stats,
}

fn vec<const N: usize>(f: impl Fn(&JointFeedback) -> f32, fb: &[JointFeedback; N]) -> SVector<f32, N> {
    SVector::from_fn(|i, _| fb.get(i).map(&f).unwrap_or(f32::NAN))
}

impl<const N: usize> CartesianTask<N> {
    /// A task for `cfg` (checked here: the model's gravity contraction bound α_g < 1 included).
    /// Starts disabled and holding: give it a command, then [`enable`](Self::enable) it.
    pub fn new(cfg: CartesianConfig<N>) -> Result<Self, ConfigError> {
        let consts = cfg.check()?;
        Ok(Self {
            design: DampingDesign::new(cfg.jacobi_sweeps),
            cfg,
            consts,
            ws: Workspace::new(),
            active: Active::Hold,
            pose_ramp: PoseRamp::at_rest(&Pose::identity()),
            joint_ramp: VectorRamp::at_rest(SVector::zeros()),
            ramp_side: None,
            last_damping: Matrix6::zeros(),
            last_gravity: SVector::zeros(),
            last_q: None,
            enable_requested: false,
            running: false,
            hold: None,
            status: Status::default(),
            stats: Stats::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CartesianConfig<N> {
        &self.cfg
    }

    /// The model constants (gravity bounds, B_θ).
    pub fn constants(&self) -> &ModelConstants<N> {
        &self.consts
    }

    /// The active (last valid) command.
    pub fn active(&self) -> &Active<N> {
        &self.active
    }

    /// Telemetry of the last tick.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The counters.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// True once every joint has reported valid sensors: the configuration is known and commands
    /// can be validated (before that they are rejected with [`Reject::NoFeedback`]).
    pub fn configuration_known(&self) -> bool {
        self.last_q.is_some()
    }

    /// Requests operation (and clears a latched safety hold). The joints are enabled at the next
    /// tick at which all of them report ready.
    pub fn enable(&mut self) {
        self.enable_requested = true;
        self.hold = None;
    }

    /// Stops operation: joints disabled at the next tick.
    pub fn disable(&mut self) {
        self.enable_requested = false;
        self.running = false;
    }

    /// Validates and activates a command. On rejection the last valid command stays active.
    pub fn command(&mut self, cmd: &Command<N>) -> Result<(), Reject> {
        let mut cx = Context {
            cfg: &self.cfg,
            consts: &self.consts,
            q_now: self.last_q,
            ws: &mut self.ws,
        };
        match prepare(cmd, &mut cx) {
            Ok(a) => {
                self.active = a;
                self.stats.accepted_commands = self.stats.accepted_commands.wrapping_add(1);
                Ok(())
            }
            Err(r) => {
                self.stats.rejected_commands = self.stats.rejected_commands.wrapping_add(1);
                self.stats.last_reject = Some(r);
                Err(r)
            }
        }
    }

    fn all_setpoints(mode: Mode, torque: &SVector<f32, N>, gravity: &SVector<f32, N>) -> [JointSetpoint; N] {
        core::array::from_fn(|i| JointSetpoint {
            mode,
            torque_nm: torque[i],
            gravity_nm: gravity[i],
            ..JointSetpoint::default()
        })
    }

    fn hold_output(&mut self, reason: HoldReason) -> CartesianOutput<N> {
        self.status.state = TaskState::Hold(reason);
        CartesianOutput {
            enable: self.running,
            joints: Self::all_setpoints(Mode::Hold, &SVector::zeros(), &self.last_gravity),
        }
    }

    fn safety_hold(&mut self, reason: HoldReason) -> CartesianOutput<N> {
        if self.hold.is_none() {
            self.stats.holds = self.stats.holds.wrapping_add(1);
        }
        self.hold = Some(reason);
        self.hold_output(reason)
    }

    /// One 1 kHz tick.
    pub fn tick(&mut self, fb: &[JointFeedback; N]) -> CartesianOutput<N> {
        self.stats.ticks = self.stats.ticks.wrapping_add(1);
        let theta = vec(|f| f.theta_rad, fb);
        let theta_dot = vec(|f| f.theta_dot_rad_s, fb);
        let tau = vec(|f| f.tau_nm, fb);
        let tau_dot = vec(|f| f.tau_dot_nm_s, fb);
        let finite = theta
            .iter()
            .chain(theta_dot.iter())
            .chain(tau.iter())
            .chain(tau_dot.iter())
            .all(|x| x.is_finite());
        let faulted = fb.iter().any(|f| f.health == NodeState::Fault);
        let ready = fb
            .iter()
            .all(|f| matches!(f.health, NodeState::Ready | NodeState::Enabled));
        if !finite {
            self.stats.bad_feedback = self.stats.bad_feedback.wrapping_add(1);
            if self.running {
                return self.safety_hold(HoldReason::BadFeedback);
            }
            self.status.state = TaskState::Disabled;
            return self.disabled_output();
        }
        let k = self.consts.k;
        let q = theta - tau.component_div(&k);
        let q_dot = theta_dot - tau_dot.component_div(&k);
        // Only a joint with valid, seeded sensors reports a meaningful θ and τ.
        let sensed = fb
            .iter()
            .all(|f| matches!(f.health, NodeState::Ready | NodeState::Enabled | NodeState::Hold));
        if sensed {
            self.last_q = Some(q);
        }
        if !self.running {
            if self.enable_requested && ready {
                self.running = true;
                self.ramp_side = None;
            } else {
                self.status.state = TaskState::Disabled;
                return self.disabled_output();
            }
        }
        if faulted {
            return self.safety_hold(HoldReason::JointFault);
        }
        if let Some(r) = self.hold {
            return self.hold_output(r);
        }
        let active = self.active;
        match active {
            Active::Hold => {
                let g = *shared_model::gravity::gravity(&self.cfg.model, &mut self.ws, &q);
                self.last_gravity = g;
                self.ramp_side = None;
                self.hold_output(HoldReason::Commanded)
            }
            Active::Joint(j) => self.joint_tick(&j, &theta, &q),
            Active::Cartesian(c) => {
                let (x, xd) = match c.outer_loop {
                    OuterLoop::PassivityBased => (theta, theta_dot),
                    OuterLoop::SingularPerturbation => (q, q_dot),
                };
                self.cartesian_tick(&c, &theta, &x, &xd)
            }
        }
    }

    fn disabled_output(&self) -> CartesianOutput<N> {
        CartesianOutput {
            enable: false,
            joints: Self::all_setpoints(Mode::Disabled, &SVector::zeros(), &self.last_gravity),
        }
    }

    fn joint_tick(&mut self, j: &ActiveJoint<N>, theta: &SVector<f32, N>, q: &SVector<f32, N>) -> CartesianOutput<N> {
        if self.ramp_side != Some(RampSide::Joint) {
            self.joint_ramp = VectorRamp::at_rest(*q);
            self.ramp_side = Some(RampSide::Joint);
        }
        self.joint_ramp.step(&j.q_d, &self.cfg.joint_ramp, self.cfg.dt_s);
        let (theta_d, g_qd) = motor_setpoint(&self.cfg.model, &mut self.ws, &self.joint_ramp.pos);
        if !theta_d.iter().chain(g_qd.iter()).all(|x| x.is_finite()) {
            return self.safety_hold(HoldReason::NonFiniteOutput);
        }
        self.last_gravity = g_qd;
        self.status.state = TaskState::Joint;
        let mut use_max: f32 = 0.0;
        for i in 0..N {
            let u = j.k_p[i] * (theta_d[i] - theta[i]) + g_qd[i];
            use_max = use_max.max(u.abs() / self.cfg.torque_max_nm[i]);
        }
        self.status.torque_use = use_max;
        CartesianOutput {
            enable: true,
            joints: core::array::from_fn(|i| JointSetpoint {
                mode: Mode::Impedance,
                torque_nm: 0.0,
                gravity_nm: g_qd[i],
                theta_d_rad: theta_d[i],
                stiffness_nm_per_rad: j.k_p[i],
                damping_nms_per_rad: j.k_d[i],
            }),
        }
    }

    fn cartesian_tick(
        &mut self,
        c: &ActiveCartesian<N>,
        theta: &SVector<f32, N>,
        x: &SVector<f32, N>,
        xd: &SVector<f32, N>,
    ) -> CartesianOutput<N> {
        let model = &self.cfg.model;
        let ws = &mut self.ws;
        // Model update at the configuration the outer loop works on.
        forward_kinematics(model, ws, x);
        link_inertias(model, ws);
        let tool = ws.tool;
        let j = *jacobian_from_kinematics(ws);
        let m = *crba_from_kinematics(ws);
        let g_x = *gravity_from_kinematics(model, ws);
        let proposed = c.nullspace.law == NullspaceLaw::Proposed;
        let coriolis = if proposed {
            Some(*coriolis_from_kinematics(ws, xd))
        } else {
            None
        };
        // Gravity term: ḡ(θ) = g(q̄(θ)) (PB, §7.3) or g(q) (SP).
        let (gravity, b_theta) = match c.outer_loop {
            OuterLoop::PassivityBased => {
                let e = link_estimate(model, ws, theta, &g_x, self.cfg.gravity_iterations, self.consts.alpha_g);
                self.status.gravity_ratio = e.ratio;
                self.status.gravity_residual = e.residual_k;
                if !e.contracting {
                    return self.safety_hold(HoldReason::GravityIteration);
                }
                (e.g_bar, self.consts.b_theta_torque)
            }
            OuterLoop::SingularPerturbation => (g_x, self.consts.b_theta_desired_torque),
        };
        // Virtual equilibrium.
        let side = RampSide::Cartesian(c.outer_loop);
        if self.ramp_side != Some(side) {
            self.pose_ramp = PoseRamp::at_rest(&tool);
            self.ramp_side = Some(side);
        }
        self.pose_ramp.step(
            &c.ramp_target,
            &self.cfg.linear_ramp,
            &self.cfg.angular_ramp,
            self.cfg.dt_s,
        );
        let desired = self.pose_ramp.pose();
        let map = ErrorMap::new(c.frame, &tool, &desired);
        let v_t = map.feedforward(
            c.frame,
            &tool,
            &desired,
            &self.pose_ramp.position.vel,
            &self.pose_ramp.omega,
        );
        // Slow inertia M + B_θ (the inertia the impedance actually moves, eq. 5.28 / §7.2).
        let mut m_s = m;
        for i in 0..N {
            m_s[(i, i)] += b_theta[i];
        }
        // Damping (§3.3).
        let d = match c.damping {
            ActiveDamping::Matrix(d) => d,
            ActiveDamping::Ratio(xi) => {
                let designed = mobility(&m_s, &map.jacobian(&j)).and_then(|a| self.design.design(&a, &c.k_d, &xi));
                match designed {
                    Some(d) => d,
                    None => {
                        self.stats.damping_fallbacks = self.stats.damping_fallbacks.wrapping_add(1);
                        self.last_damping
                    }
                }
            }
        };
        self.last_damping = d;
        let imp = impedance_torque(&map, &j, xd, &v_t, &c.k_d, &d);
        let mut out = imp.torque + gravity;
        // Nullspace (ch. 4).
        let ns = &c.nullspace;
        if ns.law != NullspaceLaw::Off {
            let k_n = SVector::<f32, N>::from_column_slice(&ns.stiffness_nm_per_rad);
            let q_n = SVector::<f32, N>::from_column_slice(&ns.equilibrium_rad);
            if let Some(z) = cofactor_nullspace(&j) {
                self.status.manipulability = z.norm();
                if proposed {
                    let jd = jacobian_dot(model, &j, xd);
                    let terms = cofactor_nullspace_rate(&j, &jd)
                        .and_then(|zd| normalize_with_rate(&z, &zd))
                        .zip(coriolis.as_ref())
                        .and_then(|((u, ud), cm)| {
                            proposed_terms(&ProposedInputs {
                                m: &m_s,
                                c: cm,
                                j: &j,
                                jdot: &jd,
                                z: &u,
                                zdot: &ud,
                                qd: xd,
                                q: x,
                                q_n: &q_n,
                                k_n: &k_n,
                                d_n: ns.damping_nms_per_rad,
                            })
                        });
                    if let Some((t, v_n)) = terms {
                        out += t;
                        self.status.nullspace_velocity = v_n;
                    }
                } else {
                    let tau0 = joint_impedance(&k_n, ns.damping_nms_per_rad, x, xd, &q_n);
                    out += project(ns.law, &m_s, &z, &tau0);
                }
            }
        }
        // Singularity avoidance (§3.4).
        if let Some(s) = &c.singularity {
            let av = s.evaluate(model, &j);
            self.status.manipulability = av.manipulability;
            out += av.torque;
        }
        if !out.iter().chain(gravity.iter()).all(|v| v.is_finite()) {
            return self.safety_hold(HoldReason::NonFiniteOutput);
        }
        let mut use_max: f32 = 0.0;
        let mut saturated = false;
        for i in 0..N {
            let lim = self.cfg.torque_max_nm[i];
            use_max = use_max.max(out[i].abs() / lim);
            if out[i].abs() > lim {
                out[i] = out[i].max(-lim).min(lim); // f32::clamp panics on a NaN limit
                saturated = true;
            }
        }
        if saturated {
            self.stats.saturated = self.stats.saturated.wrapping_add(1);
        }
        self.last_gravity = gravity;
        let st = &mut self.status;
        st.state = TaskState::Cartesian(c.outer_loop);
        st.error = imp.error;
        st.force = imp.force;
        st.equilibrium = desired;
        st.k_d = c.k_d;
        st.damping = d;
        st.modal_ratios = self.design.modal_ratios;
        st.damping_sweeps = self.design.sweeps;
        st.torque_use = use_max;
        let mode = match c.outer_loop {
            OuterLoop::PassivityBased => Mode::Torque,
            OuterLoop::SingularPerturbation => Mode::DesiredTorque,
        };
        CartesianOutput {
            enable: true,
            joints: Self::all_setpoints(mode, &out, &gravity),
        }
    }
}
