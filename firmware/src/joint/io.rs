//! The tick's input and output (the "hardware" interface of one joint node).

use super::command::JointCommand;
use super::report::JointStateReport;

/// One sample of the joint's sensors, taken at the start of the tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorSample {
    /// Motor position θ from the motor encoder, divided by the gear ratio (rad).
    pub theta_rad: f32,
    /// Joint torque τ from the torque sensor (N m).
    pub tau_nm: f32,
    /// Link position q from an optional link-side encoder (rad); only cross-checked against
    /// θ − K⁻¹τ.
    pub q_link_rad: Option<f32>,
    /// The encoder reports a valid sample.
    pub theta_valid: bool,
    /// The torque sensor reports a valid sample.
    pub tau_valid: bool,
}

impl SensorSample {
    /// A valid sample of θ and τ without a link encoder.
    pub fn valid(theta_rad: f32, tau_nm: f32) -> Self {
        Self {
            theta_rad,
            tau_nm,
            q_link_rad: None,
            theta_valid: true,
            tau_valid: true,
        }
    }
}

/// Everything one tick reads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointInput {
    /// The tick counter (3 kHz ticks, wraps).
    pub now: u32,
    /// The latest sensor sample.
    pub sample: SensorSample,
    /// The bus command decoded since the last tick (None if none arrived).
    pub command: Option<JointCommand>,
}

/// Everything one tick writes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointOutput {
    /// The motor torque command τ_m (N m, gear-reflected: motor torque × gear ratio), within the
    /// torque limit; 0 whenever the power stage is off.
    pub tau_m_nm: f32,
    /// The power stage may drive the motor (Enabled, Hold until a stop has parked the joint,
    /// the fault reaction until its brake has closed). Off: the amplifier is disabled.
    pub amplifier_on: bool,
    /// The holding brake is told to engage (closing or closed). Fail-safe in hardware: the brake
    /// engages without power, so a dead node brakes too.
    pub brake_engaged: bool,
    /// The state report for the bus.
    pub report: JointStateReport,
}
