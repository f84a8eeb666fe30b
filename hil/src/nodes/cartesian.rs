//! The Cartesian node process: `firmware::cartesian::CartesianTask` (1 kHz) on the host, bus
//! master. It runs the scenario's timeline (first command and enable, timed commands) exactly as
//! the in-process run does, sends SYNC and the joint commands over CAN FD and reads the joints'
//! state replies.
//!
//! ```text
//!  lockstep, cycle n (before joint tick 3n):
//!    n > 0: wait for the plant's sample of tick 3n − 1 (phase 2: the task's slot in the cycle)
//!           read frames until STATE(n) of every live joint (sent after the phase-0 tick 3n − 3)
//!           → timeline (command, enable), status for the recorder
//!    tick(feedback) → command frames (cycle n + 1), then SYNC(n + 1)
//!  real time: the same at 1 kHz of CLOCK_MONOTONIC; between two ticks the node reads the bus and
//!  stamps each STATE(c) on arrival (SYNC(c) sent → STATE(c) received: `sync_to_state_us`).
//! ```
//!
//! On the bus the task runs once the cycle's states are in (`docs/protocol.md`, "One cycle": at
//! worst 640 µs after SYNC, the task then starts at 700 µs), i.e. during the joints' phase-2
//! tick. The lockstep reproduces that slot: the task of cycle n waits for the plant's sample of
//! tick 3n − 1, so a fault barrier at that tick (a kill, the interface going down) finds the node
//! before its task, as it would on the bus. In lockstep a joint reads the master's frames only at
//! its phase-0 tick (`until_sync`), so a SYNC sent during phase 2 waits for it.
//!
//! A joint whose state is older than `max_missed_states` cycles counts as missing: its feedback
//! is NaN and the task holds the arm (its BadFeedback reaction).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use firmware::cartesian::validation::Active;
use firmware::cartesian::{CartesianTask, JointFeedback, NodeState, Reject, StiffnessFrame, TaskState};
use firmware::joint::JointStateReport;
use firmware::link::{MISSING_FEEDBACK, encode_output, feedback_of, through_wire_reports};
use host_sim::ipc::SensorFrame;
use host_sim::ipc::clock::{Lateness, monotonic_ns, sleep_until, try_realtime};
use host_sim::ipc::payload::control_flags;
use host_sim::ipc::payload::sensor_flags;
use host_sim::ipc::ports::{Common, err, pubsub, send};
use host_sim::ipc::ports::{Sub, wait_events};
use host_sim::ipc::{MAX_JOINTS, Pacing, RunIpc, Service};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use shared_model::wire::{self, CommandTx, Message, MessageId, Sync, Validator, decode};

use super::can::{CanPort, FaultCounts, RxFaults};
use super::spec::{NodeSpec, Role};
use super::status::{CartesianStatus, encode_state};
use crate::bus::TransportError;
use crate::scenario::Scenario;
use crate::sim::build::{apply, build};
use crate::sim::run::CommandOutcome;
use crate::sim::world::World;

/// The Cartesian node's end-of-run report.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct CartesianReport {
    /// Cycles run.
    pub cycles: u64,
    /// Why it ended.
    pub end: String,
    /// The error the in-process run would report (initial command rejected, a timeline command
    /// accepted or rejected against expectation).
    pub error: Option<String>,
    /// The timeline's commands.
    pub commands: Vec<CommandOutcome>,
    /// Task counters: ticks, accepted, rejected, bad feedback, damping fallbacks, saturated, holds.
    pub task: Vec<(String, f64)>,
    /// The task state at the end.
    pub final_state: String,
    /// True if the final state is an operating one (Cartesian or joint impedance) or the command
    /// was Hold.
    pub final_state_ok: bool,
    /// First cycle in a safety hold, and why.
    pub hold: Option<(u64, String)>,
    /// Cycles in which a joint's state was missing (per joint).
    pub missing_states: Vec<u64>,
    /// Tick at which the interface was found down, and the error.
    pub bus_down: Option<(u64, String)>,
    /// Emergency frames received: (cycle, node, code).
    pub emergencies: Vec<(u64, u8, u8)>,
    /// Validator: accepted, refused, stale.
    pub rx: [u32; 3],
    /// Refusals by kind: unknown id, bad length, bad version, decode error.
    pub rx_refused: [u32; 4],
    /// Injected bus faults.
    pub fault_counts: FaultCounts,
    /// Real time: lateness of the 1 kHz ticks.
    pub lateness: Lateness,
    /// Real time: SYNC(c) sent → STATE(c) received (stamped on arrival), per joint and cycle
    /// (µs): mean, max, count.
    pub sync_to_state_us: (f64, f64, u64),
    /// Gains frames sent (instead of a command frame).
    pub gains_frames: u32,
    /// Real time: frames and bytes this node received (for the bus load).
    pub warnings: Vec<String>,
}

