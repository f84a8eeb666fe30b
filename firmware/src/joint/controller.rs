//! The joint tick: sensor checks and signal processing, command acceptance and interpolation, the
//! state machine, and the torque loop with motor-inertia shaping (seed 002 eq. 7.3 with the
//! torque-derivative term of eq. 7.76, the inner loop of eq. 5.31):
//!
//! τ_m = B B_θ⁻¹ u + (1 − B B_θ⁻¹) τ − D̄_τ τ̇ + τ̂_f(θ̇)  =  u + K̄_τ (u − τ) − D̄_τ τ̇ + τ̂_f(θ̇),
//!
//! with u per mode (Torque: u from the bus; DesiredTorque: τ_d; Impedance: the motor PD of
//! eq. 7.7 / Thm. 5.1 plus the commanded gravity torque; Hold: damping plus the last gravity
//! torque, later a controlled stop), plus the position wall and the over-speed damper, and τ_m
//! clamped to the torque limit. A switch between two motor-on laws (into Hold, into the controlled
//! stop, back from Hold, a mode change) is bumpless: u carries an offset that makes τ_m continuous
//! at the switch and ramps to zero over the transfer time ([`crate::blocks::transfer`]); faults and
//! disabling switch at once. The derivation is in `docs/control-joint.md`.

use super::command::{CycleOrder, JointCommand, Mode, RejectReason, cycle_order, validate};
use super::config::{Coeffs, ConfigError, JointConfig};
use super::fault::{FaultCode, LimitFlags};
use super::io::{JointInput, JointOutput};
use super::report::{JointStateReport, NodeState};
use super::state_machine::{Events, HoldCause, Machine, Transition};
use crate::blocks::derivative::Derivative;
use crate::blocks::interpolator::Ramp;
use crate::blocks::limiter::clamp_symmetric;
use crate::blocks::lowpass::LowPass;
use crate::blocks::momentum_observer::MomentumObserver;
use crate::blocks::transfer::Transfer;

/// Why [`JointController::reconfigure`] refused a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReconfigureError {
    /// The motor may be on (Enabled, Hold, Fault): configuration only while Disabled or Ready.
    MotorOn(NodeState),
    /// The configuration is invalid.
    Invalid(ConfigError),
}

/// The spring-applied holding brake as the tick commands it (closed without power).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Brake {
    /// Released: the motor carries the joint.
    Released,
    /// Told to engage; the motor keeps holding for this many more ticks (the closing time).
    Closing(u32),
    /// Closed: it holds the motor side; the power stage may go off.
    Closed,
}

/// One joint node: configuration, coefficients and all state. See the module docs.
#[derive(Clone, Debug)]
pub struct JointController {
    cfg: JointConfig,
    c: Coeffs,
    sm: Machine,
    // Sensor channels.
    theta: f32,
    theta_dot: f32,
    tau: f32,
    tau_dot: f32,
    tau_raw_prev: f32,
    tau_bits: u32,
    theta_diff: Derivative,
    tau_diff: Derivative,
    tau_lp: LowPass,
    observer: MomentumObserver,
    seed_count: u8,
    stuck_count: u16,
    residual_count: u16,
    // Commands.
    cmd: JointCommand,
    has_cmd: bool,
    cmd_tick: u32,
    torque_ramp: Ramp,
    theta_d_ramp: Ramp,
    gravity_ramp: Ramp,
    // Controlled stop.
    stop_ref: f32,
    stop_vel: f32,
    tau_m_prev: f32,
    // Bumpless transfer between motor-on laws (an offset on u, ramped to zero).
    transfer: Transfer,
    // Standstill and the holding brake.
    still_count: u32,
    rest_ticks: u32,
    brake: Brake,
    fault_ticks: u32,
    // Counters.
    rejected: u32,
    last_reject: RejectReason,
    faults: u32,
    watchdog_trips: u32,
    report: JointStateReport,
}

