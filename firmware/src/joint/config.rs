//! The joint tier's configuration: the persisted parameters ([`JointConfig`]), their derivation
//! from a shared-model preset ([`JointConfig::from_model`]) with the documented gain scaling, and
//! the validated coefficients the tick runs on ([`Coeffs`], every reciprocal precomputed).
//!
//! Gain parametrisation (seed 002 ch. 8, with erratum 7 of the digest): the torque loop has the
//! dimensionless gain K̄_τ = B/B_θ − 1 and the torque-derivative gain
//! D̄_τ = 2 ξ_τ √((1 + K̄_τ) B / K) (s), which gives the locked-link torque loop
//! (B/K) τ̈ + D̄_τ τ̇ + (1 + K̄_τ) τ = (1 + K̄_τ) u the natural frequency ω_τ = √(K (1 + K̄_τ)/B) and
//! the damping ratio ξ_τ for every K and B (the printed 2ξ√(K_τ K/B) is dimensionally wrong).
//! Scaled this way, a joint keeps the same apparent inertia ratio and damping ratio from
//! 100 to 15,000 N m/rad; only ω_τ changes, and the τ̇ filter cut-off follows it (see
//! [`JointConfig::from_model`]).

use shared_model::RobotModel;

use super::command::CommandLimits;
use crate::blocks::BlockError;
use crate::blocks::derivative::DerivativeConfig;
use crate::blocks::friction::FrictionModel;
use crate::blocks::interpolator::RampConfig;
use crate::blocks::limiter::{OverspeedConfig, WallConfig};
use crate::blocks::lowpass::LowPassConfig;
use crate::blocks::momentum_observer::MomentumObserverConfig;
use crate::blocks::transfer::TransferConfig;

/// The gains of the torque loop τ_m = u + K̄_τ (u − τ) − D̄_τ τ̇ (seed 002 eq. 7.3 with the
/// derivative term of eq. 7.76; the same inner loop as eq. 5.31 with u = τ_d).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueLoopGains {
    /// K̄_τ = B/B_θ − 1 (dimensionless, ≥ 0): the apparent motor inertia is B/(1 + K̄_τ).
    pub k_bar: f32,
    /// D̄_τ (s), the gain on τ̇. Eq. 7.76 writes it as (B B_θ⁻¹ − I) K_s K⁻¹ (sign as corrected in
    /// erratum 8 of the digest), so K_s = D̄_τ K / K̄_τ.
    pub d_bar_s: f32,
}

impl TorqueLoopGains {
    /// The gains for an inertia ratio B/B_θ = `b_over_b_theta` (≥ 1) and a locked-link damping ratio
    /// `damping_ratio`, for a joint with rotor inertia `b` and stiffness `k` (seed 002 ch. 8 rule,
    /// erratum 7: D̄_τ = 2 ξ_τ √((1 + K̄_τ) B / K)).
    pub fn from_inertia_ratio(b_over_b_theta: f32, damping_ratio: f32, b: f32, k: f32) -> Self {
        let k_bar = b_over_b_theta - 1.0;
        Self {
            k_bar,
            d_bar_s: 2.0 * damping_ratio * libm::sqrtf((1.0 + k_bar) * b / k),
        }
    }

    /// The apparent motor inertia B_θ = B/(1 + K̄_τ) for rotor inertia `b`.
    pub fn apparent_inertia(&self, b: f32) -> f32 {
        b / (1.0 + self.k_bar)
    }

    /// The locked-link natural frequency ω_τ = √(K (1 + K̄_τ)/B) (rad/s).
    pub fn locked_link_frequency(&self, b: f32, k: f32) -> f32 {
        libm::sqrtf(k * (1.0 + self.k_bar) / b)
    }

    /// The locked-link damping ratio D̄_τ K / (2 B ω_τ).
    pub fn locked_link_damping_ratio(&self, b: f32, k: f32) -> f32 {
        self.d_bar_s * k / (2.0 * b * self.locked_link_frequency(b, k))
    }
}

/// Position, speed and torque limits of the joint (link side, as in the shared model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLimits {
    /// Lower position limit (rad).
    pub q_min_rad: f32,
    /// Upper position limit (rad).
    pub q_max_rad: f32,
    /// Speed limit (rad/s): above it the over-speed damper acts.
    pub qd_max_rad_s: f32,
    /// Motor torque limit |τ_m| (N m, gear-reflected).
    pub tau_m_max_nm: f32,
    /// Width of the position wall zone before each limit (rad).
    pub position_zone_rad: f32,
    /// The position fault lies this far beyond a limit (rad).
    pub position_fault_margin_rad: f32,
    /// Speed fault threshold as a multiple of `qd_max_rad_s` (> 1).
    pub overspeed_fault_factor: f32,
    /// Damping of the over-speed damper (N m s/rad).
    pub overspeed_damping_nms_per_rad: f32,
    /// Stiffness of the position wall (N m/rad).
    pub wall_stiffness_nm_per_rad: f32,
}

