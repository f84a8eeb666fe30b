//! The sans-IO nodes on their own (no bus): frames a node must refuse never take it off the bus,
//! SYNC phase-locks the tick and releases the command, the parameter service stores through the
//! driver, the boot and controller notices go out, and the master turns a lasting safety hold
//! into a controlled stop.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{TinyJoint, command, one_link_config};
use firmware::joint::{ControlWord, JointController, Mode, NodeState};
use firmware::node::{
    ControllerEvent, FrameFormat, Instant, JointNode, JointNodeConfig, MasterNode, MasterNodeConfig, Received, Refusal,
    RxFrame,
};
use shared_model::wire::schedule::PHASE0_OFFSET_US;
use shared_model::wire::{
    self, CommandTx, FaultCode, Frame, JointCommand as WireCommand, Message, ParamId, ParamOp, ParamRequest,
    ParamStatus, Sync,
};

const MS: u64 = 1_000_000;

fn node() -> JointNode {
    JointNode::new(
        JointNodeConfig::protocol(1),
        JointController::new(one_link_config()).unwrap(),
    )
    .unwrap()
}

fn fd(f: &Frame, sof: Instant) -> RxFrame<'_> {
    RxFrame::fd(f.id, f.payload(), sof)
}

/// The command frame of joint 1 for `cycle` (one joint on the bus).
fn command_frame(tx: &mut CommandTx, cycle: u16, mode: Mode, enable: bool) -> Frame {
    let c = command(cycle, mode, enable, 0.5);
    let w = WireCommand {
        cycle,
        joint: 1,
        mode: c.mode,
        control: c.control,
        torque_nm: c.torque_nm,
        theta_d_rad: f32::NAN,
        gravity_nm: 0.0,
        stiffness_nm_per_rad: f32::NAN,
        damping_nms_per_rad: f32::NAN,
    };
    tx.encode(cycle, &[w])[0]
}

/// One protocol cycle for the node: COMMAND(c) and SYNC(c) (SYNC starting 70 µs before phase 0),
/// then the three ticks; returns the frames it sent.
fn cycle(n: &mut JointNode, tx: &mut CommandTx, c: u16, mode: Mode, enable: bool, plant: &TinyJoint) -> Vec<Frame> {
    let t0 = u64::from(c) * MS;
    let sync_sof = Instant::from_nanos(t0 - u64::from(PHASE0_OFFSET_US) * 1000);
    let cmd = command_frame(tx, c, mode, enable);
    n.handle_frame(sync_sof, &fd(&cmd, sync_sof.minus_nanos(200_000)));
    let sync = Message::Sync(Sync { cycle: c }).encode();
    assert_eq!(
        n.handle_frame(sync_sof.plus_nanos(45_000), &fd(&sync, sync_sof)),
        Received::Sync { cycle: c }
    );
    let mut out = Vec::new();
    for i in 0..3u64 {
        let info = n.handle_tick(Instant::from_nanos(t0 + i * MS / 3), plant.sample());
        assert_eq!(u64::from(info.plan.index), i, "tick {i} of cycle {c}");
        assert_eq!(info.plan.cycle, c);
        assert_eq!(info.command_applied, i == 0, "the command applies at phase 0");
        while let Some(f) = n.poll_transmit() {
            out.push(f);
        }
    }
    out
}

#[test]
fn frames_the_protocol_has_no_use_for_are_refused_counted_and_never_take_the_node_off_the_bus() {
    let mut n = node();
    let plant = TinyJoint::one_link();
    let mut tx = CommandTx::new();
    let t = Instant::from_nanos(MS / 2);
    let junk = [
        (
            RxFrame {
                id: 0x010,
                extended: false,
                format: FrameFormat::Remote,
                data: &[],
                sof: t,
            },
            Refusal::Remote,
        ),
        (
            // A 29-bit id whose low 11 bits are SYNC's.
            RxFrame {
                id: 0x1234_0010,
                extended: true,
                format: FrameFormat::Fd { brs: true },
                data: &[5, 1, 0],
                sof: t,
            },
            Refusal::Extended,
        ),
        (
            RxFrame {
                id: 0x010,
                extended: false,
                format: FrameFormat::Classic,
                data: &[5, 1, 0, 0],
                sof: t,
            },
            Refusal::Classic,
        ),
        (
            RxFrame {
                id: 0,
                extended: false,
                format: FrameFormat::Error,
                data: &[],
                sof: t,
            },
            Refusal::ErrorFrame,
        ),
    ];
    for (f, why) in &junk {
        assert_eq!(n.handle_frame(t, f), Received::Refused(*why));
    }
    // Random bytes on the SYNC identifier: the end-to-end CRC refuses them.
    let random = [0x37u8, 0x91, 0x02, 0xEE, 0x10];
    assert!(matches!(
        n.handle_frame(t, &RxFrame::fd(0x010, &random, t)),
        Received::Refused(Refusal::Wire(_))
    ));
    let s = n.stats();
    assert_eq!(
        (
            s.refused.remote,
            s.refused.extended,
            s.refused.classic,
            s.refused.error_frames
        ),
        (1, 1, 1, 1)
    );
    assert_eq!(n.wire_counters().bad_crc, 1);
    // Still on the bus: it seeds, takes the enable sequence and runs.
    for c in 1..=20 {
        let enable = c > 10;
        cycle(&mut n, &mut tx, c, Mode::Torque, enable, &plant);
    }
    assert_eq!(n.report().node_state, NodeState::Enabled);
    assert!(n.poll_output().amplifier_on && !n.poll_output().brake_engaged);
}