impl JointController {
    /// Validates `cfg` once and builds a node in Disabled.
    pub fn new(cfg: JointConfig) -> Result<Self, ConfigError> {
        let c = Coeffs::new(&cfg)?;
        Ok(Self {
            cfg,
            c,
            sm: Machine::default(),
            theta: 0.0,
            theta_dot: 0.0,
            tau: 0.0,
            tau_dot: 0.0,
            tau_raw_prev: 0.0,
            tau_bits: 0,
            theta_diff: Derivative::default(),
            tau_diff: Derivative::default(),
            tau_lp: LowPass::default(),
            observer: MomentumObserver::default(),
            seed_count: 0,
            stuck_count: 0,
            residual_count: 0,
            cmd: JointCommand::default(),
            has_cmd: false,
            cmd_tick: 0,
            torque_ramp: Ramp::default(),
            theta_d_ramp: Ramp::default(),
            gravity_ramp: Ramp::default(),
            stop_ref: 0.0,
            stop_vel: 0.0,
            tau_m_prev: 0.0,
            transfer: Transfer::default(),
            still_count: 0,
            rest_ticks: 0,
            brake: Brake::Closed,
            fault_ticks: 0,
            rejected: 0,
            last_reject: RejectReason::None,
            faults: 0,
            watchdog_trips: 0,
            report: JointStateReport::default(),
        })
    }

    /// The configuration this node runs.
    pub fn config(&self) -> &JointConfig {
        &self.cfg
    }

    /// Replaces the configuration (the parameter service's writes, `crate::link::params`):
    /// validated as by [`Self::new`], and only while the motor is off (Disabled or Ready); the
    /// filters, the state machine and the counters carry on. Not for the tick: the validation
    /// derives every coefficient again.
    pub fn reconfigure(&mut self, cfg: JointConfig) -> Result<(), ReconfigureError> {
        if !matches!(self.sm.state, NodeState::Disabled | NodeState::Ready) {
            return Err(ReconfigureError::MotorOn(self.sm.state));
        }
        let c = Coeffs::new(&cfg).map_err(ReconfigureError::Invalid)?;
        self.cfg = cfg;
        self.c = c;
        Ok(())
    }

    /// The report of the last tick.
    pub fn report(&self) -> &JointStateReport {
        &self.report
    }

    /// The node state.
    pub fn node_state(&self) -> NodeState {
        self.sm.state
    }