/// What the joint accepts in a command (beyond these a command is rejected, not clamped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandAcceptance {
    /// Largest |torque_nm| and |gravity_nm| (N m).
    pub torque_max_nm: f32,
    /// Largest impedance stiffness K_θ (N m/rad).
    pub stiffness_max_nm_per_rad: f32,
    /// Largest impedance damping D_θ (N m s/rad).
    pub damping_max_nms_per_rad: f32,
    /// Largest |θ_d − θ| (rad) of an impedance command.
    pub theta_error_max_rad: f32,
}

/// Sensor plausibility thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorChecks {
    /// Torque sensor full scale (N m): a reading at or beyond it is saturated.
    pub tau_full_scale_nm: f32,
    /// Largest plausible change of the torque reading in one tick (N m).
    pub tau_jump_nm: f32,
    /// Largest plausible change of θ in one tick (rad).
    pub theta_jump_rad: f32,
    /// A torque reading repeated bit for bit this many ticks while the motor pushes is stuck.
    pub stuck_ticks: u16,
    /// "The motor pushes": |τ_m − τ| above this (N m).
    pub stuck_min_torque_nm: f32,
    /// Bandwidth K_O of the motor momentum observer (1/s).
    pub observer_gain_per_s: f32,
    /// |residual| above this (N m) for `residual_ticks` ticks is implausible.
    pub residual_limit_nm: f32,
    /// See `residual_limit_nm`.
    pub residual_ticks: u16,
    /// Largest |q_link − (θ − K⁻¹τ)| of the optional link encoder (rad).
    pub link_mismatch_rad: f32,
    /// Consecutive valid samples before Disabled → Ready (filters seeded).
    pub seed_ticks: u8,
}

/// Watchdog, hold and stop parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Supervision {
    /// Command periods without a valid command before Enabled → Hold (default 3).
    pub watchdog_missed_cycles: u8,
    /// Time without a valid command after which a Hold turns into a controlled stop (s).
    pub stop_delay_s: f32,
    /// Motor damping in Hold (N m s/rad).
    pub hold_damping_nms_per_rad: f32,
    /// Deceleration of the stop ramp (rad/s²).
    pub stop_decel_rad_s2: f32,
    /// Motor-position stiffness that holds the stop reference (N m/rad).
    pub stop_stiffness_nm_per_rad: f32,
    /// Largest torque of the stop stiffness (N m): the reference is dragged along beyond it.
    pub stop_torque_max_nm: f32,
    /// Motor damping of the fault reaction (no torque feedback) (N m s/rad).
    pub fault_damping_nms_per_rad: f32,
    /// Bumpless transfer time (s): on a switch between two motor-on laws (into Hold, into the
    /// controlled stop, back from Hold, a mode change) the torque-loop input is blended from the
    /// last applied torque to the new law over this time (linear ramp of the switching offset).
    /// 0 switches at once. Faults and disabling are never blended.
    pub transfer_time_s: f32,
    /// Standstill: |θ̇| below this (rad/s) for [`Self::standstill_time_s`] ends a controlled stop
    /// (its reference at rest) and the fault reaction: the brake engages.
    pub standstill_speed_rad_s: f32,
    /// How long |θ̇| must stay below the standstill speed (s).
    pub standstill_time_s: f32,
    /// Standstill also needs the link in balance: |τ − g| below K times this deflection (rad),
    /// with g the commanded gravity torque, so the brake does not lock the motor under a link
    /// that still swings on its spring; a joint that cannot balance (a wrong g) brakes after
    /// [`Self::stop_settle_max_s`] at rest.
    pub standstill_deflection_rad: f32,
    /// A controlled stop whose reference is at rest brakes after this long (s) even if the link
    /// has not balanced: the bound on the stop's duration (after the ramp).
    pub stop_settle_max_s: f32,
    /// Closing time of the spring-applied brake (s): the motor holds the joint this long after
    /// the brake was told to engage, then the power stage goes off (stop category 1 → 0).
    pub brake_close_time_s: f32,
    /// The fault reaction (motor damping plus gravity, no torque feedback) lasts at most this long
    /// (s) before the brake engages whatever the speed.
    pub fault_reaction_max_s: f32,
}

