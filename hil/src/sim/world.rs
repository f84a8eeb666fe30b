//! The in-process world: the elastic plant, N joint tiers and the Cartesian task, stepped by a
//! virtual clock (quinn-style: nothing reads the wall clock, the same inputs give the same run).
//!
//! ```text
//!  joint tick k (3 kHz), t_k = k / joint_hz, cycle n = k / ratio:
//!    if k % ratio == 0:  Cartesian tick (1 kHz) on STATE(n): the joint reports of the phase-0
//!                        tick k − ratio (the previous cycle's start)
//!                        → one JointCommand per joint (COMMAND(n + 1), decoded, applied now)
//!    every joint:        JointController::tick(sensor sample of t_k, command) → τ_m, report
//!    if k % ratio == 0:  these reports are STATE(n + 1), sent right after the phase-0 tick
//!    plant:              set_commands(τ_m); step() to t_{k+1}
//! ```
//!
//! This is the bus's cycle (`docs/protocol.md`, "One cycle"): SYNC(c) releases COMMAND(c) at
//! phase 0, each joint replies STATE(c) with the sample of that tick, the master's task runs on
//! STATE(c) while the joints tick phases 1 and 2, and its COMMAND(c + 1) applies at the next
//! phase 0: the task's input is one cycle (1 ms) old when its command applies, as on a real 1 / 5
//! Mbit/s bus, where the states alone take 560 µs of the cycle.
//!
//! The joint tiers and the task exchange their commands and reports through the fieldbus codec
//! (`firmware::link::loopback`: encoded into frames and decoded, so quantised exactly as on a
//! bus, with the master's choice of command or gains frame); the bus itself (SocketCAN, timing,
//! faults) comes in with the HIL runs.

use firmware::cartesian::{CartesianOutput, CartesianTask, JointFeedback};
use firmware::joint::{JointCommand, JointController, JointInput, JointStateReport, NodeState, SensorSample};
use firmware::link::{CommandLoopback, commands_of_output, through_wire_reports};
use host_sim::plant::{MotorCommand, Plant, PlantError};

/// A fault active in a time window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActiveFault {
    /// The joint's samples are invalid (encoder dropout).
    SensorDropout {
        /// Joint index (0-based).
        joint: usize,
    },
    /// No command reaches any joint.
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

/// The world of an N-joint arm.
pub struct World<const N: usize> {
    /// The plant.
    pub plant: Plant<N>,
    /// One joint tier per joint.
    pub joints: Vec<JointController>,
    /// The Cartesian task.
    pub task: CartesianTask<N>,
    /// Joint ticks per Cartesian tick.
    pub ratio: u64,
    /// The virtual clock, in joint ticks.
    pub now: u64,
    /// The latest joint reports.
    pub reports: [JointStateReport; N],
    /// The joint reports of the last phase-0 tick: the STATE frames of the current cycle, what
    /// the next Cartesian tick reads.
    pub cycle_reports: [JointStateReport; N],
    /// The last Cartesian output.
    pub last_output: Option<CartesianOutput<N>>,
    /// Injected faults.
    pub faults: Vec<FaultWindow>,
    cycle: u16,
    brakes_on: bool,
    link: CommandLoopback<N>,
}

impl<const N: usize> World<N> {
    /// Assembles a world; the plant's brakes hold the motors until every joint is enabled.
    pub fn new(mut plant: Plant<N>, joints: Vec<JointController>, task: CartesianTask<N>, ratio: u64) -> Self {
        plant.set_brakes([true; N]);
        Self {
            plant,
            joints,
            task,
            ratio: ratio.max(1),
            now: 0,
            reports: [JointStateReport::default(); N],
            cycle_reports: [JointStateReport::default(); N],
            last_output: None,
            faults: Vec::new(),
            cycle: 0,
            brakes_on: true,
            link: CommandLoopback::new(),
        }
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.plant.time()
    }

    /// True at the joint tick that starts a Cartesian period.
    pub fn at_cartesian_tick(&self) -> bool {
        self.now.is_multiple_of(self.ratio)
    }

    /// The joint reports as the Cartesian task's feedback, unquantised (the tick itself uses
    /// them through the codec).
    pub fn feedback(&self) -> [JointFeedback; N] {
        core::array::from_fn(|i| {
            let r = &self.reports[i];
            JointFeedback {
                health: r.node_state,
                theta_rad: r.theta_rad,
                theta_dot_rad_s: r.theta_dot_rad_s,
                tau_nm: r.tau_nm,
                tau_dot_nm_s: r.tau_dot_nm_s,
            }
        })
    }

    fn fault_active(&self, f: ActiveFault, t: f64) -> bool {
        self.faults.iter().any(|w| w.fault == f && t >= w.from_s && t < w.to_s)
    }

    /// One joint tick (and the Cartesian tick when due).
    pub fn step(&mut self) -> Result<(), WorldError> {
        let t = self.time();
        let phase0 = self.at_cartesian_tick();
        let commands: Option<[Option<JointCommand>; N]> = if phase0 {
            // STATE(n) (sampled at the last phase 0) and COMMAND(n + 1) pass through the fieldbus
            // codec (quantised), as in a HIL run.
            let fb = through_wire_reports(&self.cycle_reports, self.cycle);
            let out = self.task.tick(&fb);
            self.last_output = Some(out);
            self.cycle = self.cycle.wrapping_add(1);
            let cmds: [JointCommand; N] = commands_of_output(self.cycle, &out);
            Some(self.link.commands(self.cycle, &cmds))
        } else {
            None
        };
        let deliver = commands.filter(|_| !self.fault_active(ActiveFault::DropCommands, t));
        let samples = self.plant.sample();
        let mut tau_m = [MotorCommand::default(); N];
        for i in 0..N {
            let s = &samples[i];
            let dropout = self.fault_active(ActiveFault::SensorDropout { joint: i }, t);
            let sample = SensorSample {
                theta_rad: if dropout { f32::NAN } else { s.theta as f32 },
                tau_nm: s.tau as f32,
                q_link_rad: s.link_position().map(|q| q as f32),
                theta_valid: !dropout,
                tau_valid: true,
            };
            let input = JointInput {
                now: self.now as u32,
                sample,
                command: deliver.and_then(|c| c[i]),
            };
            let Some(j) = self.joints.get_mut(i) else {
                continue;
            };
            let out = j.tick(&input);
            tau_m[i] = MotorCommand {
                tau_m: out.tau_m_nm as f64,
            };
            self.reports[i] = out.report;
        }
        if phase0 {
            self.cycle_reports = self.reports;
        }
        if self.brakes_on && self.reports.iter().all(|r| r.node_state == NodeState::Enabled) {
            self.plant.set_brakes([false; N]);
            self.brakes_on = false;
        }
        self.plant.set_commands(&tau_m).map_err(WorldError::Plant)?;
        self.plant.step().map_err(WorldError::Plant)?;
        self.now += 1;
        Ok(())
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
        !self.brakes_on
    }
}
