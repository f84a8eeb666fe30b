//! Master side of the link: the Cartesian task's set-points → the joint tier's commands → the wire
//! commands and their frames; the joints' wire states → the task's feedback, with a table that
//! keeps each joint's newest state and ages it.

use shared_model::wire::{self, JointState};

use crate::cartesian::{CartesianOutput, JointFeedback, JointSetpoint, NodeState};
use crate::joint::{ControlWord, JointCommand};

/// The joint tier's command for one set-point of the task's output in `cycle`: the control word
/// asks for `enable` only (never a fault reset or a quick stop).
pub fn command_of_setpoint(sp: &JointSetpoint, cycle: u16, enable: bool) -> JointCommand {
    JointCommand {
        cycle,
        mode: sp.mode,
        control: ControlWord::empty().with_enable(enable),
        torque_nm: sp.torque_nm,
        theta_d_rad: sp.theta_d_rad,
        gravity_nm: sp.gravity_nm,
        stiffness_nm_per_rad: sp.stiffness_nm_per_rad,
        damping_nms_per_rad: sp.damping_nms_per_rad,
    }
}

/// The joint tier's commands of one task output, tagged `cycle` (`[i]` is joint i + 1).
pub fn commands_of_output<const N: usize>(cycle: u16, out: &CartesianOutput<N>) -> [JointCommand; N] {
    core::array::from_fn(|i| {
        out.joints
            .get(i)
            .map_or(JointCommand::default(), |sp| command_of_setpoint(sp, cycle, out.enable))
    })
}

/// The wire command of a joint-tier command for joint `joint` (1-based node id).
pub fn command_to_wire(c: &JointCommand, joint: u8) -> wire::JointCommand {
    wire::JointCommand {
        cycle: c.cycle,
        joint,
        mode: c.mode,
        control: c.control,
        torque_nm: c.torque_nm,
        theta_d_rad: c.theta_d_rad,
        gravity_nm: c.gravity_nm,
        stiffness_nm_per_rad: c.stiffness_nm_per_rad,
        damping_nms_per_rad: c.damping_nms_per_rad,
    }
}

/// The node id of joint index `i` (0-based): i + 1, or 0 (the master's, never a joint's) beyond
/// the id range.
pub fn node_of(i: usize) -> u8 {
    u8::try_from(i + 1).unwrap_or(0)
}

/// The wire commands of joint-tier commands (`[i]` is joint i + 1).
pub fn commands_to_wire<const N: usize>(cmds: &[JointCommand; N]) -> [wire::JointCommand; N] {
    core::array::from_fn(|i| match cmds.get(i) {
        Some(c) => command_to_wire(c, node_of(i)),
        None => wire::JointCommand::disabled(0, node_of(i)),
    })
}

/// The frames of one task output, tagged `cycle`: what the master puts on the bus before
/// SYNC(`cycle`), one per command group (the command frame, or the gains frame in a cycle where a
/// joint in Impedance needs its gains: [`wire::CommandTx`], which keeps what was sent).
pub fn encode_output<const N: usize>(
    tx: &mut wire::CommandTx,
    cycle: u16,
    out: &CartesianOutput<N>,
) -> wire::joint::CommandFrames {
    encode_output_with(tx, cycle, out, ControlWord::empty())
}

/// [`encode_output`] with the bits `extra` (e.g. `QUICK_STOP`) set in every joint's control word.
pub fn encode_output_with<const N: usize>(
    tx: &mut wire::CommandTx,
    cycle: u16,
    out: &CartesianOutput<N>,
    extra: ControlWord,
) -> wire::joint::CommandFrames {
    let mut cmds = commands_of_output(cycle, out);
    for c in &mut cmds {
        c.control |= extra;
    }
    tx.encode(cycle, &commands_to_wire(&cmds))
}

/// The Cartesian task's feedback from a received wire state.
pub fn feedback_of(s: &JointState) -> JointFeedback {
    JointFeedback {
        health: s.node_state,
        theta_rad: s.theta_rad,
        theta_dot_rad_s: s.theta_dot_rad_s,
        tau_nm: s.tau_nm,
        tau_dot_nm_s: s.tau_dot_nm_s,
    }
}

/// The feedback of a joint whose state is missing (not heard, or too old): Off and NaN, so the
/// task refuses it (a running task holds the arm: its BadFeedback reaction). Zeros instead would
/// be read as a joint at θ = 0.
pub const MISSING_FEEDBACK: JointFeedback = JointFeedback {
    health: NodeState::Disabled,
    theta_rad: f32::NAN,
    theta_dot_rad_s: f32::NAN,
    tau_nm: f32::NAN,
    tau_dot_nm_s: f32::NAN,
};

/// The newest state of each of N joints, as the master's receive side collects them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateTable<const N: usize> {
    latest: [Option<JointState>; N],
}

impl<const N: usize> Default for StateTable<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> StateTable<N> {
    /// No joint heard yet.
    pub const fn new() -> Self {
        Self { latest: [None; N] }
    }

    /// Keeps `state` as joint `node`'s newest (nodes outside 1..=N are ignored).
    pub fn update(&mut self, node: u8, state: JointState) {
        if let Some(slot) = self.latest.get_mut(usize::from(node).wrapping_sub(1)) {
            *slot = Some(state);
        }
    }

