//! The in-process world: the elastic plant, N joint nodes and the master node on a CAN FD bus
//! model, stepped by a virtual clock (quinn-style: nothing reads the wall clock, the same inputs
//! give the same run). The nodes are the firmware's own (`firmware::node`), the same machines the
//! boards and the HIL processes drive; the world only moves frames, samples and torques.
//!
//! ```text
//!  node clock T = t_sim + 1 ms (so that SYNC(1) precedes the first tick)
//!  cycle c:  T_sync(c) = c ms − 70 µs           master: SYNC(c)            (handle_cycle_start)
//!            T_0(c)    = c ms                   joint ticks 3(c−1): phase 0, COMMAND(c) applied,
//!                                               STATE(c) queued            (handle_tick)
//!            T_sync(c) + 700 µs                 master: task on STATE(c), COMMAND(c + 1) queued
//!                                                                          (handle_task)
//!            T_0(c) + 333 µs, + 667 µs          joint ticks, phases 1 and 2
//!  between:  the bus model carries the frames: arbitration, bit times, retransmission; each
//!            receiver's handle_frame at the frame's end, stamped with its start of frame
//! ```
//!
//! This is the protocol's cycle (`docs/protocol.md`, "One cycle", `shared_model::wire::schedule`)
//! on a bus that behaves like one: a controller configuration that loses frames loses them here.

use std::collections::VecDeque;

use firmware::joint::SensorSample;
use firmware::node::{Instant, JointNode, MasterNode};
use host_sim::plant::{MotorCommand, Plant, PlantError};
use host_sim::power_stage::PowerStage;
use shared_model::wire::schedule::{PHASE0_OFFSET_US, TASK_START_US};

use crate::bus::faults::is_command_frame;
use crate::bus::model::{BusEvent, BusFrame, CanFdBus, ControllerConfig};

/// A fault active in a time window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActiveFault {
    /// The joint's samples are invalid (encoder dropout).
    SensorDropout {
        /// Joint index (0-based).
        joint: usize,
    },
    /// No command or gains frame reaches any joint (the bus delivers them; the joints' receive
    /// path loses them).
    DropCommands,
}

/// A fault and its window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultWindow {
    /// The fault.
    pub fault: ActiveFault,
    /// Start (s).
    pub from_s: f64,
    /// End (s).
    pub to_s: f64,
}

/// Why the world stopped.
#[derive(Debug)]
pub enum WorldError {
    /// The plant diverged or refused a command.
    Plant(PlantError),
}

impl std::fmt::Display for WorldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Plant(e) => write!(f, "plant: {e}"),
        }
    }
}

impl std::error::Error for WorldError {}

/// The node clock's origin in sim time: T = t + 1 ms.
const ORIGIN_NS: u64 = 1_000_000;
const CYCLE_NS: u64 = 1_000_000;

/// Node time (ns) of joint tick `k` with `ratio` ticks per 1 ms cycle: exact at every cycle
/// start (tick 3c at c ms), rounded down between.
pub fn tick_ns(k: u64, ratio: u64) -> u64 {
    ORIGIN_NS + k * CYCLE_NS / ratio.max(1)
}

/// The bus as the world configures it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldBus {
    /// The bus model's configuration.
    pub bus: crate::bus::model::BusConfig,
    /// Every node's controller.
    pub controller: ControllerConfig,
    /// Keep the timeline of the first this many cycles (0: none).
    pub timeline_cycles: u64,
}

impl Default for WorldBus {
    fn default() -> Self {
        Self {
            bus: crate::bus::model::BusConfig::ARM,
            controller: ControllerConfig::BOARD,
            timeline_cycles: 200,
        }
    }
}

/// Per-cycle facts of the bus, for every cycle of the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CycleTiming {
    /// The cycle.
    pub cycle: u16,
    /// STATE(c) frames that reached the master before its task.
    pub states_in_time: u8,
    /// When the last of them ended, after SYNC(c)'s start of frame (ns; 0 if none).
    pub last_state_ns: u64,
}

