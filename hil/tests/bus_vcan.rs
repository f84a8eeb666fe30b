//! SocketCAN FD on a real interface. Runs only when `HIL_CAN_IFACE` names one (e.g. vcan0 with
//! mtu 72): `scripts/vcan-tests` runs it inside a guest kernel when the host has no CAN.
//! Otherwise each test prints that it was skipped.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write as _;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use hil::bus::socketcan::SocketCanTransport;
use hil::bus::{FdTransport, demo, report};

fn iface(test: &str) -> Option<String> {
    match std::env::var("HIL_CAN_IFACE") {
        Ok(i) if !i.is_empty() => Some(i),
        _ => {
            let _ = writeln!(
                std::io::stderr(),
                "SKIPPED {test}: set HIL_CAN_IFACE=vcan0 (or run scripts/vcan-tests) to run it on a real interface"
            );
            None
        }
    }
}

#[test]
fn socketcan_fd_frames_arrive_unchanged_with_timestamps_and_reads_do_not_block() {
    let Some(iface) = iface("socketcan_fd_frames_arrive_unchanged_with_timestamps_and_reads_do_not_block") else {
        return;
    };
    let mut a = SocketCanTransport::open(&iface).unwrap();
    let mut b = SocketCanTransport::open(&iface).unwrap();
    // Non-blocking: nothing waiting → None at once.
    let t = Instant::now();
    assert!(b.try_recv().unwrap().is_none());
    assert!(t.elapsed() < Duration::from_millis(100));

    let frames = demo::cycle_frames(demo::CYCLE);
    let before_us = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_micros() as u64;
    for f in &frames {
        a.send(f).unwrap();
    }
    let mut last_ts = 0;
    for f in &frames {
        let rx = b
            .recv_timeout(Duration::from_secs(5))
            .unwrap()
            .expect("frame within 5 s");
        assert_eq!(rx.frame.protocol(), Some(*f), "frames arrive unchanged and in order");
        assert_eq!(rx.frame.kind(), "FD", "sent as CAN FD");
        assert!(rx.timestamp_us >= last_ts, "timestamps do not go back");
        assert!(rx.timestamp_us + 1_000_000 >= before_us, "kernel timestamp is recent");
        last_ts = rx.timestamp_us;
    }
    // The sender does not hear itself.
    assert!(a.try_recv().unwrap().is_none());
}

fn candump_lines(out: &str) -> Vec<String> {
    // "(1700000000.123456) vcan0 181##1..." → "181##1..."
    out.lines()
        .filter_map(|l| l.split_whitespace().nth(2))
        .map(str::to_string)
        .collect()
}