/// Runs the Cartesian process (dispatches on the preset's joint count).
pub fn run(spec: &NodeSpec, stop: &AtomicBool) -> Result<CartesianReport, String> {
    let scenario = crate::scenario::load(&spec.scenario).map_err(|e| e.to_string())?;
    match crate::scenario::validate::joint_count(&scenario.preset) {
        Some(7) => run_n::<7>(spec, &scenario, stop),
        Some(2) => run_n::<2>(spec, &scenario, stop),
        Some(1) => run_n::<1>(spec, &scenario, stop),
        _ => Err(format!("unsupported preset {}", scenario.preset)),
    }
}

fn rows<const R: usize>(m: &nalgebra::Matrix3<f64>) -> [f64; R] {
    core::array::from_fn(|i| m[(i / 3, i % 3)])
}

fn status_of<const N: usize>(task: &CartesianTask<N>, n: u64, t: f64) -> CartesianStatus {
    let st = task.status();
    let mut s = CartesianStatus {
        cycle: n,
        t,
        state: encode_state(st.state),
        error: core::array::from_fn(|i| st.error[i]),
        torque_use: st.torque_use,
        ..CartesianStatus::default()
    };
    let eq = st.equilibrium.cast::<f64>();
    s.equilibrium_pos = [eq.pos.x, eq.pos.y, eq.pos.z];
    s.equilibrium_rot = rows(&eq.rot);
    s.k_d = core::array::from_fn(|i| st.k_d[(i / 6, i % 6)]);
    if let Active::Joint(j) = task.active() {
        s.has_joint_target = 1;
        for (d, q) in s.joint_target.iter_mut().zip(j.q_d.iter()) {
            *d = f64::from(*q);
        }
    }
    if let Active::Cartesian(c) = task.active() {
        let lt = c.link_target.cast::<f64>();
        s.has_target = 1;
        s.target_pos = [lt.pos.x, lt.pos.y, lt.pos.z];
        s.target_rot = rows(&lt.rot);
        s.k_ext = core::array::from_fn(|i| f64::from(c.k_ext[(i, i)]));
        s.frame = match c.frame {
            StiffnessFrame::Base => 0,
            StiffnessFrame::Desired => 1,
            StiffnessFrame::Tool => 2,
        };
    }
    let x = task.stats();
    s.ticks = x.ticks;
    s.counters = [
        x.accepted_commands,
        x.rejected_commands,
        x.bad_feedback,
        x.holds,
        x.saturated,
        x.damping_fallbacks,
    ];
    s
}

struct Bus {
    port: CanPort,
    validator: Validator,
    faults: RxFaults,
    ok: bool,
    down: Option<(u64, String)>,
}

impl Bus {
    fn fail(&mut self, k: u64, e: &TransportError) {
        if self.ok {
            self.ok = false;
            let detail = std::error::Error::source(e).map_or_else(|| e.to_string(), |s| format!("{e}: {s}"));
            let msg = format!("CAN interface unusable at tick {k}: {detail}");
            eprintln!("cartesian node: {msg}");
            self.down.get_or_insert((k, msg));
        }
    }