#[test]
fn sync_locks_the_phase_and_state_goes_out_after_phase_zero_tagged_with_the_cycle() {
    let mut n = node();
    let plant = TinyJoint::one_link();
    let mut tx = CommandTx::new();
    for c in 1..=15u16 {
        let sent = cycle(&mut n, &mut tx, c, Mode::Torque, false, &plant);
        let states: Vec<_> = sent
            .iter()
            .filter_map(|f| match wire::decode_frame(f) {
                Ok(Message::State { node, state }) => Some((node, wire::JointState::from_frame(&state).cycle)),
                _ => None,
            })
            .collect();
        assert_eq!(states, vec![(1, c)], "one STATE per cycle, tagged with SYNC's cycle");
    }
    // SYNC exactly 70 µs before every phase 0: locked after 10 SYNCs with no error.
    assert_eq!(n.lock_status(), firmware::link::LockStatus::Locked);
    assert_eq!(n.phase_lock().stats().last_error_counts, 0);
}

#[test]
fn a_save_goes_through_the_drivers_store_and_only_with_the_motor_off() {
    let mut n = node();
    let plant = TinyJoint::one_link();
    let mut tx = CommandTx::new();
    for c in 1..=5 {
        cycle(&mut n, &mut tx, c, Mode::Torque, false, &plant);
    }
    let t = Instant::from_nanos(6 * MS);
    let save = |seq| {
        Message::ParamRequest {
            node: 1,
            req: ParamRequest {
                seq,
                op: ParamOp::Save,
                param: ParamId::NODE_ID,
                value: 0.0,
            },
        }
        .encode()
    };
    let f = save(7);
    assert_eq!(n.handle_frame(t, &fd(&f, t)), Received::Parameter);
    n.handle_tick(t, plant.sample());
    let req = n.poll_save().expect("a save for the driver");
    assert_eq!(req.node_id, 1);
    assert_eq!(req.config, *n.controller().config());
    assert!(n.poll_save().is_none(), "taken once");
    assert!(
        n.poll_transmit()
            .into_iter()
            .all(|f| !matches!(wire::decode_frame(&f), Ok(Message::ParamResponse { .. }))),
        "no answer before the store is done"
    );
    n.handle_save_done(Ok(42));
    let resp = std::iter::from_fn(|| n.poll_transmit())
        .find_map(|f| match wire::decode_frame(&f) {
            Ok(Message::ParamResponse { resp, .. }) => Some(resp),
            _ => None,
        })
        .unwrap();
    assert_eq!((resp.seq, resp.status, resp.value), (7, ParamStatus::Ok, 42.0));
    // Enabled: refused.
    for c in 6..=20 {
        cycle(&mut n, &mut tx, c, Mode::Torque, c > 10, &plant);
    }
    assert_eq!(n.report().node_state, NodeState::Enabled);
    let t = Instant::from_nanos(21 * MS);
    let f = save(8);
    n.handle_frame(t, &fd(&f, t));
    n.handle_tick(t, plant.sample());
    assert!(n.poll_save().is_none());
    let resp = std::iter::from_fn(|| n.poll_transmit())
        .find_map(|f| match wire::decode_frame(&f) {
            Ok(Message::ParamResponse { resp, .. }) => Some(resp),
            _ => None,
        })
        .unwrap();
    assert_eq!(resp.status, ParamStatus::NotAllowedInState);
}

