//! What the user (or a scenario) commands the Cartesian task, before validation, and the per-joint
//! set-points the task sends to the joint tier.

use super::nullspace::NullspaceLaw;
use super::pose_error::StiffnessFrame;

/// The outer loop that turns the Cartesian impedance into joint commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OuterLoop {
    /// Seed 002 eq. 7.36: u = −J(θ)ᵀ(K_d x̃_θ + D_d ẋ_θ) + ḡ(θ), sent as the joint tier's input u
    /// (Torque mode, eq. 7.35).
    #[default]
    PassivityBased,
    /// Seed 002 eq. 5.32: τ_d = g(q) − J(q)ᵀ(K_d x̃ + D_d ẋ), q = θ − K⁻¹τ, sent as the desired
    /// torque of the joint tier's loop eq. 5.31 (DesiredTorque mode).
    SingularPerturbation,
}

/// How the damping is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DampingSpec {
    /// Damping ratios per Cartesian direction (x, y, z, rx, ry, rz), designed online from Λ(x)
    /// (seed 002 §3.3); the book's experiments use 0.7 everywhere.
    Ratio([f32; 6]),
    /// A constant symmetric positive definite damping matrix (N s/m, N m s/rad).
    Matrix([[f32; 6]; 6]),
}

/// Nullspace stiffness for the 7-joint arm (seed 002 ch. 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NullspaceCommand<const N: usize> {
    /// The law.
    pub law: NullspaceLaw,
    /// Joint stiffness K_n (diagonal, N m/rad) of τ₀ = −D_n q̇ − K_n (q − q_n).
    pub stiffness_nm_per_rad: [f32; N],
    /// Damping d_n (N m s/rad): D_n = d_n I for the projections, the scalar nullspace damping of
    /// the proposed controller. Negative only if the configuration allows it (seed 002 §8.2.1
    /// uses −½√k_n on purpose).
    pub damping_nms_per_rad: f32,
    /// Nullspace equilibrium q_n (rad; motor positions for the passivity-based loop).
    pub equilibrium_rad: [f32; N],
}

impl<const N: usize> Default for NullspaceCommand<N> {
    fn default() -> Self {
        Self {
            law: NullspaceLaw::Off,
            stiffness_nm_per_rad: [0.0; N],
            damping_nms_per_rad: 0.0,
            equilibrium_rad: [0.0; N],
        }
    }
}

/// Where the virtual equilibrium should go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CartesianTarget<const N: usize> {
    /// A tool pose (base frame): position (m) and unit quaternion (w, x, y, z).
    Pose {
        /// Tool position p_sd (m).
        position_m: [f32; 3],
        /// Tool orientation R_sd as a unit quaternion (w, x, y, z).
        orientation_wxyz: [f32; 4],
    },
    /// The tool pose of a link configuration q_d, x_d = f(q_d) (seed 002 §7.2.1: then
    /// x_θ,d = f(q_d + K⁻¹ g(q_d)) exactly).
    Joints {
        /// q_d (rad).
        q_rad: [f32; N],
    },
    /// The pose the tool has now (a "stay here" command).
    Current,
}

/// A Cartesian impedance command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianCommand<const N: usize> {
    /// The outer loop.
    pub outer_loop: OuterLoop,
    /// The target of the virtual equilibrium.
    pub target: CartesianTarget<N>,
    /// The frame of the translational stiffness axes.
    pub frame: StiffnessFrame,
    /// The stiffness the tool should show, K (6×6 symmetric positive definite; N/m, N m/rad,
    /// translation block in `frame` axes, rotation in tool axes).
    pub stiffness: [[f32; 6]; 6],
    /// Compensate the joint elasticity (seed 002 §7.5.1): the controller stiffness K_d is designed
    /// so that the tool shows `stiffness`. Without it the tool sees K_d in series with J K⁻¹ Jᵀ.
    pub compensate_joint_elasticity: bool,
    /// The damping.
    pub damping: DampingSpec,
    /// Nullspace stiffness.
    pub nullspace: NullspaceCommand<N>,
    /// Singularity avoidance (seed 002 §3.4): (gain k_s, threshold m₀), or off.
    pub singularity: Option<(f32, f32)>,
}

impl<const N: usize> CartesianCommand<N> {
    /// A diagonal stiffness (x, y, z, rx, ry, rz) with ξ = 0.7, base frame, compensated, no
    /// nullspace, holding the current pose.
    pub fn diagonal(stiffness: [f32; 6]) -> Self {
        let mut k = [[0.0; 6]; 6];
        for (i, row) in k.iter_mut().enumerate() {
            if let (Some(x), Some(s)) = (row.get_mut(i), stiffness.get(i)) {
                *x = *s;
            }
        }
        Self {
            outer_loop: OuterLoop::PassivityBased,
            target: CartesianTarget::Current,
            frame: StiffnessFrame::Base,
            stiffness: k,
            compensate_joint_elasticity: true,
            damping: DampingSpec::Ratio([0.7; 6]),
            nullspace: NullspaceCommand::default(),
            singularity: None,
        }
    }
}

/// A joint impedance (regulation) command (seed 000 Thm. 5.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointImpedanceCommand<const N: usize> {
    /// Link set-point q_d (rad).
    pub q_rad: [f32; N],
    /// Stiffness (N m/rad): the link-side stiffness if `compensate_joint_elasticity`, else the
    /// motor-side K_P of eq. 5.47.
    pub stiffness_nm_per_rad: [f32; N],
    /// Motor damping K_D (N m s/rad).
    pub damping_nms_per_rad: [f32; N],
    /// Design K_P = (K_ext⁻¹ − K⁻¹)⁻¹ (seed 002 §7.5.1, joint level).
    pub compensate_joint_elasticity: bool,
}

/// Any command of the task.
// No heap to box the large variant into; commands are passed by reference.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command<const N: usize> {
    /// Cartesian impedance.
    Cartesian(CartesianCommand<N>),
    /// Joint impedance.
    Joint(JointImpedanceCommand<N>),
    /// Hold: the joint tier's hold (motor damping plus gravity).
    Hold,
}

pub use shared_model::wire::{Mode, NodeState};

/// One joint's set-point of one 1 kHz cycle.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointSetpoint {
    /// Mode.
    pub mode: Mode,
    /// u, τ_d or the impedance feed-forward (N m).
    pub torque_nm: f32,
    /// Gravity torque ḡ(θ), g(q) or g(q_d) (N m), sent in every mode.
    pub gravity_nm: f32,
    /// Motor set-point θ_d (rad, Impedance).
    pub theta_d_rad: f32,
    /// Motor stiffness K_P (N m/rad, Impedance).
    pub stiffness_nm_per_rad: f32,
    /// Motor damping K_D (N m s/rad, Impedance).
    pub damping_nms_per_rad: f32,
}

/// One joint's report of one cycle (the decoded state report of the joint tier).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointFeedback {
    /// Node state.
    pub health: NodeState,
    /// Motor position θ (rad, gear-reflected).
    pub theta_rad: f32,
    /// Filtered θ̇ (rad/s).
    pub theta_dot_rad_s: f32,
    /// Joint torque τ (N m).
    pub tau_nm: f32,
    /// Filtered τ̇ (N m/s).
    pub tau_dot_nm_s: f32,
}