    fn send(&mut self, k: u64, f: &wire::Frame) {
        if !self.ok {
            return;
        }
        if let Err(e) = self.port.send(f) {
            self.fail(k, &e);
        }
    }
}

#[allow(clippy::too_many_lines)]
fn run_n<const N: usize>(spec: &NodeSpec, s: &Scenario, stop: &AtomicBool) -> Result<CartesianReport, String> {
    let (world, mut setup) = build::<N>(s).map_err(|e| e.to_string())?;
    let period = world.plant.period();
    let World { mut task, ratio, .. } = world;
    let cycles = spec.ticks.div_ceil(ratio);
    let realtime = matches!(spec.pacing, Pacing::RealTime);
    let mut rep = CartesianReport {
        missing_states: vec![0; N],
        ..CartesianReport::default()
    };
    if realtime
        && spec.rt_priority > 0
        && let Some(w) = try_realtime(spec.rt_priority)
    {
        rep.warnings.push(format!("cartesian node: {w}"));
    }
    let run = RunIpc::new(&spec.run_id).map_err(|e| e.to_string())?;
    let mut common = Common::open(&run, "cartesian")?;
    let status = pubsub::<CartesianStatus>(&common.node, &run, Service::CartesianStatus)?
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(err("status publisher"))?;
    let port = CanPort::open(
        &spec.can,
        &common.node,
        &run,
        spec.process_index,
        super::can::Listen::JointFrames,
    )?;
    let mut bus = Bus {
        port,
        validator: Validator::default(),
        faults: RxFaults::new(spec.bus_faults.clone(), spec.process_index),
        ok: true,
        down: None,
    };
    let joint_process: [Option<u32>; N] = core::array::from_fn(|j| spec.process_of_joint(j));
    let wake = common.listener(&run, Service::OtherWake)?;
    // Lockstep: the plant's samples tell where the joints are in the cycle (subscribed before
    // the start, so no sample is missed).
    let sensors = if realtime {
        None
    } else {
        Some(
            pubsub::<SensorFrame>(&common.node, &run, Service::Sensors)?
                .subscriber_builder()
                .create()
                .map_err(err("sensor subscriber"))?,
        )
    };
    let plant_process = spec.index_of(&Role::Plant);
    let mut tx = CommandTx::new();
    common.announce_ready(spec.process_index);
    let start_ns = common.wait_start(&wake, stop, Duration::from_secs(120))?.start_ns;
    // After the start the wake-up listener serves the plant clock only: the plant wakes it once
    // per cycle (`event::CYCLE`), not every tick.
    let mut plant_clock = sensors.map(|sub| PlantClock {
        sub,
        wake,
        tick: None,
        ended: false,
        events: Vec::new(),
    });

    let mut fb: [JointFeedback; N] = through_wire_reports(&[JointStateReport::default(); N], 0);
    let mut latest: [Option<(u64, wire::JointState)>; N] = [None; N];
    let mut started = false;
    let mut running = false;
    let mut next_cmd = 0usize;
    let stall = Duration::from_millis(spec.stall_timeout_ms.max(1));
    let period_ns = (period * 1e9).round() as u64 * ratio;
    let mut lateness = Lateness::default();
    let mut sync_sent: Vec<u64> = Vec::new();
    let (mut lat_sum, mut lat_max, mut lat_n) = (0.0f64, 0.0f64, 0u64);
    let mut arrival_latency = 0.0f64;
    let mut early: Vec<wire::Frame> = Vec::new();
    let mut end = "completed";
    let mut n: u64 = 0;
    while n < cycles {
        if stop.load(Ordering::Relaxed) || common.control().flags & control_flags::STOP != 0 {
            end = "stopped";
            break;
        }
        let k = n * ratio;
        let t = k as f64 * period;
        let ideal = if realtime { start_ns + n * period_ns } else { 0 };
        let down = common.control().flags & control_flags::BUS_DOWN != 0;
        bus.port.set_down(down);
        if realtime {
            // Until the tick: read the bus, stamping each state's arrival.
            loop {
                let now = monotonic_ns();
                if now >= ideal || !bus.ok {
                    break;
                }
                match bus.port.recv(Duration::from_nanos(ideal - now)) {
                    Ok(Some(f)) => {
                        if let Ok(Message::State { state, .. }) = decode(f.id, f.payload())
                            && let Some(sent) = sync_sent.get(usize::from(state.cycle) % 4096)
                            && *sent > 0
                        {
                            let us = monotonic_ns().saturating_sub(*sent) as f64 / 1e3;
                            lat_sum += us;
                            lat_n += 1;
                            lat_max = lat_max.max(us);
                            arrival_latency = arrival_latency.max(us);
                        }
                        early.push(f);
                    }
                    Ok(None) => {}
                    Err(e) => {
                        bus.fail(n * ratio, &e);
                        break;
                    }
                }
            }
            sleep_until(ideal);
        } else if n > 0
            && let Some(pc) = plant_clock.as_mut()
        {
            // The task's slot: the joints' phase-2 tick 3n − 1.
            pc.wait_for(&mut common, n * ratio - 1, plant_process, stop, stall)?;
        }
        let tick_start = monotonic_ns();
        let now_us = if realtime {
            tick_start / 1000
        } else {
            (t * 1e6).round() as u64
        };
        let cycle_latency = core::mem::take(&mut arrival_latency);
        // --- Receive the joints' STATE(n), sampled at the phase-0 tick k − ratio.
        if n > 0 && bus.ok {
            let mut raw_seen = [false; N];
            let waited = Instant::now();
            for f in bus.faults.due(now_us) {
                handle(&mut bus, &mut latest, &mut rep, n, now_us, t, f);
            }
            for f in early.drain(..) {
                if let Ok(Message::State { node, state }) = decode(f.id, f.payload()) {
                    let j = usize::from(node).saturating_sub(1);
                    if j < N && u64::from(state.cycle) == n % 65536 {
                        raw_seen[j] = true;
                    }
                }
                handle(&mut bus, &mut latest, &mut rep, n, now_us, t, f);
            }
            loop {
                let c = common.control();
                let pending =
                    (0..N).any(|j| !raw_seen[j] && joint_process[j].is_some_and(|p| c.alive_mask & (1u64 << p) != 0));
                let timeout = if realtime || !pending {
                    Duration::ZERO
                } else {
                    Duration::from_millis(2)
                };
                match bus.port.recv(timeout) {
                    Ok(Some(f)) => {
                        if let Ok(Message::State { node, state }) = decode(f.id, f.payload()) {
                            let j = usize::from(node).saturating_sub(1);
                            if j < N && u64::from(state.cycle) == n % 65536 {
                                raw_seen[j] = true;
                            }
                        }
                        handle(&mut bus, &mut latest, &mut rep, n, now_us, t, f);
                    }
                    Ok(None) => {
                        if realtime || !pending || c.flags & control_flags::STOP != 0 || stop.load(Ordering::Relaxed) {
                            break;
                        }
                        if waited.elapsed() > stall {
                            return Err(format!(
                                "lockstep stalled at cycle {n}: states missing from live joint nodes after {stall:?}"
                            ));
                        }
                    }
                    Err(e) => {
                        bus.fail(k, &e);
                        break;
                    }
                }
            }
        }
        let mut missing_mask = 0u32;
        if n > 0 {
            for j in 0..N {
                fb[j] = match &latest[j] {
                    Some((got, st)) if n.saturating_sub(*got) <= u64::from(spec.max_missed_states) => feedback_of(st),
                    _ => MISSING_FEEDBACK,
                };
                if latest[j].as_ref().is_none_or(|(got, _)| *got != n) {
                    rep.missing_states[j] += 1;
                    missing_mask |= 1 << j;
                }
            }
            // --- The timeline, exactly as the in-process run applies it (`hil::sim::run::run_n`):
            // the first command once the joints report valid sensors (retried while the task has
            // no feedback, up to 0.1 s), then enable; timed commands once every joint is enabled
            // (the world's brakes are off: the first cycle whose states are all Enabled).
            running |= fb.iter().all(|f| f.health == NodeState::Enabled);
            if !started {
                match task.command(&setup.command) {
                    Ok(()) => {
                        task.enable();
                        started = true;
                    }
                    Err(Reject::NoFeedback) if t < 0.1 => {}
                    Err(r) => {
                        rep.error = Some(format!("initial command rejected: {r:?}"));
                        end = "initial command rejected";
                        break;
                    }
                }
            }
            while let Some(tc) = s.commands.get(next_cmd).filter(|c| running && c.t_s <= t + 1e-9) {
                let cmd = apply(&setup.command, tc, &setup.tool0);
                let result = task.command(&cmd);
                let accepted = result.is_ok();
                if accepted {
                    setup.command = cmd;
                }
                if accepted == tc.expect_reject {
                    rep.error.get_or_insert(format!(
                        "command at t = {} s was {} (expected {})",
                        tc.t_s,
                        if accepted {
                            "accepted".to_string()
                        } else {
                            format!("rejected: {:?}", result.err().unwrap_or(Reject::NoFeedback))
                        },
                        if tc.expect_reject { "a rejection" } else { "acceptance" }
                    ));
                }
                rep.commands.push(CommandOutcome {
                    t_s: tc.t_s,
                    accepted,
                    reject: result.err().as_ref().map(|r| format!("{r:?}")),
                    expect_reject: tc.expect_reject,
                });
                next_cmd += 1;
            }
        }
        let mut st = status_of(&task, n, t);
        // --- The tick and the commands of cycle n + 1.
        let out = task.tick(&fb);
        if let TaskState::Hold(r) = task.status().state
            && r != firmware::cartesian::HoldReason::Commanded
        {
            rep.hold.get_or_insert((n, format!("{r:?}")));
        }
        let c = (n + 1) as u16;
        for f in &encode_output(&mut tx, c, &out) {
            bus.send(k, f);
        }
        if realtime {
            let slot = usize::from(c) % 4096;
            if sync_sent.len() <= slot {
                sync_sent.resize(4096, 0);
            }
            sync_sent[slot] = monotonic_ns();
        }
        bus.send(k, &Message::Sync(Sync { cycle: c }).encode());
        // --- Status for the recorder (n > 0: where the in-process run records).
        if n > 0 {
            st.enable = u32::from(out.enable);
            #[allow(clippy::needless_range_loop)] // four arrays of different lengths
            for i in 0..N.min(MAX_JOINTS) {
                st.torque[i] = out.joints[i].torque_nm;
                st.gravity[i] = out.joints[i].gravity_nm;
                st.health[i] = match fb[i].health {
                    NodeState::Disabled => 0,
                    NodeState::Ready => 1,
                    NodeState::Enabled => 2,
                    NodeState::Hold => 3,
                    NodeState::Fault => 4,
                };
            }
            st.missing_mask = missing_mask;
            let vc = bus.validator.counters();
            st.rx = [vc.accepted, vc.rejected(), vc.stale];
            st.fault_frames = [
                bus.faults.counts.dropped as u32,
                bus.faults.counts.corrupted as u32,
                bus.faults.counts.delayed as u32,
            ];
            st.sync_to_state_us = cycle_latency as f32;
            st.late_us = (tick_start.saturating_sub(ideal)) as f32 / 1e3;
            st.deadline_misses = lateness.deadline_misses as u32;
            send(&status, st)?;
        }
        if realtime {
            lateness.record(ideal, tick_start, monotonic_ns(), period_ns);
        }
        n += 1;
    }
    lateness.finish();
    rep.lateness = lateness;
    rep.sync_to_state_us = (if lat_n > 0 { lat_sum / lat_n as f64 } else { 0.0 }, lat_max, lat_n);
    rep.gains_frames = tx.gains_frames();
    rep.cycles = n;
    rep.end = end.into();
    let x = task.stats();
    rep.task = vec![
        ("ticks".into(), x.ticks as f64),
        ("accepted_commands".into(), f64::from(x.accepted_commands)),
        ("rejected_commands".into(), f64::from(x.rejected_commands)),
        ("bad_feedback".into(), f64::from(x.bad_feedback)),
        ("damping_fallbacks".into(), f64::from(x.damping_fallbacks)),
        ("saturated".into(), f64::from(x.saturated)),
        ("holds".into(), f64::from(x.holds)),
        ("alpha_g_bound".into(), f64::from(task.constants().alpha_g)),
        ("gravity_gradient_bound".into(), f64::from(task.constants().alpha)),
    ];
    let fs = task.status().state;
    rep.final_state = format!("{fs:?}");
    rep.final_state_ok = matches!(fs, TaskState::Cartesian(_) | TaskState::Joint)
        || matches!(setup.command, firmware::cartesian::command::Command::Hold);
    let vc = bus.validator.counters();
    rep.rx = [vc.accepted, vc.rejected(), vc.stale];
    rep.rx_refused = [vc.unknown_id, vc.bad_length, vc.bad_version, vc.decode_error];
    rep.fault_counts = bus.faults.counts;
    rep.bus_down = bus.down.take();
    Ok(rep)
}