/// The world of an N-joint arm.
pub struct World<const N: usize> {
    /// The plant.
    pub plant: Plant<N>,
    /// One joint node per joint (node i + 1).
    pub joints: Vec<JointNode>,
    /// The master node with the Cartesian task.
    pub master: MasterNode<N>,
    /// The bus model.
    pub bus: CanFdBus,
    /// Joint ticks per Cartesian cycle.
    pub ratio: u64,
    /// The virtual clock, in joint ticks.
    pub now: u64,
    /// Injected faults.
    pub faults: Vec<FaultWindow>,
    /// The joints' power stages and brakes (as the HIL's simulator applies them).
    pub stage: PowerStage,
    /// Per-cycle bus timing (every cycle).
    pub cycles: Vec<CycleTiming>,
    /// The bus timeline kept (the first `timeline_cycles` cycles).
    pub timeline: Vec<BusEvent>,
    timeline_cycles: u64,
    joint_ctl: Vec<usize>,
    master_ctl: usize,
    next_sync: u64,
    next_task: u64,
    sync_sof: VecDeque<(u16, u64)>,
    last_rx_at_master: u64,
    tx_refused: u64,
}

impl<const N: usize> World<N> {
    /// Assembles a world: the plant's brakes hold the motors until every joint is enabled.
    pub fn new(plant: Plant<N>, joints: Vec<JointNode>, master: MasterNode<N>, ratio: u64, bus: WorldBus) -> Self {
        let mut model = CanFdBus::new(bus.bus);
        let master_ctl = model.add_controller(bus.controller);
        let joint_ctl = (0..joints.len())
            .map(|_| model.add_controller(bus.controller))
            .collect();
        let ratio = ratio.max(1);
        let stage = PowerStage::new(N, true, u32::MAX);
        Self {
            plant,
            joints,
            master,
            bus: model,
            ratio,
            now: 0,
            faults: Vec::new(),
            stage,
            cycles: Vec::new(),
            timeline: Vec::new(),
            timeline_cycles: bus.timeline_cycles,
            joint_ctl,
            master_ctl,
            // The first task (cycle 0) and SYNC(1) precede tick 0.
            next_task: ORIGIN_NS + u64::from(TASK_START_US) * 1000 - u64::from(PHASE0_OFFSET_US) * 1000 - CYCLE_NS,
            next_sync: ORIGIN_NS - u64::from(PHASE0_OFFSET_US) * 1000,
            sync_sof: VecDeque::new(),
            last_rx_at_master: 0,
            tx_refused: 0,
        }
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.plant.time()
    }

    /// True at the joint tick that starts a Cartesian cycle (phase 0).
    pub fn at_cartesian_tick(&self) -> bool {
        self.now.is_multiple_of(self.ratio)
    }

    /// Frames the nodes could not queue on their controllers (every Tx buffer busy).
    pub fn tx_refused(&self) -> u64 {
        self.tx_refused
    }

    fn fault_active(&self, f: ActiveFault, t: f64) -> bool {
        self.faults.iter().any(|w| w.fault == f && t >= w.from_s && t < w.to_s)
    }

    /// Node time (ns) of joint tick k.
    fn tick_time(&self, k: u64) -> u64 {
        tick_ns(k, self.ratio)
    }

    /// One joint tick and everything on the bus until the next; `before_task` runs right before
    /// each master task (the scenario's timeline: commands to the task).
    pub fn step_with(&mut self, before_task: &mut dyn FnMut(&mut MasterNode<N>, f64)) -> Result<(), WorldError> {
        let t = self.time();
        let t_k = self.tick_time(self.now);
        self.run_bus_until(t_k, before_task);
        // The joints' tick k.
        let samples = self.plant.sample();
        let mut fresh = [false; N];
        for (i, s) in samples.iter().enumerate() {
            let dropout = self.fault_active(ActiveFault::SensorDropout { joint: i }, t);
            let sample = SensorSample {
                theta_rad: if dropout { f32::NAN } else { s.theta as f32 },
                tau_nm: s.tau as f32,
                q_link_rad: s.link_position().map(|q| q as f32),
                theta_valid: !dropout,
                tau_valid: true,
            };
            let Some(node) = self.joints.get_mut(i) else { continue };
            node.handle_tick(Instant::from_nanos(t_k), sample);
            let out = node.poll_output();
            self.stage.take(
                i,
                f64::from(out.tau_m_nm),
                out.brake_engaged && !out.amplifier_on,
                &mut fresh,
            );
            while let Some(f) = node.poll_transmit() {
                if self.bus.submit(t_k, self.joint_ctl[i], BusFrame::fd(&f)).is_err() {
                    self.tx_refused += 1;
                }
            }
        }
        self.stage.end_tick(self.now, &fresh);
        let commands: [MotorCommand; N] = core::array::from_fn(|i| self.stage.commands()[i]);
        let brakes: [bool; N] = core::array::from_fn(|i| self.stage.brakes()[i]);
        self.plant.set_brakes(brakes);
        self.plant.set_commands(&commands).map_err(WorldError::Plant)?;
        self.plant.step().map_err(WorldError::Plant)?;
        self.now += 1;
        Ok(())
    }

