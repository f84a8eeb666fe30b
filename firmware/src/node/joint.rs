//! The joint node: everything one joint does on the bus and at its outputs, as one sans-IO
//! machine that the board's interrupts, the HIL process and the in-process world all drive.
//!
//! ```text
//!  handle_frame(now, &frame)    a frame from the controller: refused (RTR, extended id, classic,
//!                               error frame, or by the wire validator) and counted, or taken:
//!                               SYNC(n) releases COMMAND(n) for the next tick and stamps the phase
//!                               lock; command and gains frames feed the command assembly; a
//!                               parameter request to this node waits for the next tick
//!  handle_tick(now, sample)     the 3 kHz tick: phase lock (label, next timer period), the joint
//!                               tier's tick with the released command, EMCY on a latched fault,
//!                               one parameter request; after phase 0 STATE(n) (+ SYNC_LOST notice
//!                               and EMCY, + the heartbeat outside the cyclic exchange)
//!  poll_transmit()              the next frame for the bus, in the order produced
//!  poll_output()                τ_m, amplifier enable, brake: the safe state is decided here
//! ```
//!
//! The driver moves bytes and samples only: it never builds, parses or acts on a frame. Time is
//! always an argument ([`Instant`], ns); the frame's start-of-frame stamp is what the phase lock
//! uses (`docs/protocol.md`, "Phase lock to SYNC"). `no_std`, no heap, no panic; every queue is
//! bounded.

use heapless::Deque;
use shared_model::wire::id::MAX_JOINTS;
use shared_model::wire::schedule::{SYNC_TIMEOUT_CYCLES, heartbeat_due};
use shared_model::wire::{
    CYCLE_US, CommandRx, Emergency, FaultCode, Frame, Message, MessageId, ParamOp, ParamRequest, ParamResponse,
    ParamStatus, RxCounters, SyncStatus, Validator,
};

use super::frame::{FrameRefusals, Refusal, RxFrame, protocol_id};
use super::queue::TxQueue;
use super::received::Received;
use super::time::Instant;
use crate::joint::{JointCommand, JointController, JointInput, JointOutput, JointStateReport, SensorSample};
use crate::link::{
    LockStatus, PhaseLock, PhaseLockConfig, PhaseLockError, SyncEdge, SyncSample, SyncWatch, TickPlan,
    command_from_wire, emergency_frame, fault_latched, heartbeat_frame, params, state_frame_with, sync_lost_frame,
};

/// Frames a joint can have waiting for the driver: a cycle produces at most STATE, one EMCY of a
/// fault, the SYNC_LOST EMCY, a heartbeat and a parameter response.
pub const JOINT_TX_QUEUE: usize = 8;
/// Parameter requests waiting for a tick (a tool sends one and waits for its response).
pub const PARAM_QUEUE: usize = 2;

/// How a joint node is set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JointNodeConfig {
    /// Node id on the bus (1..=15).
    pub node_id: u8,
    /// The tick timer's clock (Hz): the phase lock counts in its periods.
    pub timer_hz: u32,
    /// A source silent this long is forgotten by the validator (µs).
    pub forget_after_us: u64,
    /// Cycles without SYNC before `SYNC_LOST` (the `SYNC_TIMEOUT` parameter's default).
    pub sync_timeout_cycles: u16,
}

impl JointNodeConfig {
    /// The protocol's defaults for node `node_id` on an STM32G474 (170 MHz tick timer).
    pub const fn protocol(node_id: u8) -> Self {
        Self {
            node_id,
            timer_hz: 170_000_000,
            forget_after_us: Validator::DEFAULT_FORGET_AFTER_US,
            sync_timeout_cycles: SYNC_TIMEOUT_CYCLES,
        }
    }
}

/// Why a joint node cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointNodeError {
    /// The node id is not a joint's (1..=15).
    NodeId(u8),
    /// The phase lock's configuration is invalid for this timer clock.
    PhaseLock(PhaseLockError),
}

