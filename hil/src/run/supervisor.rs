//! The supervisor: starts the plant and node processes, releases them together, drains the
//! recorders' services, executes the process and interface faults at their sim times (lockstep:
//! at barriers where the plant waits; real time: at wall-clock times), notices every exit, and
//! stops everything cleanly, proving afterwards that no process and no iceoryx2 resource of the
//! run is left.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use host_sim::ipc::clock::monotonic_ns;
use host_sim::ipc::names::event;
use host_sim::ipc::payload::{control_flags, telemetry_flags};
use host_sim::ipc::ports::{Ipc, Pub, Sub, err, event as event_service, pubsub, send};
use host_sim::ipc::{Control, RunIpc, Service, Telemetry};
use host_sim::serve::ServeReport;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use serde::Serialize;

use crate::nodes::cartesian::CartesianReport;
use crate::nodes::joint::JointReport;
use crate::nodes::spec::{CanSpec, ProcessInfo, Role};
use crate::nodes::status::{CartesianStatus, JointStatus};

/// A process fault the supervisor executes.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// SIGKILL.
    Kill(u32),
    /// SIGSTOP, then SIGCONT after the wall-clock duration.
    Pause(u32, Duration),
    /// Interface down (SocketCAN: `ip link set`; shared-memory bus: the control flag).
    LinkDown,
    /// Interface up again.
    LinkUp,
}

/// An action at a plant tick (lockstep barrier) / sim time (real time).
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled {
    /// Which scenario fault it belongs to.
    pub fault: usize,
    /// Lockstep: the barrier tick.
    pub tick: u64,
    /// Sim time (s) (real time: wall time after the start).
    pub t_s: f64,
    /// What to do.
    pub action: Action,
}

/// A process to start.
#[derive(Debug, Clone)]
pub struct Launch {
    /// Its table entry.
    pub info: ProcessInfo,
    /// Short name (logs).
    pub name: String,
    /// Executable.
    pub exe: PathBuf,
    /// Arguments.
    pub args: Vec<String>,
}

/// What happened to one process.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessOutcome {
    /// Name.
    pub name: String,
    /// Index.
    pub index: u32,
    /// Exit code (None: killed by a signal).
    pub exit_code: Option<i32>,
    /// The signal that ended it, if any.
    pub signal: Option<i32>,
    /// The supervisor killed it on purpose (a fault) or at the end.
    pub killed_by_supervisor: bool,
    /// Wall time of the exit after the start (s).
    pub exit_wall_s: f64,
    /// The last lines of its log.
    pub log_tail: String,
}

/// The executed faults.
#[derive(Debug, Clone, Serialize)]
pub struct FaultEvent {
    /// Scenario fault index.
    pub fault: usize,
    /// What was done.
    pub action: String,
    /// Plant tick (lockstep) or the latest tick seen (real time).
    pub tick: u64,
    /// Sim time (s).
    pub t_s: f64,
    /// Error, if it could not be done.
    pub error: Option<String>,
}

/// The cleanup check after the run.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Cleanup {
    /// iceoryx2 files of the run present after every process ended and the supervisor closed its
    /// ports, before the sweep (what the processes left: crashed ones leave segments behind).
    pub files_after_exit: Vec<String>,
    /// Files still there after the sweep (must be empty).
    pub files_left: Vec<String>,
    /// Services of the run iceoryx2 still lists (must be empty).
    pub services_left: Vec<String>,
    /// Processes whose command line names the run (must be empty).
    pub processes_left: Vec<String>,
    /// Everything clean.
    pub clean: bool,
}

/// Frames seen on the bus.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct BusCount {
    /// Frames.
    pub frames: u64,
    /// Their total time on a 1 / 5 Mbit/s CAN FD bus (s).
    pub bus_time_s: f64,
    /// Data bytes.
    pub bytes: u64,
    /// Frames that are not the protocol's, by kind (what the nodes refuse): remote, 29-bit id,
    /// classic CAN, error frames.
    pub foreign: [u64; 4],
}

