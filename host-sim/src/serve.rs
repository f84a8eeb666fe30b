//! `host-sim serve`: the plant as a process. It publishes every joint's sensor sample each tick over
//! iceoryx2, takes the motor torques and brake requests of the joint nodes, steps the plant, and
//! publishes telemetry (full state, energies, forces) for recorders.
//!
//! ```text
//!  lockstep, tick k:   [barrier? wait for release ≥ k] → publish sensors(k), wake joints
//!                      → wait until every live node answered tick k (actuators, wake/plant)
//!                      → brakes, commands, telemetry(t_k), step t_k → t_k+1
//!  real time, tick k:  sleep until start + k·T → commands (newest of each node), step → publish sensors(k)
//! ```
//!
//! A node that stops answering (dead, paused, frozen) leaves its last command in the power stage;
//! after `power_stage_timeout_ticks` the stage cuts the torque and engages the brake, as a motor
//! driver's own watchdog does. Sensor faults (stuck torque sensor, encoder jump, dropout) are applied
//! to the published samples.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

use crate::ipc::clock::{Lateness, monotonic_ns, sleep_until};
use crate::ipc::names::event;
use crate::ipc::payload::{control_flags, sensor_flags, telemetry_flags, valid};
use crate::ipc::ports::{Common, err, pubsub, send, wait_events};
use crate::ipc::{
    ActuatorFrame, MAX_JOINTS, Pacing, RunIpc, SensorFaultSpec, SensorFrame, SensorSample, ServeConfig, Service,
    Telemetry,
};
use crate::plant::{DynPlant, Snapshot, from_preset};
use crate::power_stage::PowerStage;
use crate::sensors::JointSample;

/// Why the plant process stopped.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Ran every tick of the configuration.
    Completed,
    /// The supervisor asked to stop (or SIGTERM).
    Stopped,
    /// The plant diverged.
    PlantFailed,
    /// Lockstep: a live node did not answer within the stall timeout.
    Stalled,
}

/// What the plant process reports at the end (written as JSON for the supervisor).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ServeReport {
    /// Why it stopped.
    pub end: EndReason,
    /// Ticks stepped.
    pub ticks: u64,
    /// Simulation time reached (s).
    pub t_end: f64,
    /// A message for the log (divergence, stall).
    pub message: Option<String>,
    /// Per joint: ticks without a fresh command from its node.
    pub missing_commands: Vec<u64>,
    /// Per joint: the first tick at which the power stage cut the motor (node silent), if any.
    pub power_stage_cut_tick: Vec<Option<u64>>,
    /// Real time: commands that arrived after the step they were meant for.
    pub late_commands: u64,
    /// Real time: lateness of the plant ticks.
    pub lateness: Lateness,
    /// Warnings (SCHED_FIFO refused, ...).
    pub warnings: Vec<String>,
    /// Wall time of the run (s).
    pub wall_s: f64,
}

fn to_sample(s: &JointSample) -> SensorSample {
    let mut v = valid::THETA | valid::TAU;
    if !s.q_link.is_nan() {
        v |= valid::LINK;
    }
    SensorSample {
        t: s.t,
        theta: s.theta,
        tau: s.tau,
        q_link: s.q_link,
        valid: v,
        reserved: 0,
    }
}

/// Sensor faults with their state (the stuck value).
struct Faults {
    specs: Vec<SensorFaultSpec>,
    stuck: Vec<Option<f64>>,
}

impl Faults {
    fn apply(&mut self, k: u64, frame: &mut SensorFrame) {
        for (i, f) in self.specs.iter().enumerate() {
            match *f {
                SensorFaultSpec::StuckTorque { joint, from_tick } if k >= from_tick => {
                    if let Some(s) = frame.samples.get_mut(joint) {
                        let v = *self.stuck[i].get_or_insert(s.tau);
                        s.tau = v;
                    }
                }
                SensorFaultSpec::EncoderJump {
                    joint,
                    at_tick,
                    offset_rad,
                } if k >= at_tick => {
                    if let Some(s) = frame.samples.get_mut(joint) {
                        s.theta += offset_rad;
                    }
                }
                SensorFaultSpec::EncoderDropout {
                    joint,
                    from_tick,
                    until_tick,
                } if k >= from_tick && k < until_tick => {
                    if let Some(s) = frame.samples.get_mut(joint) {
                        s.valid &= !valid::THETA;
                        s.theta = f64::NAN;
                    }
                }
                _ => {}
            }
        }
    }
}

