//! The master node (the central controller, node 0): the Cartesian task and everything the master
//! does on the bus, as one sans-IO machine that the H7 board, the HIL's Cartesian process and the
//! in-process world all drive.
//!
//! ```text
//!  handle_frame(now, &frame)     the joints' STATE(n) into the state table (validated, aged by
//!                                cycle), EMCY and heartbeats counted; anything else refused and
//!                                counted
//!  handle_task(now)              at 700 µs into cycle n (`wire::schedule::TASK_START_US`): the
//!                                task on STATE(n), its COMMAND(n + 1) (or gains) frames queued
//!  handle_cycle_start(now)       at the 1 kHz timer: cycle n + 1 begins, SYNC(n + 1) queued
//!  poll_transmit()               the next frame for the bus
//! ```
//!
//! The safety hold ends: when the task holds the arm for a reason of its own (a joint's feedback
//! missing or invalid, a joint fault, a non-finite output) for [`MasterNodeConfig::hold_to_stop`]
//! cycles, the master adds `QUICK_STOP` to every joint's command: each joint ramps to standstill,
//! closes its brake and switches its power stage off (the joint tier's T11). The stop stays
//! until the task is disabled (the operator's acknowledgement: enable again from the start).

use shared_model::wire::id::MAX_JOINTS;
use shared_model::wire::{
    CommandTx, ControlWord, FaultCode, Frame, JointState, Message, MessageId, RxCounters, Sync, Validator,
};

use super::frame::{FrameRefusals, Refusal, RxFrame, protocol_id};
use super::queue::TxQueue;
use super::received::Received;
use super::time::Instant;
use crate::cartesian::{CartesianOutput, CartesianTask, HoldReason, JointFeedback, TaskState};
use crate::link::{StateTable, encode_output_with};

/// Frames the master can have waiting: SYNC and one frame per command group, with room for a
/// late driver.
pub const MASTER_TX_QUEUE: usize = 8;

/// How a master node is set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MasterNodeConfig {
    /// A joint's state older than this many cycles counts as missing (the task then holds).
    pub max_state_age_cycles: u16,
    /// A source silent this long is forgotten by the validator (µs).
    pub forget_after_us: u64,
    /// Cycles of a safety hold after which the master stops the arm (quick stop, then the
    /// brakes).
    pub hold_to_stop: u32,
}

impl MasterNodeConfig {
    /// The protocol's defaults: states older than 2 cycles are missing; a safety hold becomes a
    /// controlled stop after 200 ms.
    pub const fn protocol() -> Self {
        Self {
            max_state_age_cycles: 2,
            forget_after_us: Validator::DEFAULT_FORGET_AFTER_US,
            hold_to_stop: 200,
        }
    }
}

/// The newest emergency the master received.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmergencyNote {
    /// Sender.
    pub node: u8,
    /// Code.
    pub code: FaultCode,
    /// The master's cycle when it arrived.
    pub cycle: u16,
}

/// What the master node counted (wrapping).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MasterNodeStats {
    /// Frames refused before the codec, by kind.
    pub refused: FrameRefusals,
    /// Valid frames the master has no use for (e.g. another master's).
    pub not_for_this_node: u32,
    /// STATE frames taken.
    pub states: u32,
    /// EMCY frames received.
    pub emergencies: u32,
    /// The newest one.
    pub last_emergency: Option<EmergencyNote>,
    /// Heartbeats received.
    pub heartbeats: u32,
    /// Parameter responses seen (a tool's; the master does not ask).
    pub param_responses: u32,
    /// SYNCs produced.
    pub syncs: u32,
    /// Tasks run.
    pub tasks: u32,
    /// Cycles in which a joint's state of the cycle was missing at the task, per joint.
    pub missing_states: [u32; MAX_JOINTS as usize],
    /// Safety holds that the master turned into a controlled stop.
    pub safety_stops: u32,
}

/// The master node of an N-joint arm.
#[derive(Clone, Debug)]
pub struct MasterNode<const N: usize> {
    cfg: MasterNodeConfig,
    task: CartesianTask<N>,
    validator: Validator,
    states: StateTable<N>,
    cmd_tx: CommandTx,
    cycle: u16,
    tx: TxQueue<MASTER_TX_QUEUE>,
    feedback: [JointFeedback; N],
    out: CartesianOutput<N>,
    hold_cycles: u32,
    stopping: bool,
    stats: MasterNodeStats,
}

impl<const N: usize> MasterNode<N> {
    /// A master running `task`, before its first cycle (cycle 0: its first task's commands are
    /// tagged 1, then SYNC(1)).
    pub fn new(cfg: MasterNodeConfig, task: CartesianTask<N>) -> Self {
        Self {
            cfg,
            task,
            validator: Validator::new(cfg.forget_after_us),
            states: StateTable::new(),
            cmd_tx: CommandTx::new(),
            cycle: 0,
            tx: TxQueue::new(),
            feedback: [crate::link::MISSING_FEEDBACK; N],
            out: CartesianOutput {
                enable: false,
                joints: [crate::cartesian::JointSetpoint::default(); N],
            },
            hold_cycles: 0,
            stopping: false,
            stats: MasterNodeStats::default(),
        }
    }

