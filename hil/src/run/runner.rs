//! `hil run`: scenario → processes and their configurations → supervision → the run folder.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use host_sim::ipc::{ActuatorSource, InitialSpec, Pacing, PlantSpec, RunIpc, SensorFaultSpec, ServeConfig};

use super::section::{FaultTarget, HilFaultKind, Layout, can_transport};
use super::supervisor::{Action, Collected, Launch, Plan, Scheduled, supervise};
use crate::nodes::spec::{BusFaults, CanSpec, NodeSpec, ProcessInfo, Role};
use crate::record::summary::{Figures, HilSummary, judge};
use crate::scenario::{Criterion, FaultKind, RunMode, Scenario, ScenarioError};
use crate::sim::build::build;
use crate::sim::metrics::measure;
use crate::sim::record::Sample;

/// Command-line overrides of the scenario.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The run folder.
    pub out: PathBuf,
    /// CAN transport (`vcan0`, another interface, `shm`).
    pub can: Option<String>,
    /// Pacing.
    pub mode: Option<RunMode>,
    /// Joint-node layout.
    pub layout: Option<Layout>,
    /// Where `host-sim`, `joint-node` and `cartesian-node` are (default: beside this executable).
    pub bin_dir: Option<PathBuf>,
    /// Progress bar.
    pub progress: bool,
    /// Run the in-process reference (default: the scenario's `hil.reference`).
    pub reference: Option<bool>,
    /// Write the PNG plots.
    pub plots: bool,
    /// Write the MCAP recording.
    pub mcap: bool,
}

/// Why `hil run` could not run (the scenario's own failures are in the summary instead).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario file is broken.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The CAN interface is missing or down.
    #[error("{0}")]
    Interface(#[from] super::iface::IfaceError),
    /// Anything else that prevented the run.
    #[error("{0}")]
    Setup(String),
}

/// Loads a scenario for a process run: the shared checks plus those of `[hil]`.
pub fn load(file: &Path) -> Result<Scenario, ScenarioError> {
    let s = crate::scenario::load(file)?;
    if let Some((path, msg)) = super::section::check(&s).into_iter().next() {
        let src = std::fs::read_to_string(file).unwrap_or_default();
        return Err(crate::scenario::error::at_path(file, &src, path, msg));
    }
    Ok(s)
}

/// The directory of the HIL executables: `--bin-dir`, `$HIL_BIN_DIR`, or beside this executable
/// (one level up from a test's `deps/`).
pub fn bin_dir(opt: Option<&Path>) -> PathBuf {
    if let Some(d) = opt {
        return d.to_path_buf();
    }
    if let Some(d) = std::env::var_os("HIL_BIN_DIR") {
        return PathBuf::from(d);
    }
    let exe = std::env::current_exe().unwrap_or_default();
    let mut dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    if dir.ends_with("deps") {
        dir.pop();
    }
    dir
}

/// The plant ticks the in-process run executes: every k with k·T < duration − ½ Cartesian period.
pub fn ticks_of(s: &Scenario, period: f64) -> u64 {
    let end = s.duration_s - 0.5 / s.rates.cartesian_hz;
    let mut k = (end / period).floor().max(0.0) as u64;
    while (k as f64) * period < end {
        k += 1;
    }
    while k > 0 && ((k - 1) as f64) * period >= end {
        k -= 1;
    }
    k
}

/// The first tick at or after `t` (plant time k·T ≥ t).
fn tick_at(t: f64, period: f64) -> u64 {
    let mut k = (t / period).floor().max(0.0) as u64;
    while (k as f64) * period < t {
        k += 1;
    }
    while k > 0 && ((k - 1) as f64) * period >= t {
        k -= 1;
    }
    k
}

/// Runs a scenario as processes; writes the run folder; returns the summary.
pub fn run(file: &Path, opts: &Options) -> Result<HilSummary, RunError> {
    let s = load(file)?;
    match crate::scenario::validate::joint_count(&s.preset) {
        Some(7) => run_n::<7>(&s, file, opts),
        Some(2) => run_n::<2>(&s, file, opts),
        Some(1) => run_n::<1>(&s, file, opts),
        _ => Err(RunError::Setup(format!("unsupported preset {}", s.preset))),
    }
}

struct Layouted {
    processes: Vec<ProcessInfo>,
    names: Vec<String>,
}

