//! The joint node process: one or more `firmware::joint::JointController`s (3 kHz) on the host.
//! Sensor samples come from the plant over iceoryx2, motor torques go back the same way, and the
//! node talks to the Cartesian node over CAN FD (SocketCAN or the shared-memory bus).
//!
//! ```text
//!  lockstep, tick k (t_k = k·T), cycle c = k/3 + 1 at a cycle start (phase 0):
//!    wait sensors(k) ─▶ [k % 3 = 0: read frames until SYNC(c); command_for(c)]
//!    ─▶ tick every hosted joint ─▶ [k % 3 = 0: STATE(c) of each joint, the sample of this tick]
//!    ─▶ actuators(k) (τ_m, brake request), wake the plant
//! ```
//!
//! This is the bus's cycle and the in-process world's order (`hil::sim::world`): STATE(c) leaves
//! right after the phase-0 tick that applied COMMAND(c); the Cartesian node's task on it runs
//! while the joints tick phases 1 and 2, and its COMMAND(c + 1) applies at the next phase 0.
//!
//! Faults the node detects: the plant gone (no samples: the node ticks on its own clock with
//! invalid samples, the firmware latches its sensor fault, the node reports and exits), the master
//! gone (no SYNC: no commands, the firmware's watchdog holds the joint; after the SYNC timeout the
//! node reports `SYNC_LOST` in its states and one EMCY, and sends heartbeats while it stays out of
//! the cyclic exchange), the interface down.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use firmware::joint::{JointCommand, JointController, JointInput, NodeState, SensorSample};
use firmware::link::{
    SyncEdge, SyncWatch, command_from_wire, emergency_frame, fault_latched, heartbeat_frame, params, state_frame,
    state_frame_with, sync_lost_frame,
};
use host_sim::ipc::clock::{Lateness, monotonic_ns, sleep_until, try_realtime};
use host_sim::ipc::names::event;
use host_sim::ipc::payload::{control_flags, sensor_flags, valid};
use host_sim::ipc::ports::{Common, err, pubsub, send, wait_events};
use host_sim::ipc::{ActuatorFrame, MAX_JOINTS, Pacing, RunIpc, SensorFrame, Service};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use shared_model::wire::schedule::{SYNC_TIMEOUT_CYCLES, heartbeat_due};
use shared_model::wire::{CommandRx, FaultCode, Message, MessageId, ParamRequest, SyncStatus, Validator, decode};

use super::can::{CanPort, FaultCounts, RxFaults};
use super::spec::{NodeSpec, Role};
use super::status::{JointStatus, JointStatusEntry, joint_flags};
use crate::bus::TransportError;
use crate::scenario::{FaultKind, Scenario};
use crate::sim::build::build;

/// What happened to one joint during the run.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct JointOutcome {
    /// Joint (0-based).
    pub joint: usize,
    /// First tick in Hold, if any.
    pub hold_tick: Option<u64>,
    /// First tick of a controlled stop.
    pub stop_tick: Option<u64>,
    /// First tick in Fault and the firmware fault code.
    pub fault: Option<(u64, String)>,
    /// The state at the end.
    pub final_state: String,
    /// Largest |τ_m| (N m).
    pub max_tau_m: f32,
    /// Largest |τ_m(k) − τ_m(k−1)| while the joint was enabled (N m).
    pub max_tau_m_step: f32,
    /// Commands the joint tier rejected.
    pub rejected_commands: u32,
    /// Watchdog trips.
    pub watchdog_trips: u32,
}