/// Everything one joint node needs, in SI units (persisted; validated once by
/// [`super::JointController::new`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointConfig {
    /// Tick rate (Hz), 3000 on the DLR-style joint.
    pub rate_hz: f32,
    /// Fast ticks per bus command period (3 for 3 kHz / 1 kHz).
    pub ticks_per_command: u8,
    /// Joint stiffness K (N m/rad), used for q = θ − K⁻¹τ.
    pub stiffness_nm_per_rad: f32,
    /// Reflected rotor inertia B (kg m²).
    pub rotor_inertia_kg_m2: f32,
    /// Torque-loop gains in the Torque (u, passivity-based) and Impedance and Hold modes.
    pub torque_gains: TorqueLoopGains,
    /// Torque-loop gains in the DesiredTorque (τ_d, singular-perturbation) mode.
    pub desired_torque_gains: TorqueLoopGains,
    /// Motor viscous friction f_v (N m s/rad, reflected).
    pub friction_viscous_nms_per_rad: f32,
    /// Motor Coulomb friction f_c (N m, reflected).
    pub friction_coulomb_nm: f32,
    /// Half-width of the friction model's linear zone (rad/s).
    pub friction_zone_rad_s: f32,
    /// Compensated fraction of the modelled friction (0..=1).
    pub friction_fraction: f32,
    /// Cut-off of the θ̇ differentiator (Hz).
    pub theta_dot_cutoff_hz: f32,
    /// Cut-off of the τ̇ differentiator (Hz).
    pub tau_dot_cutoff_hz: f32,
    /// Cut-off of the low-pass on τ in the loop (Hz); 0 = unfiltered.
    pub tau_lowpass_hz: f32,
    /// Ramp-interpolate the 1 kHz commands to the tick rate (false: zero-order hold).
    pub interpolate_commands: bool,
    /// Motion limits.
    pub limits: MotionLimits,
    /// Command acceptance ranges.
    pub acceptance: CommandAcceptance,
    /// Sensor plausibility checks.
    pub sensors: SensorChecks,
    /// Watchdog, hold and stop.
    pub supervision: Supervision,
}

/// Why a configuration was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// A parameter is out of its range.
    Invalid {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f32,
        /// What is wrong with it.
        reason: BlockError,
    },
    /// The joint index is not in the model.
    JointIndex {
        /// The index asked for.
        index: usize,
        /// The model's joint count.
        joints: usize,
    },
}

fn invalid(field: &'static str, value: f32) -> impl Fn(BlockError) -> ConfigError {
    move |reason| ConfigError::Invalid { field, value, reason }
}

fn check(field: &'static str, value: f32, ok: bool) -> Result<(), ConfigError> {
    if !value.is_finite() {
        Err(ConfigError::Invalid {
            field,
            value,
            reason: BlockError::NonFinite,
        })
    } else if ok {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            field,
            value,
            reason: BlockError::OutOfRange,
        })
    }
}

/// Defaults of the gain design, with their sources.
pub mod defaults {
    /// B/B_θ = 3 (K̄_τ = 2): the motor-inertia reduction of the DLR impact experiment (seed 002
    /// §8.2.2, "about 3"); between the simulation cases 1.5 and 4 of §8.1.4.
    pub const INERTIA_RATIO: f32 = 3.0;
    /// ξ_τ = 0.7 for the locked-link torque loop (ch. 8 used 1.1 only to keep the backstepping
    /// gains real, §8.1.3); 0.7 gives about 5 % overshoot of the locked-link torque step.
    pub const TORQUE_DAMPING_RATIO: f32 = 0.7;
    /// θ̇ filter cut-off (Hz): well above the torque-loop frequencies (4–50 Hz for K 100–15,000
    /// N m/rad) and low enough to keep encoder quantisation noise at 3 kHz in check.
    pub const THETA_DOT_CUTOFF_HZ: f32 = 200.0;
    /// Lowest τ̇ filter cut-off (Hz); raised with ω_τ, see [`TAU_DOT_BANDWIDTH_FACTOR`].
    pub const TAU_DOT_CUTOFF_MIN_HZ: f32 = 300.0;
    /// The τ̇ cut-off is at least this many times the bandwidth 2 ξ_τ ω_τ of the τ̇ feedback, so
    /// that the filter's phase lag at the crossover stays below atan(1/4) = 14°.
    pub const TAU_DOT_BANDWIDTH_FACTOR: f32 = 4.0;
    /// Any motor-side velocity feedback D (hold, over-speed, impedance) is kept below
    /// `VELOCITY_GAIN_FRACTION` × ω_c(θ̇) × B_θ, i.e. its crossover D/B_θ stays at a quarter of
    /// the θ̇ filter cut-off (45° of phase margin left with the filter and the 1.5-tick delay).
    pub const VELOCITY_GAIN_FRACTION: f32 = 0.25;
    /// Watchdog: 3 missed 1 ms cycles (the default).
    pub const WATCHDOG_MISSED_CYCLES: u8 = 3;
    /// Hold lasts 100 ms without commands before the controlled stop.
    pub const STOP_DELAY_S: f32 = 0.1;
    /// Standstill below 2 mrad/s, motor and link side, for 50 ms ends a stop: the brake engages
    /// (a link braked faster swings on afterwards; with noisy sensors the settling bound
    /// [`STOP_SETTLE_MAX_S`] ends the stop instead).
    pub const STANDSTILL_SPEED_RAD_S: f32 = 0.002;
    /// See [`STANDSTILL_SPEED_RAD_S`].
    pub const STANDSTILL_TIME_S: f32 = 0.05;
    /// The link balances to within 0.5 mrad of deflection before the brake closes (so it swings
    /// less than about 1 mrad after).
    pub const STANDSTILL_DEFLECTION_RAD: f32 = 5.0e-4;
    /// A stop brakes at most 1 s after its ramp (a soft joint's link may need longer to balance:
    /// the one-link arm's 0.6 Hz; the LWR's joints settle in about 0.1 s).
    pub const STOP_SETTLE_MAX_S: f32 = 1.0;
    /// Spring-applied holding brakes of this size close in 20–50 ms: the motor holds for 50 ms.
    pub const BRAKE_CLOSE_TIME_S: f32 = 0.05;
    /// The fault reaction (no torque feedback) brakes the joint within 0.5 s.
    pub const FAULT_REACTION_MAX_S: f32 = 0.5;
    /// The stop ramp reaches standstill from the speed limit in 0.25 s (the reference is dragged
    /// along when the torque limit does not allow it).
    pub const STOP_TIME_FROM_MAX_SPEED_S: f32 = 0.25;
    /// Compensate 90 % of the modelled friction (over-compensation would feed energy in).
    pub const FRICTION_FRACTION: f32 = 0.9;
    /// Friction linear zone (rad/s, link side): below the θ̇ noise of a 3 kHz differentiator
    /// times ten.
    pub const FRICTION_ZONE_RAD_S: f32 = 0.02;
    /// Momentum observer bandwidth (1/s).
    pub const OBSERVER_GAIN_PER_S: f32 = 30.0;
    /// Damping ratio of the link against the stop stiffness in Hold (see `from_model`).
    pub const HOLD_DAMPING_RATIO: f32 = 0.7;
    /// Bumpless transfer time (s): half the stop delay (the Hold law is fully in place when the
    /// controlled stop begins), 5 torque-loop time constants 1/ω_τ of the stiffest LWR joints
    /// (ω_τ ≈ 100–140 rad/s), a step of at most 1/150 of the switching offset per 3 kHz tick.
    /// See `docs/control-joint.md` §2, "Transfers between laws".
    pub const TRANSFER_TIME_S: f32 = 0.05;
}