/// Lockstep: the plant's tick, from its sensor samples (published at the start of each tick).
struct PlantClock {
    sub: Sub<SensorFrame>,
    wake: iceoryx2::port::listener::Listener<host_sim::ipc::ports::Ipc>,
    tick: Option<u64>,
    ended: bool,
    events: Vec<usize>,
}

impl PlantClock {
    /// Waits until the plant has published the sample of tick `k` (the joints are in tick k),
    /// the plant ended or is gone, or the run stops.
    fn wait_for(
        &mut self,
        common: &mut Common,
        k: u64,
        plant: Option<u32>,
        stop: &AtomicBool,
        stall: Duration,
    ) -> Result<(), String> {
        let started = Instant::now();
        loop {
            while let Ok(Some(s)) = self.sub.receive() {
                self.tick = Some(self.tick.map_or(s.tick, |t| t.max(s.tick)));
                self.ended |= s.flags & sensor_flags::END != 0;
            }
            if self.ended || self.tick.is_some_and(|t| t >= k) {
                return Ok(());
            }
            let c = common.control();
            let plant_alive = plant.is_none_or(|p| c.alive_mask & (1u64 << p) != 0);
            if !plant_alive || c.flags & control_flags::STOP != 0 || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            if started.elapsed() > stall {
                return Err(format!(
                    "lockstep stalled: no sample of tick {k} from the live plant within {stall:?}"
                ));
            }
            wait_events(&self.wake, Duration::from_millis(5), &mut self.events)?;
        }
    }
}