/// The joint process's end-of-run report.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct JointReport {
    /// Process index.
    pub process: u32,
    /// Ticks run.
    pub ticks: u64,
    /// Why it ended.
    pub end: String,
    /// Tick at which the plant was found gone.
    pub plant_lost_tick: Option<u64>,
    /// Tick at which SYNC was first found missing.
    pub sync_missing_tick: Option<u64>,
    /// Tick at which `SYNC_LOST` was first raised (SYNC missing for the SYNC timeout).
    pub sync_lost_tick: Option<u64>,
    /// `SYNC_LOST` EMCY frames sent.
    pub sync_lost_emcy: u32,
    /// Heartbeats sent (only outside the cyclic exchange).
    pub heartbeats: u32,
    /// Parameter requests answered.
    pub param_responses: u32,
    /// Tick at which the interface was found down, and the error.
    pub bus_down: Option<(u64, String)>,
    /// Per joint.
    pub joints: Vec<JointOutcome>,
    /// Validator: accepted, refused, stale.
    pub rx: [u32; 3],
    /// Refusals by kind: unknown id, bad length, bad version, decode error.
    pub rx_refused: [u32; 4],
    /// Injected bus faults.
    pub fault_counts: FaultCounts,
    /// Real time: lateness of the ticks.
    pub lateness: Lateness,
    /// Real time: samples the node never saw (skipped ticks).
    pub skipped_samples: u64,
    /// Warnings.
    pub warnings: Vec<String>,
}

enum Wait {
    Sample(Box<SensorFrame>),
    End,
    PlantLost,
    Stop,
}

fn sample_of(s: &host_sim::ipc::SensorSample) -> SensorSample {
    SensorSample {
        theta_rad: s.theta as f32,
        tau_nm: s.tau as f32,
        q_link_rad: (s.valid & valid::LINK != 0).then_some(s.q_link as f32),
        theta_valid: s.valid & valid::THETA != 0,
        tau_valid: s.valid & valid::TAU != 0,
    }
}

fn invalid_sample() -> SensorSample {
    SensorSample {
        theta_rad: f32::NAN,
        tau_nm: f32::NAN,
        q_link_rad: None,
        theta_valid: false,
        tau_valid: false,
    }
}

/// Runs a joint process (dispatches on the preset's joint count).
pub fn run(spec: &NodeSpec, stop: &AtomicBool) -> Result<JointReport, String> {
    let scenario = crate::scenario::load(&spec.scenario).map_err(|e| e.to_string())?;
    match crate::scenario::validate::joint_count(&scenario.preset) {
        Some(7) => run_n::<7>(spec, &scenario, stop),
        Some(2) => run_n::<2>(spec, &scenario, stop),
        Some(1) => run_n::<1>(spec, &scenario, stop),
        _ => Err(format!("unsupported preset {}", scenario.preset)),
    }
}

struct Node {
    joint: usize,
    ctl: JointController,
    rx: CommandRx,
    outcome: JointOutcome,
    last_tau: f32,
    cycles_without_command: u32,
    commanded: bool,
}

struct Io {
    spec: NodeSpec,
    common: Common,
    port: CanPort,
    validator: Validator,
    faults: RxFaults,
    report: JointReport,
    bus_ok: bool,
    /// Parameter requests to hosted joints, answered after the tick (node, request).
    param_requests: Vec<(u8, ParamRequest)>,
}

impl Io {
    /// Handles one raw frame from the master at receiver time `now_us`, sim time `t`.
    fn handle(&mut self, nodes: &mut [Node], now_us: u64, t: f64, f: shared_model::wire::Frame) -> Option<u16> {
        let f = self.faults.filter(now_us, t, f)?;
        self.accept(nodes, now_us, f)
    }

    fn accept(&mut self, nodes: &mut [Node], now_us: u64, f: shared_model::wire::Frame) -> Option<u16> {
        match self.validator.accept(now_us, f.id, f.payload()) {
            Ok(Message::Sync(s)) => Some(s.cycle),
            Ok(Message::ParamRequest { node, req }) => {
                if nodes.iter().any(|n| n.joint + 1 == usize::from(node)) {
                    self.param_requests.push((node, req));
                }
                None
            }
            Ok(msg) => {
                nodes.iter_mut().for_each(|n| n.rx.handle(&msg));
                None
            }
            Err(_) => None,
        }
    }

    fn deliver_due(&mut self, nodes: &mut [Node], now_us: u64) -> Option<u16> {
        let mut sync = None;
        for f in self.faults.due(now_us) {
            if let Some(c) = self.accept(nodes, now_us, f) {
                sync = Some(c);
            }
        }
        sync
    }

