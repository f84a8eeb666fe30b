//! The scenario file schema (TOML). Every table refuses unknown keys, so a typo is an error with
//! its line, never a silently ignored setting. Shared by `hil sim` (in-process) and the process
//! runs of `hil run` (mode, transports and faults are for those).

use serde::Deserialize;

/// A whole scenario file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (used in reports).
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The robot preset (`shared_model::presets`), e.g. `lwr2`.
    pub preset: String,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// How a HIL run is paced; `hil sim` always runs lockstep by sim time.
    #[serde(default)]
    pub mode: RunMode,
    /// Seed of every random source (sensor noise).
    #[serde(default)]
    pub seed: u64,
    /// Tick rates.
    #[serde(default)]
    pub rates: Rates,
    /// The simulated plant.
    #[serde(default)]
    pub plant: PlantSection,
    /// The initial state.
    pub initial: Initial,
    /// The joint tier's configuration.
    #[serde(default)]
    pub joint: JointSection,
    /// The controller and its first command.
    pub controller: Controller,
    /// Timed commands (set-points, law switches).
    #[serde(default)]
    pub commands: Vec<TimedCommand>,
    /// The external wrench on the tool: piecewise-linear in time between these points.
    #[serde(default)]
    pub forces: Vec<ForcePoint>,
    /// A contact plane.
    #[serde(default)]
    pub contact: Option<Contact>,
    /// Faults to inject.
    #[serde(default)]
    pub faults: Vec<Fault>,
    /// Transports of a HIL run (ignored in-process).
    #[serde(default)]
    pub transport: Option<Transport>,
    /// What to measure.
    #[serde(default)]
    pub measure: Vec<Measurement>,
    /// Pass criteria on the measured figures.
    #[serde(default)]
    pub criteria: Vec<Criterion>,
    /// Output options.
    #[serde(default)]
    pub record: Record,
    /// The in-process world's CAN FD bus model.
    #[serde(default)]
    pub bus: BusSection,
    /// Process-run settings (`hil run`; ignored in-process): layout, faults, HIL criteria.
    #[serde(default)]
    pub hil: crate::run::section::HilSection,
}

/// Lockstep (sim time drives everything) or real-time (wall clock) pacing.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RunMode {
    /// Everything stepped by sim time.
    #[default]
    Lockstep,
    /// Paced by the wall clock (HIL only).
    RealTime,
}

/// Tick rates.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    /// Joint tier and plant period rate (Hz).
    pub joint_hz: f64,
    /// Cartesian task rate (Hz); `joint_hz` must be an integer multiple.
    pub cartesian_hz: f64,
    /// The joint tier ramps between the 1 kHz commands (false: holds them).
    pub interpolate: bool,
}

impl Default for Rates {
    fn default() -> Self {
        Self {
            joint_hz: 3000.0,
            cartesian_hz: 1000.0,
            interpolate: true,
        }
    }
}

/// Integration scheme.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorChoice {
    /// Classical RK4.
    #[default]
    Rk4,
    /// Semi-implicit Euler.
    SemiImplicitEuler,
}

/// Sensor model.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensorChoice {
    /// Exact, undelayed samples.
    #[default]
    Ideal,
    /// Encoder quantisation, torque sensor noise, one period of delay (host-sim `realistic`).
    Realistic,
}

/// A joint-limit override (the end stops sit at the limits).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitOverride {
    /// Joint index, 1-based as in the book.
    pub joint: usize,
    /// Lower limit (rad).
    pub min_rad: f64,
    /// Upper limit (rad).
    pub max_rad: f64,
}

/// The plant.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSection {
    /// Motor friction on.
    pub friction: bool,
    /// Joint damping on.
    pub joint_damping: bool,
    /// Sensor model.
    pub sensors: SensorChoice,
    /// Integrator.
    pub integrator: IntegratorChoice,
    /// Integrator steps per joint period.
    pub substeps: usize,
    /// End stops at the joint limits.
    pub end_stops: bool,
    /// End-stop stiffness (N m/rad).
    pub end_stop_stiffness: f64,
    /// End-stop damping ratio.
    pub end_stop_damping_ratio: f64,
    /// Mechanical end stops moved inside the joint limits (the plant only: the joint tiers and
    /// the Cartesian task keep the preset's limits and their software walls).
    pub joint_limits: Vec<JointLimitOverride>,
}

