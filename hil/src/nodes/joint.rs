//! The joint node process: one or more `firmware::node::JointNode`s (3 kHz) on the host, driven
//! exactly as the joint board drives its node: frames in (`handle_frame`), the tick with the
//! sensor sample (`handle_tick`), frames out (`poll_transmit`), the power stage's outputs
//! (`poll_output`). Sensor samples come from the plant over iceoryx2, motor torques and brake
//! requests go back the same way, frames go over CAN FD (SocketCAN or the shared-memory bus). This
//! file only moves bytes and samples: it never builds, parses or acts on a frame.
//!
//! ```text
//!  lockstep, tick k (t_k = k·T), at a cycle start (k % 3 = 0, phase 0):
//!    wait sensors(k) ─▶ [k % 3 = 0: hand frames to the nodes until one reports SYNC]
//!    ─▶ handle_tick of every hosted node ─▶ poll_transmit → bus (STATE(c) after phase 0)
//!    ─▶ actuators(k) (τ_m, brake), wake the plant
//! ```
//!
//! In lockstep the frames read at phase 0 are stamped 70 µs (`PHASE0_OFFSET_US`) before the tick,
//! where SYNC's start of frame is on the protocol's bus: the node's phase lock then sees SYNC
//! exactly where the in-process world's bus model puts it, and both runs label the same ticks.
//! In real time the frames are stamped on arrival and the ticks follow the plant's samples.
//!
//! Faults the process sees from outside the nodes: the plant gone (no samples: the nodes tick on
//! their own clock with invalid samples, the firmware latches its sensor fault, the process
//! reports and exits), the master gone (no SYNC: the nodes' watchdog, SYNC watch and heartbeats
//! act), the interface down.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use firmware::joint::{NodeState, SensorSample};
use firmware::link::SyncEdge;
use firmware::node::{self, JointNode, Received};
use host_sim::ipc::clock::{Lateness, monotonic_ns, sleep_until, try_realtime};
use host_sim::ipc::names::event;
use host_sim::ipc::payload::{control_flags, sensor_flags, valid};
use host_sim::ipc::ports::{Common, err, pubsub, send, wait_events};
use host_sim::ipc::{ActuatorFrame, MAX_JOINTS, Pacing, RunIpc, SensorFrame, Service};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use shared_model::wire::schedule::PHASE0_OFFSET_US;

use super::can::{CanPort, FaultCounts, RxFaults};
use super::spec::{NodeSpec, Role};
use super::status::{JointStatus, JointStatusEntry, joint_flags};
use crate::bus::{BusFrame, TransportError};
use crate::scenario::Scenario;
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
    /// First tick with the brake closed and the power stage off after the start (a stop that
    /// parked, a fault reaction that ended).
    pub braked_tick: Option<u64>,
    /// First tick in Fault and the fault code's name.
    pub fault: Option<(u64, String)>,
    /// The state at the end.
    pub final_state: String,
    /// The brake was closed at the end.
    pub final_brake: bool,
    /// Largest |τ_m| (N m).
    pub max_tau_m: f32,
    /// Largest |τ_m(k) − τ_m(k−1)| while the joint was enabled (N m).
    pub max_tau_m_step: f32,
    /// Commands the joint tier rejected.
    pub rejected_commands: u32,
    /// Watchdog trips.
    pub watchdog_trips: u32,
}

/// Frames the nodes refused before the wire codec, by kind (summed over the hosted nodes).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct RefusedFrames {
    /// Remote (RTR) frames.
    pub remote: u32,
    /// 29-bit identifiers.
    pub extended: u32,
    /// Classic CAN frames.
    pub classic: u32,
    /// Error frames.
    pub error_frames: u32,
}

