//! The joint's side of the parameter service (`docs/protocol.md`, "Parameters"): a
//! [`ParamRequest`] addressed to this node → the [`ParamResponse`] it sends back, reading and
//! writing the [`JointConfig`] it runs and the SYNC timeout of its [`SyncWatch`].
//!
//! * Reads are answered in every state.
//! * Writes only while the motor is off (Disabled or Ready): the new configuration is validated
//!   as a whole ([`JointController::reconfigure`]) and takes effect at the next tick; a value the
//!   validation refuses, NaN or ±∞ is `OutOfRange` and changes nothing. In Enabled, Hold or
//!   Fault a write is `NotAllowedInState`, so no gain changes under a moving arm.
//! * The response carries the value now in force (for a write, as the node stored it; NaN
//!   when the status is not `Ok`).
//!
//! Not for the tick: a write re-derives every coefficient. `no_std`, no heap, no panic.

use shared_model::wire::{
    Frame, Message, PROTOCOL_VERSION, ParamId, ParamOp, ParamRequest, ParamResponse, ParamStatus,
};

use super::sync_watch::SyncWatch;
use crate::joint::{JointConfig, JointController, ReconfigureError};

/// Answers `req` for node `node`; `cycle_s` is the bus cycle (the SYNC timeout's unit).
pub fn serve(
    node: u8,
    ctl: &mut JointController,
    watch: &mut SyncWatch,
    cycle_s: f32,
    req: &ParamRequest,
) -> ParamResponse {
    let result = match req.op {
        ParamOp::Read => read(node, ctl.config(), watch, cycle_s, req.param),
        ParamOp::Write => write(ctl, watch, cycle_s, req.param, req.value),
        // Storing is the node's (`crate::node::JointNode`) with its driver's store; here there
        // is none.
        ParamOp::Save => Err(ParamStatus::StorageFailed),
    };
    let (status, value) = match result {
        Ok(v) => (ParamStatus::Ok, v),
        Err(s) => (s, f32::NAN),
    };
    ParamResponse {
        seq: req.seq,
        op: req.op,
        status,
        param: req.param,
        value,
    }
}

/// The response frame of node `node`.
pub fn response_frame(node: u8, resp: &ParamResponse) -> Frame {
    Message::ParamResponse { node, resp: *resp }.encode()
}

/// The command rate (Hz): the tick rate over the ticks per command.
fn command_hz(cfg: &JointConfig) -> f32 {
    cfg.rate_hz / f32::from(cfg.ticks_per_command.max(1))
}

fn read(node: u8, cfg: &JointConfig, watch: &SyncWatch, cycle_s: f32, id: ParamId) -> Result<f32, ParamStatus> {
    let g = &cfg.torque_gains;
    Ok(match id {
        ParamId::PROTOCOL_VERSION => f32::from(PROTOCOL_VERSION),
        ParamId::NODE_ID => f32::from(node),
        ParamId::MOTOR_INERTIA => cfg.rotor_inertia_kg_m2,
        // B_θ = B / (1 + K̄_τ) (seed 002 eq. 7.3).
        ParamId::DESIRED_MOTOR_INERTIA => cfg.rotor_inertia_kg_m2 / (1.0 + g.k_bar),
        ParamId::TORQUE_DAMPING => g.d_bar_s,
        ParamId::JOINT_STIFFNESS => cfg.stiffness_nm_per_rad,
        ParamId::HOLD_DAMPING => cfg.supervision.hold_damping_nms_per_rad,
        ParamId::FRICTION_COULOMB => cfg.friction_coulomb_nm,
        ParamId::FRICTION_VISCOUS => cfg.friction_viscous_nms_per_rad,
        ParamId::THETA_DOT_CUTOFF => cfg.theta_dot_cutoff_hz,
        ParamId::TAU_DOT_CUTOFF => cfg.tau_dot_cutoff_hz,
        ParamId::TAU_LIMIT => cfg.acceptance.torque_max_nm,
        ParamId::TAU_M_LIMIT => cfg.limits.tau_m_max_nm,
        ParamId::VELOCITY_LIMIT => cfg.limits.qd_max_rad_s,
        ParamId::THETA_MIN => cfg.limits.q_min_rad,
        ParamId::THETA_MAX => cfg.limits.q_max_rad,
        ParamId::TAU_FAULT => cfg.sensors.tau_full_scale_nm,
        ParamId::VELOCITY_FAULT => cfg.limits.qd_max_rad_s * cfg.limits.overspeed_fault_factor,
        ParamId::WATCHDOG_TIME => f32::from(cfg.supervision.watchdog_missed_cycles) / command_hz(cfg),
        ParamId::HOLD_TIME => cfg.supervision.stop_delay_s,
        ParamId::SYNC_TIMEOUT => f32::from(watch.timeout_cycles()) * cycle_s,
        _ => return Err(ParamStatus::UnknownParam),
    })
}

