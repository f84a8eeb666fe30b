//! The decoded bus command of one joint (firmware side; the wire codec encodes exactly these
//! fields, 1:1) and its validation, done once when the command arrives, so the rest of the tick
//! only sees checked values (STYLE §9, moteus `PrepareCommand`).

pub use shared_model::wire::{ControlWord, Mode};

/// One joint's command of one 1 kHz bus cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointCommand {
    /// The SYNC cycle the command belongs to (wraps).
    pub cycle: u16,
    /// The requested mode.
    pub mode: Mode,
    /// The control word.
    pub control: ControlWord,
    /// u (Torque), τ_d (DesiredTorque) or a feed-forward (Impedance), link side (N m).
    pub torque_nm: f32,
    /// Desired motor position θ_d (Impedance), gear-reflected (rad).
    pub theta_d_rad: f32,
    /// Gravity torque from the central tier (N m): g(q_d) for Impedance (Thm. 5.1) or ḡ(θ); used by
    /// Hold and by the fault reaction in every mode, so the central tier sends it in every mode.
    pub gravity_nm: f32,
    /// Motor-side stiffness K_θ of eq. 7.7 (N m/rad, Impedance).
    pub stiffness_nm_per_rad: f32,
    /// Motor-side damping D_θ of eq. 7.7 (N m s/rad, Impedance).
    pub damping_nms_per_rad: f32,
}

/// Why a command was rejected (stable numbers: they go over the wire in the state report).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(u8)]
pub enum RejectReason {
    /// Nothing rejected yet.
    #[default]
    None = 0,
    /// A field is NaN or infinite.
    NonFinite = 1,
    /// |torque_nm| above the accepted command torque.
    TorqueRange = 2,
    /// theta_d outside the position range (Impedance).
    PositionRange = 3,
    /// |theta_d − θ| above the accepted position error (Impedance): the set-point would jump.
    PositionError = 4,
    /// |gravity_nm| above the accepted command torque.
    GravityRange = 5,
    /// Stiffness negative or above the maximum (Impedance).
    StiffnessRange = 6,
    /// Damping negative or above the maximum (Impedance).
    DampingRange = 7,
    /// The cycle number is older than the last accepted one (reordered or replayed frame).
    StaleCycle = 8,
}

impl RejectReason {
    /// The reason with wire number `n`, if any.
    pub fn from_u8(n: u8) -> Option<Self> {
        match n {
            0 => Some(Self::None),
            1 => Some(Self::NonFinite),
            2 => Some(Self::TorqueRange),
            3 => Some(Self::PositionRange),
            4 => Some(Self::PositionError),
            5 => Some(Self::GravityRange),
            6 => Some(Self::StiffnessRange),
            7 => Some(Self::DampingRange),
            8 => Some(Self::StaleCycle),
            _ => None,
        }
    }
}

/// The acceptance ranges for commands (derived from [`super::JointConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CommandLimits {
    pub torque_max_nm: f32,
    pub theta_min_rad: f32,
    pub theta_max_rad: f32,
    pub theta_error_max_rad: f32,
    pub stiffness_max_nm_per_rad: f32,
    pub damping_max_nms_per_rad: f32,
}

/// Checks one command against the limits; `theta_rad` is the current motor position.
#[inline]
pub(crate) fn validate(cmd: &JointCommand, lim: &CommandLimits, theta_rad: f32) -> Result<(), RejectReason> {
    let all_finite = cmd.torque_nm.is_finite()
        && cmd.theta_d_rad.is_finite()
        && cmd.gravity_nm.is_finite()
        && cmd.stiffness_nm_per_rad.is_finite()
        && cmd.damping_nms_per_rad.is_finite();
    if !all_finite {
        return Err(RejectReason::NonFinite);
    }
    if cmd.torque_nm.abs() > lim.torque_max_nm {
        return Err(RejectReason::TorqueRange);
    }
    if cmd.gravity_nm.abs() > lim.torque_max_nm {
        return Err(RejectReason::GravityRange);
    }
    if cmd.mode == Mode::Impedance {
        if cmd.theta_d_rad < lim.theta_min_rad || cmd.theta_d_rad > lim.theta_max_rad {
            return Err(RejectReason::PositionRange);
        }
        if (cmd.theta_d_rad - theta_rad).abs() > lim.theta_error_max_rad {
            return Err(RejectReason::PositionError);
        }
        if cmd.stiffness_nm_per_rad < 0.0 || cmd.stiffness_nm_per_rad > lim.stiffness_max_nm_per_rad {
            return Err(RejectReason::StiffnessRange);
        }
        if cmd.damping_nms_per_rad < 0.0 || cmd.damping_nms_per_rad > lim.damping_max_nms_per_rad {
            return Err(RejectReason::DampingRange);
        }
    }
    Ok(())
}