/// Everything the supervisor collected.
#[derive(Default)]
pub struct Collected {
    /// Plant telemetry.
    pub telemetry: Vec<Telemetry>,
    /// Cartesian status.
    pub cartesian: Vec<CartesianStatus>,
    /// Joint status.
    pub joints: Vec<JointStatus>,
    /// The plant's report.
    pub plant: Option<ServeReport>,
    /// The Cartesian node's report.
    pub cartesian_report: Option<CartesianReport>,
    /// The joint processes' reports.
    pub joint_reports: Vec<JointReport>,
    /// Per process.
    pub processes: Vec<ProcessOutcome>,
    /// Executed faults.
    pub faults: Vec<FaultEvent>,
    /// Bus traffic.
    pub bus: BusCount,
    /// Wall time from the start release to the end (s).
    pub wall_s: f64,
    /// The cleanup check.
    pub cleanup: Cleanup,
    /// Problems of the run itself (a stall, a crash nobody asked for, a timeout).
    pub errors: Vec<String>,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// How to run.
pub struct Plan {
    /// The run.
    pub run: RunIpc,
    /// Processes (index 0: plant, 1: Cartesian, then joint processes).
    pub launches: Vec<Launch>,
    /// Lockstep (else real time).
    pub lockstep: bool,
    /// Faults.
    pub schedule: Vec<Scheduled>,
    /// The CAN transport.
    pub can: CanSpec,
    /// Plant ticks (for the progress bar).
    pub ticks: u64,
    /// Plant period (s).
    pub period: f64,
    /// Show a progress bar.
    pub progress: bool,
    /// Where logs and reports go.
    pub out: PathBuf,
    /// Give up after this much wall time.
    pub wall_limit: Duration,
}

struct Proc {
    launch: Launch,
    child: Child,
    exit: Option<ExitStatus>,
    exit_wall: f64,
    killed: bool,
    paused_until: Option<Instant>,
    log: PathBuf,
}

struct Ports {
    control: Pub<Control>,
    wakes: Vec<Notifier<Ipc>>,
    ready: Listener<Ipc>,
    telemetry: Sub<Telemetry>,
    cartesian: Sub<CartesianStatus>,
    joints: Sub<JointStatus>,
    _node: Node<Ipc>,
}

impl Ports {
    fn open(run: &RunIpc) -> Result<Self, String> {
        let node = run.node("supervisor")?;
        let control = pubsub::<Control>(&node, run, Service::Control)?
            .publisher_builder()
            .create()
            .map_err(err("control publisher"))?;
        let mut wakes = Vec::new();
        for w in [Service::PlantWake, Service::JointWake, Service::OtherWake] {
            wakes.push(
                event_service(&node, run, w)?
                    .notifier_builder()
                    .create()
                    .map_err(err("notifier"))?,
            );
        }
        let ready = event_service(&node, run, Service::OtherWake)?
            .listener_builder()
            .create()
            .map_err(err("listener"))?;
        let telemetry = pubsub::<Telemetry>(&node, run, Service::Telemetry)?
            .subscriber_builder()
            .create()
            .map_err(err("telemetry subscriber"))?;
        let cartesian = pubsub::<CartesianStatus>(&node, run, Service::CartesianStatus)?
            .subscriber_builder()
            .create()
            .map_err(err("status subscriber"))?;
        let joints = pubsub::<JointStatus>(&node, run, Service::JointStatus)?
            .subscriber_builder()
            .create()
            .map_err(err("status subscriber"))?;
        // Open the services the processes use, with the same settings, so nothing races on creation.
        let _ = pubsub::<host_sim::ipc::SensorFrame>(&node, run, Service::Sensors)?;
        let _ = pubsub::<host_sim::ipc::ActuatorFrame>(&node, run, Service::Actuators)?;
        Ok(Self {
            _node: node,
            control,
            wakes,
            ready,
            telemetry,
            cartesian,
            joints,
        })
    }

    fn publish(&self, c: &Control) -> Result<(), String> {
        send(&self.control, *c)?;
        for w in &self.wakes {
            let _ = w.notify_with_custom_event_id(EventId::new(event::CONTROL));
        }
        Ok(())
    }

    fn drain(&self, into: &mut Collected) -> (Option<u64>, Option<u64>) {
        let mut held = None;
        let mut last = None;
        while let Ok(Some(s)) = self.telemetry.receive() {
            if s.flags & telemetry_flags::HELD != 0 {
                held = Some(s.tick);
            } else {
                into.telemetry.push(*s);
            }
            last = Some(s.tick);
        }
        while let Ok(Some(s)) = self.cartesian.receive() {
            into.cartesian.push(*s);
        }
        while let Ok(Some(s)) = self.joints.receive() {
            into.joints.push(*s);
        }
        (held, last)
    }
}

fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let v: Vec<&str> = text.lines().collect();
    v[v.len().saturating_sub(lines)..].join("\n")
}