    fn bus_error(&mut self, k: u64, e: &TransportError) {
        if self.bus_ok {
            self.bus_ok = false;
            let detail = std::error::Error::source(e).map_or_else(|| e.to_string(), |s| format!("{e}: {s}"));
            let msg = format!("CAN interface unusable at tick {k}: {detail}");
            eprintln!("joint node {}: {msg}", self.spec.process_index);
            self.report.bus_down.get_or_insert((k, msg));
        }
    }

    fn send(&mut self, k: u64, f: &shared_model::wire::Frame) {
        if let Err(e) = self.port.send(f) {
            self.bus_error(k, &e);
        }
    }

    fn alive(&mut self, role: &Role) -> bool {
        let c = self.common.control();
        self.spec.index_of(role).is_none_or(|p| c.alive_mask & (1u64 << p) != 0)
    }

    /// Lockstep: reads frames until the raw SYNC(c) is seen (the master sends it after the
    /// commands of the cycle), the master is gone or the interface fails. Returns whether SYNC(c)
    /// arrived.
    fn until_sync(
        &mut self,
        nodes: &mut [Node],
        k: u64,
        now_us: u64,
        t: f64,
        c: u16,
        stop: &AtomicBool,
    ) -> Result<bool, String> {
        self.deliver_due(nodes, now_us);
        if !self.bus_ok {
            return Ok(false);
        }
        let started = Instant::now();
        let stall = Duration::from_millis(self.spec.stall_timeout_ms.max(1));
        // With the master gone, only read what is already queued: no SYNC is coming.
        let wait = if self.alive(&Role::Cartesian) {
            Duration::from_millis(2)
        } else {
            Duration::ZERO
        };
        loop {
            match self.port.recv(wait) {
                Ok(Some(f)) => {
                    if !MessageId::raw_from_master(f.id) {
                        continue;
                    }
                    let is_sync = matches!(decode(f.id, f.payload()), Ok(Message::Sync(s)) if s.cycle == c);
                    self.handle(nodes, now_us, t, f);
                    if is_sync {
                        return Ok(true);
                    }
                }
                Ok(None) => {
                    if !self.alive(&Role::Cartesian) || stop.load(Ordering::Relaxed) {
                        return Ok(false);
                    }
                    if self.common.control().flags & control_flags::STOP != 0 {
                        return Ok(false);
                    }
                    if started.elapsed() > stall {
                        return Err(format!(
                            "lockstep stalled at tick {k}: no SYNC({c}) from the live Cartesian node within {stall:?}"
                        ));
                    }
                }
                Err(e) => {
                    self.bus_error(k, &e);
                    return Ok(false);
                }
            }
        }
    }

    /// Reads whatever frames are waiting; returns the newest SYNC cycle among them.
    fn drain(&mut self, nodes: &mut [Node], k: u64, now_us: u64, t: f64) -> Option<u16> {
        let mut sync = self.deliver_due(nodes, now_us);
        if !self.bus_ok {
            return sync;
        }
        loop {
            match self.port.recv(Duration::ZERO) {
                Ok(Some(f)) if MessageId::raw_from_master(f.id) => {
                    if let Some(c) = self.handle(nodes, now_us, t, f) {
                        sync = Some(c);
                    }
                }
                Ok(Some(_)) => {}
                Ok(None) => return sync,
                Err(e) => {
                    self.bus_error(k, &e);
                    return sync;
                }
            }
        }
    }
}

