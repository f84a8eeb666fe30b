//! Runs a scenario in the in-process world: applies the timeline, records at 1 kHz, measures,
//! judges the criteria, and writes `summary.json` (and `trace.csv`).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use firmware::cartesian::StiffnessFrame;
use firmware::cartesian::command::Command;
use firmware::cartesian::validation::Active;
use nalgebra::{Matrix6, Vector6};
use serde::{Deserialize, Serialize};
use shared_model::jacobian::jacobian;
use shared_model::{Pose, Workspace};

use super::build::{Setup, build};
use super::metrics::{Figures, measure};
use super::record::{Sample, write_csv};
use super::storage::storage;
use super::timeline::Timeline;
use super::world::World;
use crate::scenario::{Measurement, Scenario, validate::joint_count};

/// One judged criterion.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CriterionResult {
    /// The figure.
    pub metric: String,
    /// Its value.
    pub value: f64,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
    /// The bound from another figure (`factor × value`), if any.
    pub less_than: Option<f64>,
    /// Passed.
    pub passed: bool,
}

/// A command of the timeline and what became of it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CommandOutcome {
    /// Time (s).
    pub t_s: f64,
    /// Accepted.
    pub accepted: bool,
    /// The rejection, if any.
    pub reject: Option<String>,
    /// It was expected to be rejected.
    pub expect_reject: bool,
}

/// What a run reports (`summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Its description.
    pub description: String,
    /// The file.
    pub file: String,
    /// The preset.
    pub preset: String,
    /// Simulated time (s).
    pub duration_s: f64,
    /// Every criterion passed and the run completed.
    pub passed: bool,
    /// Why the run did not complete, if it did not.
    pub error: Option<String>,
    /// The measured figures.
    pub metrics: BTreeMap<String, f64>,
    /// The criteria.
    pub criteria: Vec<CriterionResult>,
    /// The timeline's commands.
    pub commands: Vec<CommandOutcome>,
    /// Cartesian task counters.
    pub task: BTreeMap<String, f64>,
    /// Per-joint counters (rejected commands, faults, watchdog trips).
    pub joints: Vec<BTreeMap<String, f64>>,
    /// Joint ticks run.
    pub joint_ticks: u64,
    /// Wall-clock time of the run (s).
    pub wall_time_s: f64,
    /// Simulated seconds per wall-clock second.
    pub speed_factor: f64,
    /// The CAN FD bus model: what the controllers and the nodes saw.
    pub bus: BusSummary,
}

/// What the in-process bus did (`summary.json` → `bus`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BusSummary {
    /// Automatic retransmission of every controller.
    pub auto_retransmit: bool,
    /// Cycles the master's task ran on.
    pub cycles: u64,
    /// Cycles in which at least one STATE of the cycle was not in before the task.
    pub cycles_missing_states: u64,
    /// STATE frames that missed their task, per joint.
    pub missing_states: Vec<u32>,
    /// Latest end of a cycle's last reply, after SYNC's start of frame (µs).
    pub worst_states_done_us: f64,
    /// Per controller (0: the master, then joint 1, 2, …): sent, lost arbitrations, frames lost
    /// for want of retransmission, Tx buffer full, error frames, bus-off.
    pub controllers: Vec<crate::bus::model::ControllerStats>,
    /// Frames the nodes could not hand to their controllers (all Tx buffers busy).
    pub tx_refused: u64,
}

/// A run's summary and samples.
pub struct RunResult<const N: usize> {
    /// The summary.
    pub summary: Summary,
    /// The 1 kHz samples.
    pub samples: Vec<Sample<N>>,
    /// The bus timeline of the first cycles (`[bus] timeline_cycles`).
    pub bus_timeline: Vec<crate::bus::model::BusEvent>,
}

fn judge(s: &Scenario, figures: &Figures) -> Vec<CriterionResult> {
    s.criteria
        .iter()
        .map(|c| {
            let value = figures.get(&c.metric).copied().unwrap_or(f64::NAN);
            let other = c
                .less_than
                .as_ref()
                .map(|o| figures.get(o).copied().unwrap_or(f64::NAN) * c.factor);
            let passed = value.is_finite()
                && c.min.is_none_or(|m| value >= m)
                && c.max.is_none_or(|m| value <= m)
                && other.is_none_or(|o| value <= o);
            CriterionResult {
                metric: c.metric.clone(),
                value,
                min: c.min,
                max: c.max,
                less_than: other,
                passed,
            }
        })
        .collect()
}

fn f64_pose(p: &Pose<f32>) -> Pose<f64> {
    p.cast::<f64>()
}