fn layout(n: usize, l: Layout) -> Layouted {
    let mut processes = vec![
        ProcessInfo {
            index: 0,
            role: Role::Plant,
        },
        ProcessInfo {
            index: 1,
            role: Role::Cartesian,
        },
    ];
    let mut names = vec!["plant".to_string(), "cartesian".to_string()];
    match l {
        Layout::PerJoint => {
            for j in 0..n {
                processes.push(ProcessInfo {
                    index: 2 + j as u32,
                    role: Role::Joints { joints: vec![j] },
                });
                names.push(format!("joint{}", j + 1));
            }
        }
        Layout::Single => {
            processes.push(ProcessInfo {
                index: 2,
                role: Role::Joints {
                    joints: (0..n).collect(),
                },
            });
            names.push("joints".into());
        }
    }
    Layouted { processes, names }
}

fn write_json<T: serde::Serialize>(path: &Path, v: &T) -> Result<(), RunError> {
    let json = serde_json::to_string_pretty(v).map_err(|e| RunError::Setup(e.to_string()))?;
    std::fs::write(path, json).map_err(|e| RunError::Setup(format!("{}: {e}", path.display())))
}

#[allow(clippy::too_many_lines)]
fn run_n<const N: usize>(s: &Scenario, file: &Path, opts: &Options) -> Result<HilSummary, RunError> {
    let (world, setup) = build::<N>(s).map_err(|e| RunError::Setup(format!("build: {e}")))?;
    let period = world.plant.period();
    let ratio = world.ratio;
    let ticks = ticks_of(s, period);
    let mode = opts.mode.unwrap_or(s.mode);
    let lockstep = mode == RunMode::Lockstep;
    let can_name = opts.can.clone().unwrap_or_else(|| can_transport(s));
    let can = if can_name == "shm" {
        CanSpec::Shm
    } else {
        CanSpec::SocketCan {
            iface: can_name.clone(),
        }
    };
    if let CanSpec::SocketCan { iface } = &can {
        super::iface::check(iface, &file.display().to_string())?;
    }
    let lay = opts.layout.unwrap_or(s.hil.layout);
    let bins = bin_dir(opts.bin_dir.as_deref());
    let plant_exe = if bins.join("host-sim").exists() {
        "host-sim"
    } else {
        "hil-plant"
    };
    for exe in [plant_exe, "joint-node", "cartesian-node"] {
        if !bins.join(exe).exists() {
            return Err(RunError::Setup(format!(
                "{} not found in {} (build them: cargo build --release -p hil -p host-sim, or give --bin-dir)",
                exe,
                bins.display()
            )));
        }
    }
    let out = &opts.out;
    let cfg_dir = out.join("config");
    std::fs::create_dir_all(&cfg_dir).map_err(|e| RunError::Setup(format!("{}: {e}", cfg_dir.display())))?;
    let scenario_copy = out.join("scenario.toml");
    std::fs::copy(file, &scenario_copy).map_err(|e| RunError::Setup(format!("copying the scenario: {e}")))?;
    let scenario_copy = std::fs::canonicalize(&scenario_copy).unwrap_or(scenario_copy);
    let run = RunIpc::fresh();
    let l = layout(N, lay);
    let pacing = if lockstep { Pacing::Lockstep } else { Pacing::RealTime };

    // --- Faults → barriers, plant faults, bus faults, supervisor actions.
    let cart_tick = |t: f64| -> u64 {
        // The Cartesian is waiting for cycle m's states at tick m·ratio − 1: killing (or cutting
        // the bus) there is deterministic; m is the first cycle at or after t.
        let m = tick_at(t, period).div_ceil(ratio).max(1);
        m * ratio - 1
    };
    let mut barriers = vec![0u64];
    let mut schedule = Vec::new();
    let mut sensor_faults = Vec::new();
    let mut bus_faults = BusFaults::default();
    let process_of_joint = |j: usize| -> u32 {
        l.processes
            .iter()
            .find(|p| matches!(&p.role, Role::Joints { joints } if joints.contains(&j)))
            .map_or(2, |p| p.index)
    };
    for (i, f) in s.hil.faults.iter().enumerate() {
        let joint0 = f.joint.map(|j| j - 1);
        let target = match f.target {
            Some(FaultTarget::Cartesian) => Some(1u32),
            Some(FaultTarget::Plant) => Some(0),
            Some(FaultTarget::Joint) => joint0.map(process_of_joint),
            None => None,
        };
        let tick = match (f.kind, f.target) {
            (HilFaultKind::InterfaceDown, _) | (_, Some(FaultTarget::Cartesian)) => cart_tick(f.t_s),
            _ => tick_at(f.t_s, period).max(1),
        };
        let t_s = tick as f64 * period;
        let mut push = |tick: u64, action: Action| {
            if !barriers.contains(&tick) {
                barriers.push(tick);
            }
            schedule.push(Scheduled {
                fault: i,
                tick,
                t_s: if lockstep { tick as f64 * period } else { f.t_s },
                action,
            });
        };
        match f.kind {
            HilFaultKind::Kill => push(tick, Action::Kill(target.unwrap_or(1))),
            HilFaultKind::Pause => push(
                tick,
                Action::Pause(
                    target.unwrap_or(1),
                    Duration::from_secs_f64(f.duration_s.unwrap_or(0.1)),
                ),
            ),
            HilFaultKind::InterfaceDown => {
                push(tick, Action::LinkDown);
                if let Some(d) = f.duration_s.filter(|d| *d > 0.0) {
                    push(cart_tick(f.t_s + d), Action::LinkUp);
                }
            }
            HilFaultKind::FrameDrop | HilFaultKind::FrameDelay | HilFaultKind::FrameCorrupt => {
                bus_faults = BusFaults {
                    drop_rate: if f.kind == HilFaultKind::FrameDrop { f.rate } else { 0.0 },
                    corrupt_rate: if f.kind == HilFaultKind::FrameCorrupt {
                        f.rate
                    } else {
                        0.0
                    },
                    delay_rate: if f.kind == HilFaultKind::FrameDelay {
                        f.rate
                    } else {
                        0.0
                    },
                    delay_us: (f.delay_ms * 1000.0).round() as u64,
                    from_s: f.t_s,
                    to_s: f.duration_s.map_or(1e300, |d| f.t_s + d),
                    seed: f.seed,
                };
            }
            HilFaultKind::StuckTorque => sensor_faults.push(SensorFaultSpec::StuckTorque {
                joint: joint0.unwrap_or(0),
                from_tick: tick_at(f.t_s, period),
            }),
            HilFaultKind::EncoderJump => sensor_faults.push(SensorFaultSpec::EncoderJump {
                joint: joint0.unwrap_or(0),
                at_tick: tick_at(f.t_s, period),
                offset_rad: f.offset_rad,
            }),
        }
        let _ = t_s;
    }
    for f in &s.faults {
        if f.kind == FaultKind::SensorDropout {
            sensor_faults.push(SensorFaultSpec::EncoderDropout {
                joint: f.joint.unwrap_or(1).saturating_sub(1),
                from_tick: tick_at(f.t_s, period),
                until_tick: tick_at(f.t_s + f.duration_s, period),
            });
        }
    }
    barriers.sort_unstable();

    // --- Configurations.
    let pc = world.plant.config();
    let st = world.plant.state();
    let serve = ServeConfig {
        run_id: run.id().to_string(),
        process_index: 0,
        preset: s.preset.clone(),
        joint_limits: s
            .plant
            .joint_limits
            .iter()
            .map(|o| (o.joint - 1, o.min_rad, o.max_rad))
            .collect(),
        plant: PlantSpec::from_config(pc).map_err(RunError::Setup)?,
        initial: InitialSpec {
            q: st.q.as_slice().to_vec(),
            qd: st.qd.as_slice().to_vec(),
            theta: Some(st.theta.as_slice().to_vec()),
            thetad: st.thetad.as_slice().to_vec(),
        },
        brakes_engaged: true,
        ticks,
        pacing,
        telemetry_every: ratio as u32,
        sources: l
            .processes
            .iter()
            .filter_map(|p| match &p.role {
                Role::Joints { joints } => Some(ActuatorSource {
                    process: p.index,
                    joint_mask: joints.iter().fold(0, |m, j| m | (1 << j)),
                }),
                _ => None,
            })
            .collect(),
        barriers: if lockstep { barriers.clone() } else { Vec::new() },
        sensor_faults,
        power_stage_timeout_ticks: (s.hil.power_stage_timeout_ms * 1e-3 / period).ceil().max(1.0) as u32,
        stall_timeout_ms: s.hil.stall_timeout_ms,
        rt_priority: s.hil.rt_priority,
    };
    drop(world);
    write_json(&cfg_dir.join("plant.json"), &serve)?;
    let mut launches = Vec::new();
    for (p, name) in l.processes.iter().zip(&l.names) {
        let (exe, args) = match &p.role {
            Role::Plant => (
                bins.join(plant_exe),
                vec![
                    "serve".to_string(),
                    "--config".into(),
                    cfg_dir.join("plant.json").display().to_string(),
                    "--report".into(),
                    cfg_dir.join("plant.report.json").display().to_string(),
                    "--die-with-parent".into(),
                ],
            ),
            role => {
                let spec = NodeSpec {
                    run_id: run.id().to_string(),
                    process_index: p.index,
                    role: role.clone(),
                    processes: l.processes.clone(),
                    scenario: scenario_copy.clone(),
                    pacing,
                    can: can.clone(),
                    ticks,
                    bus_faults: bus_faults.clone(),
                    stall_timeout_ms: s.hil.stall_timeout_ms,
                    max_missed_states: s.hil.max_missed_states,
                    sample_timeout_periods: s.hil.sample_timeout_periods,
                    rt_priority: s.hil.rt_priority,
                    report: cfg_dir.join(format!("{name}.report.json")),
                };
                let path = cfg_dir.join(format!("{name}.json"));
                write_json(&path, &spec)?;
                let exe = if matches!(role, Role::Cartesian) {
                    "cartesian-node"
                } else {
                    "joint-node"
                };
                (bins.join(exe), vec!["--spec".to_string(), path.display().to_string()])
            }
        };
        launches.push(Launch {
            info: p.clone(),
            name: name.clone(),
            exe,
            args,
        });
    }
    let plan = Plan {
        run: run.clone(),
        launches,
        lockstep,
        schedule,
        can: can.clone(),
        ticks,
        period,
        progress: opts.progress,
        out: out.clone(),
        wall_limit: Duration::from_secs_f64(60.0 + s.duration_s * if lockstep { 200.0 } else { 5.0 }),
    };
    let stop = AtomicBool::new(false);
    let col = supervise(&plan, &stop).map_err(RunError::Setup)?;

    // --- Judge.
    let with_storage = s
        .measure
        .iter()
        .any(|m| matches!(m, crate::scenario::Measurement::Storage { .. }));
    let samples = crate::record::samples::rebuild::<N>(&col.telemetry, &col.cartesian, &setup, ratio, with_storage);
    let limits: [(f64, f64); N] =
        core::array::from_fn(|i| (setup.model.joints[i].limits.q_min, setup.model.joints[i].limits.q_max));
    let mut figures = Figures::new();
    for m in &s.measure {
        measure(m, &samples, &limits, &mut figures);
    }
    let criteria = judge(&s.criteria, &figures);
    let mut failures = Vec::new();
    let mut hil_criteria_defs: Vec<Criterion> = s.hil.criteria.clone();
    hil_figures::<N>(
        s,
        &col,
        &setup,
        period,
        ratio,
        lockstep,
        &mut figures,
        &mut hil_criteria_defs,
        &mut failures,
    );
    let reference = opts.reference.unwrap_or(s.hil.reference);
    if reference {
        let r = crate::sim::run::run_n::<N>(s, file);
        compare_reference(&samples, &r.samples, &mut figures);
    }
    let hil_criteria = judge(&hil_criteria_defs, &figures);
    for c in criteria.iter().chain(&hil_criteria) {
        if !c.passed {
            failures.push(format!(
                "criterion {} = {} not within [{:?}, {:?}]",
                c.metric, c.value, c.min, c.max
            ));
        }
    }
    let faults_present = !s.hil.faults.is_empty();
    if let Some(r) = &col.cartesian_report {
        if let Some(e) = &r.error {
            failures.push(e.clone());
        }
        if !faults_present && !r.final_state_ok {
            failures.push(format!("the task ended in {}", r.final_state));
        }
    }
    failures.extend(col.errors.iter().cloned());
    if !col.cleanup.clean {
        failures.push(format!(
            "left behind: files {:?}, services {:?}, processes {:?}",
            col.cleanup.files_left, col.cleanup.services_left, col.cleanup.processes_left
        ));
    }
    let sim_time = ticks as f64 * period;
    let mut warnings: Vec<String> = col.warnings.clone();
    if let Some(p) = &col.plant {
        warnings.extend(p.warnings.iter().cloned());
    }
    if let Some(c) = &col.cartesian_report {
        warnings.extend(c.warnings.iter().cloned());
    }
    for j in &col.joint_reports {
        warnings.extend(j.warnings.iter().cloned());
    }
    warnings.sort();
    warnings.dedup();
    let summary = HilSummary {
        scenario: s.name.clone(),
        file: file.display().to_string(),
        preset: s.preset.clone(),
        mode: if lockstep {
            "lockstep".into()
        } else {
            "real-time".into()
        },
        can: can_name,
        layout: format!("{lay:?}"),
        duration_s: s.duration_s,
        passed: failures.is_empty(),
        failures,
        metrics: figures,
        criteria,
        hil_criteria,
        commands: col
            .cartesian_report
            .as_ref()
            .map(|r| r.commands.clone())
            .unwrap_or_default(),
        faults: col.faults.clone(),
        processes: col.processes.clone(),
        cleanup: col.cleanup.clone(),
        warnings,
        plant: col.plant.clone(),
        cartesian: col.cartesian_report.clone(),
        joints: col.joint_reports.clone(),
        speed_factor: sim_time / col.wall_s.max(1e-9),
        wall_time_s: col.wall_s,
    };
    write_json(&out.join("summary.json"), &summary)?;
    crate::record::outputs::write_all::<N>(out, s, &samples, &col, &setup, opts)
        .map_err(|e| RunError::Setup(format!("writing the run folder: {e}")))?;
    Ok(summary)
}