fn run_n<const N: usize>(spec: &NodeSpec, scenario: &Scenario, stop: &AtomicBool) -> Result<JointReport, String> {
    let (world, _) = build::<N>(scenario).map_err(|e| e.to_string())?;
    let hosted = spec.joints_of(spec.process_index);
    if hosted.is_empty() || hosted.iter().any(|&j| j >= N) {
        return Err(format!(
            "process {} hosts joints {hosted:?}, the arm has {N}",
            spec.process_index
        ));
    }
    let period = world.plant.period();
    let ratio = world.ratio;
    let mut nodes: Vec<Node> = hosted
        .iter()
        .map(|&j| Node {
            joint: j,
            ctl: world.joints[j].clone(),
            rx: CommandRx::new((j + 1) as u8),
            outcome: JointOutcome {
                joint: j,
                ..JointOutcome::default()
            },
            last_tau: 0.0,
            cycles_without_command: 0,
            commanded: false,
        })
        .collect();
    drop(world);
    let drop_windows: Vec<(f64, f64)> = scenario
        .faults
        .iter()
        .filter(|f| f.kind == FaultKind::DropCommands)
        .map(|f| (f.t_s, f.t_s + f.duration_s))
        .collect();

    let realtime = matches!(spec.pacing, Pacing::RealTime);
    let mut warnings = Vec::new();
    if realtime
        && spec.rt_priority > 0
        && let Some(w) = try_realtime(spec.rt_priority)
    {
        warnings.push(format!("joint node {}: {w}", spec.process_index));
    }
    let run = RunIpc::new(&spec.run_id).map_err(|e| e.to_string())?;
    let common = Common::open(&run, &format!("joints{}", spec.process_index))?;
    let sensors = pubsub::<SensorFrame>(&common.node, &run, Service::Sensors)?
        .subscriber_builder()
        .create()
        .map_err(err("sensor subscriber"))?;
    let actuators = pubsub::<ActuatorFrame>(&common.node, &run, Service::Actuators)?
        .publisher_builder()
        .create()
        .map_err(err("actuator publisher"))?;
    let status = pubsub::<JointStatus>(&common.node, &run, Service::JointStatus)?
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(err("status publisher"))?;
    let wake = common.listener(&run, Service::JointWake)?;
    let port = CanPort::open(
        &spec.can,
        &common.node,
        &run,
        spec.process_index,
        super::can::Listen::MasterFrames,
    )?;
    let mut io = Io {
        spec: spec.clone(),
        common,
        port,
        validator: Validator::default(),
        faults: RxFaults::new(spec.bus_faults.clone(), spec.process_index),
        report: JointReport {
            process: spec.process_index,
            warnings,
            ..JointReport::default()
        },
        bus_ok: true,
        param_requests: Vec::new(),
    };
    io.common.announce_ready(spec.process_index);
    let start_ns = io.common.wait_start(&wake, stop, Duration::from_secs(120))?.start_ns;
    if realtime {
        // The plant's tick 0 is at start_ns: the sample watchdog starts there.
        sleep_until(start_ns);
    }

    let stall = Duration::from_millis(spec.stall_timeout_ms.max(1));
    let mut events = Vec::new();
    let mut k: u64 = 0;
    let mut last_tick: Option<u64> = None;
    let mut rt_tag: u16 = 0;
    let mut rt_phase: u64 = 0;
    let period_ns = (period * 1e9).round() as u64;
    let sample_timeout = Duration::from_nanos(period_ns * u64::from(spec.sample_timeout_periods.max(2)));
    let mut lateness = Lateness::default();
    let mut flags_now = 0u32;
    let mut sync_watch = SyncWatch::new(SYNC_TIMEOUT_CYCLES);
    let mut sync_seen = false;
    let end_reason;
    loop {
        // --- 1. The sample of this tick.
        let down = io.common.control().flags & control_flags::BUS_DOWN != 0;
        io.port.set_down(down);
        let waited = Instant::now();
        let got = loop {
            let mut newest: Option<SensorFrame> = None;
            while let Ok(Some(s)) = sensors.receive() {
                let take = if realtime {
                    last_tick.is_none_or(|l| s.tick > l)
                } else {
                    s.tick == k
                };
                if take && newest.is_none_or(|n| s.tick > n.tick) {
                    newest = Some(*s);
                }
            }
            if let Some(f) = newest {
                if f.flags & sensor_flags::END != 0 {
                    break if f.flags & sensor_flags::PLANT_FAILED != 0 {
                        Wait::PlantLost
                    } else {
                        Wait::End
                    };
                }
                break Wait::Sample(Box::new(f));
            }
            let c = io.common.control();
            if c.flags & control_flags::STOP != 0 || stop.load(Ordering::Relaxed) {
                break Wait::Stop;
            }
            if !io.alive(&Role::Plant) {
                break Wait::PlantLost;
            }
            if realtime {
                if waited.elapsed() > sample_timeout {
                    break Wait::PlantLost;
                }
            } else if waited.elapsed() > stall {
                return Err(format!(
                    "lockstep stalled at tick {k}: no sample from the live plant within {stall:?}"
                ));
            }
            let timeout = if realtime {
                Duration::from_nanos(period_ns / 2)
            } else {
                Duration::from_millis(5)
            };
            wait_events(&wake, timeout, &mut events)?;
        };
        let frame = match got {
            Wait::Sample(f) => f,
            Wait::End => {
                end_reason = "completed";
                break;
            }
            Wait::Stop => {
                end_reason = "stopped";
                break;
            }
            Wait::PlantLost => {
                io.report.plant_lost_tick = Some(k);
                eprintln!(
                    "joint node {}: no sensor samples from the plant after tick {k}: marking samples invalid",
                    spec.process_index
                );
                free_run(&mut io, &mut nodes, k, ratio, period_ns);
                end_reason = "plant lost";
                break;
            }
        };
        if realtime {
            if let Some(l) = last_tick {
                io.report.skipped_samples += frame.tick.saturating_sub(l + 1);
            }
            k = frame.tick;
        }
        last_tick = Some(k);
        let started_ns = monotonic_ns();
        let t = frame.t;
        let now_us = if realtime {
            started_ns / 1000
        } else {
            (t * 1e6).round() as u64
        };

        // --- 2. The bus: commands at a cycle start.
        let mut start_cycle: Option<u16> = None;
        // Phase 0: the first tick of a cycle (after SYNC, or on the joint's own count without it).
        let mut phase0 = false;
        if realtime {
            match io.drain(&mut nodes, k, now_us, t) {
                Some(c) => {
                    rt_tag = c;
                    rt_phase = 0;
                    phase0 = true;
                    sync_seen = true;
                    start_cycle = Some(c);
                    flags_now &= !joint_flags::SYNC_MISSING;
                }
                None => {
                    rt_phase += 1;
                    if rt_phase >= ratio {
                        rt_phase = 0;
                        phase0 = true;
                        sync_seen = false;
                        rt_tag = rt_tag.wrapping_add(1);
                        flags_now |= joint_flags::SYNC_MISSING;
                        io.report.sync_missing_tick.get_or_insert(k);
                    }
                }
            }
        } else if k.is_multiple_of(ratio) {
            let c = (k / ratio + 1) as u16;
            phase0 = true;
            sync_seen = io.until_sync(&mut nodes, k, now_us, t, c, stop)?;
            if sync_seen {
                flags_now &= !joint_flags::SYNC_MISSING;
            } else {
                flags_now |= joint_flags::SYNC_MISSING;
                io.report.sync_missing_tick.get_or_insert(k);
            }
            start_cycle = Some(c);
        }
        // Lockstep, phases 1 and 2: the master's frames wait for the next phase 0 (`until_sync`
        // reads them in order), so a SYNC sent during phase 2 cannot be taken a tick early.
        let sync_edge = if phase0 {
            sync_watch.cycle(sync_seen)
        } else {
            SyncEdge::None
        };
        let dropping = drop_windows.iter().any(|(a, b)| t >= *a && t < *b);
        let commands: Vec<Option<JointCommand>> = nodes
            .iter()
            .map(|n| {
                start_cycle
                    .filter(|_| !dropping)
                    .and_then(|c| n.rx.command_for(c).ok())
                    .map(|c| command_from_wire(&c))
            })
            .collect();

        // --- 3. The ticks.
        let mut act = ActuatorFrame {
            tick: k,
            process: spec.process_index,
            ..ActuatorFrame::default()
        };
        for (n, cmd) in nodes.iter_mut().zip(&commands) {
            let was = n.ctl.node_state();
            if start_cycle.is_some() {
                n.commanded = cmd.is_some();
                n.cycles_without_command = if cmd.is_some() {
                    0
                } else {
                    n.cycles_without_command.saturating_add(1)
                };
            }
            let input = JointInput {
                now: k as u32,
                sample: sample_of(&frame.samples[n.joint]),
                command: *cmd,
            };
            let out = n.ctl.tick(&input);
            let r = out.report;
            note(&mut n.outcome, k, &r, out.tau_m_nm, n.last_tau, was);
            n.last_tau = out.tau_m_nm;
            if fault_latched(was, &r) {
                io.send(k, &emergency_frame((n.joint + 1) as u8, &r, rt_tag));
            }
            if n.joint < MAX_JOINTS {
                act.valid_mask |= 1 << n.joint;
                act.tau_m[n.joint] = f64::from(out.tau_m_nm);
                // Brake: closed once the joint's power stage is off.
                if out.brake_engaged && !out.amplifier_on {
                    act.brake_mask |= 1 << n.joint;
                }
            }
        }

        // --- Parameter requests (read and write the joint's configuration; writes only with the
        // motor off): answered after the tick, one response each.
        for (node, req) in core::mem::take(&mut io.param_requests) {
            if let Some(n) = nodes.iter_mut().find(|n| n.joint + 1 == usize::from(node)) {
                let resp = params::serve(node, &mut n.ctl, &mut sync_watch, period as f32 * ratio as f32, &req);
                io.report.param_responses += 1;
                io.send(k, &params::response_frame(node, &resp));
            }
        }

        // --- 4. STATE(c) right after the phase-0 tick, with its sample (and SYNC_LOST while it
        // lasts); outside the cyclic exchange also the heartbeat, staggered by node id.
        let last_of_cycle = if realtime {
            rt_phase + 1 == ratio
        } else {
            (k + 1).is_multiple_of(ratio)
        };
        if phase0 {
            let c = if realtime { rt_tag } else { (k / ratio + 1) as u16 };
            let notice = sync_watch.lost().then_some(FaultCode::SYNC_LOST);
            if sync_edge == SyncEdge::Lost {
                io.report.sync_lost_tick.get_or_insert(k);
                flags_now |= joint_flags::SYNC_LOST;
            }
            if sync_edge == SyncEdge::Regained {
                flags_now &= !joint_flags::SYNC_LOST;
            }
            for n in &nodes {
                let node = (n.joint + 1) as u8;
                io.send(k, &state_frame_with(node, n.ctl.report(), c, notice));
                if sync_edge == SyncEdge::Lost {
                    io.report.sync_lost_emcy += 1;
                    io.send(
                        k,
                        &sync_lost_frame(node, n.ctl.report(), c, sync_watch.missing_cycles()),
                    );
                }
                if !sync_seen && heartbeat_due(node, c) {
                    let status = if sync_watch.seen() {
                        SyncStatus::FreeRunning
                    } else {
                        SyncStatus::NoSync
                    };
                    io.report.heartbeats += 1;
                    let uptime_ms = (t * 1e3) as u32;
                    io.send(k, &heartbeat_frame(node, n.ctl.report(), status, uptime_ms));
                }
            }
        }

        // --- 5. Motor torques to the plant.
        send(&actuators, act)?;
        let _ = io
            .common
            .wake_plant
            .notify_with_custom_event_id(EventId::new(event::ACTUATORS));

        // --- 6. Status for the recorders.
        if last_of_cycle {
            if !io.bus_ok {
                flags_now |= joint_flags::BUS_DOWN;
            }
            send(&status, status_of(&io, &nodes, k, t, flags_now, &lateness))?;
        }
        if realtime {
            lateness.record(start_ns + k * period_ns, started_ns, monotonic_ns(), period_ns);
        }
        k += 1;
        if !realtime && k > spec.ticks + 1 {
            end_reason = "completed";
            break;
        }
    }
    lateness.finish();
    io.report.lateness = lateness;
    io.report.ticks = k;
    io.report.end = end_reason.into();
    let c = io.validator.counters();
    io.report.rx = [c.accepted, c.rejected(), c.stale];
    io.report.rx_refused = [c.unknown_id, c.bad_length, c.bad_version, c.decode_error];
    io.report.fault_counts = io.faults.counts;
    for n in &mut nodes {
        let r = n.ctl.report();
        n.outcome.final_state = format!("{:?}", r.node_state);
        n.outcome.rejected_commands = r.rejected_commands;
        n.outcome.watchdog_trips = r.watchdog_trips;
    }
    io.report.joints = nodes.into_iter().map(|n| n.outcome).collect();
    Ok(io.report)
}

