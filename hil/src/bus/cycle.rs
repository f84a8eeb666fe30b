//! The two ends of the example cycle over a real interface, for `bus-cycle-master` and
//! `bus-cycle-joints` (the SocketCAN test runs them as two processes on vcan0).

use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use shared_model::wire::{CommandRx, JointState, Message, Sync, Validator, encode_commands};

use super::socketcan::SocketCanTransport;
use super::{FdTransport, demo};

fn close(a: f32, b: f32, lsb: f32) -> bool {
    // Half an LSB of the wire, plus the f32 rounding of the value.
    (a - b).abs() <= 0.5 * lsb + 4.0 * f32::EPSILON * b.abs().max(1.0)
}

/// Whether a received state equals the example's (within the wire's quantization).
pub fn state_matches(got: &JointState, want: &JointState) -> bool {
    got.cycle == want.cycle
        && got.node_state == want.node_state
        && got.mode == want.mode
        && got.fault == want.fault
        && close(got.theta_rad, want.theta_rad, 1e-6)
        && close(got.tau_nm, want.tau_nm, 0.01)
        && close(got.theta_dot_rad_s, want.theta_dot_rad_s, 0.001)
        && close(got.tau_dot_nm_s, want.tau_dot_nm_s, 0.1)
        && close(got.tau_m_nm, want.tau_m_nm, 0.01)
}

fn send_all(t: &mut SocketCanTransport, frames: &[shared_model::wire::Frame]) -> Result<()> {
    for f in frames {
        let deadline = Instant::now() + Duration::from_secs(2);
        loop {
            match t.send(f) {
                Ok(()) => break,
                Err(super::TransportError::WouldBlock) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_micros(200));
                }
                Err(e) => return Err(e).context("send"),
            }
        }
    }
    Ok(())
}

/// The master: for each cycle n, SYNC(n), wait for the 7 STATE(n), check them, send the
/// commands for n + 1. Returns the frames it received.
pub fn run_master(iface: &str, first: u16, cycles: u16, timeout: Duration) -> Result<u64> {
    let mut t = SocketCanTransport::open(iface)?;
    let mut v = Validator::default();
    let mut received = 0;
    // Joint 7 starts in Impedance: the first cycle carries its gains instead of the commands.
    send_all(&mut t, &demo::gains_frames(first))?;
    for k in 0..cycles {
        let n = first.wrapping_add(k);
        send_all(&mut t, &[Message::Sync(Sync { cycle: n }).encode()])?;
        let mut seen = [false; demo::JOINTS as usize];
        let deadline = Instant::now() + timeout;
        while seen.iter().any(|s| !s) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                bail!("cycle {n}: no STATE from joints {:?}", missing(&seen));
            }
            let Some(rx) = t.recv_timeout(left)? else { continue };
            received += 1;
            let Some(f) = rx.frame.protocol() else { continue };
            let msg = v.accept(rx.timestamp_us, f.id, f.payload());
            match msg {
                Ok(Message::State { node, state }) => {
                    let got = JointState::from_frame(&state);
                    let want = demo::state(n, node);
                    if !state_matches(&got, &want) {
                        bail!("cycle {n}: joint {node} sent {got:?}, expected {want:?}");
                    }
                    if let Some(s) = seen.get_mut(usize::from(node.saturating_sub(1))) {
                        *s = true;
                    }
                }
                Ok(other) => bail!("cycle {n}: unexpected {other:?}"),
                Err(e) => bail!("cycle {n}: refused frame {:03X}: {e:?}", rx.frame.id),
            }
        }
        let next = n.wrapping_add(1);
        send_all(&mut t, &encode_commands(next, &demo::commands(next)))?;
    }
    Ok(received)
}

fn missing(seen: &[bool]) -> Vec<usize> {
    seen.iter()
        .enumerate()
        .filter(|(_, s)| !**s)
        .map(|(i, _)| i + 1)
        .collect()
}

/// The joints: on SYNC(n) reply STATE(n) for joints 1..=7, then collect the commands for n + 1
/// and check every joint got its own. `ready` is called once the socket is open.
pub fn run_joints(iface: &str, cycles: u16, timeout: Duration, ready: impl FnOnce()) -> Result<u64> {
    let mut t = SocketCanTransport::open(iface)?;
    ready();
    let mut v = Validator::default();
    let mut rx_state: Vec<CommandRx> = (1..=demo::JOINTS).map(CommandRx::new).collect();
    let mut received = 0;
    let mut done = 0;
    let mut due: Option<u16> = None;
    let mut deadline = Instant::now() + timeout;
    while done < cycles {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            bail!(
                "timed out after {done} of {cycles} cycles (waiting for {})",
                if due.is_some() { "commands" } else { "SYNC" }
            );
        }
        let Some(rx) = t.recv_timeout(left)? else { continue };
        received += 1;
        let Some(f) = rx.frame.protocol() else { continue };
        let msg = v
            .accept(rx.timestamp_us, f.id, f.payload())
            .map_err(|e| anyhow::anyhow!("refused frame {:03X}: {e:?}", f.id))?;
        if let Message::Sync(s) = msg {
            let replies: Vec<_> = (1..=demo::JOINTS)
                .map(|j| {
                    Message::State {
                        node: j,
                        state: demo::state(s.cycle, j).to_frame(),
                    }
                    .encode()
                })
                .collect();
            send_all(&mut t, &replies)?;
            due = Some(s.cycle.wrapping_add(1));
            deadline = Instant::now() + timeout;
            continue;
        }
        for r in &mut rx_state {
            r.handle(&msg);
        }
        let Some(next) = due else { continue };
        let cmds: Vec<_> = rx_state.iter().map(|r| r.command_for(next)).collect();
        if cmds.iter().all(Result::is_ok) {
            for (want, got) in demo::commands(next).iter().zip(cmds.into_iter().flatten()) {
                // By mode: the torque set-point in the torque modes; θ_d (command slot) and the
                // gains (gains frame) in Impedance.
                let impedance = got.mode == shared_model::wire::Mode::Impedance;
                let ok = got.mode == want.mode
                    && got.control == want.control
                    && close(got.gravity_nm, want.gravity_nm, 0.01)
                    && if impedance {
                        close(got.theta_d_rad, want.theta_d_rad, 1e-6)
                            && close(got.stiffness_nm_per_rad, want.stiffness_nm_per_rad, 1.0)
                            && close(got.damping_nms_per_rad, want.damping_nms_per_rad, 0.01)
                    } else {
                        close(got.torque_nm, want.torque_nm, 0.01)
                    };
                if !ok {
                    bail!("cycle {next}: joint {} got {got:?}, expected {want:?}", want.joint);
                }
            }
            done += 1;
            due = None;
        }
    }
    Ok(received)
}
