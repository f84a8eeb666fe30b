//! The node state machine, in the style of CiA 402 (DS402 "power drive system" states reduced to
//! what a torque-controlled joint needs). Pure: it maps (state, this tick's events) to the next
//! state and names the transition, so the tick can apply its side effects.
//!
//! | # | from | to | when |
//! |---|---|---|---|
//! | T1 | Disabled | Ready | sensors valid and plausible for `seed_ticks` ticks in a row |
//! | T2 | Ready | Enabled | command: enable (rising edge), no quick stop, mode Torque/DesiredTorque/Impedance |
//! | T3 | Ready | Hold | command: enable (rising edge), no quick stop, mode Hold |
//! | T4 | Enabled | Ready | command: enable = 0 or mode Disabled |
//! | T5 | Enabled | Hold | command mode Hold; or quick stop (stopping at once); or watchdog expired |
//! | T6 | Hold | Enabled | command: enable, operating mode, no quick stop; only before the stop began and not after a quick stop |
//! | T7 | Hold | Ready | command: enable = 0 or mode Disabled |
//! | T8 | Hold | Hold (stopping) | no valid command for the stop delay, or quick stop |
//! | T9 | Ready, Enabled, Hold | Fault | a sensor or motion fault (latched) |
//! | T10 | Fault | Disabled | command: clear fault (rising edge) while the sensors are valid |
//! | T11 | Hold (stopping) | Ready | the controlled stop is complete: standstill, brake closed (the power stage goes off; re-enabling needs `enable = 0` first) |
//!
//! Mode changes between Torque, DesiredTorque and Impedance happen in Enabled (no state change).
//! In Disabled, invalid samples only restart the seeding (the drive is off, nothing to protect).
//! "Rising edge" of enable: a command with enable = 0 must have been accepted in Disabled or Ready
//! since the node got there (the CiA 402 shutdown → switch on → enable operation sequence, folded
//! into one bit).

use super::command::{JointCommand, Mode};
use super::fault::FaultCode;
use super::report::NodeState;

/// Why the node is in Hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HoldCause {
    /// The central tier commanded Hold.
    #[default]
    Commanded,
    /// The watchdog expired.
    Watchdog,
    /// The quick-stop bit.
    QuickStop,
}

/// What happened this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// Nothing.
    None,
    /// T1.
    Ready,
    /// T2 or T6 (the mode is in the machine).
    Enabled,
    /// A mode change inside Enabled.
    ModeChange,
    /// T4 or T7.
    Disabled,
    /// T3 or T5 (with the cause); `stopping` says whether the controlled stop starts at once.
    Hold {
        /// Why.
        cause: HoldCause,
        /// The controlled stop starts now.
        stopping: bool,
    },
    /// T8 from a non-stopping Hold.
    StartStop,
    /// T9.
    Fault(FaultCode),
    /// T10.
    FaultCleared,
    /// T11: the controlled stop ended with the brake closed.
    Parked,
}

/// This tick's inputs to the machine.
#[derive(Clone, Copy, Debug)]
pub struct Events<'a> {
    /// The sensor checks passed this tick.
    pub sensors_ok: bool,
    /// The filters have been seeded by enough valid samples.
    pub seeded: bool,
    /// A fault detected this tick (None if none).
    pub fault: FaultCode,
    /// The command accepted this tick, if any.
    pub command: Option<&'a JointCommand>,
    /// No valid command for the watchdog time.
    pub watchdog_expired: bool,
    /// No valid command for the stop delay.
    pub stop_due: bool,
    /// The controlled stop reached standstill and the brake has closed.
    pub parked: bool,
}