/// M_jj(q = 0), the link-side inertia joint `joint` moves at the zero configuration (kg m²); 0 if
/// the model gives nothing finite. Only used to size the hold damping.
fn link_inertia_at_zero<const N: usize>(model: &RobotModel<f32, N>, joint: usize) -> f32 {
    let mut ws = shared_model::Workspace::<f32, N>::new();
    let m = shared_model::crba::crba(model, &mut ws, &nalgebra::SVector::zeros());
    match m.get((joint, joint)) {
        Some(&x) if x.is_finite() && x > 0.0 => x,
        _ => 0.0,
    }
}

impl JointConfig {
    /// The configuration of joint `joint` of `model`, ticking at `rate_hz`, with the default gain
    /// design of [`defaults`]:
    ///
    /// * K, B, friction and limits from the model;
    /// * torque loop: K̄_τ = 2 (B/B_θ = 3) and D̄_τ for ξ_τ = 0.7 (seed 002 ch. 8, erratum 7), in
    ///   both torque modes;
    /// * τ̇ cut-off max(300 Hz, 4 · 2ξ_τω_τ / 2π), capped at 0.4 × rate; θ̇ cut-off 200 Hz;
    /// * the velocity-feedback ceiling D_max = 0.25 · 2π f_θ̇ · B_θ for hold, over-speed damper and
    ///   the impedance damping accepted from the bus;
    /// * hold damping min(τ_max / (2 q̇_max), D_max): half the torque limit at the speed limit;
    /// * watchdog 3 cycles, stop after 100 ms, stop ramp from q̇_max in 0.25 s;
    /// * bumpless transfer between motor-on laws over 50 ms.
    pub fn from_model<const N: usize>(
        model: &RobotModel<f32, N>,
        joint: usize,
        rate_hz: f32,
    ) -> Result<Self, ConfigError> {
        let (Some(e), Some(j)) = (model.elastic.get(joint), model.joints.get(joint)) else {
            return Err(ConfigError::JointIndex {
                index: joint,
                joints: N,
            });
        };
        let k = e.stiffness;
        let b = e.rotor_inertia;
        let lim = j.limits;
        check("rate_hz", rate_hz, rate_hz >= 100.0)?;
        check("stiffness_nm_per_rad", k, k > 0.0)?;
        check("rotor_inertia_kg_m2", b, b > 0.0)?;
        let gains = TorqueLoopGains::from_inertia_ratio(defaults::INERTIA_RATIO, defaults::TORQUE_DAMPING_RATIO, b, k);
        let omega_tau = gains.locked_link_frequency(b, k);
        let tau_dot_cutoff_hz = (defaults::TAU_DOT_BANDWIDTH_FACTOR * 2.0 * defaults::TORQUE_DAMPING_RATIO * omega_tau
            / (2.0 * core::f32::consts::PI))
            .max(defaults::TAU_DOT_CUTOFF_MIN_HZ)
            .min(0.4 * rate_hz);
        let b_theta = gains.apparent_inertia(b);
        let theta_dot_cutoff_hz = defaults::THETA_DOT_CUTOFF_HZ.min(0.4 * rate_hz);
        let d_max = defaults::VELOCITY_GAIN_FRACTION * 2.0 * core::f32::consts::PI * theta_dot_cutoff_hz * b_theta;
        let tau_max = lim.tau_max;
        let qd_max = lim.qd_max;
        let span = lim.q_max - lim.q_min;
        let zone = (0.1f32).min(0.1 * span);
        // Hold / stop damping: ζ = 0.7 for the link moving against the stop stiffness K_θ = K in
        // series with the spring (K/2), with the link inertia M_jj at q = 0 plus B_θ; at least half
        // the torque limit at the speed limit; at most the velocity-feedback ceiling.
        let m_link = link_inertia_at_zero(model, joint);
        let hold_damping = (2.0 * defaults::HOLD_DAMPING_RATIO * libm::sqrtf(0.5 * k * (m_link + b_theta)))
            .max(0.5 * tau_max / qd_max)
            .min(d_max);
        let ticks_per_command = libm::roundf(rate_hz / 1000.0).clamp(1.0, 255.0) as u8;
        Ok(Self {
            rate_hz,
            ticks_per_command,
            stiffness_nm_per_rad: k,
            rotor_inertia_kg_m2: b,
            torque_gains: gains,
            desired_torque_gains: gains,
            friction_viscous_nms_per_rad: e.friction_viscous,
            friction_coulomb_nm: e.friction_coulomb,
            friction_zone_rad_s: defaults::FRICTION_ZONE_RAD_S,
            friction_fraction: defaults::FRICTION_FRACTION,
            theta_dot_cutoff_hz,
            tau_dot_cutoff_hz,
            tau_lowpass_hz: 0.0,
            interpolate_commands: true,
            limits: MotionLimits {
                q_min_rad: lim.q_min,
                q_max_rad: lim.q_max,
                qd_max_rad_s: qd_max,
                tau_m_max_nm: tau_max,
                position_zone_rad: zone,
                position_fault_margin_rad: 0.05,
                overspeed_fault_factor: 1.5,
                overspeed_damping_nms_per_rad: (tau_max / (0.25 * qd_max)).min(d_max),
                wall_stiffness_nm_per_rad: tau_max / zone,
            },
            acceptance: CommandAcceptance {
                torque_max_nm: 1.5 * tau_max,
                stiffness_max_nm_per_rad: 10.0 * k,
                damping_max_nms_per_rad: d_max,
                theta_error_max_rad: 0.2,
            },
            sensors: SensorChecks {
                tau_full_scale_nm: 2.0 * tau_max,
                // |τ̇| = K |θ̇ − q̇| ≤ K · 3 q̇_max (both sides at 1.5 × the speed limit, opposite).
                tau_jump_nm: (3.0 * k * qd_max / rate_hz).max(0.05 * tau_max),
                theta_jump_rad: (4.0 * qd_max / rate_hz).max(1e-3),
                stuck_ticks: 150,
                stuck_min_torque_nm: 0.05 * tau_max,
                observer_gain_per_s: defaults::OBSERVER_GAIN_PER_S,
                residual_limit_nm: 0.2 * tau_max + 2.0 * e.friction_coulomb,
                residual_ticks: 30,
                link_mismatch_rad: 0.05,
                seed_ticks: 3,
            },
            supervision: Supervision {
                watchdog_missed_cycles: defaults::WATCHDOG_MISSED_CYCLES,
                stop_delay_s: defaults::STOP_DELAY_S,
                hold_damping_nms_per_rad: hold_damping,
                stop_decel_rad_s2: qd_max / defaults::STOP_TIME_FROM_MAX_SPEED_S,
                stop_stiffness_nm_per_rad: k,
                stop_torque_max_nm: 0.5 * tau_max,
                fault_damping_nms_per_rad: hold_damping,
                transfer_time_s: defaults::TRANSFER_TIME_S,
                standstill_speed_rad_s: defaults::STANDSTILL_SPEED_RAD_S,
                standstill_time_s: defaults::STANDSTILL_TIME_S,
                standstill_deflection_rad: defaults::STANDSTILL_DEFLECTION_RAD,
                stop_settle_max_s: defaults::STOP_SETTLE_MAX_S,
                brake_close_time_s: defaults::BRAKE_CLOSE_TIME_S,
                fault_reaction_max_s: defaults::FAULT_REACTION_MAX_S,
            },
        })
    }

