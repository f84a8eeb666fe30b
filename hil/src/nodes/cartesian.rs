//! The Cartesian node process: `firmware::node::MasterNode` (the 1 kHz Cartesian task, bus
//! master) on the host, driven as the central board drives it: frames in (`handle_frame`), the
//! task (`handle_task`), the cycle start (`handle_cycle_start`, SYNC), frames out
//! (`poll_transmit`). It runs the scenario's timeline (`hil::sim::timeline`: first command and
//! enable, timed commands) exactly as the in-process run does. This file only moves bytes: it
//! never builds, parses or acts on a frame.
//!
//! ```text
//!  lockstep, cycle n (before joint tick 3n):
//!    n > 0: wait for the plant's sample of tick 3n − 1 (phase 2: the task's slot in the cycle)
//!           hand frames to the node until STATE(n) of every live joint is in (the node says)
//!           → timeline (command, enable), status for the recorder
//!    handle_task → COMMAND(n + 1), handle_cycle_start → SYNC(n + 1), onto the bus
//!  real time: the same at 1 kHz of CLOCK_MONOTONIC; between two ticks the process hands the
//!  node every frame on arrival and times SYNC(c) sent → STATE(c) received (`sync_to_state_us`).
//! ```
//!
//! A joint whose state is older than `max_missed_states` cycles counts as missing: its feedback
//! is NaN and the task holds the arm (its BadFeedback reaction); a hold that lasts becomes a
//! controlled stop with the brakes on (`MasterNode`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use firmware::cartesian::validation::Active;
use firmware::cartesian::{CartesianTask, StiffnessFrame, TaskState};
use firmware::node::{self, MasterNode, Received};
use host_sim::ipc::SensorFrame;
use host_sim::ipc::clock::{Lateness, monotonic_ns, sleep_until, try_realtime};
use host_sim::ipc::payload::control_flags;
use host_sim::ipc::payload::sensor_flags;
use host_sim::ipc::ports::{Common, err, pubsub, send};
use host_sim::ipc::ports::{Sub, wait_events};
use host_sim::ipc::{MAX_JOINTS, Pacing, RunIpc, Service};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

use super::can::{CanPort, FaultCounts, RxFaults};
use super::joint::RefusedFrames;
use super::spec::{NodeSpec, Role};
use super::status::{CartesianStatus, encode_state};
use crate::bus::{BusFrame, TransportError};
use crate::scenario::Scenario;
use crate::sim::build::build;
use crate::sim::run::CommandOutcome;
use crate::sim::timeline::Timeline;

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
    /// Refusals before the codec: remote, extended, classic, error frames.
    pub refused_frames: RefusedFrames,
    /// Frames the node could not queue (its transmit queue was full).
    pub tx_overflow: u32,
    /// Safety holds the master turned into a controlled stop (quick stop, then the brakes).
    pub safety_stops: u32,
    /// First cycle of that stop.
    pub stop_cycle: Option<u64>,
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

    /// Everything the node wants on the bus.
    fn send_all<const N: usize>(&mut self, k: u64, m: &mut MasterNode<N>) {
        while let Some(f) = m.poll_transmit() {
            if self.ok
                && let Err(e) = self.port.send(&f)
            {
                self.fail(k, &e);
            }
        }
    }
}

/// Node time (ns) of cycle n's task in lockstep: the in-process world's clock (T = t + 1 ms), at
/// the plant tick 3n − 1 the process waits for.
fn lockstep_ns(n: u64) -> u64 {
    1_000_000 + n * 1_000_000
}