    /// [`Self::step_with`] without a timeline.
    pub fn step(&mut self) -> Result<(), WorldError> {
        self.step_with(&mut |_, _| {})
    }

    /// The master's timers and the bus, up to (not including) node time `until`.
    fn run_bus_until(&mut self, until: u64, before_task: &mut dyn FnMut(&mut MasterNode<N>, f64)) {
        loop {
            let bus_next = self.bus.next_event();
            let timer = self.next_sync.min(self.next_task);
            let next = bus_next.map_or(timer, |b| b.min(timer));
            if next >= until {
                break;
            }
            if bus_next.is_some_and(|b| b <= timer) {
                self.bus.advance_to(next);
                self.deliver();
                continue;
            }
            // A master timer (the bus is brought up to it first, so what ended is in).
            self.bus.advance_to(next);
            self.deliver();
            let now = Instant::from_nanos(next);
            if self.next_task <= self.next_sync {
                let t_sim = next.saturating_sub(ORIGIN_NS) as f64 * 1e-9;
                self.note_cycle_states();
                before_task(&mut self.master, t_sim);
                self.master.handle_task(now);
                self.next_task += CYCLE_NS;
            } else {
                self.master.handle_cycle_start(now);
                self.sync_sof.push_back((self.master.cycle(), next));
                if self.sync_sof.len() > 4 {
                    self.sync_sof.pop_front();
                }
                self.next_sync += CYCLE_NS;
            }
            while let Some(f) = self.master.poll_transmit() {
                if self.bus.submit(next, self.master_ctl, BusFrame::fd(&f)).is_err() {
                    self.tx_refused += 1;
                }
            }
        }
        if self.timeline_cycles > 0 && u64::from(self.master.cycle()) > self.timeline_cycles {
            self.timeline.extend(self.bus.take_timeline());
            self.bus.keep_timeline(false);
            self.timeline_cycles = 0;
        }
    }

    /// Before the task of cycle c: which STATE(c) made it, and when the last one ended.
    fn note_cycle_states(&mut self) {
        let c = self.master.cycle();
        let heard = self.master.heard(c);
        let sof = self.sync_sof.iter().find(|(k, _)| *k == c).map(|(_, t)| *t);
        // The master hears only the joints' frames: the last one since SYNC(c) ended when the
        // cycle's replies were in.
        let last = sof.map_or(0, |s| self.last_rx_at_master.saturating_sub(s));
        self.cycles.push(CycleTiming {
            cycle: c,
            states_in_time: heard.count_ones() as u8,
            last_state_ns: last,
        });
    }

    fn deliver(&mut self) {
        let t = self.time();
        let drop_commands = self.fault_active(ActiveFault::DropCommands, t);
        let deliveries: Vec<_> = self.bus.take_deliveries().collect();
        for d in deliveries {
            let now = Instant::from_nanos(d.eof_ns);
            let rx = d.frame.as_rx(Instant::from_nanos(d.sof_ns));
            if d.to == self.master_ctl {
                self.last_rx_at_master = d.eof_ns;
                self.master.handle_frame(now, &rx);
            } else if let Some(j) = self.joint_ctl.iter().position(|&c| c == d.to) {
                if drop_commands && is_command_frame(d.frame.id) {
                    continue;
                }
                if let Some(node) = self.joints.get_mut(j) {
                    node.handle_frame(now, &rx);
                }
            }
        }
    }

    /// Runs joint ticks until the next Cartesian tick is due (one Cartesian period).
    pub fn step_cartesian_period(&mut self) -> Result<(), WorldError> {
        self.step()?;
        while !self.at_cartesian_tick() {
            self.step()?;
        }
        Ok(())
    }

    /// True once the brakes are released (every joint enabled).
    pub fn running(&self) -> bool {
        !self.stage.holding_at_start()
    }

    /// The bus timeline: what was kept, plus what the model still holds.
    pub fn bus_timeline(&self) -> Vec<BusEvent> {
        let mut v = self.timeline.clone();
        v.extend_from_slice(self.bus.timeline());
        v
    }

    /// The master's controller index on the bus.
    pub fn master_controller(&self) -> usize {
        self.master_ctl
    }

    /// Joint i's controller index on the bus.
    pub fn joint_controller(&self, i: usize) -> Option<usize> {
        self.joint_ctl.get(i).copied()
    }
}