    /// The apparent motor inertia B_θ = B/(1 + K̄_τ) of the Torque mode (kg m²).
    pub fn apparent_inertia_kg_m2(&self) -> f32 {
        self.torque_gains.apparent_inertia(self.rotor_inertia_kg_m2)
    }

    /// The motor-side stiffness K_θ that gives the link-side joint stiffness `k_ext` in series with
    /// the joint spring K (seed 002 §7.5.1: K_θ = (K_ext⁻¹ − K⁻¹)⁻¹); `None` unless 0 ≤ k_ext < K.
    pub fn motor_stiffness_for(&self, k_ext_nm_per_rad: f32) -> Option<f32> {
        let k = self.stiffness_nm_per_rad;
        if k_ext_nm_per_rad.is_nan() || k_ext_nm_per_rad < 0.0 || k_ext_nm_per_rad >= k {
            return None;
        }
        Some(k_ext_nm_per_rad * k / (k - k_ext_nm_per_rad))
    }
}

/// Torque-loop gains as the tick uses them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LoopGains {
    pub k_bar: f32,
    pub d_bar_s: f32,
    /// 1/(1 + K̄_τ): converts a motor-torque offset into the torque-loop input that produces it.
    pub inv_gain: f32,
}

/// The validated coefficients of a [`JointConfig`]: everything the tick needs, with every
/// reciprocal and exponential precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Coeffs {
    pub dt_s: f32,
    pub inv_k: f32,
    pub pb: LoopGains,
    pub sp: LoopGains,
    pub friction: FrictionModel,
    pub theta_dot: DerivativeConfig,
    pub tau_dot: DerivativeConfig,
    pub tau_lp: LowPassConfig,
    pub ramp: RampConfig,
    pub wall: WallConfig,
    pub overspeed: OverspeedConfig,
    pub tau_m_max: f32,
    pub qd_fault: f32,
    pub q_fault_lo: f32,
    pub q_fault_hi: f32,
    pub cmd: CommandLimits,
    pub tau_full_scale: f32,
    pub tau_jump: f32,
    pub theta_jump: f32,
    pub stuck_ticks: u16,
    pub stuck_min: f32,
    pub observer: MomentumObserverConfig,
    pub residual_limit: f32,
    pub residual_ticks: u16,
    pub link_mismatch: f32,
    pub seed_ticks: u8,
    pub late_ticks: u32,
    pub watchdog_ticks: u32,
    pub stop_ticks: u32,
    pub hold_damping: f32,
    pub stop_dv: f32,
    pub stop_stiffness: f32,
    pub stop_drag: f32,
    pub fault_damping: f32,
    pub transfer: TransferConfig,
    pub still_speed: f32,
    pub still_torque: f32,
    pub still_ticks: u32,
    pub brake_ticks: u32,
    pub fault_reaction_ticks: u32,
    pub settle_ticks: u32,
}