/// The machine's memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Machine {
    /// The node state.
    pub state: NodeState,
    /// The running mode in Enabled.
    pub mode: Mode,
    /// Why in Hold.
    pub hold_cause: HoldCause,
    /// The controlled stop runs (Hold only).
    pub stopping: bool,
    /// The latched fault (Fault only).
    pub fault: FaultCode,
    /// A command with enable = 0 was seen in Disabled/Ready: the next enable is a rising edge.
    pub enable_armed: bool,
    /// The clear-fault bit of the last accepted command (for edge detection).
    pub clear_prev: bool,
    /// The motor was on (Enabled or Hold) when the fault latched.
    pub motor_on_at_fault: bool,
}

impl Machine {
    /// One step.
    pub fn step(&mut self, ev: &Events<'_>) -> Transition {
        let cmd = ev.command;
        let clear_edge = match cmd {
            Some(c) => {
                let edge = c.control.clear_fault() && !self.clear_prev;
                self.clear_prev = c.control.clear_fault();
                edge
            }
            None => false,
        };
        match self.state {
            NodeState::Disabled => {
                if let Some(c) = cmd
                    && !c.control.enable()
                {
                    self.enable_armed = true;
                }
                if ev.sensors_ok && ev.seeded {
                    self.state = NodeState::Ready;
                    return Transition::Ready;
                }
                Transition::None
            }
            NodeState::Ready => {
                if ev.fault != FaultCode::NONE {
                    return self.enter_fault(ev.fault, false);
                }
                let Some(c) = cmd else {
                    return Transition::None;
                };
                if !c.control.enable() {
                    self.enable_armed = true;
                    return Transition::None;
                }
                if !self.enable_armed || c.control.quick_stop() {
                    return Transition::None;
                }
                if c.mode.is_operating() {
                    self.enable_armed = false;
                    self.state = NodeState::Enabled;
                    self.mode = c.mode;
                    return Transition::Enabled;
                }
                if c.mode == Mode::Hold {
                    self.enable_armed = false;
                    return self.enter_hold(HoldCause::Commanded, false);
                }
                Transition::None
            }
            NodeState::Enabled => {
                if ev.fault != FaultCode::NONE {
                    return self.enter_fault(ev.fault, true);
                }
                if let Some(c) = cmd {
                    if !c.control.enable() || c.mode == Mode::Disabled {
                        return self.enter_ready(c);
                    }
                    if c.control.quick_stop() {
                        return self.enter_hold(HoldCause::QuickStop, true);
                    }
                    if c.mode == Mode::Hold {
                        return self.enter_hold(HoldCause::Commanded, false);
                    }
                    if c.mode != self.mode {
                        self.mode = c.mode;
                        return Transition::ModeChange;
                    }
                    return Transition::None;
                }
                if ev.watchdog_expired {
                    return self.enter_hold(HoldCause::Watchdog, false);
                }
                Transition::None
            }
            NodeState::Hold => {
                if ev.fault != FaultCode::NONE {
                    return self.enter_fault(ev.fault, true);
                }
                if self.stopping && ev.parked {
                    self.state = NodeState::Ready;
                    self.stopping = false;
                    self.enable_armed = false;
                    return Transition::Parked;
                }
                if let Some(c) = cmd {
                    if !c.control.enable() || c.mode == Mode::Disabled {
                        return self.enter_ready(c);
                    }
                    if c.control.quick_stop() {
                        self.hold_cause = HoldCause::QuickStop;
                        if !self.stopping {
                            self.stopping = true;
                            return Transition::StartStop;
                        }
                        return Transition::None;
                    }
                    let resumable = !self.stopping && self.hold_cause != HoldCause::QuickStop;
                    if resumable && c.mode.is_operating() {
                        self.state = NodeState::Enabled;
                        self.mode = c.mode;
                        return Transition::Enabled;
                    }
                    if resumable && c.mode == Mode::Hold {
                        self.hold_cause = HoldCause::Commanded;
                    }
                }
                if !self.stopping && ev.stop_due {
                    self.stopping = true;
                    return Transition::StartStop;
                }
                Transition::None
            }
            NodeState::Fault => {
                if clear_edge && ev.sensors_ok {
                    self.state = NodeState::Disabled;
                    self.fault = FaultCode::NONE;
                    self.enable_armed = false;
                    self.stopping = false;
                    return Transition::FaultCleared;
                }
                Transition::None
            }
        }
    }