#[test]
fn two_processes_exchange_one_cycle_and_candump_sees_exactly_the_documented_frames() {
    let Some(iface) = iface("two_processes_exchange_one_cycle_and_candump_sees_exactly_the_documented_frames") else {
        return;
    };
    let expected: Vec<String> = report::example_cycle().lines().map(str::to_string).collect();
    assert_eq!(expected.len(), 10);

    let candump = Command::new("candump")
        .args(["-L", "-n", &expected.len().to_string(), &iface])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("candump (can-utils) installed");
    // candump has no ready signal; give it time to bind (slow under emulation).
    std::thread::sleep(Duration::from_secs(2));

    let mut joints = Command::new(env!("CARGO_BIN_EXE_bus-cycle-joints"))
        .args([&iface, "1"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut ready = String::new();
    BufReader::new(joints.stdout.as_mut().unwrap())
        .read_line(&mut ready)
        .unwrap();
    assert_eq!(ready.trim(), "ready");
    let master = Command::new(env!("CARGO_BIN_EXE_bus-cycle-master"))
        .args([&iface, "1"])
        .output()
        .unwrap();
    assert!(
        master.status.success(),
        "master: {}",
        String::from_utf8_lossy(&master.stderr)
    );
    let j = joints.wait_with_output().unwrap();
    assert!(j.status.success(), "joints failed");
    eprintln!("{}", String::from_utf8_lossy(&master.stdout).trim());

    let dump = candump.wait_with_output().unwrap();
    assert!(
        dump.status.success(),
        "candump: {}",
        String::from_utf8_lossy(&dump.stderr)
    );
    let seen = candump_lines(&String::from_utf8_lossy(&dump.stdout));
    assert_eq!(
        seen, expected,
        "candump saw other frames than docs/protocol.md describes"
    );

    // And those are the lines printed in docs/protocol.md.
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md")).unwrap();
    for line in &expected {
        assert!(doc.contains(line.as_str()), "docs/protocol.md lacks {line}");
    }
}

#[test]
fn a_missing_interface_is_a_clear_error() {
    let Err(e) = SocketCanTransport::open("nosuchcan7") else {
        panic!("opened a missing interface")
    };
    let msg = format!("{e}");
    assert!(msg.contains("nosuchcan7"), "{msg}");
}

#[test]
fn hil_bus_monitor_decodes_live_traffic_and_names_refusals() {
    let Some(iface) = iface("hil_bus_monitor_decodes_live_traffic_and_names_refusals") else {
        return;
    };
    let frames = demo::cycle_frames(demo::CYCLE);
    let monitor = Command::new(env!("CARGO_BIN_EXE_hil"))
        .args([
            "bus",
            "monitor",
            &iface,
            "--count",
            &(frames.len() + 5).to_string(),
            "--seconds",
            "30",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let mut tx = SocketCanTransport::open(&iface).unwrap();
    for f in &frames {
        tx.send(f).unwrap();
    }
    // A corrupted frame (one flipped bit in SYNC's cycle) and a frame of another protocol
    // version (9, with a valid CRC).
    let mut flipped = frames[1];
    flipped.data[1] ^= 0x04;
    tx.send(&flipped).unwrap();
    let mut bad = frames[1];
    bad.data[0] = 9;
    shared_model::wire::crc::seal(bad.id, &mut bad.data[..usize::from(bad.len)]);
    tx.send(&bad).unwrap();
    // Frames that are not the protocol's: an RTR on SYNC's id, a 29-bit id whose low 11 bits are
    // SYNC's, a classic frame on the command id. The monitor shows them, it does not exit.
    use firmware::node::FrameFormat;
    use hil::bus::BusFrame;
    tx.send_raw(&BusFrame::raw(0x010, false, FrameFormat::Remote, &[]))
        .unwrap();
    tx.send_raw(&BusFrame::raw(
        0x1234_0010,
        true,
        FrameFormat::Fd { brs: true },
        &[5, 1, 0, 0],
    ))
    .unwrap();
    tx.send_raw(&BusFrame::raw(
        0x100,
        false,
        FrameFormat::Classic,
        &[1, 2, 3, 4, 5, 6, 7, 8],
    ))
    .unwrap();
    let out = monitor.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), frames.len() + 5, "{text}");
    assert!(
        lines[0].contains("GAINS group=0 cycle=100") && lines[0].contains("J7 K=3500"),
        "{}",
        lines[0]
    );
    assert!(lines[1].contains("SYNC cycle=100"), "{}", lines[1]);
    assert!(
        lines[8].contains("STATE J7 cycle=100 Enabled/Impedance"),
        "{}",
        lines[8]
    );
    assert!(
        lines[9].contains("COMMAND group=0 cycle=101")
            && lines[9].contains("J3 Torque")
            && lines[9].contains("J7 Impedance ctl=001 theta_d=0.350000"),
        "{}",
        lines[9]
    );
    assert!(
        lines[10].contains("REJECTED") && lines[10].contains("CRC"),
        "{}",
        lines[10]
    );
    assert!(
        lines[11].contains("REJECTED") && lines[11].contains("protocol version 9"),
        "{}",
        lines[11]
    );
    assert!(
        lines[12].contains("RTR") && lines[12].contains("REFUSED remote"),
        "{}",
        lines[12]
    );
    assert!(
        lines[13].contains("12340010") && lines[13].contains("REFUSED 29-bit"),
        "{}",
        lines[13]
    );
    assert!(
        lines[14].contains("classic") && lines[14].contains("REFUSED classic"),
        "{}",
        lines[14]
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("0 dropped by the kernel"), "{err}");
}

/// `hil bus param` against a joint on vcan0: the joint's side is its `firmware::node::JointNode`
/// (a thread with its own socket, ticking at 3 kHz), the master's side the CLI process.
#[test]
fn hil_bus_param_reads_and_writes_a_joint_over_vcan0() {
    use firmware::joint::SensorSample;
    use firmware::joint::{JointConfig, JointController};
    use firmware::node::{JointNode, JointNodeConfig};
    use shared_model::wire::ParamId;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    let Some(iface) = iface("hil_bus_param_reads_and_writes_a_joint_over_vcan0") else {
        return;
    };
    let model = shared_model::presets::lwr2().unwrap().cast::<f32>();
    let cfg = JointConfig::from_model(&model, 2, 3000.0).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let joint = {
        let (iface, done) = (iface.clone(), done.clone());
        std::thread::spawn(move || {
            // The joint's own node on the bus: frames in, ticks at 3 kHz, frames out.
            let mut bus = SocketCanTransport::open(&iface).unwrap();
            let mut node = JointNode::new(JointNodeConfig::protocol(3), JointController::new(cfg).unwrap()).unwrap();
            let t0 = Instant::now();
            let now = || firmware::node::Instant::from_nanos(t0.elapsed().as_nanos() as u64);
            let mut next_tick = Duration::ZERO;
            while !done.load(Ordering::Relaxed) {
                if let Some(rx) = bus.recv_timeout(Duration::from_micros(300)).unwrap() {
                    node.handle_frame(now(), &rx.frame.as_rx(now()));
                }
                if t0.elapsed() >= next_tick {
                    next_tick += Duration::from_nanos(333_333);
                    node.handle_tick(now(), SensorSample::valid(0.0, 0.0));
                    // Everything it sends (its states and heartbeats too: the tool skips them).
                    while let Some(f) = node.poll_transmit() {
                        bus.send(&f).unwrap();
                    }
                }
            }
            let answered = node.stats().param_responses;
            let ctl = node.controller().clone();
            (ctl, answered)
        })
    };
    let hil = |args: &[&str]| {
        let mut all = vec!["bus", "param", iface.as_str()];
        all.extend_from_slice(args);
        Command::new(env!("CARGO_BIN_EXE_hil")).args(&all).output().unwrap()
    };
    // A write, as the joint stored it.
    let w = hil(&["3", "WATCHDOG_TIME", "0.005"]);
    let text = String::from_utf8_lossy(&w.stdout);
    assert!(w.status.success(), "{text}{}", String::from_utf8_lossy(&w.stderr));
    assert!(text.contains("WATCHDOG_TIME = 0.005 s (write: Ok)"), "{text}");
    // Every parameter read back.
    let r = hil(&["3"]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{text}{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(text.lines().count(), ParamId::DEFINED.len(), "{text}");
    assert!(text.lines().all(|l| l.ends_with("(read: Ok)")), "{text}");
    assert!(text.contains("NODE_ID = 3"), "{text}");
    // A value the joint's validation refuses: a clear error, nothing changed.
    let bad = hil(&["3", "THETA_DOT_CUTOFF", "-1"]);
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stdout).contains("THETA_DOT_CUTOFF = NaN Hz (write: OutOfRange)"),
        "{}{}",
        String::from_utf8_lossy(&bad.stdout),
        String::from_utf8_lossy(&bad.stderr)
    );
    // Nobody at node 9: a timeout with a message.
    let none = hil(&["9", "HOLD_TIME", "--timeout-ms", "200"]);
    assert!(!none.status.success());
    assert!(String::from_utf8_lossy(&none.stderr).contains("did not answer"));
    done.store(true, Ordering::Relaxed);
    let (ctl, answered) = joint.join().unwrap();
    assert_eq!(answered as usize, 2 + ParamId::DEFINED.len());
    assert_eq!(ctl.config().supervision.watchdog_missed_cycles, 5);
    assert_eq!(ctl.config().theta_dot_cutoff_hz, cfg.theta_dot_cutoff_hz);
}