impl Coeffs {
    /// Validates `c` and precomputes the coefficients.
    pub(crate) fn new(c: &JointConfig) -> Result<Self, ConfigError> {
        check("rate_hz", c.rate_hz, c.rate_hz >= 100.0)?;
        let dt_s = 1.0 / c.rate_hz;
        let k = c.stiffness_nm_per_rad;
        let b = c.rotor_inertia_kg_m2;
        check("stiffness_nm_per_rad", k, k > 0.0)?;
        check("rotor_inertia_kg_m2", b, b > 0.0)?;
        if c.ticks_per_command == 0 {
            return Err(ConfigError::Invalid {
                field: "ticks_per_command",
                value: 0.0,
                reason: BlockError::NotPositive,
            });
        }
        let theta_dot = DerivativeConfig::new(c.theta_dot_cutoff_hz, c.rate_hz)
            .map_err(invalid("theta_dot_cutoff_hz", c.theta_dot_cutoff_hz))?;
        let tau_dot = DerivativeConfig::new(c.tau_dot_cutoff_hz, c.rate_hz)
            .map_err(invalid("tau_dot_cutoff_hz", c.tau_dot_cutoff_hz))?;
        let tau_lp =
            LowPassConfig::new(c.tau_lowpass_hz, c.rate_hz).map_err(invalid("tau_lowpass_hz", c.tau_lowpass_hz))?;
        let omega_theta = 2.0 * core::f32::consts::PI * c.theta_dot_cutoff_hz;
        let omega_tau_dot = 2.0 * core::f32::consts::PI * c.tau_dot_cutoff_hz;
        let loop_gains = |g: &TorqueLoopGains, field_k: &'static str, field_d: &'static str| {
            check(field_k, g.k_bar, g.k_bar >= 0.0 && g.k_bar <= 20.0)?;
            // The τ̇ feedback acts on the real rotor as a damping D̄_τ K; its crossover D̄_τ K / B must
            // stay below half the τ̇ filter cut-off.
            check(
                field_d,
                g.d_bar_s,
                g.d_bar_s >= 0.0 && g.d_bar_s * k / b <= 0.5 * omega_tau_dot,
            )?;
            Ok::<_, ConfigError>(LoopGains {
                k_bar: g.k_bar,
                d_bar_s: g.d_bar_s,
                inv_gain: 1.0 / (1.0 + g.k_bar),
            })
        };
        let pb = loop_gains(&c.torque_gains, "torque_gains.k_bar", "torque_gains.d_bar_s")?;
        let sp = loop_gains(
            &c.desired_torque_gains,
            "desired_torque_gains.k_bar",
            "desired_torque_gains.d_bar_s",
        )?;
        let friction = FrictionModel::new(
            c.friction_viscous_nms_per_rad,
            c.friction_coulomb_nm,
            c.friction_zone_rad_s,
            c.friction_fraction,
        )
        .map_err(invalid("friction", c.friction_fraction))?;
        let ramp = RampConfig::new(if c.interpolate_commands { c.ticks_per_command } else { 1 })
            .map_err(invalid("ticks_per_command", f32::from(c.ticks_per_command)))?;

        let l = &c.limits;
        check("limits.q_min_rad", l.q_min_rad, l.q_min_rad < l.q_max_rad)?;
        check("limits.q_max_rad", l.q_max_rad, true)?;
        check("limits.qd_max_rad_s", l.qd_max_rad_s, l.qd_max_rad_s > 0.0)?;
        check("limits.tau_m_max_nm", l.tau_m_max_nm, l.tau_m_max_nm > 0.0)?;
        check(
            "limits.overspeed_fault_factor",
            l.overspeed_fault_factor,
            l.overspeed_fault_factor > 1.0,
        )?;
        check(
            "limits.position_fault_margin_rad",
            l.position_fault_margin_rad,
            l.position_fault_margin_rad >= 0.0,
        )?;
        // The velocity-feedback ceiling (see defaults::VELOCITY_GAIN_FRACTION), with a factor 2 of
        // headroom over the default design.
        let b_theta = c.torque_gains.apparent_inertia(b);
        let d_ceiling = 2.0 * defaults::VELOCITY_GAIN_FRACTION * omega_theta * b_theta;
        let wall = WallConfig::new(
            l.q_min_rad,
            l.q_max_rad,
            l.position_zone_rad,
            l.wall_stiffness_nm_per_rad,
            c.supervision.hold_damping_nms_per_rad,
        )
        .map_err(invalid("limits.position_zone_rad", l.position_zone_rad))?;
        check(
            "limits.overspeed_damping_nms_per_rad",
            l.overspeed_damping_nms_per_rad,
            l.overspeed_damping_nms_per_rad <= d_ceiling,
        )?;
        let overspeed = OverspeedConfig::new(l.qd_max_rad_s, l.overspeed_damping_nms_per_rad).map_err(invalid(
            "limits.overspeed_damping_nms_per_rad",
            l.overspeed_damping_nms_per_rad,
        ))?;

        let a = &c.acceptance;
        check("acceptance.torque_max_nm", a.torque_max_nm, a.torque_max_nm > 0.0)?;
        check(
            "acceptance.stiffness_max_nm_per_rad",
            a.stiffness_max_nm_per_rad,
            a.stiffness_max_nm_per_rad >= 0.0,
        )?;
        check(
            "acceptance.damping_max_nms_per_rad",
            a.damping_max_nms_per_rad,
            a.damping_max_nms_per_rad >= 0.0 && a.damping_max_nms_per_rad <= d_ceiling,
        )?;
        check(
            "acceptance.theta_error_max_rad",
            a.theta_error_max_rad,
            a.theta_error_max_rad > 0.0,
        )?;
        // θ = q + K⁻¹τ: the motor range is the link range widened by the largest spring deflection.
        let deflection = a.torque_max_nm * (1.0 / k);
        let cmd = CommandLimits {
            torque_max_nm: a.torque_max_nm,
            theta_min_rad: l.q_min_rad - deflection,
            theta_max_rad: l.q_max_rad + deflection,
            theta_error_max_rad: a.theta_error_max_rad,
            stiffness_max_nm_per_rad: a.stiffness_max_nm_per_rad,
            damping_max_nms_per_rad: a.damping_max_nms_per_rad,
        };

        let s = &c.sensors;
        check(
            "sensors.tau_full_scale_nm",
            s.tau_full_scale_nm,
            s.tau_full_scale_nm > 0.0,
        )?;
        check("sensors.tau_jump_nm", s.tau_jump_nm, s.tau_jump_nm > 0.0)?;
        check("sensors.theta_jump_rad", s.theta_jump_rad, s.theta_jump_rad > 0.0)?;
        check(
            "sensors.stuck_min_torque_nm",
            s.stuck_min_torque_nm,
            s.stuck_min_torque_nm >= 0.0,
        )?;
        check(
            "sensors.residual_limit_nm",
            s.residual_limit_nm,
            s.residual_limit_nm > 0.0,
        )?;
        check(
            "sensors.link_mismatch_rad",
            s.link_mismatch_rad,
            s.link_mismatch_rad > 0.0,
        )?;
        let observer = MomentumObserverConfig::new(b, s.observer_gain_per_s, c.rate_hz)
            .map_err(invalid("sensors.observer_gain_per_s", s.observer_gain_per_s))?;

        let v = &c.supervision;
        if v.watchdog_missed_cycles == 0 {
            return Err(ConfigError::Invalid {
                field: "supervision.watchdog_missed_cycles",
                value: 0.0,
                reason: BlockError::NotPositive,
            });
        }
        let tpc = u32::from(c.ticks_per_command);
        // Expires on the tick the last of the missed commands was due (3 missed → 9 ticks = 3 ms
        // after the last valid command); a command arriving on that tick still counts.
        let watchdog_ticks = u32::from(v.watchdog_missed_cycles) * tpc;
        check("supervision.stop_delay_s", v.stop_delay_s, v.stop_delay_s > 0.0)?;
        let stop_ticks_f = libm::roundf(v.stop_delay_s * c.rate_hz);
        check(
            "supervision.stop_delay_s",
            v.stop_delay_s,
            stop_ticks_f > watchdog_ticks as f32 && stop_ticks_f < 1.0e9,
        )?;
        check(
            "supervision.hold_damping_nms_per_rad",
            v.hold_damping_nms_per_rad,
            v.hold_damping_nms_per_rad >= 0.0 && v.hold_damping_nms_per_rad <= d_ceiling,
        )?;
        check(
            "supervision.stop_decel_rad_s2",
            v.stop_decel_rad_s2,
            v.stop_decel_rad_s2 > 0.0,
        )?;
        check(
            "supervision.stop_stiffness_nm_per_rad",
            v.stop_stiffness_nm_per_rad,
            v.stop_stiffness_nm_per_rad > 0.0,
        )?;
        check(
            "supervision.stop_torque_max_nm",
            v.stop_torque_max_nm,
            v.stop_torque_max_nm > 0.0,
        )?;
        check(
            "supervision.fault_damping_nms_per_rad",
            v.fault_damping_nms_per_rad,
            v.fault_damping_nms_per_rad >= 0.0 && v.fault_damping_nms_per_rad * dt_s < b,
        )?;

        let transfer = TransferConfig::new(v.transfer_time_s, c.rate_hz)
            .map_err(invalid("supervision.transfer_time_s", v.transfer_time_s))?;
        let ticks_of = |field: &'static str, t: f32, min: f32| {
            let n = libm::roundf(t * c.rate_hz);
            check(field, t, t >= min && n < 1.0e9).map(|()| n as u32)
        };
        check(
            "supervision.standstill_speed_rad_s",
            v.standstill_speed_rad_s,
            v.standstill_speed_rad_s > 0.0 && v.standstill_speed_rad_s < l.qd_max_rad_s,
        )?;
        let still_ticks = ticks_of("supervision.standstill_time_s", v.standstill_time_s, dt_s)?;
        check(
            "supervision.standstill_deflection_rad",
            v.standstill_deflection_rad,
            v.standstill_deflection_rad > 0.0 && v.standstill_deflection_rad < 0.1,
        )?;
        let brake_ticks = ticks_of("supervision.brake_close_time_s", v.brake_close_time_s, 0.0)?;
        let fault_reaction_ticks = ticks_of("supervision.fault_reaction_max_s", v.fault_reaction_max_s, dt_s)?;
        let settle_ticks = ticks_of("supervision.stop_settle_max_s", v.stop_settle_max_s, dt_s)?;

