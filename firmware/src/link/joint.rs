//! Joint side of the link: the wire command → the joint tier's command, the joint tier's report →
//! the wire state and emergency.

use shared_model::wire::{self, Emergency, FaultCode, Frame, Heartbeat, Message, SyncStatus};

use crate::joint::{JointCommand, JointStateReport, Mode, NodeState};

/// The joint tier's command of a wire command.
///
/// The impedance fields (θ_d, stiffness, damping) are NaN in the wire view of every mode but
/// Impedance (its slot carries no θ_d, the gains are not read): for those modes they become 0 here
/// (the joint tier ignores them there, but refuses a non-finite field in any mode). In Impedance
/// they pass as received, so a NaN the master sent is refused by the tier; the torque (no
/// feed-forward on the wire in Impedance) is 0.
pub fn command_from_wire(c: &wire::JointCommand) -> JointCommand {
    let mode = c.mode;
    let imp = |x: f32| if mode == Mode::Impedance { x } else { 0.0 };
    JointCommand {
        cycle: c.cycle,
        mode,
        control: c.control,
        torque_nm: c.torque_nm,
        theta_d_rad: imp(c.theta_d_rad),
        gravity_nm: c.gravity_nm,
        stiffness_nm_per_rad: imp(c.stiffness_nm_per_rad),
        damping_nms_per_rad: imp(c.damping_nms_per_rad),
    }
}

/// The wire state of a joint report, tagged with the SYNC cycle `cycle` whose phase-0 tick sampled
/// it (not the report's own `cycle`, which is that of the last accepted command). The counters go
/// mod 16 (`wire::Counters`).
pub fn state_of(r: &JointStateReport, cycle: u16) -> wire::JointState {
    wire::JointState {
        cycle,
        node_state: r.node_state,
        mode: r.mode,
        fault: r.fault,
        limits: r.limits,
        rejected: (r.rejected_commands & 0x0f) as u8,
        faults: (r.fault_count & 0x0f) as u8,
        theta_rad: r.theta_rad,
        tau_nm: r.tau_nm,
        theta_dot_rad_s: r.theta_dot_rad_s,
        tau_dot_nm_s: r.tau_dot_nm_s,
        tau_m_nm: r.tau_m_nm,
    }
}

/// The STATE frame of joint `node` (1..=15) for the report `r`, tagged `cycle`.
pub fn state_frame(node: u8, r: &JointStateReport, cycle: u16) -> Frame {
    Message::State {
        node,
        state: state_of(r, cycle).to_frame(),
    }
    .encode()
}

/// The STATE frame of joint `node` for the report `r`, tagged `cycle`, with `notice` (e.g.
/// `SYNC_LOST`) in the fault field unless a fault is latched (the latched fault stays in front).
pub fn state_frame_with(node: u8, r: &JointStateReport, cycle: u16, notice: Option<FaultCode>) -> Frame {
    let mut s = state_of(r, cycle);
    if let Some(n) = notice
        && s.fault == FaultCode::NONE
    {
        s.fault = n;
    }
    Message::State {
        node,
        state: s.to_frame(),
    }
    .encode()
}

/// The EMCY joint `node` sends when SYNC has been missing for the SYNC timeout: code
/// `SYNC_LOST`, its node state, the cycle (its own count), and the cycles without SYNC as the
/// value.
pub fn sync_lost_frame(node: u8, r: &JointStateReport, cycle: u16, missing_cycles: u16) -> Frame {
    Message::Emergency {
        node,
        emcy: Emergency {
            code: FaultCode::SYNC_LOST,
            state: r.node_state,
            cycle,
            value: f32::from(missing_cycles),
        },
    }
    .encode()
}

/// The heartbeat of joint `node` (sent only outside the cyclic exchange: without SYNC).
pub fn heartbeat_frame(node: u8, r: &JointStateReport, sync: SyncStatus, uptime_ms: u32) -> Frame {
    Message::Heartbeat {
        node,
        hb: Heartbeat {
            state: r.node_state,
            sync,
            uptime_ms,
        },
    }
    .encode()
}

/// The EMCY frame joint `node` sends when its report `r` has just latched a fault, tagged with the
/// current cycle (the value field is not used: NaN).
pub fn emergency_frame(node: u8, r: &JointStateReport, cycle: u16) -> Frame {
    Message::Emergency {
        node,
        emcy: Emergency {
            code: r.fault,
            state: r.node_state,
            cycle,
            value: f32::NAN,
        },
    }
    .encode()
}