impl Default for PlantSection {
    fn default() -> Self {
        Self {
            friction: true,
            joint_damping: true,
            sensors: SensorChoice::Ideal,
            integrator: IntegratorChoice::Rk4,
            substeps: 1,
            end_stops: true,
            end_stop_stiffness: 1.0e4,
            end_stop_damping_ratio: 0.3,
            joint_limits: Vec::new(),
        }
    }
}

/// The initial state: at rest in static equilibrium (θ = q + K⁻¹ g(q)), brakes on until the joints
/// are enabled.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Link positions q (rad), one per joint.
    pub q_rad: Vec<f64>,
}

/// The τ̇ feedback of the joint torque loop.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum TorqueDerivative {
    /// The joint tier's default design (ξ_τ).
    #[default]
    Default,
    /// None (seed 002 eq. 7.3 alone).
    Off,
    /// D̄_τ = K̄_τ D K⁻¹: eq. 7.73 with the plant's joint damping D (the passive choice K_s = D).
    JointDamping,
}

/// The joint tier.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointSection {
    /// B/B_θ of the torque loop (1 + K̄_τ), both torque modes.
    pub inertia_ratio: f64,
    /// Locked-link damping ratio of the torque loop (for the default τ̇ gain).
    pub torque_damping_ratio: f64,
    /// The τ̇ feedback.
    pub torque_derivative: TorqueDerivative,
    /// Compensated fraction of the motor friction (0..=1).
    pub friction_compensation: f64,
    /// Half-width of the friction compensation's linear zone (rad/s); none: the joint tier's
    /// default (sized for encoder noise).
    pub friction_zone_rad_s: Option<f64>,
}

impl Default for JointSection {
    fn default() -> Self {
        Self {
            inertia_ratio: 3.0,
            torque_damping_ratio: 0.7,
            torque_derivative: TorqueDerivative::Default,
            friction_compensation: 0.9,
            friction_zone_rad_s: None,
        }
    }
}

/// Which law runs.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Cartesian impedance.
    #[default]
    Cartesian,
    /// Joint impedance (seed 000 Thm. 5.1).
    Joint,
}

/// The Cartesian outer loop.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum OuterLoopChoice {
    /// Seed 002 eq. 7.36.
    #[default]
    PassivityBased,
    /// Seed 002 eq. 5.31/5.32.
    SingularPerturbation,
}

/// The translational stiffness frame.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FrameChoice {
    /// Base.
    #[default]
    Base,
    /// Desired.
    Desired,
    /// Tool.
    Tool,
}

/// A scalar or one value per component.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum OneOrMany {
    /// The same value everywhere.
    One(f64),
    /// One value per component.
    Many(Vec<f64>),
}

impl OneOrMany {
    /// Expanded to `n` values (None if the count is wrong).
    pub fn expand(&self, n: usize) -> Option<Vec<f64>> {
        match self {
            Self::One(x) => Some(vec![*x; n]),
            Self::Many(v) if v.len() == n => Some(v.clone()),
            Self::Many(_) => None,
        }
    }
}

/// The nullspace law.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum NullspaceLawChoice {
    /// Off.
    #[default]
    Off,
    /// Static projection P1 (G = I).
    P1,
    /// Dynamically consistent P2 = M P1.
    P2,
    /// Dynamically consistent P3.
    P3,
    /// The joint-space-decomposition controller (seed 002 eq. 4.70–4.72).
    Proposed,
}

/// The nullspace equilibrium.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Equilibrium {
    /// `"initial"`: the initial configuration.
    Named(String),
    /// Explicit (rad).
    Explicit(Vec<f64>),
}

/// Nullspace stiffness.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Nullspace {
    /// The law.
    pub law: NullspaceLawChoice,
    /// K_n (N m/rad), scalar or per joint.
    #[serde(default = "zero_one")]
    pub stiffness: OneOrMany,
    /// d_n (N m s/rad).
    #[serde(default)]
    pub damping: f64,
    /// q_n.
    #[serde(default = "initial_equilibrium")]
    pub equilibrium: Equilibrium,
}

fn zero_one() -> OneOrMany {
    OneOrMany::One(0.0)
}

fn initial_equilibrium() -> Equilibrium {
    Equilibrium::Named("initial".into())
}