/// Takes a node's actuator frame: fresh commands and brakes of the joints it carries.
fn take_frame(stage: &mut PowerStage, f: &ActuatorFrame, fresh: &mut [bool]) {
    for j in 0..fresh.len().min(MAX_JOINTS) {
        if f.valid_mask & (1 << j) != 0 {
            stage.take(j, f.tau_m[j], f.brake_mask & (1 << j) != 0, fresh);
        }
    }
}

fn telemetry(k: u64, snap: &Snapshot, brakes: &[bool], missing: u32, flags: u32) -> Telemetry {
    let mut t = Telemetry {
        tick: k,
        t: snap.t,
        joints: snap.q.len() as u32,
        flags,
        missing_mask: missing,
        ..Telemetry::default()
    };
    let copy = |dst: &mut [f64; MAX_JOINTS], src: &[f64]| {
        for (d, s) in dst.iter_mut().zip(src) {
            *d = *s;
        }
    };
    copy(&mut t.q, &snap.q);
    copy(&mut t.qd, &snap.qd);
    copy(&mut t.theta, &snap.theta);
    copy(&mut t.thetad, &snap.thetad);
    copy(&mut t.tau_joint, &snap.tau_joint);
    copy(&mut t.tau_command, &snap.tau_command);
    copy(&mut t.tau_motor, &snap.tau_motor);
    copy(&mut t.tau_end_stop, &snap.tau_end_stop);
    t.brake_mask = brakes
        .iter()
        .enumerate()
        .fold(0, |m, (i, b)| if *b { m | (1 << i) } else { m });
    t.tool_position = snap.tool_position;
    t.contact_force = snap.contact_force;
    let e = &snap.external;
    t.external_wrench = [e.force.x, e.force.y, e.force.z, e.moment.x, e.moment.y, e.moment.z];
    let l = &snap.energy;
    t.kinetic = l.kinetic;
    t.gravity = l.gravity;
    t.spring = l.spring;
    t.residual = l.residual();
    t.work_motor = l.work.motor;
    let w = &l.work;
    t.work_other = [w.friction, w.damping, w.end_stops, w.contact, w.external, w.brakes];
    t
}