/// What the joint node counted (wrapping).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JointNodeStats {
    /// Frames refused before the codec, by kind.
    pub refused: FrameRefusals,
    /// Valid frames for another node.
    pub not_for_this_node: u32,
    /// SYNCs taken.
    pub syncs: u32,
    /// Commands the ticks applied (released by SYNC).
    pub commands_applied: u32,
    /// Parameter requests answered.
    pub param_responses: u32,
    /// Parameter requests dropped (the queue was full).
    pub param_dropped: u32,
    /// STATE frames produced.
    pub states: u32,
    /// EMCY frames of latched faults produced.
    pub fault_emergencies: u32,
    /// `SYNC_LOST` EMCY frames produced.
    pub sync_lost_emergencies: u32,
    /// Heartbeats produced.
    pub heartbeats: u32,
    /// Emergency stops from the master (EMCY of node 0) received.
    pub master_emergencies: u32,
    /// Configurations stored (Save requests that the driver completed).
    pub saves: u32,
    /// Frames the CAN controller's receive FIFO lost (reported by the driver).
    pub rx_overruns: u32,
    /// Times the CAN controller was bus-off (reported by the driver).
    pub bus_off: u32,
}

/// What the driver's CAN controller reports to the node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerEvent {
    /// The receive FIFO overflowed: `lost` frames are gone.
    RxOverrun {
        /// Frames lost.
        lost: u32,
    },
    /// The controller was bus-off and is back on the bus.
    BusOffRecovered,
}

/// A request to store the configuration, for the driver's non-volatile store: the driver
/// writes it (outside the tick: a flash page erase takes milliseconds) and reports the result
/// with [`JointNode::handle_save_done`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaveRequest {
    /// The node id.
    pub node_id: u8,
    /// The configuration to store.
    pub config: crate::joint::JointConfig,
    /// The SYNC timeout in cycles (the `SYNC_TIMEOUT` parameter).
    pub sync_timeout_cycles: u16,
}

/// What one tick did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickInfo {
    /// The phase lock's plan: this tick's place in the cycle, its cycle, the next timer period
    /// (counts) and the lock state.
    pub plan: TickPlan,
    /// A command released by SYNC was applied at this tick.
    pub command_applied: bool,
    /// SYNC loss raised or cleared at this cycle (phase 0 only).
    pub sync_edge: SyncEdge,
}

/// The joint's outputs to its power stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointOutputs {
    /// Motor torque command τ_m (N m, gear-reflected); 0 whenever the amplifier is off.
    pub tau_m_nm: f32,
    /// The amplifier may drive the motor.
    pub amplifier_on: bool,
    /// The holding brake is told to engage (it is closed once the amplifier is off).
    pub brake_engaged: bool,
}

#[derive(Clone, Copy, Debug)]
struct PendingSync {
    cycle: u16,
    sof: Instant,
    released: Option<JointCommand>,
}

/// One joint node.
#[derive(Clone, Debug)]
pub struct JointNode {
    id: u8,
    timer_hz: u32,
    ctl: JointController,
    validator: Validator,
    rx: CommandRx,
    lock: PhaseLock,
    watch: SyncWatch,
    pending: Option<PendingSync>,
    params: Deque<ParamRequest, PARAM_QUEUE>,
    tx: TxQueue<JOINT_TX_QUEUE>,
    synced: bool,
    ticks: u32,
    out: JointOutput,
    stats: JointNodeStats,
    save: Option<(ParamRequest, bool)>,
    overrun_pending: u32,
}