#[test]
fn the_boot_and_the_controllers_troubles_are_reported_on_the_bus() {
    let mut n = node();
    let plant = TinyJoint::one_link();
    let mut tx = CommandTx::new();
    n.report_boot(3);
    n.handle_controller(ControllerEvent::RxOverrun { lost: 2 });
    n.handle_controller(ControllerEvent::BusOffRecovered);
    let mut sent: Vec<Frame> = std::iter::from_fn(|| n.poll_transmit()).collect();
    sent.extend(cycle(&mut n, &mut tx, 1, Mode::Torque, false, &plant));
    let notices: Vec<(FaultCode, f32)> = sent
        .iter()
        .filter_map(|f| match wire::decode_frame(f) {
            Ok(Message::Emergency { node: 1, emcy }) => Some((emcy.code, emcy.value)),
            _ => None,
        })
        .collect();
    assert_eq!(
        notices,
        vec![
            (FaultCode::NOTICE_BOOT, 3.0),
            (FaultCode::BUS_OFF_RECOVERED, 1.0),
            (FaultCode::NOTICE_RX_OVERRUN, 2.0)
        ]
    );
    assert_eq!((n.stats().rx_overruns, n.stats().bus_off), (2, 1));
}

/// The lwr2 at rest at `q`, as seven STATE frames of `cycle`.
fn states_at(q: &[f32; 7], cycle: u16, state: NodeState) -> Vec<Frame> {
    let model = shared_model::presets::lwr2().unwrap().cast::<f32>();
    let mut ws = shared_model::Workspace::new();
    let qv = nalgebra::SVector::<f32, 7>::from_column_slice(q);
    let theta = shared_model::elastic::static_motor_position(&model, &mut ws, &qv);
    (0..7)
        .map(|i| {
            let s = wire::JointState {
                cycle,
                node_state: state,
                mode: Mode::Torque,
                fault: FaultCode::NONE,
                limits: wire::LimitFlags::empty(),
                rejected: 0,
                faults: 0,
                theta_rad: theta[i],
                tau_nm: model.elastic[i].stiffness * (theta[i] - qv[i]),
                theta_dot_rad_s: 0.0,
                tau_dot_nm_s: 0.0,
                tau_m_nm: 0.0,
            };
            Message::State {
                node: i as u8 + 1,
                state: s.to_frame(),
            }
            .encode()
        })
        .collect()
}

#[test]
fn a_lasting_safety_hold_becomes_a_quick_stop_of_every_joint() {
    use firmware::cartesian::{CartesianCommand, CartesianConfig, CartesianTask, Command, HoldReason, TaskState};
    let model = shared_model::presets::lwr2().unwrap().cast::<f32>();
    let task = CartesianTask::new(CartesianConfig::from_model(&model)).unwrap();
    let cfg = MasterNodeConfig {
        hold_to_stop: 50,
        ..MasterNodeConfig::protocol()
    };
    let mut m = MasterNode::new(cfg, task);
    let q0 = [0.1, 0.8, -0.1, 1.2, 0.1, 1.14, 0.1];
    // The joints report for cycles 1..=100 (Ready, then Enabled once enabled), then go silent.
    let mut commanded = false;
    let mut stop_at = None;
    let mut held_at = None;
    for c in 0..300u16 {
        let t = Instant::from_nanos(u64::from(c) * MS);
        if (1..=100).contains(&c) {
            let state = if m.output().enable {
                NodeState::Enabled
            } else {
                NodeState::Ready
            };
            for f in states_at(&q0, c, state) {
                assert!(matches!(m.handle_frame(t, &fd(&f, t)), Received::State { .. }));
            }
        }
        if !commanded && m.task().configuration_known() {
            m.task_mut()
                .command(&Command::Cartesian(CartesianCommand::diagonal([
                    1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0,
                ])))
                .unwrap();
            m.task_mut().enable();
            commanded = true;
        }
        m.handle_task(t);
        if held_at.is_none() && m.task().status().state == TaskState::Hold(HoldReason::BadFeedback) {
            held_at = Some(c);
        }
        m.handle_cycle_start(t);
        let quick = std::iter::from_fn(|| m.poll_transmit()).any(|f| match wire::decode_frame(&f) {
            Ok(Message::Command { frame, .. }) => frame
                .slots
                .iter()
                .any(|s| s.control().contains(ControlWord::QUICK_STOP)),
            _ => false,
        });
        if quick {
            stop_at.get_or_insert(c);
        } else {
            assert!(
                stop_at.is_none(),
                "the stop is kept until the task is disabled (cycle {c})"
            );
        }
    }
    let held_at = held_at.expect("the silent joints put the task in its safety hold");
    assert!((101..=104).contains(&held_at), "held at cycle {held_at}");
    assert_eq!(
        stop_at,
        Some(held_at + 49),
        "the stop follows the hold by hold_to_stop cycles"
    );
    assert_eq!(m.stats().safety_stops, 1);
    // The operator's acknowledgement: disabling ends the stop.
    m.task_mut().disable();
    let t = Instant::from_nanos(300 * MS);
    m.handle_task(t);
    assert!(!m.stopping());
}