fn note(o: &mut JointOutcome, k: u64, r: &firmware::joint::JointStateReport, tau: f32, last: f32, was: NodeState) {
    o.max_tau_m = o.max_tau_m.max(tau.abs());
    if matches!(was, NodeState::Enabled | NodeState::Hold)
        && matches!(r.node_state, NodeState::Enabled | NodeState::Hold)
    {
        o.max_tau_m_step = o.max_tau_m_step.max((tau - last).abs());
    }
    if r.node_state == NodeState::Hold {
        o.hold_tick.get_or_insert(k);
    }
    if r.stopping {
        o.stop_tick.get_or_insert(k);
    }
    if r.node_state == NodeState::Fault && o.fault.is_none() {
        o.fault = Some((k, r.fault.name_or_unknown().to_string()));
    }
}

fn status_of(io: &Io, nodes: &[Node], k: u64, t: f64, flags: u32, lateness: &Lateness) -> JointStatus {
    let c = io.validator.counters();
    let mut s = JointStatus {
        tick: k,
        t,
        process: io.spec.process_index,
        count: nodes.len() as u32,
        flags,
        rx_accepted: c.accepted,
        rx_rejected: c.rejected(),
        rx_stale: c.stale,
        fault_dropped: io.faults.counts.dropped as u32,
        fault_corrupted: io.faults.counts.corrupted as u32,
        fault_delayed: io.faults.counts.delayed as u32,
        late_us: lateness.max_us as f32,
        deadline_misses: lateness.deadline_misses as u32,
        ..JointStatus::default()
    };
    for (e, n) in s.joints.iter_mut().zip(nodes) {
        let r = n.ctl.report();
        *e = JointStatusEntry {
            joint: n.joint as u32,
            node_state: r.node_state as u8,
            mode: r.mode as u8,
            fault: r.fault.0,
            stopping: u8::from(r.stopping),
            limits: r.limits.bits(),
            commanded: u8::from(n.commanded),
            reserved: [0; 2],
            rejected_commands: r.rejected_commands,
            fault_count: r.fault_count,
            watchdog_trips: r.watchdog_trips,
            cycles_without_command: n.cycles_without_command,
            tau_m: r.tau_m_nm,
            u: r.u_nm,
            q: r.q_rad,
            theta: r.theta_rad,
            tau: r.tau_nm,
            residual: r.residual_nm,
        };
    }
    s
}

/// The plant is gone: the node keeps ticking on its own clock (3 kHz of wall time) with invalid
/// samples, so the firmware latches its sensor fault and cuts the motor; it reports its state on
/// the bus for a few cycles, then returns.
fn free_run(io: &mut Io, nodes: &mut [Node], k0: u64, ratio: u64, period_ns: u64) {
    let start = monotonic_ns();
    for i in 0..(6 * ratio) {
        let k = k0 + i;
        sleep_until(start + i * period_ns);
        for n in nodes.iter_mut() {
            let was = n.ctl.node_state();
            let out = n.ctl.tick(&JointInput {
                now: k as u32,
                sample: invalid_sample(),
                command: None,
            });
            note(&mut n.outcome, k, &out.report, out.tau_m_nm, n.last_tau, was);
            n.last_tau = out.tau_m_nm;
        }
        if k.is_multiple_of(ratio) {
            let tag = (k / ratio + 1) as u16;
            for n in nodes.iter() {
                io.send(k, &state_frame((n.joint + 1) as u8, n.ctl.report(), tag));
            }
        }
    }
}