/// `cfg` with parameter `id` set to `v` (not validated yet); `None` for a parameter that is not
/// part of the configuration.
fn with_param(cfg: &JointConfig, id: ParamId, v: f32) -> Result<Option<JointConfig>, ParamStatus> {
    let mut c = *cfg;
    match id {
        ParamId::MOTOR_INERTIA => c.rotor_inertia_kg_m2 = v,
        ParamId::DESIRED_MOTOR_INERTIA => {
            // K̄_τ = B/B_θ − 1 ≥ 0: the shaped inertia is at most the motor's.
            if !(v > 0.0 && v <= c.rotor_inertia_kg_m2) {
                return Err(ParamStatus::OutOfRange);
            }
            c.torque_gains.k_bar = c.rotor_inertia_kg_m2 / v - 1.0;
        }
        ParamId::TORQUE_DAMPING => c.torque_gains.d_bar_s = v,
        ParamId::JOINT_STIFFNESS => c.stiffness_nm_per_rad = v,
        ParamId::HOLD_DAMPING => c.supervision.hold_damping_nms_per_rad = v,
        ParamId::FRICTION_COULOMB => c.friction_coulomb_nm = v,
        ParamId::FRICTION_VISCOUS => c.friction_viscous_nms_per_rad = v,
        ParamId::THETA_DOT_CUTOFF => c.theta_dot_cutoff_hz = v,
        ParamId::TAU_DOT_CUTOFF => c.tau_dot_cutoff_hz = v,
        ParamId::TAU_LIMIT => c.acceptance.torque_max_nm = v,
        ParamId::TAU_M_LIMIT => c.limits.tau_m_max_nm = v,
        ParamId::VELOCITY_LIMIT => c.limits.qd_max_rad_s = v,
        ParamId::THETA_MIN => c.limits.q_min_rad = v,
        ParamId::THETA_MAX => c.limits.q_max_rad = v,
        ParamId::TAU_FAULT => c.sensors.tau_full_scale_nm = v,
        ParamId::VELOCITY_FAULT => {
            let qd = c.limits.qd_max_rad_s;
            if qd.is_nan() || qd <= 0.0 {
                return Err(ParamStatus::OutOfRange);
            }
            c.limits.overspeed_fault_factor = v / qd;
        }
        ParamId::WATCHDOG_TIME => {
            // Whole command cycles, 1..=255.
            let n = libm::roundf(v * command_hz(&c));
            if !(1.0..=255.0).contains(&n) {
                return Err(ParamStatus::OutOfRange);
            }
            c.supervision.watchdog_missed_cycles = n as u8;
        }
        ParamId::HOLD_TIME => c.supervision.stop_delay_s = v,
        ParamId::PROTOCOL_VERSION | ParamId::NODE_ID => return Err(ParamStatus::ReadOnly),
        _ => return Ok(None),
    }
    Ok(Some(c))
}

