//! The codec without a bus: the commands and the reports encoded into frames and decoded again,
//! exactly as the joints and the master receive them (quantised by the wire, with the same
//! choice of command or gains frame per cycle). The in-process world uses these so that it puts
//! the same numbers into the tiers as a bus does.

use shared_model::wire::{self, CommandRx, CommandTx, Message, decode_frame};

use super::joint::{command_from_wire, state_frame};
use super::master::{MISSING_FEEDBACK, commands_to_wire, feedback_of, node_of};
use crate::cartesian::JointFeedback;
use crate::joint::{JointCommand, JointStateReport};

/// The command path of a bus without the bus: the master's [`CommandTx`] (it chooses the command
/// or the gains frame per group and remembers the gains it sent) and one [`CommandRx`] per joint
/// (each keeps its newest gains), exactly as the master node and the joint nodes hold them.
#[derive(Debug, Clone)]
pub struct CommandLoopback<const N: usize> {
    tx: CommandTx,
    rx: [CommandRx; N],
}

impl<const N: usize> Default for CommandLoopback<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> CommandLoopback<N> {
    /// Nothing sent yet; joint i is node i + 1.
    pub fn new() -> Self {
        Self {
            tx: CommandTx::new(),
            rx: core::array::from_fn(|i| CommandRx::new(node_of(i))),
        }
    }

    /// One cycle's commands (`[i]` for joint i + 1) encoded into frames, decoded and assembled
    /// per joint as a joint node does at SYNC(`cycle`): `None` for a joint whose command did not
    /// come through (a gains cycle, or Impedance without gains).
    pub fn commands(&mut self, cycle: u16, cmds: &[JointCommand; N]) -> [Option<JointCommand>; N] {
        let frames = self.tx.encode(cycle, &commands_to_wire(cmds));
        for f in &frames {
            if let Ok(msg) = decode_frame(f) {
                self.rx.iter_mut().for_each(|r| r.handle(&msg));
            }
        }
        core::array::from_fn(|i| {
            self.rx
                .get(i)
                .and_then(|r| r.command_for(cycle).ok())
                .map(|c| command_from_wire(&c))
        })
    }
}

/// The joints' reports encoded as STATE frames tagged `cycle` and decoded, as the master receives
/// them; a report that does not come through is [`MISSING_FEEDBACK`].
pub fn through_wire_reports<const N: usize>(reports: &[JointStateReport; N], cycle: u16) -> [JointFeedback; N] {
    core::array::from_fn(|i| {
        let Some(r) = reports.get(i) else {
            return MISSING_FEEDBACK;
        };
        match decode_frame(&state_frame(node_of(i), r, cycle)) {
            Ok(Message::State { state, .. }) => feedback_of(&wire::JointState::from_frame(&state)),
            _ => MISSING_FEEDBACK,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::{ControlWord, Mode, NodeState};

    #[test]
    fn commands_arrive_quantised_and_complete() {
        let cmds: [JointCommand; 7] = core::array::from_fn(|i| JointCommand {
            cycle: 3,
            mode: if i == 6 { Mode::Impedance } else { Mode::Torque },
            control: ControlWord::ENABLE,
            torque_nm: 1.234_567 * i as f32,
            gravity_nm: -0.5,
            theta_d_rad: 0.1,
            stiffness_nm_per_rad: 300.0,
            damping_nms_per_rad: 3.0,
        });
        let mut lb = CommandLoopback::<7>::new();
        // Cycle 3 carries the gains of joint 7 (its first Impedance cycle): nobody gets a command.
        assert!(lb.commands(3, &cmds).iter().all(Option::is_none));
        let got = lb.commands(4, &cmds);
        for (i, (g, c)) in got.iter().zip(&cmds).enumerate() {
            let Some(g) = g else { panic!("joint {i} got nothing") };
            assert_eq!((g.cycle, g.mode, g.control), (4, c.mode, c.control));
            if c.mode == Mode::Impedance {
                assert!((g.theta_d_rad - 0.1).abs() < 1e-6);
                assert!((g.stiffness_nm_per_rad - 300.0).abs() < 0.5);
                assert_eq!(g.torque_nm, 0.0, "no feed-forward on the wire");
            } else {
                // 0.01 N m steps on the wire; the impedance fields are not read: zero.
                assert!((g.torque_nm - c.torque_nm).abs() <= 0.005 + 1e-5, "{i}");
                assert_eq!(g.stiffness_nm_per_rad, 0.0);
            }
        }
    }

    #[test]
    fn reports_arrive_as_feedback() {
        let reports: [JointStateReport; 2] = [
            JointStateReport {
                node_state: NodeState::Enabled,
                theta_rad: 0.5,
                tau_nm: 10.0,
                ..JointStateReport::default()
            },
            JointStateReport {
                node_state: NodeState::Fault,
                ..JointStateReport::default()
            },
        ];
        let fb = through_wire_reports(&reports, 11);
        assert_eq!(fb[0].health, NodeState::Enabled);
        assert!((fb[0].theta_rad - 0.5).abs() < 1e-6);
        assert!((fb[0].tau_nm - 10.0).abs() < 1e-4);
        assert_eq!(fb[1].health, NodeState::Fault);
    }
}