impl JointNode {
    /// A node running `ctl`, in NoSync, nothing received.
    pub fn new(cfg: JointNodeConfig, ctl: JointController) -> Result<Self, JointNodeError> {
        if !(1..=MAX_JOINTS).contains(&cfg.node_id) {
            return Err(JointNodeError::NodeId(cfg.node_id));
        }
        let lock = PhaseLock::new(PhaseLockConfig::protocol(cfg.timer_hz)).map_err(JointNodeError::PhaseLock)?;
        Ok(Self {
            id: cfg.node_id,
            timer_hz: cfg.timer_hz,
            ctl,
            validator: Validator::new(cfg.forget_after_us),
            rx: CommandRx::new(cfg.node_id),
            lock,
            watch: SyncWatch::new(cfg.sync_timeout_cycles),
            pending: None,
            params: Deque::new(),
            tx: TxQueue::new(),
            synced: false,
            ticks: 0,
            out: JointOutput::default(),
            stats: JointNodeStats::default(),
            save: None,
            overrun_pending: 0,
        })
    }

    /// The node id.
    pub fn id(&self) -> u8 {
        self.id
    }

    /// Takes one received frame at `now`.
    pub fn handle_frame(&mut self, now: Instant, f: &RxFrame<'_>) -> Received {
        let id = match protocol_id(f, &mut self.stats.refused) {
            Ok(id) => id,
            Err(r) => return Received::Refused(r),
        };
        // A joint listens to the master only (its acceptance filter would pass nothing else);
        // an identifier outside the plan goes to the validator, which counts it.
        if MessageId::from_raw(id).is_some_and(|m| !m.from_master()) {
            self.stats.not_for_this_node = self.stats.not_for_this_node.wrapping_add(1);
            return Received::NotForThisNode;
        }
        let msg = match self.validator.accept(now.as_micros(), id, f.data) {
            Ok(m) => m,
            Err(r) => return Received::Refused(Refusal::Wire(r)),
        };
        match msg {
            Message::Sync(s) => {
                let released = self.rx.command_for(s.cycle).ok().map(|c| command_from_wire(&c));
                self.pending = Some(PendingSync {
                    cycle: s.cycle,
                    sof: f.sof,
                    released,
                });
                self.stats.syncs = self.stats.syncs.wrapping_add(1);
                Received::Sync { cycle: s.cycle }
            }
            Message::ParamRequest { node, req } if node == self.id => {
                if self.params.push_back(req).is_err() {
                    self.stats.param_dropped = self.stats.param_dropped.wrapping_add(1);
                }
                Received::Parameter
            }
            Message::Emergency { node, emcy } => {
                self.stats.master_emergencies = self.stats.master_emergencies.wrapping_add(1);
                Received::Emergency { node, code: emcy.code }
            }
            Message::Heartbeat { node, .. } => Received::Heartbeat { node },
            m @ (Message::Command { .. } | Message::Gains { .. }) => {
                self.rx.handle(&m);
                Received::Command
            }
            _ => {
                self.stats.not_for_this_node = self.stats.not_for_this_node.wrapping_add(1);
                Received::NotForThisNode
            }
        }
    }