fn spawn(l: &Launch, logs: &Path) -> Result<(Child, PathBuf), String> {
    let log = logs.join(format!("{}.log", l.name));
    let f = File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let f2 = f.try_clone().map_err(|e| e.to_string())?;
    let child = Command::new(&l.exe)
        .args(&l.args)
        .stdin(Stdio::null())
        .stdout(f)
        .stderr(f2)
        .spawn()
        .map_err(|e| format!("cannot start {} ({}): {e}", l.name, l.exe.display()))?;
    Ok((child, log))
}

fn signal(p: &Proc, s: Signal) -> Result<(), String> {
    let pid = Pid::from_raw(p.child.id() as i32);
    kill(pid, s).map_err(|e| format!("{s:?} to {}: {e}", p.launch.name))
}

/// The counting bus monitor (a listen-only node on the interface).
fn bus_monitor(can: &CanSpec, run: &RunIpc, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<BusCount> {
    let can = can.clone();
    let run = run.clone();
    std::thread::spawn(move || {
        let mut count = BusCount::default();
        let mut add = |f: &crate::bus::BusFrame| {
            use firmware::node::FrameFormat;
            count.frames += 1;
            count.bytes += u64::from(f.len);
            count.bus_time_s += crate::bus::model::frame_time_ps(
                f,
                shared_model::wire::busload::BitRates::ARM,
                crate::bus::model::Stuffing::Exact,
            ) as f64
                * 1e-12;
            let kind = match (f.format, f.extended) {
                (FrameFormat::Remote, _) => Some(0),
                (FrameFormat::Error, _) => Some(3),
                (_, true) => Some(1),
                (FrameFormat::Classic, false) => Some(2),
                (FrameFormat::Fd { .. }, false) => None,
            };
            if let Some(i) = kind {
                count.foreign[i] += 1;
            }
        };
        let mut port = match &can {
            CanSpec::SocketCan { iface } => match crate::bus::socketcan::SocketCanTransport::open(iface) {
                Ok(p) => crate::nodes::can::CanPort::Socket(p),
                Err(_) => return count,
            },
            CanSpec::Shm => {
                let Ok(node) = run.node("busmonitor") else { return count };
                match crate::nodes::can::ShmBus::open(&node, &run, u32::MAX, crate::nodes::can::Listen::All) {
                    Ok(b) => {
                        let mut port = crate::nodes::can::CanPort::Shm(Box::new(b));
                        while !stop.load(Ordering::Relaxed) {
                            if let Ok(Some(f)) = port.recv(Duration::from_millis(20)) {
                                add(&f);
                            }
                        }
                        drop(port);
                        drop(node);
                        return count;
                    }
                    Err(_) => return count,
                }
            }
        };
        while !stop.load(Ordering::Relaxed) {
            match port.recv(Duration::from_millis(20)) {
                Ok(Some(f)) => add(&f),
                Ok(None) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(5)),
            }
        }
        count
    })
}

fn processes_naming(marker: &str) -> Vec<String> {
    let mut out = Vec::new();
    let me = std::process::id();
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            if pid == me {
                continue;
            }
            let cmd = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(marker) {
                out.push(format!("{pid}: {}", cmd.trim()));
            }
        }
    }
    out
}