    /// One tick. Pure and bounded: no allocation, no division, no panic.
    pub fn tick(&mut self, input: &JointInput) -> JointOutput {
        let c = &self.c;
        let s = &input.sample;
        let now = input.now;
        let state = self.sm.state;
        // The motor drives the joint freely (the stuck-sensor and momentum checks assume it; a
        // closing brake takes torque the model does not know).
        let driving = matches!(state, NodeState::Enabled | NodeState::Hold) && self.brake == Brake::Released;
        let seeded = self.seed_count >= c.seed_ticks;
        let mut fault = FaultCode::NONE;
        let mut set = |code: FaultCode| {
            if fault == FaultCode::NONE {
                fault = code;
            }
        };

        // --- 1. Sensors: validity, plausibility, filtered derivatives.
        let theta_ok = s.theta_valid && s.theta_rad.is_finite();
        if theta_ok {
            if seeded && (s.theta_rad - self.theta).abs() > c.theta_jump {
                set(FaultCode::ENCODER_JUMP);
                self.theta_diff.reset();
            }
            self.theta = s.theta_rad;
            self.theta_dot = self.theta_diff.step(&c.theta_dot, s.theta_rad);
        } else {
            set(FaultCode::ENCODER_INVALID);
            self.theta_diff.reset();
            self.theta_dot = 0.0;
        }
        let tau_ok = s.tau_valid && s.tau_nm.is_finite();
        if tau_ok {
            let raw = s.tau_nm;
            if raw.abs() >= c.tau_full_scale {
                set(FaultCode::TORQUE_SENSOR_SATURATED);
            } else if seeded && (raw - self.tau_raw_prev).abs() > c.tau_jump {
                set(FaultCode::TORQUE_SENSOR_JUMP);
            }
            let bits = raw.to_bits();
            if driving && bits == self.tau_bits && (self.tau_m_prev - raw).abs() > c.stuck_min {
                self.stuck_count = self.stuck_count.saturating_add(1);
                if self.stuck_count >= c.stuck_ticks {
                    set(FaultCode::TORQUE_SENSOR_STUCK);
                }
            } else {
                self.stuck_count = 0;
            }
            self.tau_bits = bits;
            self.tau_raw_prev = raw;
            self.tau = self.tau_lp.step(&c.tau_lp, raw);
            self.tau_dot = self.tau_diff.step(&c.tau_dot, raw);
        } else {
            set(FaultCode::TORQUE_SENSOR_INVALID);
            self.tau_diff.reset();
            self.tau_lp.reset();
            self.tau_dot = 0.0;
        }
        // Link position as the DLR LWR computes it (seed 002 §8.2): q = θ − K⁻¹τ.
        let q_hat = self.theta - self.tau * c.inv_k;
        let tau_f = c.friction.torque(self.theta_dot);
        if theta_ok
            && tau_ok
            && let Some(q_link) = s.q_link_rad
            && (!q_link.is_finite() || (q_link - q_hat).abs() > c.link_mismatch)
        {
            set(FaultCode::LINK_ENCODER_MISMATCH);
        }
        if driving && theta_ok && tau_ok {
            let r = self
                .observer
                .step(&c.observer, self.theta_dot, self.tau_m_prev, s.tau_nm, tau_f);
            if r.abs() > c.residual_limit {
                self.residual_count = self.residual_count.saturating_add(1);
                if self.residual_count >= c.residual_ticks {
                    set(FaultCode::TORQUE_SENSOR_IMPLAUSIBLE);
                }
            } else {
                self.residual_count = 0;
            }
            if self.theta_dot.abs() > c.qd_fault {
                set(FaultCode::OVER_VELOCITY);
            }
            if q_hat < c.q_fault_lo || q_hat > c.q_fault_hi {
                set(FaultCode::POSITION_LIMIT);
            }
        } else {
            self.observer.reset();
            self.residual_count = 0;
        }
        let sensors_ok = theta_ok && tau_ok && fault == FaultCode::NONE;
        self.seed_count = if sensors_ok {
            self.seed_count.saturating_add(1)
        } else {
            0
        };

        // --- 2. Command acceptance (once per arriving command).
        let mut accepted: Option<JointCommand> = None;
        let mut reject = RejectReason::None;
        if let Some(cmd) = &input.command {
            let alive = self.has_cmd && now.wrapping_sub(self.cmd_tick) < c.watchdog_ticks;
            let last = if alive { Some(self.cmd.cycle) } else { None };
            match cycle_order(cmd.cycle, last) {
                CycleOrder::Duplicate => {}
                CycleOrder::Stale => reject = RejectReason::StaleCycle,
                CycleOrder::New => match validate(cmd, &c.cmd, self.theta) {
                    Ok(()) => accepted = Some(*cmd),
                    Err(r) => reject = r,
                },
            }
        }
        if reject != RejectReason::None {
            self.rejected = self.rejected.wrapping_add(1);
            self.last_reject = reject;
        }
        if let Some(cmd) = &accepted {
            self.cmd = *cmd;
            self.has_cmd = true;
            self.cmd_tick = now;
        }
        let since = if self.has_cmd {
            now.wrapping_sub(self.cmd_tick)
        } else {
            u32::MAX
        };

        // --- 3. State machine.
        let tr = self.sm.step(&Events {
            sensors_ok,
            seeded: self.seed_count >= c.seed_ticks,
            fault: if state == NodeState::Disabled {
                FaultCode::NONE
            } else {
                fault
            },
            command: accepted.as_ref(),
            watchdog_expired: since >= c.watchdog_ticks,
            stop_due: since >= c.stop_ticks,
            parked: self.brake == Brake::Closed,
        });
        let mut start_stop = false;
        // A switch from one motor-on law to another (T5, T6, T8, a mode change): blend (§2 of
        // docs/control-joint.md). T3 and T2 start from a motor that was off: no blend.
        let mut switched = false;
        match tr {
            Transition::Hold { cause, stopping } => {
                if cause == HoldCause::Watchdog {
                    self.watchdog_trips = self.watchdog_trips.saturating_add(1);
                }
                start_stop = stopping;
                switched = driving;
            }
            Transition::StartStop => {
                start_stop = true;
                switched = true;
            }
            Transition::Enabled => {
                switched = driving;
                self.brake = Brake::Released;
            }
            Transition::ModeChange => switched = true,
            Transition::Fault(_) => {
                self.faults = self.faults.wrapping_add(1);
                self.fault_ticks = 0;
                self.still_count = 0;
            }
            Transition::FaultCleared => {
                self.seed_count = 0;
                self.theta_diff.reset();
                self.tau_diff.reset();
                self.tau_lp.reset();
                self.stuck_count = 0;
            }
            _ => {}
        }
        if start_stop {
            self.stop_ref = self.theta;
            self.stop_vel = self.theta_dot;
            self.still_count = 0;
            self.rest_ticks = 0;
        }
        let state = self.sm.state;
        let motor_on = matches!(state, NodeState::Enabled | NodeState::Hold);
        if let Some(cmd) = &accepted {
            let fresh_mode = matches!(tr, Transition::Enabled | Transition::ModeChange);
            if motor_on && !fresh_mode {
                self.torque_ramp.set_target(&c.ramp, cmd.torque_nm);
                self.theta_d_ramp.set_target(&c.ramp, cmd.theta_d_rad);
            } else {
                self.torque_ramp.jump(cmd.torque_nm);
                self.theta_d_ramp.jump(cmd.theta_d_rad);
            }
            if motor_on {
                self.gravity_ramp.set_target(&c.ramp, cmd.gravity_nm);
            } else {
                self.gravity_ramp.jump(cmd.gravity_nm);
            }
        }
        let torque_cmd = self.torque_ramp.step();
        let theta_d = self.theta_d_ramp.step();
        let gravity = self.gravity_ramp.step();

        // --- 4. Control.
        let mut limits = LimitFlags::empty();
        let theta = self.theta;
        let theta_dot = self.theta_dot;
        let (u, tau_m) = match state {
            NodeState::Disabled | NodeState::Ready => {
                self.transfer.reset();
                self.brake = Brake::Closed;
                (0.0, 0.0)
            }
            NodeState::Fault => {
                // Never blended: a fault switches at once.
                self.transfer.reset();
                // Fault reaction without torque feedback: last gravity torque plus motor damping
                // if the motor was on and θ̇ can be trusted, until standstill (or at most the
                // reaction time), then the brake; otherwise the brake at once.
                let on = self.sm.motor_on_at_fault && theta_ok && !self.sm.fault.is_encoder_fault();
                if on {
                    self.fault_ticks = self.fault_ticks.saturating_add(1);
                    let due = self.fault_ticks >= c.fault_reaction_ticks;
                    let q_dot = theta_dot - self.tau_dot * c.inv_k;
                    let still = Still {
                        speeds: [theta_dot, q_dot],
                        imbalance_nm: self.tau - gravity,
                        at_rest: true,
                        due,
                    };
                    self.brake = brake_step(self.brake, &mut self.still_count, &still, c);
                } else {
                    self.brake = Brake::Closed;
                }
                let reacting = on && self.brake != Brake::Closed;
                (
                    0.0,
                    if reacting {
                        gravity - c.fault_damping * theta_dot
                    } else {
                        0.0
                    },
                )
            }
            NodeState::Enabled | NodeState::Hold => {
                let (u0, g) = if state == NodeState::Enabled {
                    match self.sm.mode {
                        Mode::DesiredTorque => (torque_cmd, &c.sp),
                        Mode::Impedance => (
                            // Seed 002 eq. 7.7 + u_g (seed 000 Thm. 5.1: θ_d = q_d + K⁻¹ g(q_d)).
                            torque_cmd + gravity
                                - self.cmd.stiffness_nm_per_rad * (theta - theta_d)
                                - self.cmd.damping_nms_per_rad * theta_dot,
                            &c.pb,
                        ),
                        _ => (torque_cmd, &c.pb),
                    }
                } else if self.sm.stopping {
                    // Controlled stop: the Hold law plus a spring to a reference that starts at
                    // (θ, θ̇) and decelerates at the configured rate to standstill; the reference
                    // is dragged along when the joint cannot follow, so the spring torque stays
                    // bounded. The damping acts on θ̇ itself (not on θ̇ − θ̇_ref), so at its start
                    // the stop law equals the Hold law: the switch is bumpless by construction,
                    // and no braking torque is dropped and re-applied while the reference
                    // decelerates faster than the joint can.
                    let dv = c.stop_dv;
                    self.stop_vel = if self.stop_vel > dv {
                        self.stop_vel - dv
                    } else if self.stop_vel < -dv {
                        self.stop_vel + dv
                    } else {
                        0.0
                    };
                    self.stop_ref += self.stop_vel * c.dt_s;
                    // Standstill with the reference at rest: close the brake (T11 follows).
                    let q_dot = theta_dot - self.tau_dot * c.inv_k;
                    let at_rest = self.stop_vel == 0.0;
                    self.rest_ticks = if at_rest { self.rest_ticks.saturating_add(1) } else { 0 };
                    let still = Still {
                        speeds: [theta_dot, q_dot],
                        imbalance_nm: self.tau - gravity,
                        at_rest,
                        due: self.rest_ticks >= c.settle_ticks,
                    };
                    self.brake = brake_step(self.brake, &mut self.still_count, &still, c);
                    let e = theta - self.stop_ref;
                    if e > c.stop_drag {
                        self.stop_ref = theta - c.stop_drag;
                    } else if e < -c.stop_drag {
                        self.stop_ref = theta + c.stop_drag;
                    }
                    (
                        gravity - c.stop_stiffness * (theta - self.stop_ref) - c.hold_damping * theta_dot,
                        &c.pb,
                    )
                } else {
                    (gravity - c.hold_damping * theta_dot, &c.pb)
                };
                let (f_wall, wall_on) = c.wall.force(theta, theta_dot);
                let (f_speed, speed_on) = c.overspeed.force(theta_dot);
                if wall_on {
                    limits |= LimitFlags::POSITION;
                }
                if speed_on {
                    limits |= LimitFlags::VELOCITY;
                }
                if since >= c.late_ticks {
                    limits |= LimitFlags::COMMAND_LATE;
                }
                let u = u0 + f_wall + f_speed;
                // Seed 002 eq. 7.3 + 7.76 (= eq. 5.31 with τ_d = u), plus friction feed-forward.
                // Friction feed-forward only while the joint runs a commanded motion: a joint that
                // holds or stops lets friction help (compensating Coulomb friction near θ̇ = 0
                // makes the held joint hunt in a limit cycle, and no brake could close on it).
                let tau_ff = if state == NodeState::Enabled { tau_f } else { 0.0 };
                let law = u + g.k_bar * (u - self.tau) - g.d_bar_s * self.tau_dot + tau_ff;
                // Bumpless transfer: at a switch, the offset δu with (1 + K̄_τ) δu = τ_m,prev − law
                // makes τ_m continue from the last applied torque; it ramps to zero (δu/n a tick,
                // the first step on the switch tick).
                // τ_m is linear in u with slope 1 + K̄_τ, so the offset is an input of the shaped
                // motor B_θ θ̈ + … = u + δu(t), as if the central tier had ramped its command.
                if switched {
                    self.transfer.start(&c.transfer, (self.tau_m_prev - law) * g.inv_gain);
                }
                if self.transfer.active() {
                    let du = self.transfer.step();
                    (u + du, law + du + g.k_bar * du)
                } else {
                    (u, law)
                }
            }
        };
        if state == NodeState::Enabled || (state == NodeState::Hold && !self.sm.stopping) {
            self.brake = Brake::Released;
        }
        let amplifier_on = match state {
            NodeState::Enabled | NodeState::Hold => true,
            NodeState::Fault => self.brake != Brake::Closed && tau_m != 0.0,
            NodeState::Disabled | NodeState::Ready => false,
        };
        let brake_engaged = self.brake != Brake::Released;
        let tau_m = if amplifier_on { tau_m } else { 0.0 };
        let (tau_m, clamped) = clamp_symmetric(tau_m, c.tau_m_max);
        if clamped && tau_m != 0.0 {
            limits |= LimitFlags::MOTOR_TORQUE;
        }
        self.tau_m_prev = tau_m;

        self.report = JointStateReport {
            cycle: self.cmd.cycle,
            node_state: state,
            mode: match state {
                NodeState::Enabled => self.sm.mode,
                NodeState::Hold => Mode::Hold,
                _ => Mode::Disabled,
            },
            fault: self.sm.fault,
            stopping: self.sm.stopping,
            brake_engaged,
            theta_rad: theta,
            tau_nm: self.tau,
            theta_dot_rad_s: theta_dot,
            tau_dot_nm_s: self.tau_dot,
            q_rad: q_hat,
            u_nm: u,
            tau_m_nm: tau_m,
            residual_nm: self.observer.residual,
            rejected_commands: self.rejected,
            last_reject: self.last_reject,
            fault_count: self.faults,
            watchdog_trips: self.watchdog_trips,
            limits,
        };
        JointOutput {
            tau_m_nm: tau_m,
            amplifier_on,
            brake_engaged,
            report: self.report,
        }
    }
}