    /// One tick at `now` with the sensor sample taken at its start.
    pub fn handle_tick(&mut self, now: Instant, sample: SensorSample) -> TickInfo {
        let pending = self.pending.take();
        let sync = pending.map(|p| SyncSample {
            cycle: p.cycle,
            age_counts: self.counts(now.nanos_since(p.sof)),
        });
        let plan = self.lock.tick(sync);
        // The command SYNC released applies at the first tick after it (phase 0 when locked).
        let command = pending.and_then(|p| p.released);
        let was = self.ctl.node_state();
        self.out = self.ctl.tick(&JointInput {
            now: self.ticks,
            sample,
            command,
        });
        self.ticks = self.ticks.wrapping_add(1);
        if command.is_some() {
            self.stats.commands_applied = self.stats.commands_applied.wrapping_add(1);
        }
        if fault_latched(was, &self.out.report) {
            self.tx.push(emergency_frame(self.id, &self.out.report, plan.cycle));
            self.stats.fault_emergencies = self.stats.fault_emergencies.wrapping_add(1);
        }
        // One parameter request per tick, after the control output: a read is a lookup; a write
        // (motor off only) validates the whole configuration (`crate::link::params`).
        if let Some(req) = self.params.pop_front() {
            if req.op == ParamOp::Save {
                self.request_save(req);
            } else {
                let cycle_s = CYCLE_US as f32 * 1e-6;
                let resp = params::serve(self.id, &mut self.ctl, &mut self.watch, cycle_s, &req);
                self.respond(&resp);
            }
        }
        // A receive FIFO overrun is reported once per cycle at most (phase 0), with the count.
        if plan.index == 0 && self.overrun_pending > 0 {
            let lost = core::mem::take(&mut self.overrun_pending);
            self.notice(FaultCode::NOTICE_RX_OVERRUN, plan.cycle, lost as f32);
        }
        self.synced |= pending.is_some();
        let mut sync_edge = SyncEdge::None;
        // STATE(n) right after the phase-0 tick of cycle n, with its sample (docs/protocol.md,
        // "One cycle"); the SYNC watch counts the cycles without SYNC.
        if plan.index == 0 {
            let synced = core::mem::take(&mut self.synced);
            sync_edge = self.watch.cycle(synced);
            let report = *self.ctl.report();
            let notice = self.watch.lost().then_some(FaultCode::SYNC_LOST);
            self.tx.push(state_frame_with(self.id, &report, plan.cycle, notice));
            self.stats.states = self.stats.states.wrapping_add(1);
            if sync_edge == SyncEdge::Lost {
                self.tx.push(sync_lost_frame(
                    self.id,
                    &report,
                    plan.cycle,
                    self.watch.missing_cycles(),
                ));
                self.stats.sync_lost_emergencies = self.stats.sync_lost_emergencies.wrapping_add(1);
            }
            // Outside the cyclic exchange (no SYNC this cycle) only: staggered by node id.
            if !synced && heartbeat_due(self.id, plan.cycle) {
                let status = if self.watch.seen() {
                    SyncStatus::FreeRunning
                } else {
                    SyncStatus::NoSync
                };
                self.tx
                    .push(heartbeat_frame(self.id, &report, status, self.uptime_ms()));
                self.stats.heartbeats = self.stats.heartbeats.wrapping_add(1);
            }
        }
        TickInfo {
            plan,
            command_applied: command.is_some(),
            sync_edge,
        }
    }

    /// The next frame for the bus.
    pub fn poll_transmit(&mut self) -> Option<Frame> {
        self.tx.pop()
    }

    /// The node has started: its boot notice (EMCY `NOTICE_BOOT`) with the board's reset cause
    /// code, so the master and a monitor see a restart and why (a watchdog reset, say).
    pub fn report_boot(&mut self, reset_cause: u8) {
        self.notice(FaultCode::NOTICE_BOOT, 0, f32::from(reset_cause));
    }

    /// What the CAN controller reports: counted, and on the bus as a notice (a receive overrun
    /// at the next cycle start with the frames lost, a bus-off recovery at once).
    pub fn handle_controller(&mut self, e: ControllerEvent) {
        match e {
            ControllerEvent::RxOverrun { lost } => {
                self.stats.rx_overruns = self.stats.rx_overruns.wrapping_add(lost);
                self.overrun_pending = self.overrun_pending.saturating_add(lost);
            }
            ControllerEvent::BusOffRecovered => {
                self.stats.bus_off = self.stats.bus_off.wrapping_add(1);
                self.notice(
                    FaultCode::BUS_OFF_RECOVERED,
                    self.lock.status_cycle(),
                    self.stats.bus_off as f32,
                );
            }
        }
    }

    /// A Save request waiting for the driver's store (taken once).
    pub fn poll_save(&mut self) -> Option<SaveRequest> {
        let (_, taken) = self.save.as_mut()?;
        if *taken {
            return None;
        }
        *taken = true;
        Some(SaveRequest {
            node_id: self.id,
            config: *self.ctl.config(),
            sync_timeout_cycles: self.watch.timeout_cycles(),
        })
    }