/// Singularity avoidance.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Singularity {
    /// k_s.
    pub gain: f64,
    /// m₀.
    pub threshold: f64,
}

/// Motion limits of the virtual equilibrium.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RampSection {
    /// m/s.
    pub linear_speed: f64,
    /// m/s².
    pub linear_accel: f64,
    /// rad/s.
    pub angular_speed: f64,
    /// rad/s².
    pub angular_accel: f64,
    /// Joint set-points: rad/s.
    pub joint_speed: f64,
    /// Joint set-points: rad/s².
    pub joint_accel: f64,
}

impl Default for RampSection {
    fn default() -> Self {
        Self {
            linear_speed: 0.25,
            linear_accel: 1.0,
            angular_speed: 0.5,
            angular_accel: 2.0,
            joint_speed: 0.5,
            joint_accel: 2.0,
        }
    }
}

/// Command-bound overrides.
#[derive(Clone, Copy, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BoundsSection {
    /// Smallest nullspace damping (N m s/rad); negative only for the seed 002 §8.2.1 experiment.
    pub nullspace_damping_min: Option<f64>,
    /// Largest translational stiffness (N/m).
    pub stiffness_translation_max: Option<f64>,
    /// Largest rotational stiffness (N m/rad).
    pub stiffness_rotation_max: Option<f64>,
}

/// The controller and its first command.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Cartesian or joint impedance.
    #[serde(default)]
    pub kind: ControllerKind,
    /// Cartesian outer loop.
    #[serde(default)]
    pub outer_loop: OuterLoopChoice,
    /// Translational stiffness frame.
    #[serde(default)]
    pub frame: FrameChoice,
    /// Stiffness: 6 diagonal values (N/m ×3, N m/rad ×3) for Cartesian, N for joint impedance.
    pub stiffness: Vec<f64>,
    /// A full symmetric 6×6 stiffness instead of the diagonal.
    #[serde(default)]
    pub stiffness_matrix: Option<Vec<Vec<f64>>>,
    /// Damping ratio ξ, scalar or per direction (Cartesian).
    #[serde(default = "default_ratio")]
    pub damping_ratio: OneOrMany,
    /// A fixed 6×6 damping matrix instead of the design.
    #[serde(default)]
    pub damping_matrix: Option<Vec<Vec<f64>>>,
    /// Joint damping K_D (N m s/rad), joint impedance only.
    #[serde(default)]
    pub joint_damping: Option<OneOrMany>,
    /// Compensate the joint elasticity (seed 002 §7.5.1).
    #[serde(default = "yes")]
    pub compensate_joint_elasticity: bool,
    /// Nullspace stiffness.
    #[serde(default)]
    pub nullspace: Option<Nullspace>,
    /// Singularity avoidance.
    #[serde(default)]
    pub singularity: Option<Singularity>,
    /// Equilibrium motion limits.
    #[serde(default)]
    pub ramp: RampSection,
    /// Command-bound overrides.
    #[serde(default)]
    pub bounds: BoundsSection,
    /// q̄ iterations per tick.
    #[serde(default = "two")]
    pub gravity_iterations: u8,
}

fn default_ratio() -> OneOrMany {
    OneOrMany::One(0.7)
}

fn yes() -> bool {
    true
}

fn two() -> u8 {
    2
}

/// A target change.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// Tool position offset from the initial tool pose (m, base frame).
    pub offset_m: Option<[f64; 3]>,
    /// Absolute tool position (m).
    pub position_m: Option<[f64; 3]>,
    /// Rotation offset from the initial orientation, as a rotation vector (rad, base frame).
    pub rotation_rad: Option<[f64; 3]>,
    /// Absolute orientation (w, x, y, z).
    pub orientation_wxyz: Option<[f64; 4]>,
    /// A link configuration (Cartesian: its tool pose; joint impedance: the set-point).
    pub q_rad: Option<Vec<f64>>,
}