fn record<const N: usize>(
    world: &World<N>,
    setup: &Setup<N>,
    ws: &mut Workspace<f64, N>,
    with_storage: bool,
) -> Sample<N> {
    let st = world.plant.state();
    let (q, qd, theta, thetad) = (st.q, st.qd, st.theta, st.thetad);
    let j = *jacobian(&setup.model, ws, &q);
    let tool = ws.tool;
    let tool_vel: Vector6<f64> = j * qd;
    let t = world.time();
    let wrench = setup.wrench.at(t);
    let status = world.master.task().status();
    let active = world.master.task().active();
    let (link_target, k_ext, frame) = match active {
        Active::Cartesian(c) => (
            Some(f64_pose(&c.link_target)),
            core::array::from_fn(|i| c.k_ext[(i, i)] as f64),
            c.frame,
        ),
        _ => (None, [0.0; 6], StiffnessFrame::Base),
    };
    let joint_target = match active {
        Active::Joint(j) => Some(j.q_d.cast::<f64>()),
        _ => None,
    };

    let (contact_force, contact_expected) = match &setup.contact {
        Some(c) => {
            let v = tool_vel.fixed_rows::<3>(0).into_owned();
            let f = c.force(&tool.pos, &v).dot(&c.normal);
            let expected = link_target
                .map(|lt| {
                    let pen = (c.point - lt.pos).dot(&c.normal);
                    let kn = (0..3).map(|i| k_ext[i] * c.normal[i] * c.normal[i]).sum::<f64>();
                    kn * pen.max(0.0)
                })
                .unwrap_or(0.0);
            (f, expected)
        }
        None => (0.0, 0.0),
    };
    let equilibrium = f64_pose(&status.equilibrium);
    let storage = (with_storage && link_target.is_some()).then(|| {
        let k_d: Matrix6<f64> = status.k_d.cast();
        storage(
            &setup.model,
            ws,
            &setup.b_theta,
            &q,
            &qd,
            &theta,
            &thetad,
            frame,
            &equilibrium,
            &k_d,
        )
    });
    Sample {
        t,
        q,
        qd,
        theta,
        thetad,
        tool,
        tool_vel,
        wrench,
        contact_force,
        contact_expected,
        equilibrium,
        link_target,
        k_ext,
        joint_target,
        error: status.error.cast(),
        state: status.state,
        storage,
    }
}

fn bus_summary<const N: usize>(world: &World<N>, s: &Scenario) -> BusSummary {
    // Cycle 0 has no states yet (its task precedes the first tick).
    let cycles: Vec<_> = world.cycles.iter().filter(|c| c.cycle > 0).collect();
    let ms = &world.master.stats().missing_states;
    BusSummary {
        auto_retransmit: s.bus.auto_retransmit,
        cycles: cycles.len() as u64,
        cycles_missing_states: cycles.iter().filter(|c| usize::from(c.states_in_time) < N).count() as u64,
        // The master counts from cycle 0, whose task no state can reach.
        missing_states: ms.iter().take(N).map(|m| m.saturating_sub(1)).collect(),
        worst_states_done_us: cycles.iter().map(|c| c.last_state_ns).max().unwrap_or(0) as f64 / 1e3,
        controllers: (0..=N).map(|c| world.bus.stats(c)).collect(),
        tx_refused: world.tx_refused(),
    }
}