    fn enter_fault(&mut self, code: FaultCode, motor_on: bool) -> Transition {
        self.state = NodeState::Fault;
        self.fault = code;
        self.motor_on_at_fault = motor_on;
        self.stopping = false;
        Transition::Fault(code)
    }

    fn enter_hold(&mut self, cause: HoldCause, stopping: bool) -> Transition {
        self.state = NodeState::Hold;
        self.hold_cause = cause;
        self.stopping = stopping;
        Transition::Hold { cause, stopping }
    }

    fn enter_ready(&mut self, c: &JointCommand) -> Transition {
        self.state = NodeState::Ready;
        self.stopping = false;
        self.enable_armed = !c.control.enable();
        Transition::Disabled
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint::command::ControlWord;

    fn cmd(mode: Mode, enable: bool) -> JointCommand {
        JointCommand {
            mode,
            control: ControlWord::empty().with_enable(enable),
            ..Default::default()
        }
    }

    fn ev(command: Option<&JointCommand>) -> Events<'_> {
        Events {
            sensors_ok: true,
            seeded: true,
            fault: FaultCode::NONE,
            command,
            watchdog_expired: false,
            stop_due: false,
            parked: false,
        }
    }

    fn ready() -> Machine {
        let mut m = Machine::default();
        assert_eq!(m.step(&ev(None)), Transition::Ready);
        m
    }

    #[test]
    fn disabled_waits_for_seeded_valid_sensors() {
        let mut m = Machine::default();
        let e = Events {
            seeded: false,
            ..ev(None)
        };
        assert_eq!(m.step(&e), Transition::None);
        // A sensor fault in Disabled does not latch.
        let e = Events {
            sensors_ok: false,
            fault: FaultCode::ENCODER_INVALID,
            ..ev(None)
        };
        assert_eq!(m.step(&e), Transition::None);
        assert_eq!(m.state, NodeState::Disabled);
        assert_eq!(m.step(&ev(None)), Transition::Ready);
    }

    #[test]
    fn enable_needs_a_rising_edge() {
        let mut m = ready();
        let on = cmd(Mode::Torque, true);
        let off = cmd(Mode::Torque, false);
        assert_eq!(
            m.step(&ev(Some(&on))),
            Transition::None,
            "enable held high from power-up"
        );
        assert_eq!(m.step(&ev(Some(&off))), Transition::None);
        assert_eq!(m.step(&ev(Some(&on))), Transition::Enabled);
        assert_eq!((m.state, m.mode), (NodeState::Enabled, Mode::Torque));
    }

    fn enabled(mode: Mode) -> Machine {
        let mut m = ready();
        m.step(&ev(Some(&cmd(mode, false))));
        assert_eq!(m.step(&ev(Some(&cmd(mode, true)))), Transition::Enabled);
        m
    }