/// A command at a time: only the given fields change.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimedCommand {
    /// When (s).
    pub t_s: f64,
    /// New target.
    #[serde(default)]
    pub target: Option<Target>,
    /// New stiffness (diagonal).
    #[serde(default)]
    pub stiffness: Option<Vec<f64>>,
    /// New nullspace law.
    #[serde(default)]
    pub nullspace_law: Option<NullspaceLawChoice>,
    /// New nullspace equilibrium q_n (rad).
    #[serde(default)]
    pub nullspace_equilibrium: Option<Vec<f64>>,
    /// New outer loop.
    #[serde(default)]
    pub outer_loop: Option<OuterLoopChoice>,
    /// Hold.
    #[serde(default)]
    pub hold: bool,
    /// The command is expected to be rejected (a validation check); the run fails otherwise.
    #[serde(default)]
    pub expect_reject: bool,
}

/// One point of the external wrench (base frame, at the tool point).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForcePoint {
    /// Time (s).
    pub t_s: f64,
    /// Force (N).
    #[serde(default)]
    pub force_n: [f64; 3],
    /// Moment (N m).
    #[serde(default)]
    pub moment_nm: [f64; 3],
}

/// A horizontal-ish plane the tool point can press on.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Surface height relative to the initial tool point (m, along the normal).
    pub offset_m: f64,
    /// Unit normal (into free space).
    #[serde(default = "up")]
    pub normal: [f64; 3],
    /// Contact stiffness (N/m).
    #[serde(default = "wood_k")]
    pub stiffness: f64,
    /// Contact damping (N s/m).
    #[serde(default = "wood_c")]
    pub damping: f64,
}

fn up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn wood_k() -> f64 {
    1.0e5
}

fn wood_c() -> f64 {
    300.0
}

/// Fault kinds.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The joint's encoder sample is invalid (NaN).
    SensorDropout,
    /// The bus loses every command for the duration.
    DropCommands,
}

/// A fault to inject.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fault {
    /// Kind.
    pub kind: FaultKind,
    /// Start (s).
    pub t_s: f64,
    /// Duration (s).
    pub duration_s: f64,
    /// Joint (1-based), for joint faults.
    #[serde(default)]
    pub joint: Option<usize>,
}

/// HIL transports.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transport {
    /// CAN interface, e.g. `vcan0`.
    #[serde(default)]
    pub can: Option<String>,
    /// Sample transport, e.g. `iceoryx2`.
    #[serde(default)]
    pub samples: Option<String>,
}

/// An axis of the tool (base frame).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x translation.
    X,
    /// y translation.
    Y,
    /// z translation.
    Z,
    /// Rotation about x.
    Rx,
    /// Rotation about y.
    Ry,
    /// Rotation about z.
    Rz,
}

impl Axis {
    /// Index 0..6 in (x, y, z, rx, ry, rz).
    pub fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
            Self::Rx => 3,
            Self::Ry => 4,
            Self::Rz => 5,
        }
    }

    /// Name as in the file.
    pub fn name(self) -> &'static str {
        ["x", "y", "z", "rx", "ry", "rz"][self.index()]
    }
}