    /// The newest state of joint `node`, if heard.
    pub fn get(&self, node: u8) -> Option<&JointState> {
        self.latest.get(usize::from(node).wrapping_sub(1))?.as_ref()
    }

    /// The feedback for the tick of `cycle`: a joint whose newest state is tagged more than
    /// `max_age` cycles before `cycle` (wrapping), or never heard, is [`MISSING_FEEDBACK`].
    pub fn feedback(&self, cycle: u16, max_age: u16) -> [JointFeedback; N] {
        core::array::from_fn(|i| match self.latest.get(i).copied().flatten() {
            Some(s) if cycle.wrapping_sub(s.cycle) <= max_age => feedback_of(&s),
            _ => MISSING_FEEDBACK,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::Mode;

    fn output() -> CartesianOutput<3> {
        CartesianOutput {
            enable: true,
            joints: [
                JointSetpoint {
                    mode: Mode::Torque,
                    torque_nm: 1.0,
                    gravity_nm: 2.0,
                    ..JointSetpoint::default()
                },
                JointSetpoint {
                    mode: Mode::Impedance,
                    torque_nm: 0.5,
                    gravity_nm: -1.0,
                    theta_d_rad: 0.3,
                    stiffness_nm_per_rad: 500.0,
                    damping_nms_per_rad: 4.0,
                },
                JointSetpoint {
                    mode: Mode::Hold,
                    gravity_nm: 7.0,
                    ..JointSetpoint::default()
                },
            ],
        }
    }

    #[test]
    fn setpoints_become_commands_with_the_enable_bit_only() {
        let cmds = commands_of_output(42, &output());
        assert_eq!(cmds[0].mode, Mode::Torque);
        assert_eq!(cmds[1].mode, Mode::Impedance);
        assert_eq!(cmds[2].mode, Mode::Hold);
        for c in &cmds {
            assert_eq!(c.cycle, 42);
            assert!(c.control.enable() && !c.control.clear_fault() && !c.control.quick_stop());
        }
        assert_eq!(cmds[1].stiffness_nm_per_rad, 500.0);
        let w = commands_to_wire(&cmds);
        assert_eq!(w.map(|c| c.joint), [1, 2, 3]);
        assert_eq!(w[1].control, wire::ControlWord::ENABLE);
        let off = commands_of_output(
            1,
            &CartesianOutput {
                enable: false,
                ..output()
            },
        );
        assert!(off.iter().all(|c| !c.control.enable()));
    }

    #[test]
    fn encoded_output_is_one_frame_and_the_gains_frame_only_when_a_joint_needs_it() {
        let mut tx = wire::CommandTx::new();
        // Joint 2 is in Impedance: its gains go first (instead of the command frame), then the
        // commands; the gains again only on a change, a repeat or the refresh.
        let ids = |tx: &mut wire::CommandTx, c: u16, out: &CartesianOutput<3>| -> [u16; 1] {
            let f = encode_output(tx, c, out);
            assert_eq!(f.len(), 1, "one frame per group and cycle");
            [f[0].id]
        };
        assert_eq!(ids(&mut tx, 5, &output()), [0x110]);
        assert_eq!(ids(&mut tx, 6, &output()), [0x100]);
        assert_eq!(ids(&mut tx, 7, &output()), [0x110], "the repeat");
        assert_eq!(ids(&mut tx, 8, &output()), [0x100]);
        let torque_only = CartesianOutput {
            enable: true,
            joints: [output().joints[0]; 3],
        };
        let mut tx = wire::CommandTx::new();
        assert!((1..300).all(|c| ids(&mut tx, c, &torque_only) == [0x100]));
    }

    fn state(cycle: u16, theta: f32) -> JointState {
        JointState {
            cycle,
            node_state: wire::NodeState::Enabled,
            mode: wire::Mode::Torque,
            fault: wire::FaultCode::NONE,
            limits: wire::LimitFlags::empty(),
            rejected: 0,
            faults: 0,
            theta_rad: theta,
            tau_nm: 1.0,
            theta_dot_rad_s: 0.0,
            tau_dot_nm_s: 0.0,
            tau_m_nm: 0.0,
        }
    }

    #[test]
    fn stale_or_unheard_joints_are_missing_not_zero() {
        let mut t = StateTable::<2>::new();
        let fb = t.feedback(10, 2);
        assert!(
            fb.iter()
                .all(|f| f.health == NodeState::Disabled && f.theta_rad.is_nan())
        );
        t.update(1, state(9, 0.5));
        t.update(2, state(7, 0.25));
        t.update(0, state(10, 9.0)); // the master's own id: ignored
        t.update(3, state(10, 9.0)); // beyond N: ignored
        let fb = t.feedback(10, 2);
        assert_eq!(fb[0].health, NodeState::Enabled);
        assert_eq!(fb[0].theta_rad, 0.5);
        assert!(fb[1].theta_rad.is_nan(), "3 cycles old with max_age 2");
        assert_eq!(t.get(2).map(|s| s.cycle), Some(7));
        // Ages wrap with the cycle counter.
        t.update(1, state(u16::MAX, 0.1));
        assert_eq!(t.feedback(1, 2)[0].theta_rad, 0.1);
    }
}