fn crit(metric: String, min: Option<f64>, max: Option<f64>) -> Criterion {
    Criterion {
        metric,
        min,
        max,
        less_than: None,
        factor: 1.0,
    }
}

/// The figures of the process run and the faults' expected reactions.
#[allow(clippy::too_many_arguments)]
fn hil_figures<const N: usize>(
    s: &Scenario,
    col: &Collected,
    setup: &crate::sim::build::Setup<N>,
    period: f64,
    ratio: u64,
    lockstep: bool,
    fig: &mut Figures,
    crits: &mut Vec<Criterion>,
    failures: &mut Vec<String>,
) {
    let mut put = |k: &str, v: f64| {
        fig.insert(k.to_string(), v);
    };
    let sim_time = col.plant.as_ref().map_or(0.0, |p| p.t_end);
    put(
        "hil.completed",
        f64::from(
            col.plant
                .as_ref()
                .is_some_and(|p| p.end == host_sim::serve::EndReason::Completed),
        ),
    );
    put("hil.speed_factor", sim_time / col.wall_s.max(1e-9));
    put("hil.wall_s", col.wall_s);
    put("hil.sim_s", sim_time);
    put("hil.clean", f64::from(col.cleanup.clean));
    let holds = col
        .cartesian_report
        .as_ref()
        .map_or(0.0, |r| f64::from(u8::from(r.hold.is_some())));
    put("hil.task_safety_hold", holds);
    let faulted = col
        .joint_reports
        .iter()
        .flat_map(|r| &r.joints)
        .filter(|j| j.fault.is_some())
        .count();
    put("hil.joints_faulted", faulted as f64);
    // Bus.
    let b = &col.bus;
    let cycles = (sim_time / (period * ratio as f64)).max(1.0);
    put("bus.frames", b.frames as f64);
    put("bus.frames_per_cycle", b.frames as f64 / cycles);
    let span = if lockstep { sim_time } else { col.wall_s.max(1e-9) };
    put("bus.load_percent", 100.0 * b.bus_time_s / span.max(1e-9));
    let mut rx = [0u64; 3];
    let mut fc = [0u64; 4];
    // The end-to-end CRC refusals: what the validators refused that was neither stale nor one
    // of the other reported kinds (the nodes report rx = [accepted, rejected, stale] and
    // rx_refused = [unknown id, length, version, field]; rejected is the sum of every kind).
    let mut bad_crc = 0u64;
    let mut add = |r: &[u32; 3], refused: &[u32; 4]| {
        for (a, b) in rx.iter_mut().zip(r) {
            *a += u64::from(*b);
        }
        let others: u64 = refused.iter().map(|&x| u64::from(x)).sum::<u64>() + u64::from(r[2]);
        bad_crc += u64::from(r[1]).saturating_sub(others);
    };
    for r in &col.joint_reports {
        add(&r.rx, &r.rx_refused);
        fc[0] += r.fault_counts.dropped;
        fc[1] += r.fault_counts.corrupted;
        fc[2] += r.fault_counts.delayed;
        fc[3] += r.fault_counts.passed;
    }
    if let Some(c) = &col.cartesian_report {
        add(&c.rx, &c.rx_refused);
        fc[0] += c.fault_counts.dropped;
        fc[1] += c.fault_counts.corrupted;
        fc[2] += c.fault_counts.delayed;
        fc[3] += c.fault_counts.passed;
    }
    put("bus.rx_accepted", rx[0] as f64);
    put("bus.rx_rejected", rx[1] as f64);
    put("bus.rx_stale", rx[2] as f64);
    put("bus.rx_bad_crc", bad_crc as f64);
    let corrupted_not_refused = fc[1].saturating_sub(bad_crc);
    put("bus.fault_dropped", fc[0] as f64);
    put("bus.fault_corrupted", fc[1] as f64);
    put("bus.fault_delayed", fc[2] as f64);
    // Frames the receivers' fault layers let through (each process counts the frames it reads).
    put("bus.fault_passed", fc[3] as f64);
    // Timing (real time).
    if !lockstep {
        let refused = col
            .plant
            .iter()
            .flat_map(|p| &p.warnings)
            .chain(col.cartesian_report.iter().flat_map(|c| &c.warnings))
            .chain(col.joint_reports.iter().flat_map(|j| &j.warnings))
            .any(|w| w.contains("SCHED_FIFO"));
        put(
            "timing.sched_fifo",
            f64::from(u8::from(!refused && s.hil.rt_priority > 0)),
        );
        if let Some(p) = &col.plant {
            put("timing.plant_deadline_misses", p.lateness.deadline_misses as f64);
            put("timing.plant_max_late_us", p.lateness.max_us);
            put("timing.plant_p99_late_us", p.lateness.p99_us);
            put("timing.plant_period_jitter_us", p.lateness.period_jitter_us);
            put("timing.plant_late_commands", p.late_commands as f64);
        }
        if let Some(c) = &col.cartesian_report {
            put("timing.cartesian_deadline_misses", c.lateness.deadline_misses as f64);
            put("timing.cartesian_max_late_us", c.lateness.max_us);
            put("timing.cartesian_p99_late_us", c.lateness.p99_us);
            put("timing.cartesian_period_jitter_us", c.lateness.period_jitter_us);
            put("timing.sync_to_state_mean_us", c.sync_to_state_us.0);
            put("timing.sync_to_state_max_us", c.sync_to_state_us.1);
            let missing: u64 = c.missing_states.iter().sum();
            put("timing.cartesian_stale_states", missing as f64);
        }
        let jm: u64 = col.joint_reports.iter().map(|r| r.lateness.deadline_misses).sum();
        let jl = col.joint_reports.iter().map(|r| r.lateness.max_us).fold(0.0, f64::max);
        let jj = col
            .joint_reports
            .iter()
            .map(|r| r.lateness.period_jitter_us)
            .fold(0.0, f64::max);
        let sk: u64 = col.joint_reports.iter().map(|r| r.skipped_samples).sum();
        put("timing.joint_deadline_misses", jm as f64);
        put("timing.joint_max_late_us", jl);
        put("timing.joint_period_jitter_us", jj);
        put("timing.joint_skipped_samples", sk as f64);
    }
    // Faults.
    let joints: Vec<&crate::nodes::joint::JointOutcome> = col.joint_reports.iter().flat_map(|r| &r.joints).collect();
    for (i, f) in s.hil.faults.iter().enumerate() {
        let name = |x: &str| format!("fault{i}.{x}");
        let ev = col.faults.iter().find(|e| e.fault == i);
        let t_tick = ev.map_or_else(|| tick_at(f.t_s, period), |e| e.tick);
        let ms = |k: u64| (k as f64 - t_tick as f64) * period * 1e3;
        if let Some(e) = ev.and_then(|e| e.error.clone()) {
            failures.push(format!("fault {i} ({:?}) could not be injected: {e}", f.kind));
        }
        let all_hold = |only: Option<&[usize]>| -> f64 {
            let sel: Vec<_> = joints
                .iter()
                .filter(|j| only.is_none_or(|o| o.contains(&j.joint)))
                .collect();
            if sel.is_empty()
                || sel
                    .iter()
                    .any(|j| j.hold_tick.is_none_or(|h| h < t_tick) && j.fault.is_none())
            {
                return f64::NAN;
            }
            sel.iter()
                .filter_map(|j| j.hold_tick.or(j.fault.as_ref().map(|x| x.0)))
                .map(ms)
                .fold(0.0, f64::max)
        };
        let task_hold = col
            .cartesian_report
            .as_ref()
            .and_then(|r| r.hold.as_ref())
            .map_or(f64::NAN, |(cyc, _)| ms(cyc * ratio));
        let violations = limit_violations::<N>(col, setup, t_tick);
        let fault_of = |j: usize| joints.iter().find(|o| o.joint == j).and_then(|o| o.fault.clone());
        match f.kind {
            HilFaultKind::Kill | HilFaultKind::Pause => match f.target {
                Some(FaultTarget::Cartesian) => {
                    put(&name("hold_latency_ms"), all_hold(None));
                    let stopped = joints.iter().all(|j| j.stop_tick.is_some());
                    put(&name("all_stopped"), f64::from(u8::from(stopped)));
                    put(&name("limit_violations"), violations as f64);
                    put(&name("final_speed_rad_s"), final_speed(col));
                    if f.kind == HilFaultKind::Kill || !lockstep {
                        crits.push(crit(
                            name("hold_latency_ms"),
                            None,
                            Some(f.hold_within_ms.unwrap_or(3.0)),
                        ));
                        crits.push(crit(name("limit_violations"), None, Some(0.0)));
                    }
                    if f.kind == HilFaultKind::Kill {
                        crits.push(crit(name("all_stopped"), Some(1.0), None));
                    }
                }
                Some(FaultTarget::Joint) => {
                    let j = f.joint.unwrap_or(1) - 1;
                    let others: Vec<usize> = (0..N).filter(|&x| x != j).collect();
                    put(&name("task_hold_latency_ms"), task_hold);
                    put(&name("others_hold_latency_ms"), all_hold(Some(&others)));
                    let cut = col
                        .plant
                        .as_ref()
                        .and_then(|p| p.power_stage_cut_tick.get(j).copied().flatten());
                    put(&name("power_cut_latency_ms"), cut.map_or(f64::NAN, ms));
                    put(&name("limit_violations"), violations as f64);
                    if f.kind == HilFaultKind::Kill {
                        let bound = f
                            .task_hold_within_ms
                            .unwrap_or((s.hil.max_missed_states as f64 + 2.0) * 1e3 / s.rates.cartesian_hz);
                        crits.push(crit(name("task_hold_latency_ms"), None, Some(bound)));
                        crits.push(crit(
                            name("power_cut_latency_ms"),
                            None,
                            Some(s.hil.power_stage_timeout_ms + 1.0),
                        ));
                        crits.push(crit(name("limit_violations"), None, Some(0.0)));
                    }
                }
                Some(FaultTarget::Plant) => {
                    let n_faulted = joints
                        .iter()
                        .filter(|j| j.fault.as_ref().is_some_and(|x| x.0 >= t_tick))
                        .count();
                    put(&name("joints_faulted"), n_faulted as f64 / N as f64);
                    let lat = joints
                        .iter()
                        .filter_map(|j| j.fault.as_ref().map(|x| ms(x.0)))
                        .fold(0.0, f64::max);
                    put(&name("fault_latency_ms"), if n_faulted == N { lat } else { f64::NAN });
                    let lost = col.joint_reports.iter().filter(|r| r.plant_lost_tick.is_some()).count();
                    put(
                        &name("nodes_detected_loss"),
                        lost as f64 / col.joint_reports.len().max(1) as f64,
                    );
                    if f.kind == HilFaultKind::Kill {
                        crits.push(crit(name("joints_faulted"), Some(1.0), None));
                        crits.push(crit(name("nodes_detected_loss"), Some(1.0), None));
                        if let Some(b) = f.fault_within_ms {
                            crits.push(crit(name("fault_latency_ms"), None, Some(b)));
                        }
                    }
                }
                None => {}
            },
            HilFaultKind::InterfaceDown => {
                put(&name("hold_latency_ms"), all_hold(None));
                let msg = col.joint_reports.iter().any(|r| r.bus_down.is_some())
                    || col.cartesian_report.as_ref().is_some_and(|c| c.bus_down.is_some());
                put(&name("reported"), f64::from(u8::from(msg)));
                put(&name("limit_violations"), violations as f64);
                crits.push(crit(
                    name("hold_latency_ms"),
                    None,
                    Some(f.hold_within_ms.unwrap_or(5.0)),
                ));
                crits.push(crit(name("reported"), Some(1.0), None));
                crits.push(crit(name("limit_violations"), None, Some(0.0)));
            }
            HilFaultKind::FrameDrop | HilFaultKind::FrameDelay | HilFaultKind::FrameCorrupt => {
                // Largest change of a motor torque between two 1 kHz telemetry samples, during the
                // fault and, for comparison, before it (from 10 ms after the brakes opened).
                let (before, during) = torque_steps::<N>(col, t_tick, period);
                put(&name("max_torque_step_nm"), during);
                put(&name("baseline_torque_step_nm"), before);
                put(&name("task_safety_hold"), holds);
                put(&name("joints_faulted"), faulted as f64);
                put(&name("limit_violations"), violations as f64);
                crits.push(crit(name("limit_violations"), None, Some(0.0)));
                crits.push(crit(name("task_safety_hold"), None, Some(0.0)));
                crits.push(crit(name("joints_faulted"), None, Some(0.0)));
                if f.kind == HilFaultKind::FrameCorrupt {
                    // Refused (by the end-to-end CRC) and counted: every corrupted frame.
                    put(&name("corrupted_not_refused"), corrupted_not_refused as f64);
                    crits.push(crit("bus.rx_rejected".into(), Some(1.0), None));
                    crits.push(crit(name("corrupted_not_refused"), None, Some(0.0)));
                }
                if let Some(b) = f.max_torque_step_nm {
                    crits.push(crit(name("max_torque_step_nm"), None, Some(b)));
                }
                if let Some(b) = f.max_deviation_m {
                    crits.push(crit("reference.max_tool_dev_m".into(), None, Some(b)));
                }
                if f.kind == HilFaultKind::FrameCorrupt {
                    crits.push(crit("bus.fault_corrupted".into(), Some(1.0), None));
                }
            }
            HilFaultKind::StuckTorque | HilFaultKind::EncoderJump => {
                let j = f.joint.unwrap_or(1) - 1;
                let want = if f.kind == HilFaultKind::StuckTorque {
                    "TORQUE_SENSOR_STUCK"
                } else {
                    "ENCODER_JUMP"
                };
                let got = fault_of(j);
                put(&name("fault_latency_ms"), got.as_ref().map_or(f64::NAN, |x| ms(x.0)));
                put(
                    &name("expected_code"),
                    f64::from(u8::from(got.as_ref().is_some_and(|x| x.1 == want))),
                );
                put(&name("task_hold_latency_ms"), task_hold);
                put(&name("limit_violations"), violations as f64);
                crits.push(crit(name("expected_code"), Some(1.0), None));
                crits.push(crit(
                    name("fault_latency_ms"),
                    None,
                    Some(f.fault_within_ms.unwrap_or(if f.kind == HilFaultKind::StuckTorque {
                        100.0
                    } else {
                        1.0
                    })),
                ));
                crits.push(crit(name("limit_violations"), None, Some(0.0)));
                if let Some(b) = f.task_hold_within_ms {
                    crits.push(crit(name("task_hold_latency_ms"), None, Some(b)));
                }
            }
        }
    }
}