/// True if `r` is the first report in Fault after `was` (the edge an EMCY is sent on).
pub fn fault_latched(was: NodeState, r: &JointStateReport) -> bool {
    r.node_state == NodeState::Fault && was != NodeState::Fault
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::{ControlWord, FaultCode, LimitFlags};

    fn wire_cmd(mode: wire::Mode) -> wire::JointCommand {
        wire::JointCommand {
            cycle: 7,
            joint: 3,
            mode,
            control: wire::ControlWord::ENABLE,
            torque_nm: 1.5,
            theta_d_rad: f32::NAN,
            gravity_nm: -2.0,
            stiffness_nm_per_rad: f32::NAN,
            damping_nms_per_rad: f32::NAN,
        }
    }

    #[test]
    fn missing_impedance_fields_become_zero_outside_impedance() {
        for mode in [
            wire::Mode::Disabled,
            wire::Mode::Torque,
            wire::Mode::DesiredTorque,
            wire::Mode::Hold,
        ] {
            let c = command_from_wire(&wire_cmd(mode));
            assert_eq!(c.cycle, 7);
            assert_eq!(c.mode, mode);
            assert_eq!(c.control, ControlWord::ENABLE);
            assert_eq!((c.torque_nm, c.gravity_nm), (1.5, -2.0));
            assert_eq!(
                (c.theta_d_rad, c.stiffness_nm_per_rad, c.damping_nms_per_rad),
                (0.0, 0.0, 0.0),
                "{mode:?}"
            );
        }
        // In Impedance a NaN stays NaN, so the tier refuses the command.
        let c = command_from_wire(&wire_cmd(wire::Mode::Impedance));
        assert!(c.theta_d_rad.is_nan() && c.stiffness_nm_per_rad.is_nan() && c.damping_nms_per_rad.is_nan());
        let c = command_from_wire(&wire::JointCommand {
            theta_d_rad: 0.25,
            stiffness_nm_per_rad: 100.0,
            damping_nms_per_rad: 2.0,
            ..wire_cmd(wire::Mode::Impedance)
        });
        assert_eq!(
            (c.theta_d_rad, c.stiffness_nm_per_rad, c.damping_nms_per_rad),
            (0.25, 100.0, 2.0)
        );
    }

    #[test]
    fn state_is_tagged_with_the_sync_cycle_and_decodes_to_the_report() {
        let r = JointStateReport {
            cycle: 100,
            node_state: NodeState::Fault,
            mode: Mode::Hold,
            fault: FaultCode::TORQUE_SENSOR_JUMP,
            theta_rad: 0.123456,
            tau_nm: -12.34,
            theta_dot_rad_s: 0.5,
            tau_dot_nm_s: 20.0,
            tau_m_nm: 3.21,
            rejected_commands: 300,
            fault_count: 257,
            limits: LimitFlags::VELOCITY,
            ..JointStateReport::default()
        };
        let f = state_frame(4, &r, 321);
        let Ok(Message::State { node, state }) = wire::decode_frame(&f) else {
            panic!("a STATE frame")
        };
        assert_eq!(node, 4);
        let s = wire::JointState::from_frame(&state);
        assert_eq!(s.cycle, 321, "the SYNC cycle, not the command's");
        assert_eq!(s.node_state, wire::NodeState::Fault);
        assert_eq!(s.mode, wire::Mode::Hold);
        assert_eq!(s.fault, wire::FaultCode::TORQUE_SENSOR_JUMP);
        assert_eq!(s.limits, wire::LimitFlags::VELOCITY);
        assert_eq!((s.rejected, s.faults), (12, 1), "300 and 257 mod 16 on the wire");
        // Quantised by the wire: 1 µrad, 0.01 N m, 1 mrad/s, 0.1 N m/s.
        assert!((s.theta_rad - r.theta_rad).abs() <= 0.5e-6 + 1e-7);
        assert!((s.tau_nm - r.tau_nm).abs() <= 0.005 + 1e-5);
        assert!((s.tau_m_nm - r.tau_m_nm).abs() <= 0.005 + 1e-5);
    }

    #[test]
    fn sync_lost_goes_in_the_fault_field_unless_a_fault_is_latched_and_in_one_emcy() {
        let ok = JointStateReport {
            node_state: NodeState::Hold,
            ..JointStateReport::default()
        };
        let field = |f: &Frame| match wire::decode_frame(f) {
            Ok(Message::State { state, .. }) => state.fault,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(&state_frame_with(3, &ok, 9, None)), wire::FaultCode::NONE);
        assert_eq!(
            field(&state_frame_with(3, &ok, 9, Some(wire::FaultCode::SYNC_LOST))),
            wire::FaultCode::SYNC_LOST
        );
        let faulted = JointStateReport {
            node_state: NodeState::Fault,
            fault: FaultCode::ENCODER_JUMP,
            ..JointStateReport::default()
        };
        assert_eq!(
            field(&state_frame_with(3, &faulted, 9, Some(wire::FaultCode::SYNC_LOST))),
            wire::FaultCode::ENCODER_JUMP,
            "the latched fault stays in front"
        );
        let Ok(Message::Emergency { node, emcy }) = wire::decode_frame(&sync_lost_frame(3, &ok, 12, 5)) else {
            panic!("an EMCY")
        };
        assert_eq!(
            (node, emcy.code, emcy.state, emcy.cycle, emcy.value),
            (3, wire::FaultCode::SYNC_LOST, wire::NodeState::Hold, 12, 5.0)
        );
        let Ok(Message::Heartbeat { node, hb }) =
            wire::decode_frame(&heartbeat_frame(3, &ok, wire::SyncStatus::FreeRunning, 1234))
        else {
            panic!("a heartbeat")
        };
        assert_eq!(
            (node, hb.state, hb.sync, hb.uptime_ms),
            (3, wire::NodeState::Hold, wire::SyncStatus::FreeRunning, 1234)
        );
    }

    #[test]
    fn emergency_carries_the_wire_fault() {
        let r = JointStateReport {
            node_state: NodeState::Fault,
            fault: FaultCode::ENCODER_INVALID,
            ..JointStateReport::default()
        };
        assert!(fault_latched(NodeState::Enabled, &r));
        assert!(!fault_latched(NodeState::Fault, &r));
        let Ok(Message::Emergency { node, emcy }) = wire::decode_frame(&emergency_frame(2, &r, 9)) else {
            panic!("an EMCY frame")
        };
        assert_eq!(
            (node, emcy.code, emcy.state, emcy.cycle),
            (2, wire::FaultCode::ENCODER_INVALID, wire::NodeState::Fault, 9),
            "the joint's own code travels, not INTERNAL"
        );
    }
}
