//! The joint's fault vocabulary is the wire's ([`FaultCode`], STYLE §9, moteus `errc`: stable
//! numbers in bands, because they go over the wire and into logs); there is no second table to
//! map. Limits that are active but handled (torque clamp, speed damper, position wall, a late
//! command) are not faults; they are reported as [`LimitFlags`].

pub use shared_model::wire::{FaultCode, LimitFlags};

/// The faults the joint tier latches itself (every one in the wire's latched band 32..=95).
pub const JOINT_FAULTS: [FaultCode; 10] = [
    FaultCode::TORQUE_SENSOR_INVALID,
    FaultCode::TORQUE_SENSOR_SATURATED,
    FaultCode::TORQUE_SENSOR_JUMP,
    FaultCode::TORQUE_SENSOR_STUCK,
    FaultCode::TORQUE_SENSOR_IMPLAUSIBLE,
    FaultCode::ENCODER_INVALID,
    FaultCode::ENCODER_JUMP,
    FaultCode::LINK_ENCODER_MISMATCH,
    FaultCode::OVER_VELOCITY,
    FaultCode::POSITION_LIMIT,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_faults_are_latched_and_named() {
        for c in JOINT_FAULTS {
            assert!(c.is_latched(), "{c:?}");
            assert!(c.name().is_some(), "{c:?}");
        }
        assert!(!FaultCode::NONE.is_latched());
        assert!(!FaultCode::SYNC_LOST.is_latched());
    }
}