impl RefusedFrames {
    /// The counts of one node.
    pub fn of(r: &node::FrameRefusals) -> Self {
        Self {
            remote: r.remote,
            extended: r.extended,
            classic: r.classic,
            error_frames: r.error_frames,
        }
    }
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
    /// Validator: accepted, refused, stale (summed over the hosted nodes).
    pub rx: [u32; 3],
    /// Refusals by kind: unknown id, bad length, bad version, decode error.
    pub rx_refused: [u32; 4],
    /// Refusals before the codec: remote, extended, classic, error frames.
    pub refused_frames: RefusedFrames,
    /// Frames the nodes could not queue (their transmit queue was full).
    pub tx_overflow: u32,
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

/// One hosted joint: its node and what the process records of it.
struct Hosted {
    joint: usize,
    node: JointNode,
    outcome: JointOutcome,
    last_tau: f32,
    cycles_without_command: u32,
    commanded: bool,
}

struct Io {
    spec: NodeSpec,
    common: Common,
    port: CanPort,
    faults: RxFaults,
    report: JointReport,
    bus_ok: bool,
}

impl Io {
    /// One frame from the interface: through the injected-fault layer to every hosted node.
    /// Returns whether it was the cycle's SYNC: a node took it as SYNC, or the fault layer took
    /// a SYNC away from the nodes (lost, corrupted, delayed: it was on the wire all the same).
    fn deliver(&mut self, nodes: &mut [Hosted], now: node::Instant, t: f64, f: BusFrame) -> bool {
        let (f, taken) = self.faults.filter_tagged(now.as_micros(), t, f);
        let synced = f.is_some_and(|f| hand_over(nodes, now, &f));
        synced || taken == Some(crate::bus::faults::Slot::Sync)
    }