/// Runs the plan; returns what was collected (never leaves a process behind).
#[allow(clippy::too_many_lines)]
pub fn supervise(plan: &Plan, stop: &AtomicBool) -> Result<Collected, String> {
    let mut col = Collected::default();
    let logs = plan.out.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
    let ports = Ports::open(&plan.run)?;
    let mut procs: Vec<Proc> = Vec::new();
    let all_mask: u64 = plan.launches.iter().fold(0, |m, l| m | (1u64 << l.info.index));
    let mut control = Control {
        generation: 1,
        alive_mask: all_mask,
        release_tick: 0,
        start_ns: 0,
        flags: 0,
        reserved: 0,
    };
    ports.publish(&control)?;
    let mon_stop = Arc::new(AtomicBool::new(false));
    let monitor = bus_monitor(&plan.can, &plan.run, Arc::clone(&mon_stop));
    std::thread::sleep(Duration::from_millis(50));
    for l in &plan.launches {
        match spawn(l, &logs) {
            Ok((child, log)) => procs.push(Proc {
                launch: l.clone(),
                child,
                exit: None,
                exit_wall: 0.0,
                killed: false,
                paused_until: None,
                log,
            }),
            Err(e) => {
                col.errors.push(e);
                break;
            }
        }
    }
    // --- Wait until every process announced itself ready.
    let t_ready = Instant::now();
    let mut ready = 0u64;
    let mut evs = Vec::new();
    while col.errors.is_empty() && ready & all_mask != all_mask {
        let _ = host_sim::ipc::ports::wait_events(&ports.ready, Duration::from_millis(20), &mut evs);
        for id in &evs {
            if (100..100 + 64).contains(id) {
                ready |= 1u64 << (id - 100);
            }
        }
        for p in &mut procs {
            if let Ok(Some(st)) = p.child.try_wait() {
                col.errors.push(format!(
                    "{} exited during start-up ({st}):\n{}",
                    p.launch.name,
                    tail(&p.log, 15)
                ));
                p.exit = Some(st);
            }
        }
        if t_ready.elapsed() > Duration::from_secs(120) || stop.load(Ordering::Relaxed) {
            col.errors.push(format!(
                "not every process got ready within 120 s (ready mask {ready:b} of {all_mask:b})"
            ));
        }
    }
    // --- Start.
    let started = Instant::now();
    let start_ns = monotonic_ns() + 200_000_000;
    control.generation += 1;
    control.release_tick = 1;
    control.start_ns = start_ns;
    if !col.errors.is_empty() {
        control.flags |= control_flags::STOP;
    }
    ports.publish(&control)?;
    let bar = (plan.progress && col.errors.is_empty()).then(|| {
        let b = indicatif::ProgressBar::new(plan.ticks);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} sim {msg} [{bar:40}] {percent:>3}% eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let mut done_faults = vec![false; plan.schedule.len()];
    let mut last_tick = 0u64;
    let mut end_since: Option<Instant> = None;
    let mut stop_sent = false;
    let mut term_sent = false;
    let mut kill_sent = false;
    loop {
        let (held, last) = ports.drain(&mut col);
        if let Some(t) = last {
            last_tick = last_tick.max(t);
        }
        if let Some(b) = &bar {
            b.set_position(last_tick);
            b.set_message(format!("{:.3} s", last_tick as f64 * plan.period));
        }
        // Exits.
        let mut changed = false;
        for p in &mut procs {
            if p.exit.is_none()
                && let Ok(Some(st)) = p.child.try_wait()
            {
                p.exit = Some(st);
                p.exit_wall = started.elapsed().as_secs_f64();
                control.alive_mask &= !(1u64 << p.launch.info.index);
                changed = true;
            }
            if let Some(until) = p.paused_until
                && Instant::now() >= until
            {
                let _ = signal(p, Signal::SIGCONT);
                p.paused_until = None;
            }
        }
        // Faults due.
        let now_s = started.elapsed().as_secs_f64() - 0.2;
        let mut release = None;
        for (i, s) in plan.schedule.iter().enumerate() {
            if done_faults[i] {
                continue;
            }
            let due = if plan.lockstep {
                held == Some(s.tick)
            } else {
                now_s >= s.t_s
            };
            if !due {
                continue;
            }
            done_faults[i] = true;
            let error = execute(&s.action, &mut procs, plan, &mut control, &mut changed).err();
            col.faults.push(FaultEvent {
                fault: s.fault,
                action: format!("{:?}", s.action),
                tick: if plan.lockstep { s.tick } else { last_tick },
                t_s: if plan.lockstep {
                    s.tick as f64 * plan.period
                } else {
                    last_tick as f64 * plan.period
                },
                error,
            });
            if plan.lockstep {
                release = Some(s.tick + 1);
            }
        }
        if plan.lockstep
            && let Some(h) = held
        {
            // Every fault of this barrier done: let the plant go on.
            if plan.schedule.iter().zip(&done_faults).all(|(s, d)| s.tick != h || *d) {
                release = Some(release.unwrap_or(h + 1).max(h + 1));
            }
        }
        if let Some(r) = release
            && r > control.release_tick
        {
            control.release_tick = r;
            changed = true;
        }
        if changed {
            control.generation += 1;
            ports.publish(&control)?;
        }
        // The end: the plant is gone (done, failed or killed).
        let plant_done = procs.first().is_none_or(|p| p.exit.is_some());
        let all_done = procs.iter().all(|p| p.exit.is_some());
        if all_done {
            break;
        }
        let over_time = started.elapsed() > plan.wall_limit;
        if over_time && end_since.is_none() {
            col.errors
                .push(format!("the run took longer than {:?}: stopped", plan.wall_limit));
        }
        if (plant_done || over_time || stop.load(Ordering::Relaxed) || !col.errors.is_empty()) && end_since.is_none() {
            end_since = Some(Instant::now());
        }
        if let Some(t) = end_since {
            let e = t.elapsed();
            if e > Duration::from_secs(5) && !stop_sent {
                stop_sent = true;
                control.flags |= control_flags::STOP;
                control.generation += 1;
                ports.publish(&control)?;
            }
            if e > Duration::from_secs(8) && !term_sent {
                term_sent = true;
                for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
                    let _ = signal(p, Signal::SIGCONT);
                    let _ = signal(p, Signal::SIGTERM);
                    p.killed = true;
                }
            }
            if e > Duration::from_secs(10) && !kill_sent {
                kill_sent = true;
                for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
                    let _ = signal(p, Signal::SIGKILL);
                    p.killed = true;
                }
            }
        }
        let _ = host_sim::ipc::ports::wait_events(&ports.ready, Duration::from_millis(1), &mut evs);
    }
    col.wall_s = started.elapsed().as_secs_f64();
    let _ = ports.drain(&mut col);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    mon_stop.store(true, Ordering::Relaxed);
    col.bus = monitor.join().unwrap_or_default();
    for p in &procs {
        let st = p.exit;
        col.processes.push(ProcessOutcome {
            name: p.launch.name.clone(),
            index: p.launch.info.index,
            exit_code: st.and_then(|s| s.code()),
            signal: st.and_then(|s| std::os::unix::process::ExitStatusExt::signal(&s)),
            killed_by_supervisor: p.killed,
            exit_wall_s: p.exit_wall,
            log_tail: tail(&p.log, 12),
        });
    }
    // Reports.
    let read = |name: &str| std::fs::read_to_string(plan.out.join("config").join(name)).ok();
    col.plant = read("plant.report.json").and_then(|t| serde_json::from_str(&t).ok());
    col.cartesian_report = read("cartesian.report.json").and_then(|t| serde_json::from_str(&t).ok());
    for l in &plan.launches {
        if let Role::Joints { .. } = l.info.role
            && let Some(r) = read(&format!("{}.report.json", l.name)).and_then(|t| serde_json::from_str(&t).ok())
        {
            col.joint_reports.push(r);
        }
    }
    // Cleanup: close our ports, then look.
    drop(ports);
    std::thread::sleep(Duration::from_millis(20));
    let c = &mut col.cleanup;
    c.files_after_exit = plan
        .run
        .leftover_files()
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    plan.run.sweep();
    c.files_left = plan
        .run
        .leftover_files()
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    c.services_left = plan.run.leftover_services();
    c.processes_left = processes_naming(&plan.out.join("config").display().to_string());
    c.clean = c.files_left.is_empty() && c.services_left.is_empty() && c.processes_left.is_empty();
    Ok(col)
}