/// One received frame: through the fault layer and the validator; keeps each joint's newest state.
fn handle<const N: usize>(
    bus: &mut Bus,
    latest: &mut [Option<(u64, wire::JointState)>; N],
    rep: &mut CartesianReport,
    n: u64,
    now_us: u64,
    t: f64,
    f: wire::Frame,
) {
    let is_joint_frame = matches!(
        MessageId::from_raw(f.id),
        Some(MessageId::State(_) | MessageId::Emergency(1..))
    );
    if !is_joint_frame {
        return;
    }
    let Some(f) = bus.faults.filter(now_us, t, f) else {
        return;
    };
    match bus.validator.accept(now_us, f.id, f.payload()) {
        Ok(Message::State { node, state }) => {
            let j = usize::from(node).saturating_sub(1);
            if let Some(slot) = latest.get_mut(j) {
                let st = wire::JointState::from_frame(&state);
                // The state tagged c was sampled at the phase-0 tick SYNC(c) started; its age
                // counts in cycles from there.
                let cycle = n - (n % 65536) + u64::from(state.cycle);
                *slot = Some((cycle.min(n), st));
            }
        }
        Ok(Message::Emergency { node, emcy }) => rep.emergencies.push((n, node, emcy.code.0)),
        _ => {}
    }
}