/// What decides a joint is at standstill, one tick.
struct Still {
    /// Motor speed θ̇ and link speed q̇ = θ̇ − K⁻¹τ̇ (rad/s).
    speeds: [f32; 2],
    /// τ − g: the torque the link's balance lacks (N m).
    imbalance_nm: f32,
    /// The stop reference no longer moves (always true in the fault reaction).
    at_rest: bool,
    /// Brake now whatever the motion (the reaction or the settling took too long).
    due: bool,
}

/// One tick of the brake during a stop or the fault reaction: the motor and the link at rest and
/// the link in balance (|τ − g| below K times the standstill deflection) for the standstill time,
/// or `due`, start the closing; the closing time later the brake is closed. Checking the link's
/// speed and balance keeps the brake from locking the motor under a link that still swings on
/// its spring.
fn brake_step(brake: Brake, still_count: &mut u32, s: &Still, c: &Coeffs) -> Brake {
    let slow = s.speeds.iter().all(|v| v.abs() < c.still_speed);
    let balanced = s.imbalance_nm.abs() < c.still_torque;
    let due = s.due;
    let still = still_count;
    *still = if s.at_rest && slow && balanced {
        still.saturating_add(1)
    } else {
        0
    };
    match brake {
        Brake::Released if *still >= c.still_ticks || due => {
            if c.brake_ticks == 0 {
                Brake::Closed
            } else {
                Brake::Closing(c.brake_ticks)
            }
        }
        Brake::Closing(n) if n <= 1 => Brake::Closed,
        Brake::Closing(n) => Brake::Closing(n - 1),
        other => other,
    }
}