/// How a command's cycle number relates to the last accepted one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CycleOrder {
    /// Newer (or no reference): accept.
    New,
    /// The same cycle again: ignore silently (a duplicate delivery).
    Duplicate,
    /// Older: reject as stale.
    Stale,
}

/// Compares `cycle` with the last accepted `last` in wrapping (serial-number) arithmetic.
#[inline]
pub(crate) fn cycle_order(cycle: u16, last: Option<u16>) -> CycleOrder {
    match last {
        None => CycleOrder::New,
        Some(l) => {
            let d = cycle.wrapping_sub(l) as i16;
            if d > 0 {
                CycleOrder::New
            } else if d == 0 {
                CycleOrder::Duplicate
            } else {
                CycleOrder::Stale
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CommandLimits {
        CommandLimits {
            torque_max_nm: 10.0,
            theta_min_rad: -1.0,
            theta_max_rad: 1.0,
            theta_error_max_rad: 0.2,
            stiffness_max_nm_per_rad: 100.0,
            damping_max_nms_per_rad: 5.0,
        }
    }

    #[test]
    fn every_non_finite_field_is_rejected() {
        let base = JointCommand::default();
        let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        for x in bad {
            let cases = [
                JointCommand { torque_nm: x, ..base },
                JointCommand { theta_d_rad: x, ..base },
                JointCommand { gravity_nm: x, ..base },
                JointCommand {
                    stiffness_nm_per_rad: x,
                    ..base
                },
                JointCommand {
                    damping_nms_per_rad: x,
                    ..base
                },
            ];
            for c in cases {
                assert_eq!(validate(&c, &limits(), 0.0), Err(RejectReason::NonFinite));
            }
        }
        assert_eq!(validate(&base, &limits(), 0.0), Ok(()));
    }

    #[test]
    fn ranges_are_checked_for_the_fields_the_mode_uses() {
        let l = limits();
        let t = JointCommand {
            mode: Mode::Torque,
            torque_nm: 10.5,
            ..Default::default()
        };
        assert_eq!(validate(&t, &l, 0.0), Err(RejectReason::TorqueRange));
        let g = JointCommand {
            gravity_nm: -11.0,
            ..Default::default()
        };
        assert_eq!(validate(&g, &l, 0.0), Err(RejectReason::GravityRange));
        // theta_d is ignored outside Impedance...
        let t = JointCommand {
            mode: Mode::Torque,
            theta_d_rad: 5.0,
            stiffness_nm_per_rad: 1e6,
            ..Default::default()
        };
        assert_eq!(validate(&t, &l, 0.0), Ok(()));
        // ...and checked in it.
        let imp = JointCommand {
            mode: Mode::Impedance,
            theta_d_rad: 0.1,
            stiffness_nm_per_rad: 50.0,
            damping_nms_per_rad: 1.0,
            ..Default::default()
        };
        assert_eq!(validate(&imp, &l, 0.0), Ok(()));
        assert_eq!(
            validate(
                &JointCommand {
                    theta_d_rad: 1.1,
                    ..imp
                },
                &l,
                1.0
            ),
            Err(RejectReason::PositionRange)
        );
        assert_eq!(validate(&imp, &l, 0.35), Err(RejectReason::PositionError));
        assert_eq!(
            validate(
                &JointCommand {
                    stiffness_nm_per_rad: -1.0,
                    ..imp
                },
                &l,
                0.0
            ),
            Err(RejectReason::StiffnessRange)
        );
        assert_eq!(
            validate(
                &JointCommand {
                    damping_nms_per_rad: 6.0,
                    ..imp
                },
                &l,
                0.0
            ),
            Err(RejectReason::DampingRange)
        );
    }

    #[test]
    fn cycle_order_wraps() {
        assert_eq!(cycle_order(5, None), CycleOrder::New);
        assert_eq!(cycle_order(6, Some(5)), CycleOrder::New);
        assert_eq!(cycle_order(5, Some(5)), CycleOrder::Duplicate);
        assert_eq!(cycle_order(4, Some(5)), CycleOrder::Stale);
        assert_eq!(cycle_order(0, Some(u16::MAX)), CycleOrder::New);
        assert_eq!(cycle_order(u16::MAX, Some(0)), CycleOrder::Stale);
    }

    #[test]
    fn reject_numbers_round_trip() {
        for n in 0..=8u8 {
            assert_eq!(RejectReason::from_u8(n).map(|r| r as u8), Some(n));
        }
        assert_eq!(RejectReason::from_u8(9), None);
    }
}