/// What to measure over a time window; each produces named figures `<name>.<figure>`.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Measurement {
    /// Regression slope of the external force (moment) against the tool displacement (rotation)
    /// along `axis`: `.stiffness`, `.commanded`, `.rel_error`.
    StaticStiffness {
        /// Name.
        name: String,
        /// Axis.
        axis: Axis,
        /// Window start (s).
        from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
    /// A step response along `axis` starting at `from_s`: `.damping_ratio` (from the overshoot,
    /// ζ = −ln(os)/√(π² + ln² os)), `.overshoot`, and a second-order least-squares fit
    /// `.fit_damping_ratio`, `.natural_frequency_hz`, `.fit_rms`.
    StepDamping {
        /// Name.
        name: String,
        /// Axis.
        axis: Axis,
        /// The step time (s).
        from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
    /// Link-side tool deviation from the reference (the link-side target x_d, or the tool pose at
    /// `from_s`): `.max_m`, `.rms_m` (translation), `.max_rad` (rotation angle).
    ToolDeviation {
        /// Name.
        name: String,
        /// What the deviation is measured from.
        #[serde(default)]
        reference: DeviationReference,
        /// Window start (s).
        from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
    /// Link position error against the active joint impedance set-point q_d (or `q_rad` if
    /// given): `.max_rad` (largest |q_i − q_i,ref| over the window), `.final_rad` (at its end).
    JointError {
        /// Name.
        name: String,
        /// A fixed reference configuration (rad) instead of the active set-point.
        #[serde(default)]
        q_rad: Option<Vec<f64>>,
        /// Window start (s).
        from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
    /// Nullspace motion: `.joint_range_rad` (largest range of a joint), `.end_stop_hits`.
    NullspaceMotion {
        /// Name.
        name: String,
        /// Window start (s).
        from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
    /// Contact with the plane: `.peak_force_n`, `.settled_force_n`, `.expected_force_n`,
    /// `.force_rel_error`, `.settled_force_std_n`, `.contact_breaks`, `.impact_speed_m_s`.
    Contact {
        /// Name.
        name: String,
        /// Window start (s).
        from_s: f64,
        /// Settling window start (s).
        settle_from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
    /// The closed loop's storage function (seed 002 eq. 7.40 + 7.42): `.max_increase_j`,
    /// `.decrease_j`, `.initial_j`.
    Storage {
        /// Name.
        name: String,
        /// Window start (s).
        from_s: f64,
        /// Window end (s).
        to_s: f64,
    },
}

impl Measurement {
    /// The measurement's name.
    pub fn name(&self) -> &str {
        match self {
            Self::StaticStiffness { name, .. }
            | Self::StepDamping { name, .. }
            | Self::ToolDeviation { name, .. }
            | Self::JointError { name, .. }
            | Self::NullspaceMotion { name, .. }
            | Self::Contact { name, .. }
            | Self::Storage { name, .. } => name,
        }
    }

    /// The window (from, to).
    pub fn window(&self) -> (f64, f64) {
        match self {
            Self::StaticStiffness { from_s, to_s, .. }
            | Self::StepDamping { from_s, to_s, .. }
            | Self::ToolDeviation { from_s, to_s, .. }
            | Self::JointError { from_s, to_s, .. }
            | Self::NullspaceMotion { from_s, to_s, .. }
            | Self::Contact { from_s, to_s, .. }
            | Self::Storage { from_s, to_s, .. } => (*from_s, *to_s),
        }
    }
}

/// The reference of a tool deviation.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum DeviationReference {
    /// The active link-side target x_d (the commanded pose).
    #[default]
    Target,
    /// The tool pose at the window start.
    Start,
}

/// A pass criterion: `min ≤ metric ≤ max`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// A figure name (`<measurement>.<figure>`).
    pub metric: String,
    /// Lower bound.
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound.
    #[serde(default)]
    pub max: Option<f64>,
    /// Compare against another figure times `factor` instead of a number: passes if
    /// metric ≤ factor · `less_than_metric`.
    #[serde(default)]
    pub less_than: Option<String>,
    /// The factor of `less_than`.
    #[serde(default = "one")]
    pub factor: f64,
}

fn one() -> f64 {
    1.0
}

/// Output options.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Record {
    /// Write `trace.csv` (1 kHz).
    pub trace: bool,
}

impl Default for Record {
    fn default() -> Self {
        Self { trace: true }
    }
}

/// How the stuff bits of the in-process bus model are counted.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum StuffingChoice {
    /// On each frame's actual bits.
    #[default]
    Exact,
    /// The worst case of each frame's length (the bus-load calculator's).
    WorstCase,
}

/// The CAN FD bus of the in-process world (`hil sim`; a process run's bus is vcan0 or the
/// shared-memory bus): every node's controller as the boards configure it, unless changed here.
///
/// ```toml
/// [bus]
/// auto_retransmit = true     # FDCAN CCCR.DAR = 0 (false: a frame that loses arbitration is lost)
/// tx_buffers = 3             # Tx buffers per controller (FDCAN: 3)
/// stuffing = "exact"         # or "worst_case"
/// timeline_cycles = 200      # cycles of the bus timeline written to the run folder
/// ```
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BusSection {
    /// Automatic retransmission after a lost arbitration or an error.
    pub auto_retransmit: bool,
    /// Tx buffers per controller.
    pub tx_buffers: usize,
    /// Stuff bits.
    pub stuffing: StuffingChoice,
    /// Cycles of the bus timeline kept for the run folder.
    pub timeline_cycles: u64,
}

impl Default for BusSection {
    fn default() -> Self {
        Self {
            auto_retransmit: true,
            tx_buffers: 3,
            stuffing: StuffingChoice::Exact,
            timeline_cycles: 200,
        }
    }
}