fn execute(
    a: &Action,
    procs: &mut [Proc],
    plan: &Plan,
    control: &mut Control,
    changed: &mut bool,
) -> Result<(), String> {
    let find = |procs: &mut [Proc], i: u32| procs.iter_mut().position(|p| p.launch.info.index == i);
    match a {
        Action::Kill(i) => {
            let Some(k) = find(procs, *i) else {
                return Err(format!("no process {i}"));
            };
            let p = &mut procs[k];
            signal(p, Signal::SIGKILL)?;
            p.killed = true;
            let st = p.child.wait().map_err(|e| e.to_string())?;
            p.exit = Some(st);
            control.alive_mask &= !(1u64 << i);
            *changed = true;
            // The dead process's iceoryx2 node: remove its ports so nobody waits on them.
            if let Ok(n) = plan.run.node("reaper") {
                let _ = n.try_cleanup_dead_nodes();
            }
            Ok(())
        }
        Action::Pause(i, d) => {
            let Some(k) = find(procs, *i) else {
                return Err(format!("no process {i}"));
            };
            let p = &mut procs[k];
            signal(p, Signal::SIGSTOP)?;
            p.paused_until = Some(Instant::now() + *d);
            Ok(())
        }
        Action::LinkDown | Action::LinkUp => {
            let up = *a == Action::LinkUp;
            match &plan.can {
                CanSpec::SocketCan { iface } => super::iface::set_link(iface, up),
                CanSpec::Shm => {
                    if up {
                        control.flags &= !control_flags::BUS_DOWN;
                    } else {
                        control.flags |= control_flags::BUS_DOWN;
                    }
                    *changed = true;
                    Ok(())
                }
            }
        }
    }
}
