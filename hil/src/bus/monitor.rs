//! One line of text per frame, for `hil bus monitor`: decoded values in SI units, or why the
//! frame was refused.

use std::fmt::Write as _;

use shared_model::wire::busload::BitRates;
use shared_model::wire::id::{JOINTS_PER_COMMAND_FRAME, JOINTS_PER_GAINS_FRAME};
use shared_model::wire::{JointState, Message, Mode, Rejection, Validator};

use super::RxFrame;

fn hex(data: &[u8]) -> String {
    data.iter().fold(String::with_capacity(data.len() * 2), |mut s, b| {
        let _ = write!(s, "{b:02X}");
        s
    })
}

/// The decoded fields of a message, as `name=value` pairs.
pub fn describe(msg: &Message) -> String {
    let mut s = String::new();
    match msg {
        Message::Sync(b) => {
            let _ = write!(s, "SYNC cycle={}", b.cycle);
        }
        Message::Emergency { node, emcy } => {
            let _ = write!(
                s,
                "EMCY node={node} code={} ({}) state={} cycle={} value={}",
                emcy.code.0,
                emcy.code.name().unwrap_or("?"),
                emcy.state.name(),
                emcy.cycle,
                emcy.value
            );
        }
        Message::Command { group, frame } => {
            let _ = write!(s, "COMMAND group={group} cycle={}", frame.cycle);
            for (i, c) in frame.slots.iter().enumerate() {
                let j = usize::from(*group) * usize::from(JOINTS_PER_COMMAND_FRAME) + i + 1;
                let _ = write!(s, " | J{j} {} ctl={:03b}", c.mode().name(), c.control().bits());
                // The set-point bytes are read by the slot's mode.
                match c.mode() {
                    Mode::Torque | Mode::DesiredTorque => {
                        let _ = write!(s, " torque={:.2}", c.setpoint.as_torque().to_si());
                    }
                    Mode::Impedance => {
                        let _ = write!(s, " theta_d={:.6}", c.setpoint.as_theta_d().to_si());
                    }
                    Mode::Disabled | Mode::Hold => {}
                }
                let _ = write!(s, " gravity={:.2}", c.gravity.to_si());
            }
        }
        Message::Gains { group, frame } => {
            let _ = write!(s, "GAINS group={group} cycle={}", frame.cycle);
            for (i, c) in frame.slots.iter().enumerate() {
                let j = usize::from(*group) * usize::from(JOINTS_PER_GAINS_FRAME) + i + 1;
                let _ = write!(s, " | J{j} K={:.0} D={:.2}", c.stiffness.to_si(), c.damping.to_si());
            }
        }
        Message::State { node, state } => {
            let st = JointState::from_frame(state);
            let _ = write!(
                s,
                "STATE J{node} cycle={} {}/{} fault={} theta={:.6} tau={:.2} theta_dot={:.3} tau_dot={:.1} tau_m={:.2} rej={} faults={} limits={:05b}",
                st.cycle,
                st.node_state.name(),
                st.mode.name(),
                st.fault.0,
                st.theta_rad,
                st.tau_nm,
                st.theta_dot_rad_s,
                st.tau_dot_nm_s,
                st.tau_m_nm,
                st.rejected,
                st.faults,
                st.limits.bits()
            );
        }
        Message::ParamRequest { node, req } => {
            let name = req.param.info().map_or("?", |p| p.name);
            let _ = write!(
                s,
                "PARAM_REQ J{node} seq={} {} 0x{:04X} ({name}) value={}",
                req.seq,
                req.op.name(),
                req.param.0,
                req.value
            );
        }
        Message::ParamResponse { node, resp } => {
            let name = resp.param.info().map_or("?", |p| p.name);
            let _ = write!(
                s,
                "PARAM_RESP J{node} seq={} {} {} 0x{:04X} ({name}) value={}",
                resp.seq,
                resp.op.name(),
                resp.status.name(),
                resp.param.0,
                resp.value
            );
        }
        Message::Heartbeat { node, hb } => {
            let _ = write!(
                s,
                "HEARTBEAT node={node} {} sync={} uptime_ms={}",
                hb.state.name(),
                hb.sync.name(),
                hb.uptime_ms
            );
        }
    }
    s
}

/// One monitor line: time since `t0_us`, id, length, data, and the decoded message (or the
/// refusal, with the offending value).
/// Frames that are not the protocol's (remote, extended, classic, error) are shown as what they
/// are, with the reason every node refuses them.
pub fn line(validator: &mut Validator, t0_us: u64, rx: &RxFrame, raw: bool) -> String {
    let f = &rx.frame;
    let t = rx.timestamp_us.saturating_sub(t0_us) as f64 / 1e6;
    let decoded = match f.protocol() {
        Some(p) => match validator.accept(rx.timestamp_us, p.id, p.payload()) {
            Ok(m) => describe(&m),
            Err(Rejection::Wire(e)) => format!("REJECTED {e}"),
            Err(Rejection::Stale { cycle, last, .. }) => format!("REJECTED stale cycle {cycle} (last {last})"),
        },
        None => format!("REFUSED {}", foreign_reason(f)),
    };
    let kind = match f.kind() {
        "FD" => String::new(),
        k => format!(" {k}"),
    };
    let id = if f.extended {
        format!("{:08X}", f.id)
    } else {
        format!("{:03X}", f.id)
    };
    if raw {
        format!("{t:12.6} {id} [{:2}]{kind} {}  {decoded}", f.len, hex(f.payload()))
    } else {
        format!("{t:12.6} {id} [{:2}]{kind}  {decoded}", f.len)
    }
}

/// Why no node of the protocol acts on a frame that is not a CAN FD frame with an 11-bit id.
pub fn foreign_reason(f: &super::BusFrame) -> &'static str {
    use firmware::node::FrameFormat;
    match (f.format, f.extended) {
        (FrameFormat::Remote, _) => "remote (RTR) frame: the protocol has none",
        (FrameFormat::Error, _) => "error frame",
        (_, true) => "29-bit identifier: the protocol uses 11-bit ones",
        (FrameFormat::Classic, false) => "classic CAN frame: the protocol needs CAN FD",
        (FrameFormat::Fd { .. }, false) => "not a CAN FD length",
    }
}

/// Running totals for the monitor's periodic summary.
#[derive(Debug, Default, Clone, Copy)]
pub struct Stats {
    /// Frames seen.
    pub frames: u64,
    /// Bus time of those frames with their actual stuffing, ps.
    pub busy_ps: u64,
}

impl Stats {
    /// Adds a frame.
    pub fn add(&mut self, rx: &RxFrame, rates: BitRates) {
        self.frames += 1;
        self.busy_ps += super::model::frame_time_ps(&rx.frame, rates, super::model::Stuffing::Exact);
    }

    /// The bus load over `window_us` (at the given bit rates; a vcan has no bit rate, so this is
    /// what the same traffic would load a real bus with).
    pub fn load(&self, window_us: u64) -> f64 {
        if window_us == 0 {
            0.0
        } else {
            self.busy_ps as f64 / (window_us as f64 * 1e6)
        }
    }
}