    /// Takes one received frame at `now`.
    pub fn handle_frame(&mut self, now: Instant, f: &RxFrame<'_>) -> Received {
        let id = match protocol_id(f, &mut self.stats.refused) {
            Ok(id) => id,
            Err(r) => return Received::Refused(r),
        };
        if MessageId::from_raw(id).is_some_and(MessageId::from_master) {
            self.stats.not_for_this_node = self.stats.not_for_this_node.wrapping_add(1);
            return Received::NotForThisNode;
        }
        let msg = match self.validator.accept(now.as_micros(), id, f.data) {
            Ok(m) => m,
            Err(r) => return Received::Refused(Refusal::Wire(r)),
        };
        match msg {
            Message::State { node, state } => {
                let s = JointState::from_frame(&state);
                self.states.update(node, s);
                self.stats.states = self.stats.states.wrapping_add(1);
                Received::State { node, cycle: s.cycle }
            }
            Message::Emergency { node, emcy } => {
                self.stats.emergencies = self.stats.emergencies.wrapping_add(1);
                self.stats.last_emergency = Some(EmergencyNote {
                    node,
                    code: emcy.code,
                    cycle: self.cycle,
                });
                Received::Emergency { node, code: emcy.code }
            }
            Message::Heartbeat { node, .. } => {
                self.stats.heartbeats = self.stats.heartbeats.wrapping_add(1);
                Received::Heartbeat { node }
            }
            Message::ParamResponse { .. } => {
                self.stats.param_responses = self.stats.param_responses.wrapping_add(1);
                Received::Parameter
            }
            _ => {
                self.stats.not_for_this_node = self.stats.not_for_this_node.wrapping_add(1);
                Received::NotForThisNode
            }
        }
    }

    /// The task of the current cycle n on STATE(n): runs the task and queues the frames tagged
    /// n + 1 (the command frame, or the gains frame of a group that needs it), with `QUICK_STOP`
    /// once a safety hold has lasted [`MasterNodeConfig::hold_to_stop`] cycles.
    pub fn handle_task(&mut self, _now: Instant) -> &CartesianOutput<N> {
        self.feedback = self.states.feedback(self.cycle, self.cfg.max_state_age_cycles);
        for (j, missing) in self.stats.missing_states.iter_mut().enumerate().take(N) {
            let heard = self
                .states
                .get(crate::link::node_of(j))
                .is_some_and(|s| s.cycle == self.cycle);
            if !heard {
                *missing = missing.wrapping_add(1);
            }
        }
        self.out = self.task.tick(&self.feedback);
        self.stats.tasks = self.stats.tasks.wrapping_add(1);
        let safety_hold = matches!(self.task.status().state, TaskState::Hold(r) if r != HoldReason::Commanded);
        self.hold_cycles = if safety_hold {
            self.hold_cycles.saturating_add(1)
        } else {
            0
        };
        if !self.stopping && self.hold_cycles >= self.cfg.hold_to_stop {
            self.stopping = true;
            self.stats.safety_stops = self.stats.safety_stops.wrapping_add(1);
        }
        if !self.out.enable {
            // Disabled: the operator's acknowledgement of a stop (enable again from the start).
            self.stopping = false;
        }
        let extra = if self.stopping {
            ControlWord::QUICK_STOP
        } else {
            ControlWord::empty()
        };
        for f in &encode_output_with(&mut self.cmd_tx, self.cycle.wrapping_add(1), &self.out, extra) {
            self.tx.push(*f);
        }
        &self.out
    }

    /// The 1 kHz timer: cycle n + 1 begins, SYNC(n + 1) is queued.
    pub fn handle_cycle_start(&mut self, _now: Instant) {
        self.cycle = self.cycle.wrapping_add(1);
        self.tx.push(Message::Sync(Sync { cycle: self.cycle }).encode());
        self.stats.syncs = self.stats.syncs.wrapping_add(1);
    }

    /// The next frame for the bus.
    pub fn poll_transmit(&mut self) -> Option<Frame> {
        self.tx.pop()
    }

    /// The current cycle (that of the last SYNC).
    pub fn cycle(&self) -> u16 {
        self.cycle
    }

    /// The feedback the last task ran on.
    pub fn feedback(&self) -> &[JointFeedback; N] {
        &self.feedback
    }

    /// The feedback a task would see now (the newest states, aged at the current cycle).
    pub fn current_feedback(&self) -> [JointFeedback; N] {
        self.states.feedback(self.cycle, self.cfg.max_state_age_cycles)
    }

    /// Joints (bit j for joint j + 1) whose STATE of `cycle` has arrived.
    pub fn heard(&self, cycle: u16) -> u32 {
        (0..N)
            .filter(|&j| {
                self.states
                    .get(crate::link::node_of(j))
                    .is_some_and(|s| s.cycle == cycle)
            })
            .fold(0, |m, j| m | (1 << j))
    }

    /// The newest state of joint `node`.
    pub fn state(&self, node: u8) -> Option<&JointState> {
        self.states.get(node)
    }

    /// The last task output.
    pub fn output(&self) -> &CartesianOutput<N> {
        &self.out
    }

    /// The master is stopping the arm (a safety hold lasted too long).
    pub fn stopping(&self) -> bool {
        self.stopping
    }

    /// The task.
    pub fn task(&self) -> &CartesianTask<N> {
        &self.task
    }

    /// The task, for the application's commands (`command`, `enable`, `disable`); frames are the
    /// node's.
    pub fn task_mut(&mut self) -> &mut CartesianTask<N> {
        &mut self.task
    }

    /// The node's counters.
    pub fn stats(&self) -> &MasterNodeStats {
        &self.stats
    }

    /// The wire validator's counters.
    pub fn wire_counters(&self) -> &RxCounters {
        self.validator.counters()
    }

    /// Gains frames sent (instead of a command frame).
    pub fn gains_frames(&self) -> u32 {
        self.cmd_tx.gains_frames()
    }

    /// Frames queued and dropped by the transmit queue.
    pub fn tx_counts(&self) -> (u32, u32) {
        (self.tx.queued(), self.tx.overflow())
    }
}