/// The largest |τ_m(n) − τ_m(n−1)| over joints and consecutive telemetry samples: (before tick
/// `at`, from 10 ms after the brakes opened; from `at` on).
fn torque_steps<const N: usize>(col: &Collected, at: u64, period: f64) -> (f64, f64) {
    let open = col
        .telemetry
        .iter()
        .find(|t| t.brake_mask == 0)
        .map_or(u64::MAX, |t| t.tick);
    let settle = open.saturating_add((0.01 / period).round() as u64);
    let (mut before, mut during) = (0.0f64, 0.0f64);
    for w in col.telemetry.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.tick < settle {
            continue;
        }
        let step = (0..N)
            .map(|i| (b.tau_motor[i] - a.tau_motor[i]).abs())
            .fold(0.0, f64::max);
        if b.tick < at {
            before = before.max(step);
        } else {
            during = during.max(step);
        }
    }
    (before, during)
}

/// Telemetry samples after tick `from` with a joint beyond its limits (end stops are beyond the
/// limits) or a motor torque beyond its limit.
fn limit_violations<const N: usize>(col: &Collected, setup: &crate::sim::build::Setup<N>, from: u64) -> u64 {
    let mut n = 0;
    for t in col.telemetry.iter().filter(|t| t.tick >= from) {
        let bad = (0..N).any(|i| {
            let lim = &setup.model.joints[i].limits;
            t.q[i] < lim.q_min - 1e-9 || t.q[i] > lim.q_max + 1e-9 || t.tau_motor[i].abs() > lim.tau_max * (1.0 + 1e-9)
        });
        n += u64::from(bad);
    }
    n
}