    #[test]
    fn mode_changes_inside_enabled_and_disable_returns_to_ready() {
        let mut m = enabled(Mode::Torque);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Impedance, true)))), Transition::ModeChange);
        assert_eq!(m.mode, Mode::Impedance);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Impedance, false)))), Transition::Disabled);
        assert_eq!(m.state, NodeState::Ready);
        // enable = 0 armed the next enable.
        assert_eq!(m.step(&ev(Some(&cmd(Mode::DesiredTorque, true)))), Transition::Enabled);
        // Mode Disabled with enable = 1 goes to Ready but does not arm.
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Disabled, true)))), Transition::Disabled);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Torque, true)))), Transition::None);
    }

    #[test]
    fn watchdog_holds_and_a_fresh_command_resumes_before_the_stop() {
        let mut m = enabled(Mode::Torque);
        let e = Events {
            watchdog_expired: true,
            ..ev(None)
        };
        assert_eq!(
            m.step(&e),
            Transition::Hold {
                cause: HoldCause::Watchdog,
                stopping: false
            }
        );
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Torque, true)))), Transition::Enabled);
    }

    #[test]
    fn after_the_stop_began_resuming_needs_enable_low_then_high() {
        let mut m = enabled(Mode::Torque);
        m.step(&Events {
            watchdog_expired: true,
            ..ev(None)
        });
        let e = Events {
            watchdog_expired: true,
            stop_due: true,
            ..ev(None)
        };
        assert_eq!(m.step(&e), Transition::StartStop);
        assert!(m.stopping);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Torque, true)))), Transition::None);
        assert_eq!(m.state, NodeState::Hold);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Torque, false)))), Transition::Disabled);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Torque, true)))), Transition::Enabled);
    }

    #[test]
    fn quick_stop_stops_at_once_and_cannot_be_resumed_directly() {
        let mut m = enabled(Mode::Impedance);
        let mut qs = cmd(Mode::Impedance, true);
        qs.control |= ControlWord::QUICK_STOP;
        assert_eq!(
            m.step(&ev(Some(&qs))),
            Transition::Hold {
                cause: HoldCause::QuickStop,
                stopping: true
            }
        );
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Impedance, true)))), Transition::None);
        assert_eq!(m.state, NodeState::Hold);
    }

    #[test]
    fn commanded_hold_switches_back_to_a_mode() {
        let mut m = enabled(Mode::Torque);
        assert_eq!(
            m.step(&ev(Some(&cmd(Mode::Hold, true)))),
            Transition::Hold {
                cause: HoldCause::Commanded,
                stopping: false
            }
        );
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Hold, true)))), Transition::None);
        assert_eq!(m.step(&ev(Some(&cmd(Mode::DesiredTorque, true)))), Transition::Enabled);
        assert_eq!(m.mode, Mode::DesiredTorque);
    }

    #[test]
    fn faults_latch_until_a_clear_edge_with_valid_sensors() {
        let mut m = enabled(Mode::Torque);
        let f = Events {
            sensors_ok: false,
            fault: FaultCode::TORQUE_SENSOR_JUMP,
            ..ev(None)
        };
        assert_eq!(m.step(&f), Transition::Fault(FaultCode::TORQUE_SENSOR_JUMP));
        assert!(m.motor_on_at_fault);
        // Commands do nothing; a later, different fault does not overwrite the first.
        assert_eq!(m.step(&ev(Some(&cmd(Mode::Torque, true)))), Transition::None);
        let f2 = Events {
            sensors_ok: false,
            fault: FaultCode::ENCODER_JUMP,
            ..ev(None)
        };
        m.step(&f2);
        assert_eq!(m.fault, FaultCode::TORQUE_SENSOR_JUMP);
        let mut clr = cmd(Mode::Disabled, false);
        clr.control |= ControlWord::CLEAR_FAULT;
        // Clear while the sensors are still bad: stays.
        let bad = Events {
            sensors_ok: false,
            fault: FaultCode::TORQUE_SENSOR_INVALID,
            command: Some(&clr),
            ..ev(None)
        };
        assert_eq!(m.step(&bad), Transition::None);
        // Level held high is not an edge.
        assert_eq!(m.step(&ev(Some(&clr))), Transition::None);
        let low = cmd(Mode::Disabled, false);
        m.step(&ev(Some(&low)));
        assert_eq!(m.step(&ev(Some(&clr))), Transition::FaultCleared);
        assert_eq!((m.state, m.fault), (NodeState::Disabled, FaultCode::NONE));
    }

    #[test]
    fn fault_from_ready_keeps_the_motor_off() {
        let mut m = ready();
        let f = Events {
            sensors_ok: false,
            fault: FaultCode::TORQUE_SENSOR_SATURATED,
            ..ev(None)
        };
        assert_eq!(m.step(&f), Transition::Fault(FaultCode::TORQUE_SENSOR_SATURATED));
        assert!(!m.motor_on_at_fault);
    }
}