/// Runs a scenario of an N-joint preset.
pub fn run_n<const N: usize>(s: &Scenario, file: &Path) -> RunResult<N> {
    let wall = Instant::now();
    let mut summary = Summary {
        scenario: s.name.clone(),
        description: s.description.clone(),
        file: file.display().to_string(),
        preset: s.preset.clone(),
        duration_s: s.duration_s,
        passed: false,
        error: None,
        metrics: BTreeMap::new(),
        criteria: Vec::new(),
        commands: Vec::new(),
        task: BTreeMap::new(),
        joints: Vec::new(),
        joint_ticks: 0,
        wall_time_s: 0.0,
        speed_factor: 0.0,
        bus: BusSummary::default(),
    };
    let mut samples = Vec::new();
    let (mut world, mut setup) = match build::<N>(s) {
        Ok(x) => x,
        Err(e) => {
            summary.error = Some(format!("build: {e}"));
            return RunResult {
                summary,
                samples,
                bus_timeline: Vec::new(),
            };
        }
    };
    let with_storage = s.measure.iter().any(|m| matches!(m, Measurement::Storage { .. }));
    let mut ws = Workspace::<f64, N>::new();
    let mut timeline = Timeline::new();
    let mut error: Option<String> = None;
    let end = s.duration_s - 0.5 / s.rates.cartesian_hz;
    let period = 1.0 / s.rates.cartesian_hz;
    while world.time() < end && !timeline.fatal {
        if world.at_cartesian_tick() && world.now > 0 {
            samples.push(record(&world, &setup, &mut ws, with_storage && world.running()));
        }
        // The timeline runs right before each task (the central controller's application), as
        // in the HIL's Cartesian process.
        let step = world.step_with(&mut |master, _t| {
            let c = master.cycle();
            if c == 0 {
                return;
            }
            let fb = master.current_feedback();
            timeline.before_task(s, &mut setup, master.task_mut(), &fb, f64::from(c) * period);
        });
        if let Err(e) = step {
            error = Some(e.to_string());
            break;
        }
    }
    summary.commands = std::mem::take(&mut timeline.commands);
    if let Some(e) = timeline.error.take() {
        error.get_or_insert(e);
    }
    // Measure and judge.
    let limits: [(f64, f64); N] =
        core::array::from_fn(|i| (setup.model.joints[i].limits.q_min, setup.model.joints[i].limits.q_max));
    for m in &s.measure {
        measure(m, &samples, &limits, &mut summary.metrics);
    }
    summary.criteria = judge(s, &summary.metrics);
    let st = world.master.task().stats();
    for (k, v) in [
        ("ticks", st.ticks as f64),
        ("accepted_commands", st.accepted_commands as f64),
        ("rejected_commands", st.rejected_commands as f64),
        ("bad_feedback", st.bad_feedback as f64),
        ("damping_fallbacks", st.damping_fallbacks as f64),
        ("saturated", st.saturated as f64),
        ("holds", st.holds as f64),
        ("alpha_g_bound", world.master.task().constants().alpha_g as f64),
        ("gravity_gradient_bound", world.master.task().constants().alpha as f64),
    ] {
        summary.task.insert(k.to_string(), v);
    }
    for j in &world.joints {
        let r = j.report();
        let mut m = BTreeMap::new();
        m.insert("rejected_commands".into(), r.rejected_commands as f64);
        m.insert("faults".into(), r.fault_count as f64);
        m.insert("watchdog_trips".into(), r.watchdog_trips as f64);
        summary.joints.push(m);
    }
    if error.is_none()
        && !matches!(
            world.master.task().status().state,
            firmware::cartesian::TaskState::Cartesian(_) | firmware::cartesian::TaskState::Joint
        )
        && !matches!(setup.command, Command::Hold)
    {
        error = Some(format!("the task ended in {:?}", world.master.task().status().state));
    }
    summary.bus = bus_summary(&world, s);
    if summary.bus.cycles_missing_states > 0 {
        // The bus is the first cause: say so before what followed from it.
        let b = &summary.bus;
        let lost: u64 = b.controllers.iter().map(|c| c.dropped_no_retransmit).sum();
        let then = error.take().map(|e| format!("; then: {e}")).unwrap_or_default();
        error = Some(
            format!(
                "bus: the joints' states missed the master's task in {} of {} cycles ({:?} per joint); {lost} frames were \
             lost after a lost arbitration or an error because automatic retransmission is {}",
                b.cycles_missing_states,
                b.cycles,
                b.missing_states,
                if b.auto_retransmit {
                    "on (look for errors or a full queue)"
                } else {
                    "off"
                }
            ) + &then,
        );
    }
    summary.joint_ticks = world.now;
    summary.wall_time_s = wall.elapsed().as_secs_f64();
    summary.speed_factor = world.time() / summary.wall_time_s.max(1e-9);
    summary.passed = error.is_none() && summary.criteria.iter().all(|c| c.passed);
    summary.error = error;
    RunResult {
        summary,
        samples,
        bus_timeline: world.bus_timeline(),
    }
}

/// Writes the bus timeline (`bus_timeline.csv`, `bus_timeline.png`) into `dir`, if there is one.
pub fn write_bus_timeline(dir: &Path, events: &[crate::bus::model::BusEvent], name: &str) -> std::io::Result<()> {
    if events.is_empty() {
        return Ok(());
    }
    crate::record::bus_timeline::write_csv(&dir.join("bus_timeline.csv"), events)?;
    crate::record::bus_timeline::plot(
        &dir.join("bus_timeline.png"),
        events,
        &format!("{name}: the bus cycle (in-process bus model), cycles laid over each other"),
    )
    .map_err(std::io::Error::other)
}

/// Runs a scenario (any supported preset) and returns its summary; writes `summary.json` and, if
/// the scenario asks for it, `trace.csv` into `out` when given.
pub fn run(s: &Scenario, file: &Path, out: Option<&Path>) -> std::io::Result<Summary> {
    fn finish<const N: usize>(r: RunResult<N>, s: &Scenario, out: Option<&Path>) -> std::io::Result<Summary> {
        if let Some(dir) = out {
            std::fs::create_dir_all(dir)?;
            let json = serde_json::to_string_pretty(&r.summary).map_err(std::io::Error::other)?;
            std::fs::write(dir.join("summary.json"), json + "\n")?;
            if s.record.trace {
                let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("trace.csv"))?);
                write_csv(&mut f, &r.samples)?;
            }
            write_bus_timeline(dir, &r.bus_timeline, &s.name)?;
        }
        Ok(r.summary)
    }
    match joint_count(&s.preset) {
        Some(7) => finish(run_n::<7>(s, file), s, out),
        Some(2) => finish(run_n::<2>(s, file), s, out),
        Some(1) => finish(run_n::<1>(s, file), s, out),
        _ => Err(std::io::Error::other(format!("unsupported preset {}", s.preset))),
    }
}