#[allow(clippy::too_many_lines)]
fn run_n<const N: usize>(spec: &NodeSpec, s: &Scenario, stop: &AtomicBool) -> Result<CartesianReport, String> {
    let (world, mut setup) = build::<N>(s).map_err(|e| e.to_string())?;
    let period = world.plant.period();
    let ratio = world.ratio;
    let mut master = world.master;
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

    let mut timeline = Timeline::new();
    let stall = Duration::from_millis(spec.stall_timeout_ms.max(1));
    let period_ns = (period * 1e9).round() as u64 * ratio;
    let cycle_s = period * ratio as f64;
    let mut lateness = Lateness::default();
    let mut sync_sent: Vec<u64> = vec![0; 4096];
    let (mut lat_sum, mut lat_max, mut lat_n) = (0.0f64, 0.0f64, 0u64);
    let mut arrival_latency = 0.0f64;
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
            // Until the tick: every frame to the node on arrival, timing SYNC(c) → STATE(c).
            loop {
                let now = monotonic_ns();
                if now >= ideal || !bus.ok {
                    break;
                }
                match bus.port.recv(Duration::from_nanos(ideal - now)) {
                    Ok(Some(f)) => {
                        let at = node::Instant::from_nanos(monotonic_ns());
                        if let Some(Received::State { cycle, .. }) =
                            deliver(&mut bus, &mut master, &mut rep, at, t, f, &mut 0)
                            && let Some(sent) = sync_sent.get(usize::from(cycle) % 4096)
                            && *sent > 0
                        {
                            let us = at.as_nanos().saturating_sub(*sent) as f64 / 1e3;
                            lat_sum += us;
                            lat_n += 1;
                            lat_max = lat_max.max(us);
                            arrival_latency = arrival_latency.max(us);
                        }
                    }
                    Ok(None) => {}
                    Err(e) => {
                        bus.fail(k, &e);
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
        let now = if realtime {
            node::Instant::from_nanos(tick_start)
        } else {
            node::Instant::from_nanos(lockstep_ns(n))
        };
        let cycle_latency = core::mem::take(&mut arrival_latency);
        // States of this cycle the fault layer took away (they count as arrived for the wait).
        let mut taken_now = 0u32;
        // --- The joints' STATE(n), sampled at their phase-0 tick k − ratio.
        if n > 0 && bus.ok {
            for f in bus.faults.due(now.as_micros()) {
                hand_over(&mut master, &mut rep, now, &f);
            }
            let waited = Instant::now();
            loop {
                let c = common.control();
                let heard = master.heard(n as u16) | taken_now;
                let pending = (0..N).any(|j| {
                    heard & (1 << j) == 0 && joint_process[j].is_some_and(|p| c.alive_mask & (1u64 << p) != 0)
                });
                let timeout = if realtime || !pending {
                    Duration::ZERO
                } else {
                    Duration::from_millis(2)
                };
                match bus.port.recv(timeout) {
                    Ok(Some(f)) => {
                        deliver(&mut bus, &mut master, &mut rep, now, t, f, &mut taken_now);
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
        let heard = master.heard(n as u16);
        let mut missing_mask = 0u32;
        if n > 0 {
            for (j, m) in rep.missing_states.iter_mut().enumerate() {
                if heard & (1 << j) == 0 {
                    *m += 1;
                    missing_mask |= 1 << j;
                }
            }
            // The timeline, exactly as the in-process run applies it (`hil::sim::timeline`).
            let fb = master.current_feedback();
            timeline.before_task(s, &mut setup, master.task_mut(), &fb, n as f64 * cycle_s);
            if timeline.fatal {
                end = "initial command rejected";
                break;
            }
        }
        let mut st = status_of(master.task(), n, t);
        // --- The task, the commands of cycle n + 1, SYNC(n + 1).
        let out = *master.handle_task(now);
        let fb = *master.feedback();
        if let TaskState::Hold(r) = master.task().status().state
            && r != firmware::cartesian::HoldReason::Commanded
        {
            rep.hold.get_or_insert((n, format!("{r:?}")));
        }
        if master.stopping() {
            rep.stop_cycle.get_or_insert(n);
        }
        master.handle_cycle_start(now);
        if realtime && let Some(slot) = sync_sent.get_mut(usize::from(master.cycle()) % 4096) {
            *slot = monotonic_ns();
        }
        bus.send_all(k, &mut master);
        // --- Status for the recorder (n > 0: where the in-process run records).
        if n > 0 {
            st.enable = u32::from(out.enable);
            #[allow(clippy::needless_range_loop)] // four arrays of different lengths
            for i in 0..N.min(MAX_JOINTS) {
                st.torque[i] = out.joints[i].torque_nm;
                st.gravity[i] = out.joints[i].gravity_nm;
                st.health[i] = u8::from(fb[i].health);
            }
            st.missing_mask = missing_mask;
            let vc = master.wire_counters();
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
    rep.commands = std::mem::take(&mut timeline.commands);
    rep.error = timeline.error.take();
    lateness.finish();
    rep.lateness = lateness;
    rep.sync_to_state_us = (if lat_n > 0 { lat_sum / lat_n as f64 } else { 0.0 }, lat_max, lat_n);
    rep.gains_frames = master.gains_frames();
    rep.cycles = n;
    rep.end = end.into();
    let task = master.task();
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
    let vc = master.wire_counters();
    rep.rx = [vc.accepted, vc.rejected(), vc.stale];
    rep.rx_refused = [vc.unknown_id, vc.bad_length, vc.bad_version, vc.decode_error];
    rep.refused_frames = RefusedFrames::of(&master.stats().refused);
    rep.tx_overflow = master.tx_counts().1;
    rep.safety_stops = master.stats().safety_stops;
    rep.fault_counts = bus.faults.counts;
    rep.bus_down = bus.down.take();
    Ok(rep)
}

/// One frame from the interface: through the injected-fault layer to the node. A state the
/// fault layer took away (lost, corrupted, delayed) is noted in `taken` (bit j for joint j + 1):
/// in lockstep it was on the wire all the same, so the wait for the cycle's states ends.
fn deliver<const N: usize>(
    bus: &mut Bus,
    master: &mut MasterNode<N>,
    rep: &mut CartesianReport,
    now: node::Instant,
    t: f64,
    f: BusFrame,
    taken: &mut u32,
) -> Option<Received> {
    let (f, slot) = bus.faults.filter_tagged(now.as_micros(), t, f);
    if let Some(crate::bus::faults::Slot::State(n)) = slot {
        *taken |= 1u32.checked_shl(u32::from(n).saturating_sub(1)).unwrap_or(0);
    }
    Some(hand_over(master, rep, now, &f?))
}

/// Gives a frame to the node; notes the emergencies it reports.
fn hand_over<const N: usize>(
    master: &mut MasterNode<N>,
    rep: &mut CartesianReport,
    now: node::Instant,
    f: &BusFrame,
) -> Received {
    let r = master.handle_frame(now, &f.as_rx(now));
    if let Received::Emergency { node, code } = r {
        rep.emergencies.push((u64::from(master.cycle()), node, code.0));
    }
    r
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