fn write(
    ctl: &mut JointController,
    watch: &mut SyncWatch,
    cycle_s: f32,
    id: ParamId,
    v: f32,
) -> Result<f32, ParamStatus> {
    if id.info().is_some_and(|p| !p.writable) {
        return Err(ParamStatus::ReadOnly);
    }
    if !v.is_finite() {
        return Err(ParamStatus::OutOfRange);
    }
    if id == ParamId::SYNC_TIMEOUT {
        // A link parameter: whole cycles, 1..=1000 (1 s).
        let n = libm::ceilf(v / cycle_s - 1e-4);
        if !(1.0..=1000.0).contains(&n) {
            return Err(ParamStatus::OutOfRange);
        }
        watch.set_timeout_cycles(n as u16);
        return Ok(f32::from(watch.timeout_cycles()) * cycle_s);
    }
    let Some(cfg) = with_param(ctl.config(), id, v)? else {
        return Err(ParamStatus::UnknownParam);
    };
    match ctl.reconfigure(cfg) {
        // The value as stored (writable parameters do not depend on the node id).
        Ok(()) => read(0, ctl.config(), watch, cycle_s, id),
        Err(ReconfigureError::MotorOn(_)) => Err(ParamStatus::NotAllowedInState),
        Err(ReconfigureError::Invalid(_)) => Err(ParamStatus::OutOfRange),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::{ControlWord, JointCommand, JointInput, Mode, NodeState, SensorSample};
    use shared_model::wire::schedule::SYNC_TIMEOUT_CYCLES;

    const CYCLE_S: f32 = 0.001;

    fn node() -> (JointController, SyncWatch) {
        let m = shared_model::presets::lwr2()
            .map(|m| m.cast::<f32>())
            .ok()
            .unwrap_or_else(|| panic!("lwr2"));
        let cfg = JointConfig::from_model(&m, 1, 3000.0).unwrap_or_else(|e| panic!("{e:?}"));
        (
            JointController::new(cfg).unwrap_or_else(|e| panic!("{e:?}")),
            SyncWatch::new(SYNC_TIMEOUT_CYCLES),
        )
    }

    fn req(seq: u8, op: ParamOp, param: ParamId, value: f32) -> ParamRequest {
        ParamRequest { seq, op, param, value }
    }

    #[test]
    fn every_defined_parameter_reads_back_what_a_write_stored() {
        let (mut ctl, mut watch) = node();
        for p in ParamId::DEFINED {
            let r = serve(3, &mut ctl, &mut watch, CYCLE_S, &req(1, ParamOp::Read, p.id, 0.0));
            assert_eq!(r.status, ParamStatus::Ok, "{}", p.name);
            assert!(r.value.is_finite(), "{} = {}", p.name, r.value);
            if !p.writable {
                let w = serve(3, &mut ctl, &mut watch, CYCLE_S, &req(2, ParamOp::Write, p.id, 1.0));
                assert_eq!(w.status, ParamStatus::ReadOnly, "{}", p.name);
                continue;
            }
            // Writing the value read is accepted and changes nothing.
            let before = *ctl.config();
            let w = serve(3, &mut ctl, &mut watch, CYCLE_S, &req(2, ParamOp::Write, p.id, r.value));
            assert_eq!((w.status, w.seq, w.param), (ParamStatus::Ok, 2, p.id), "{}", p.name);
            assert!((w.value - r.value).abs() <= 1e-5 * r.value.abs().max(1.0), "{}", p.name);
            assert_eq!(*ctl.config(), before, "{}", p.name);
        }
        assert_eq!(
            serve(
                3,
                &mut ctl,
                &mut watch,
                CYCLE_S,
                &req(1, ParamOp::Read, ParamId::NODE_ID, 0.0)
            )
            .value,
            3.0
        );
    }

    #[test]
    fn a_write_takes_effect_and_a_bad_value_changes_nothing() {
        let (mut ctl, mut watch) = node();
        let w = serve(
            1,
            &mut ctl,
            &mut watch,
            CYCLE_S,
            &req(7, ParamOp::Write, ParamId::WATCHDOG_TIME, 0.005),
        );
        assert_eq!((w.status, w.value), (ParamStatus::Ok, 0.005));
        assert_eq!(ctl.config().supervision.watchdog_missed_cycles, 5);
        let b = ctl.config().rotor_inertia_kg_m2;
        let w = serve(
            1,
            &mut ctl,
            &mut watch,
            CYCLE_S,
            &req(8, ParamOp::Write, ParamId::DESIRED_MOTOR_INERTIA, b / 4.0),
        );
        assert_eq!(w.status, ParamStatus::Ok);
        assert!((ctl.config().torque_gains.k_bar - 3.0).abs() < 1e-4, "K̄ = B/B_θ − 1");
        let before = *ctl.config();
        for (id, v) in [
            (ParamId::DESIRED_MOTOR_INERTIA, 2.0 * b), // B_θ > B: K̄ < 0
            (ParamId::JOINT_STIFFNESS, -5.0),
            (ParamId::THETA_DOT_CUTOFF, f32::NAN),
            (ParamId::TAU_M_LIMIT, f32::INFINITY),
            (ParamId::WATCHDOG_TIME, 0.0),
            (ParamId::THETA_MIN, 10.0), // above THETA_MAX
        ] {
            let w = serve(1, &mut ctl, &mut watch, CYCLE_S, &req(9, ParamOp::Write, id, v));
            assert_eq!(w.status, ParamStatus::OutOfRange, "{id:?} = {v}");
            assert!(w.value.is_nan());
            assert_eq!(*ctl.config(), before, "{id:?} = {v} changed the configuration");
        }
        let u = serve(
            1,
            &mut ctl,
            &mut watch,
            CYCLE_S,
            &req(9, ParamOp::Read, ParamId(0x0999), 0.0),
        );
        assert_eq!(u.status, ParamStatus::UnknownParam);
        let w = serve(
            1,
            &mut ctl,
            &mut watch,
            CYCLE_S,
            &req(9, ParamOp::Write, ParamId::SYNC_TIMEOUT, 0.02),
        );
        assert_eq!((w.status, watch.timeout_cycles()), (ParamStatus::Ok, 20));
    }

    #[test]
    fn no_write_while_the_motor_may_be_on() {
        let (mut ctl, mut watch) = node();
        // Bring the joint up: valid samples, then enable with a zero torque command.
        let sample = SensorSample::valid(0.1, 0.0);
        for k in 0..300u32 {
            let cmd = JointCommand {
                cycle: (k / 3 + 1) as u16,
                mode: Mode::Torque,
                // Enable low until the joint is Ready, then high (the edge enables).
                control: (if k >= 150 {
                    ControlWord::ENABLE
                } else {
                    ControlWord::empty()
                }),
                ..JointCommand::default()
            };
            ctl.tick(&JointInput {
                now: k,
                sample,
                command: (k % 3 == 0).then_some(cmd),
            });
        }
        assert_eq!(ctl.node_state(), NodeState::Enabled);
        let before = *ctl.config();
        let w = serve(
            1,
            &mut ctl,
            &mut watch,
            CYCLE_S,
            &req(1, ParamOp::Write, ParamId::TORQUE_DAMPING, 0.01),
        );
        assert_eq!(w.status, ParamStatus::NotAllowedInState);
        assert_eq!(*ctl.config(), before);
        // Reads still work.
        let r = serve(
            1,
            &mut ctl,
            &mut watch,
            CYCLE_S,
            &req(2, ParamOp::Read, ParamId::TORQUE_DAMPING, 0.0),
        );
        assert_eq!((r.status, r.value), (ParamStatus::Ok, before.torque_gains.d_bar_s));
    }
}