        Ok(Self {
            dt_s,
            inv_k: 1.0 / k,
            pb,
            sp,
            friction,
            theta_dot,
            tau_dot,
            tau_lp,
            ramp,
            wall,
            overspeed,
            tau_m_max: l.tau_m_max_nm,
            qd_fault: l.overspeed_fault_factor * l.qd_max_rad_s,
            q_fault_lo: l.q_min_rad - l.position_fault_margin_rad,
            q_fault_hi: l.q_max_rad + l.position_fault_margin_rad,
            cmd,
            tau_full_scale: s.tau_full_scale_nm,
            tau_jump: s.tau_jump_nm,
            theta_jump: s.theta_jump_rad,
            stuck_ticks: s.stuck_ticks.max(1),
            stuck_min: s.stuck_min_torque_nm,
            observer,
            residual_limit: s.residual_limit_nm,
            residual_ticks: s.residual_ticks.max(1),
            link_mismatch: s.link_mismatch_rad,
            seed_ticks: s.seed_ticks.max(2),
            late_ticks: tpc,
            watchdog_ticks,
            stop_ticks: stop_ticks_f as u32,
            hold_damping: v.hold_damping_nms_per_rad,
            stop_dv: v.stop_decel_rad_s2 * dt_s,
            stop_stiffness: v.stop_stiffness_nm_per_rad,
            stop_drag: v.stop_torque_max_nm / v.stop_stiffness_nm_per_rad,
            fault_damping: v.fault_damping_nms_per_rad,
            transfer,
            still_speed: v.standstill_speed_rad_s,
            still_torque: k * v.standstill_deflection_rad,
            still_ticks,
            brake_ticks,
            fault_reaction_ticks,
            settle_ticks,
        })
    }
}