    /// The driver's store finished the Save: `Ok(sequence number)` or `Err(())`; the response
    /// goes out.
    pub fn handle_save_done(&mut self, result: Result<u32, ()>) {
        let Some((req, _)) = self.save.take() else { return };
        let (status, value) = match result {
            Ok(seq) => {
                self.stats.saves = self.stats.saves.wrapping_add(1);
                (ParamStatus::Ok, seq as f32)
            }
            Err(()) => (ParamStatus::StorageFailed, f32::NAN),
        };
        self.respond(&ParamResponse {
            seq: req.seq,
            op: req.op,
            status,
            param: req.param,
            value,
        });
    }

    fn request_save(&mut self, req: ParamRequest) {
        let refuse = |status| ParamResponse {
            seq: req.seq,
            op: req.op,
            status,
            param: req.param,
            value: f32::NAN,
        };
        if self.ctl.node_state().motor_on() || self.ctl.node_state() == crate::joint::NodeState::Fault {
            self.respond(&refuse(ParamStatus::NotAllowedInState));
        } else if self.save.is_some() {
            // One store at a time: the tool asks again.
            self.respond(&refuse(ParamStatus::NotAllowedInState));
        } else {
            self.save = Some((req, false));
        }
    }

    fn respond(&mut self, resp: &ParamResponse) {
        self.tx.push(params::response_frame(self.id, resp));
        self.stats.param_responses = self.stats.param_responses.wrapping_add(1);
    }

    fn notice(&mut self, code: FaultCode, cycle: u16, value: f32) {
        let report = *self.ctl.report();
        self.tx.push(
            Message::Emergency {
                node: self.id,
                emcy: Emergency {
                    code,
                    state: report.node_state,
                    cycle,
                    value,
                },
            }
            .encode(),
        );
    }

    /// The outputs of the last tick.
    pub fn poll_output(&self) -> JointOutputs {
        JointOutputs {
            tau_m_nm: self.out.tau_m_nm,
            amplifier_on: self.out.amplifier_on,
            brake_engaged: self.out.brake_engaged,
        }
    }

    /// The joint tier's output of the last tick (for recorders).
    pub fn output(&self) -> &JointOutput {
        &self.out
    }

    /// The joint tier's report of the last tick.
    pub fn report(&self) -> &JointStateReport {
        self.ctl.report()
    }

    /// The joint tier (configuration, state).
    pub fn controller(&self) -> &JointController {
        &self.ctl
    }

    /// The node's counters.
    pub fn stats(&self) -> &JointNodeStats {
        &self.stats
    }

    /// The wire validator's counters (accepted, refused by reason, stale).
    pub fn wire_counters(&self) -> &RxCounters {
        self.validator.counters()
    }

    /// Frames queued and dropped by the transmit queue.
    pub fn tx_counts(&self) -> (u32, u32) {
        (self.tx.queued(), self.tx.overflow())
    }

    /// The phase lock's state.
    pub fn lock_status(&self) -> LockStatus {
        self.lock.status()
    }

    /// The phase lock (its counters).
    pub fn phase_lock(&self) -> &PhaseLock {
        &self.lock
    }

    /// The SYNC watch.
    pub fn sync_watch(&self) -> &SyncWatch {
        &self.watch
    }

    /// Ticks run.
    pub fn ticks(&self) -> u32 {
        self.ticks
    }

    fn uptime_ms(&self) -> u32 {
        let per_ms = (self.ctl.config().rate_hz / 1000.0) as u32;
        self.ticks.checked_div(per_ms).unwrap_or(0)
    }

    /// Nanoseconds in tick-timer counts (saturating).
    fn counts(&self, ns: u64) -> u32 {
        let c = ns.saturating_mul(u64::from(self.timer_hz)) / 1_000_000_000;
        u32::try_from(c).unwrap_or(u32::MAX)
    }
}