    fn deliver_due(&mut self, nodes: &mut [Hosted], now: node::Instant) -> bool {
        let mut sync = false;
        for f in self.faults.due(now.as_micros()) {
            sync |= hand_over(nodes, now, &f);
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

    fn send_all(&mut self, k: u64, nodes: &mut [Hosted]) {
        for n in nodes.iter_mut() {
            while let Some(f) = n.node.poll_transmit() {
                if self.bus_ok
                    && let Err(e) = self.port.send(&f)
                {
                    self.bus_error(k, &e);
                }
            }
        }
    }

    fn alive(&mut self, role: &Role) -> bool {
        let c = self.common.control();
        self.spec.index_of(role).is_none_or(|p| c.alive_mask & (1u64 << p) != 0)
    }

    /// Lockstep, phase 0: hands frames to the nodes until one reports SYNC (the master sends it
    /// after the cycle's commands), the master is gone or the interface fails. Returns whether
    /// SYNC arrived.
    fn until_sync(
        &mut self,
        nodes: &mut [Hosted],
        k: u64,
        now: node::Instant,
        t: f64,
        stop: &AtomicBool,
    ) -> Result<bool, String> {
        let mut synced = self.deliver_due(nodes, now);
        if !self.bus_ok {
            return Ok(synced);
        }
        let started = Instant::now();
        let stall = Duration::from_millis(self.spec.stall_timeout_ms.max(1));
        // With the master gone, only read what is already queued: no SYNC is coming.
        let wait = if self.alive(&Role::Cartesian) {
            Duration::from_millis(2)
        } else {
            Duration::ZERO
        };
        while !synced {
            match self.port.recv(wait) {
                Ok(Some(f)) => synced |= self.deliver(nodes, now, t, f),
                Ok(None) => {
                    if !self.alive(&Role::Cartesian) || stop.load(Ordering::Relaxed) {
                        return Ok(false);
                    }
                    if self.common.control().flags & control_flags::STOP != 0 {
                        return Ok(false);
                    }
                    if started.elapsed() > stall {
                        return Err(format!(
                            "lockstep stalled at tick {k}: no SYNC from the live Cartesian node within {stall:?}"
                        ));
                    }
                }
                Err(e) => {
                    self.bus_error(k, &e);
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }

    /// Real time: hands every waiting frame to the nodes, stamped on arrival.
    fn drain(&mut self, nodes: &mut [Hosted], k: u64, t: f64) {
        self.deliver_due(nodes, node::Instant::from_nanos(monotonic_ns()));
        while self.bus_ok {
            match self.port.recv(Duration::ZERO) {
                Ok(Some(f)) => {
                    let now = node::Instant::from_nanos(monotonic_ns());
                    self.deliver(nodes, now, t, f);
                }
                Ok(None) => return,
                Err(e) => self.bus_error(k, &e),
            }
        }
    }
}

/// Gives a frame to every hosted node (all of them are on the same bus); true if one took it as
/// SYNC.
fn hand_over(nodes: &mut [Hosted], now: node::Instant, f: &BusFrame) -> bool {
    let rx = f.as_rx(now);
    let mut sync = false;
    for n in nodes.iter_mut() {
        sync |= matches!(n.node.handle_frame(now, &rx), Received::Sync { .. });
    }
    sync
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
    let mut nodes: Vec<Hosted> = hosted
        .iter()
        .map(|&j| Hosted {
            joint: j,
            node: world.joints[j].clone(),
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
        faults: RxFaults::new(spec.bus_faults.clone(), spec.process_index),
        report: JointReport {
            process: spec.process_index,
            warnings,
            ..JointReport::default()
        },
        bus_ok: true,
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
    let period_ns = (period * 1e9).round() as u64;
    let sample_timeout = Duration::from_nanos(period_ns * u64::from(spec.sample_timeout_periods.max(2)));
    let mut lateness = Lateness::default();
    let mut flags_now = 0u32;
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

        // --- 2. The bus: in lockstep the master's frames at phase 0 (stamped where SYNC starts
        // on the protocol's bus), in real time whatever has arrived.
        let now = if realtime {
            node::Instant::from_nanos(started_ns)
        } else {
            node::Instant::from_nanos(crate::sim::world::tick_ns(k, ratio))
        };
        if realtime {
            io.drain(&mut nodes, k, t);
        } else if k.is_multiple_of(ratio) {
            let stamp = now.minus_nanos(u64::from(PHASE0_OFFSET_US) * 1000);
            let synced = io.until_sync(&mut nodes, k, stamp, t, stop)?;
            if !synced {
                io.report.sync_missing_tick.get_or_insert(k);
            }
        }

        // --- 3. The ticks.
        let mut act = ActuatorFrame {
            tick: k,
            process: spec.process_index,
            ..ActuatorFrame::default()
        };
        let mut last_of_cycle = false;
        for n in nodes.iter_mut() {
            let was = n.node.report().node_state;
            let info = n.node.handle_tick(now, sample_of(&frame.samples[n.joint]));
            let out = n.node.poll_output();
            note(&mut n.outcome, k, n.node.report(), out, n.last_tau, was);
            n.last_tau = out.tau_m_nm;
            if info.plan.index == 0 {
                n.commanded = info.command_applied;
                n.cycles_without_command = if info.command_applied {
                    0
                } else {
                    n.cycles_without_command.saturating_add(1)
                };
                match info.sync_edge {
                    SyncEdge::Lost => {
                        io.report.sync_lost_tick.get_or_insert(k);
                        flags_now |= joint_flags::SYNC_LOST;
                    }
                    SyncEdge::Regained => flags_now &= !joint_flags::SYNC_LOST,
                    SyncEdge::None => {}
                }
                if info.command_applied {
                    flags_now &= !joint_flags::SYNC_MISSING;
                } else {
                    flags_now |= joint_flags::SYNC_MISSING;
                }
            }
            last_of_cycle |= u64::from(info.plan.index) + 1 == ratio;
            if n.joint < MAX_JOINTS {
                act.valid_mask |= 1 << n.joint;
                act.tau_m[n.joint] = f64::from(out.tau_m_nm);
                // The brake is closed once the joint's power stage is off.
                if out.brake_engaged && !out.amplifier_on {
                    act.brake_mask |= 1 << n.joint;
                }
            }
        }
        if realtime && nodes.iter().any(|n| n.node.sync_watch().lost()) {
            io.report.sync_missing_tick.get_or_insert(k);
        }

        // A host joint node has no non-volatile store (the board's is
        // `firmware/boards/param-store`): a Save is answered StorageFailed.
        for n in nodes.iter_mut() {
            if n.node.poll_save().is_some() {
                n.node.handle_save_done(Err(()));
            }
        }

        // --- 4. What the nodes want on the bus (STATE after phase 0, EMCY, heartbeats,
        // parameter responses), in the order they produced it.
        io.send_all(k, &mut nodes);

        // --- 5. Motor torques and brakes to the plant.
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
    let mut rx = [0u32; 3];
    let mut refused = [0u32; 4];
    for n in &nodes {
        let c = n.node.wire_counters();
        let s = n.node.stats();
        rx[0] += c.accepted;
        rx[1] += c.rejected();
        rx[2] += c.stale;
        refused[0] += c.unknown_id;
        refused[1] += c.bad_length;
        refused[2] += c.bad_version;
        refused[3] += c.decode_error;
        let f = RefusedFrames::of(&s.refused);
        io.report.refused_frames.remote += f.remote;
        io.report.refused_frames.extended += f.extended;
        io.report.refused_frames.classic += f.classic;
        io.report.refused_frames.error_frames += f.error_frames;
        io.report.tx_overflow += n.node.tx_counts().1;
        io.report.heartbeats += s.heartbeats;
        io.report.param_responses += s.param_responses;
        io.report.sync_lost_emcy += s.sync_lost_emergencies;
    }
    io.report.rx = rx;
    io.report.rx_refused = refused;
    io.report.fault_counts = io.faults.counts;
    for n in &mut nodes {
        let r = n.node.report();
        n.outcome.final_state = format!("{:?}", r.node_state);
        n.outcome.final_brake = n.node.poll_output().brake_engaged && !n.node.poll_output().amplifier_on;
        n.outcome.rejected_commands = r.rejected_commands;
        n.outcome.watchdog_trips = r.watchdog_trips;
    }
    io.report.joints = nodes.into_iter().map(|n| n.outcome).collect();
    Ok(io.report)
}

fn note(
    o: &mut JointOutcome,
    k: u64,
    r: &firmware::joint::JointStateReport,
    out: node::JointOutputs,
    last: f32,
    was: NodeState,
) {
    let tau = out.tau_m_nm;
    o.max_tau_m = o.max_tau_m.max(tau.abs());
    if was.motor_on() && r.node_state.motor_on() {
        o.max_tau_m_step = o.max_tau_m_step.max((tau - last).abs());
    }
    if r.node_state == NodeState::Hold {
        o.hold_tick.get_or_insert(k);
    }
    if r.stopping {
        o.stop_tick.get_or_insert(k);
    }
    if o.hold_tick.is_some() && out.brake_engaged && !out.amplifier_on {
        o.braked_tick.get_or_insert(k);
    }
    if r.node_state == NodeState::Fault && o.fault.is_none() {
        o.fault = Some((k, r.fault.name_or_unknown().to_string()));
    }
}

fn status_of(io: &Io, nodes: &[Hosted], k: u64, t: f64, flags: u32, lateness: &Lateness) -> JointStatus {
    let (mut accepted, mut rejected, mut stale) = (0u32, 0u32, 0u32);
    for n in nodes {
        let c = n.node.wire_counters();
        accepted += c.accepted;
        rejected += c.rejected();
        stale += c.stale;
    }
    let mut s = JointStatus {
        tick: k,
        t,
        process: io.spec.process_index,
        count: nodes.len() as u32,
        flags,
        rx_accepted: accepted,
        rx_rejected: rejected,
        rx_stale: stale,
        fault_dropped: io.faults.counts.dropped as u32,
        fault_corrupted: io.faults.counts.corrupted as u32,
        fault_delayed: io.faults.counts.delayed as u32,
        late_us: lateness.max_us as f32,
        deadline_misses: lateness.deadline_misses as u32,
        ..JointStatus::default()
    };
    for (e, n) in s.joints.iter_mut().zip(nodes) {
        let r = n.node.report();
        *e = JointStatusEntry {
            joint: n.joint as u32,
            node_state: u8::from(r.node_state),
            mode: u8::from(r.mode),
            fault: r.fault.0,
            stopping: u8::from(r.stopping),
            limits: r.limits.bits(),
            commanded: u8::from(n.commanded),
            reserved: [u8::from(r.brake_engaged), 0],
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

/// The plant is gone: the nodes keep ticking on their own clock (3 kHz of wall time) with
/// invalid samples, so the firmware latches its sensor fault and cuts the motor; their frames
/// (the state, the fault's EMCY) go out for a few cycles, then the process returns.
fn free_run(io: &mut Io, nodes: &mut [Hosted], k0: u64, ratio: u64, period_ns: u64) {
    let start = monotonic_ns();
    for i in 0..(6 * ratio) {
        let k = k0 + i;
        sleep_until(start + i * period_ns);
        let now = node::Instant::from_nanos(monotonic_ns());
        for n in nodes.iter_mut() {
            let was = n.node.report().node_state;
            n.node.handle_tick(now, invalid_sample());
            let out = n.node.poll_output();
            note(&mut n.outcome, k, n.node.report(), out, n.last_tau, was);
            n.last_tau = out.tau_m_nm;
        }
        io.send_all(k, nodes);
    }
}