/// Runs the plant process until the configured duration, a stop request or a failure.
pub fn serve(cfg: &ServeConfig, stop: &AtomicBool) -> Result<ServeReport, String> {
    let wall = Instant::now();
    let run = RunIpc::new(&cfg.run_id).map_err(|e| e.to_string())?;
    let plant_cfg = cfg.plant.to_config()?;
    let mut plant = make_plant(cfg, plant_cfg)?;
    let n = plant.joints();
    if n > MAX_JOINTS {
        return Err(format!(
            "{} has {n} joints; the HIL payloads carry at most {MAX_JOINTS}",
            cfg.preset
        ));
    }
    let mut warnings = Vec::new();
    if cfg.pacing == Pacing::RealTime
        && cfg.rt_priority > 0
        && let Some(w) = crate::ipc::clock::try_realtime(cfg.rt_priority)
    {
        warnings.push(format!("plant: {w}"));
    }
    let mut common = Common::open(&run, "plant")?;
    let sensors = pubsub::<SensorFrame>(&common.node, &run, Service::Sensors)?
        .publisher_builder()
        .create()
        .map_err(err("sensor publisher"))?;
    let actuators = pubsub::<ActuatorFrame>(&common.node, &run, Service::Actuators)?
        .subscriber_builder()
        .create()
        .map_err(err("actuator subscriber"))?;
    let telem = pubsub::<Telemetry>(&common.node, &run, Service::Telemetry)?
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(err("telemetry publisher"))?;
    let wake = common.listener(&run, Service::PlantWake)?;

    let mut stage = PowerStage::new(n, cfg.brakes_engaged, cfg.power_stage_timeout_ticks);
    plant.set_brakes_from(stage.brakes()).map_err(|e| e.to_string())?;
    let mut faults = Faults {
        specs: cfg.sensor_faults.clone(),
        stuck: vec![None; cfg.sensor_faults.len()],
    };
    let mut samples = vec![JointSample::default(); n];
    let mut snap = Snapshot::default();
    let mut events = Vec::new();
    let mut answered: Vec<Option<u64>> = vec![None; cfg.sources.len()];
    let mut fresh = vec![false; n];
    let mut lateness = Lateness::default();
    let mut late_commands = 0u64;
    let period_ns = (plant.period() * 1e9).round() as u64;
    let stall = Duration::from_millis(cfg.stall_timeout_ms.max(1));
    let every = u64::from(cfg.telemetry_every.max(1));
    let report = |end: EndReason,
                  k: u64,
                  t: f64,
                  message: Option<String>,
                  stage: &PowerStage,
                  lateness: &Lateness,
                  late: u64| ServeReport {
        end,
        ticks: k,
        t_end: t,
        message,
        missing_commands: stage.missing().to_vec(),
        power_stage_cut_tick: stage.cut().to_vec(),
        late_commands: late,
        lateness: lateness.clone(),
        warnings: warnings.clone(),
        wall_s: wall.elapsed().as_secs_f64(),
    };
    common.announce_ready(cfg.process_index);
    let mut start_ns = 0u64;
    if let Pacing::RealTime = cfg.pacing {
        start_ns = common.wait_start(&wake, stop, Duration::from_secs(120))?.start_ns;
    }

    let source_of = |process: u32| cfg.sources.iter().position(|s| s.process == process);
    let mut k: u64 = 0;
    let mut missing_now = 0u32;
    loop {
        if stop.load(Ordering::Relaxed) || common.control().flags & control_flags::STOP != 0 {
            let _ = send(
                &telem,
                Telemetry {
                    tick: k,
                    t: plant.time(),
                    flags: telemetry_flags::END,
                    ..Telemetry::default()
                },
            );
            lateness.finish();
            return Ok(report(
                EndReason::Stopped,
                k,
                plant.time(),
                None,
                &stage,
                &lateness,
                late_commands,
            ));
        }
        // --- Real time: wait for the deadline of tick k, then step k-1 → k with the newest commands.
        if let Pacing::RealTime = cfg.pacing {
            let ideal = start_ns + k * period_ns;
            sleep_until(ideal);
            let started = monotonic_ns();
            if k > 0 {
                fresh.iter_mut().for_each(|f| *f = false);
                while let Ok(Some(f)) = actuators.receive() {
                    if f.tick + 1 < k {
                        late_commands += 1;
                    }
                    take_frame(&mut stage, &f, &mut fresh);
                }
                missing_now = stage.end_tick(k - 1, &fresh);
                if let Err(e) = step(&mut *plant, &stage) {
                    let _ = publish_end(&sensors, &telem, &common, k, plant.time(), n);
                    lateness.finish();
                    return Ok(report(
                        EndReason::PlantFailed,
                        k,
                        plant.time(),
                        Some(e),
                        &stage,
                        &lateness,
                        late_commands,
                    ));
                }
            }
            publish_sensors(
                &mut *plant,
                &mut samples,
                &mut faults,
                &sensors,
                &common,
                k,
                cfg.ticks,
                n,
            )?;
            if (k.is_multiple_of(every) || k == cfg.ticks) && plant.snapshot_into(&mut snap).is_ok() {
                let flags = if k == cfg.ticks { telemetry_flags::END } else { 0 };
                send(&telem, telemetry(k, &snap, stage.brakes(), missing_now, flags))?;
            }
            lateness.record(ideal, started, monotonic_ns(), period_ns);
            if k == cfg.ticks {
                lateness.finish();
                return Ok(report(
                    EndReason::Completed,
                    k,
                    plant.time(),
                    None,
                    &stage,
                    &lateness,
                    late_commands,
                ));
            }
            k += 1;
            continue;
        }

        // --- Lockstep.
        if cfg.barriers.contains(&k) {
            let _ = send(
                &telem,
                Telemetry {
                    tick: k,
                    t: plant.time(),
                    flags: telemetry_flags::HELD,
                    ..Telemetry::default()
                },
            );
            let _ = common
                .wake_other
                .notify_with_custom_event_id(EventId::new(event::CONTROL));
            loop {
                let c = common.control();
                if c.release_tick > k || c.flags & control_flags::STOP != 0 {
                    break;
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                wait_events(&wake, Duration::from_millis(20), &mut events)?;
            }
            if common.control().flags & control_flags::STOP != 0 || stop.load(Ordering::Relaxed) {
                continue;
            }
        }
        publish_sensors(
            &mut *plant,
            &mut samples,
            &mut faults,
            &sensors,
            &common,
            k,
            cfg.ticks,
            n,
        )?;
        if (k + 1).is_multiple_of(every) || k == cfg.ticks {
            // The lockstep clock of the Cartesian node: the joints are in the last tick of a
            // cycle (phase 2), the task's slot (`hil::nodes::cartesian`).
            let _ = common
                .wake_other
                .notify_with_custom_event_id(EventId::new(event::CYCLE));
        }
        if k == cfg.ticks {
            if plant.snapshot_into(&mut snap).is_ok() {
                send(
                    &telem,
                    telemetry(k, &snap, stage.brakes(), missing_now, telemetry_flags::END),
                )?;
            }
            lateness.finish();
            return Ok(report(
                EndReason::Completed,
                k,
                plant.time(),
                None,
                &stage,
                &lateness,
                late_commands,
            ));
        }
        // Wait for every live node's answer to tick k.
        fresh.iter_mut().for_each(|f| *f = false);
        let waited = Instant::now();
        loop {
            while let Ok(Some(f)) = actuators.receive() {
                if let Some(s) = source_of(f.process)
                    && f.tick == k
                {
                    answered[s] = Some(k);
                    take_frame(&mut stage, &f, &mut fresh);
                }
            }
            let c = common.control();
            let pending: Vec<u32> = cfg
                .sources
                .iter()
                .zip(&answered)
                .filter(|(s, a)| **a != Some(k) && c.alive_mask & (1u64 << s.process) != 0)
                .map(|(s, _)| s.process)
                .collect();
            if pending.is_empty() || c.flags & control_flags::STOP != 0 || stop.load(Ordering::Relaxed) {
                break;
            }
            if waited.elapsed() > stall {
                let _ = publish_end(&sensors, &telem, &common, k, plant.time(), n);
                let msg =
                    format!("lockstep stalled at tick {k}: processes {pending:?} did not answer within {stall:?}");
                lateness.finish();
                return Ok(report(
                    EndReason::Stalled,
                    k,
                    plant.time(),
                    Some(msg),
                    &stage,
                    &lateness,
                    late_commands,
                ));
            }
            wait_events(&wake, Duration::from_millis(5), &mut events)?;
        }
        // Telemetry of t_k with the brakes as they were at t_k (the world records before it
        // releases them), the commands of this tick.
        let brakes_before = stage.brakes().to_vec();
        missing_now = stage.end_tick(k, &fresh);
        if k.is_multiple_of(every) && plant.set_brakes_from(stage.brakes()).is_ok() {
            let _ = plant.set_commands_from(stage.commands());
            if plant.snapshot_into(&mut snap).is_ok() {
                send(&telem, telemetry(k, &snap, &brakes_before, missing_now, 0))?;
            }
        }
        if let Err(e) = step(&mut *plant, &stage) {
            let _ = publish_end(&sensors, &telem, &common, k, plant.time(), n);
            lateness.finish();
            return Ok(report(
                EndReason::PlantFailed,
                k,
                plant.time(),
                Some(e),
                &stage,
                &lateness,
                late_commands,
            ));
        }
        k += 1;
    }
}

/// The plant of `cfg`: the preset's model with the limit overrides, the initial state as given.
fn make_plant(cfg: &ServeConfig, pc: crate::plant::PlantConfig) -> Result<Box<dyn DynPlant>, String> {
    fn chain<const N: usize>(
        model: Result<shared_model::RobotModel<f64, N>, shared_model::robot::ModelError>,
        cfg: &ServeConfig,
        pc: crate::plant::PlantConfig,
    ) -> Result<Box<dyn DynPlant>, String> {
        let mut model = model.map_err(|e| format!("preset {}: {e:?}", cfg.preset))?;
        for &(j, lo, hi) in &cfg.joint_limits {
            let joint = model
                .joints
                .get_mut(j)
                .ok_or_else(|| format!("joint-limit override for joint {} of {N}", j + 1))?;
            joint.limits.q_min = lo;
            joint.limits.q_max = hi;
        }
        let v = |x: &[f64], what: &str| -> Result<nalgebra::SVector<f64, N>, String> {
            if x.is_empty() {
                Ok(nalgebra::SVector::zeros())
            } else if x.len() == N {
                Ok(nalgebra::SVector::from_column_slice(x))
            } else {
                Err(format!("{what}: {} values for {N} joints", x.len()))
            }
        };
        let i = &cfg.initial;
        let q = v(&i.q, "q0")?;
        let state = crate::plant::PlantState {
            qd: v(&i.qd, "qd0")?,
            theta: match &i.theta {
                Some(t) => v(t, "theta0")?,
                None => q,
            },
            thetad: v(&i.thetad, "thetad0")?,
            ..crate::plant::PlantState::at_rest(q)
        };
        let p = crate::plant::Plant::<N>::new(model, pc, state).map_err(|e| format!("plant: {e}"))?;
        Ok(Box::new(p))
    }
    use shared_model::presets;
    if !cfg.joint_limits.is_empty() || cfg.preset != "flexarm" {
        match cfg.preset.as_str() {
            "lwr2" => return chain::<7>(presets::lwr2(), cfg, pc),
            "one_link_elastic" => return chain::<1>(presets::one_link_elastic(), cfg, pc),
            "two_link_elastic" => return chain::<2>(presets::two_link_elastic(), cfg, pc),
            "planar_2r_elastic" => return chain::<2>(presets::planar_2r_elastic(), cfg, pc),
            _ => {}
        }
    }
    from_preset(&cfg.preset, pc, &cfg.initial.to_conditions()).map_err(|e| format!("plant: {e}"))
}

/// Brakes and commands into the plant, then one period.
fn step(plant: &mut dyn DynPlant, stage: &PowerStage) -> Result<(), String> {
    plant.set_brakes_from(stage.brakes()).map_err(|e| e.to_string())?;
    plant.set_commands_from(stage.commands()).map_err(|e| e.to_string())?;
    plant.step().map_err(|e| e.to_string())
}

#[allow(clippy::too_many_arguments)]
fn publish_sensors(
    plant: &mut dyn DynPlant,
    samples: &mut [JointSample],
    faults: &mut Faults,
    sensors: &crate::ipc::ports::SensorPub,
    common: &Common,
    k: u64,
    last: u64,
    n: usize,
) -> Result<(), String> {
    plant.sample_into(samples).map_err(|e| e.to_string())?;
    let mut frame = SensorFrame {
        tick: k,
        t: plant.time(),
        joints: n as u32,
        flags: if k == last { sensor_flags::END } else { 0 },
        ..SensorFrame::default()
    };
    for (d, s) in frame.samples.iter_mut().zip(samples.iter()) {
        *d = to_sample(s);
    }
    faults.apply(k, &mut frame);
    send(sensors, frame)?;
    let _ = common
        .wake_joints
        .notify_with_custom_event_id(EventId::new(event::SENSORS));
    Ok(())
}

fn publish_end(
    sensors: &crate::ipc::ports::SensorPub,
    telem: &crate::ipc::ports::TelemetryPub,
    common: &Common,
    k: u64,
    t: f64,
    n: usize,
) -> Result<(), String> {
    let f = SensorFrame {
        tick: k,
        t,
        joints: n as u32,
        flags: sensor_flags::END | sensor_flags::PLANT_FAILED,
        ..SensorFrame::default()
    };
    send(sensors, f)?;
    let _ = common
        .wake_joints
        .notify_with_custom_event_id(EventId::new(event::SENSORS));
    let _ = common
        .wake_other
        .notify_with_custom_event_id(EventId::new(event::CYCLE));
    send(
        telem,
        Telemetry {
            tick: k,
            t,
            flags: telemetry_flags::FAILED | telemetry_flags::END,
            ..Telemetry::default()
        },
    )
}