fn final_speed(col: &Collected) -> f64 {
    col.telemetry.last().map_or(f64::NAN, |t| {
        t.qd.iter()
            .take(t.joints as usize)
            .fold(0.0, |m: f64, x| m.max(x.abs()))
    })
}

/// The deviation of the process run from the in-process run: samples matched by time.
fn compare_reference<const N: usize>(hil: &[Sample<N>], reference: &[Sample<N>], fig: &mut Figures) {
    let mut max_q = 0.0f64;
    let mut max_theta = 0.0f64;
    let mut max_tool = 0.0f64;
    let mut compared = 0u64;
    let mut identical = true;
    let mut j = 0;
    for h in hil {
        while j < reference.len() && reference[j].t < h.t - 1e-9 {
            j += 1;
        }
        let Some(r) = reference.get(j).filter(|r| (r.t - h.t).abs() < 1e-9) else {
            identical = false;
            continue;
        };
        compared += 1;
        for i in 0..N {
            max_q = max_q.max((h.q[i] - r.q[i]).abs());
            max_theta = max_theta.max((h.theta[i] - r.theta[i]).abs());
            if h.q[i].to_bits() != r.q[i].to_bits() || h.theta[i].to_bits() != r.theta[i].to_bits() {
                identical = false;
            }
        }
        max_tool = max_tool.max((h.tool.pos - r.tool.pos).norm());
    }
    let both = compared > 0 && compared as usize == reference.len().min(hil.len());
    fig.insert("reference.samples_compared".into(), compared as f64);
    fig.insert("reference.samples_in_process".into(), reference.len() as f64);
    fig.insert(
        "reference.max_q_diff_rad".into(),
        if compared > 0 { max_q } else { f64::NAN },
    );
    fig.insert(
        "reference.max_theta_diff_rad".into(),
        if compared > 0 { max_theta } else { f64::NAN },
    );
    fig.insert(
        "reference.max_tool_dev_m".into(),
        if compared > 0 { max_tool } else { f64::NAN },
    );
    fig.insert(
        "reference.bit_identical".into(),
        f64::from(u8::from(identical && both && compared as usize == reference.len())),
    );
}
