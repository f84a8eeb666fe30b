//! The CAN FD bus model against what a real bus does: bit-exact frame times, arbitration by
//! identifier, the retransmission setting, fault confinement; and its cycle timeline against the
//! bus-load calculator's worst-case budget.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use firmware::node::FrameFormat;
use hil::bus::demo;
use hil::bus::model::{
    BitFault, BusConfig, BusFrame, CanFdBus, ControllerConfig, ErrorState, Outcome, Stuffing, TxOrder, TxRefused,
};
use shared_model::wire::busload::{BitRates, CycleSpec, cycle_budget, frame_bits_exact};
use shared_model::wire::schedule::{JOINT_TICK_BUDGET_US, PHASE0_OFFSET_US, TASK_BUDGET_US, TASK_START_US};
use shared_model::wire::{Message, Sync, encode_commands};

fn state(cycle: u16, node: u8) -> BusFrame {
    BusFrame::fd(
        &Message::State {
            node,
            state: demo::state(cycle, node).to_frame(),
        }
        .encode(),
    )
}

/// A master (controller 0) and seven joints (1..=7), all configured alike.
fn arm(cfg: ControllerConfig, stuffing: Stuffing) -> CanFdBus {
    let mut bus = CanFdBus::new(BusConfig {
        rates: BitRates::ARM,
        stuffing,
    });
    for _ in 0..8 {
        bus.add_controller(cfg);
    }
    bus
}

fn run_all(bus: &mut CanFdBus) {
    while let Some(t) = bus.next_event() {
        bus.advance_to(t);
    }
}

#[test]
fn a_frame_takes_its_bit_exact_time_and_arrives_stamped_with_its_start() {
    let mut bus = arm(ControllerConfig::BOARD, Stuffing::Exact);
    let f = state(5, 3);
    bus.submit(10_000, 3, f).unwrap();
    run_all(&mut bus);
    let bits = frame_bits_exact(f.id as u16, f.payload(), true).unwrap();
    let whole_ns = bits.duration_ps(BitRates::ARM) / 1000;
    let ifs_ns = u64::from(bits.ifs) * 1000;
    let d: Vec<_> = bus.take_deliveries().collect();
    assert_eq!(d.len(), 7, "every other controller receives it");
    for x in &d {
        assert_ne!(x.to, 3);
        assert_eq!(x.sof_ns, 10_000);
        assert_eq!(x.eof_ns, 10_000 + whole_ns - ifs_ns);
    }
    // A 20-byte state at 1 / 5 Mbit/s: between 58 µs (no stuff bits) and 80 µs (worst case).
    assert!((58_000..=80_000).contains(&whole_ns), "{whole_ns} ns");
}

#[test]
fn frames_pending_together_go_in_identifier_order_back_to_back() {
    let mut bus = arm(ControllerConfig::BOARD, Stuffing::Exact);
    // Every joint's state at the same instant, joint 7 first in the submission order.
    for node in (1..=7u8).rev() {
        bus.submit(0, usize::from(node), state(1, node)).unwrap();
    }
    run_all(&mut bus);
    let to_master: Vec<_> = bus.take_deliveries().filter(|d| d.to == 0).collect();
    let ids: Vec<u32> = to_master.iter().map(|d| d.frame.id).collect();
    assert_eq!(ids, (0x181..=0x187).collect::<Vec<_>>(), "lowest identifier first");
    // Each starts when the previous one's intermission ends: the bus is never idle between.
    let tl = bus.timeline();
    for w in tl.windows(2) {
        assert_eq!(w[1].sof_ns, w[0].end_ns + 3_000, "3 intermission bits at 1 Mbit/s");
    }
    // Joint k lost the arbitration k − 1 times and retried each time.
    for k in 1..=7usize {
        let s = bus.stats(k);
        assert_eq!(
            (s.sent, s.lost_arbitration, s.dropped_no_retransmit),
            (1, k as u64 - 1, 0)
        );
    }
}

#[test]
fn without_automatic_retransmission_a_lost_arbitration_loses_the_frame() {
    let one_shot = ControllerConfig {
        auto_retransmit: false,
        ..ControllerConfig::BOARD
    };
    let mut bus = arm(one_shot, Stuffing::Exact);
    for node in 1..=7u8 {
        bus.submit(0, usize::from(node), state(1, node)).unwrap();
    }
    run_all(&mut bus);
    let to_master: Vec<_> = bus.take_deliveries().filter(|d| d.to == 0).collect();
    assert_eq!(to_master.len(), 1, "only the winner of the first arbitration");
    assert_eq!(to_master[0].frame.id, 0x181);
    let lost: u64 = (2..=7).map(|k| bus.stats(k).dropped_no_retransmit).sum();
    assert_eq!(lost, 6);
}

#[test]
fn the_cycle_timeline_agrees_with_the_bus_load_calculator() {
    // Worst-case stuffing, the protocol's instants: SYNC at 0, the states after the joints'
    // phase-0 tick, the commands after the master's task.
    let mut bus = arm(ControllerConfig::BOARD, Stuffing::WorstCase);
    let us = 1_000u64;
    bus.submit(0, 0, BusFrame::fd(&Message::Sync(Sync { cycle: 9 }).encode()))
        .unwrap();
    let states_at = u64::from(PHASE0_OFFSET_US + JOINT_TICK_BUDGET_US) * us;
    for node in 1..=7u8 {
        bus.submit(states_at, usize::from(node), state(9, node)).unwrap();
    }
    let commands_at = u64::from(TASK_START_US + TASK_BUDGET_US) * us;
    for f in encode_commands(10, &demo::commands(10)) {
        bus.submit(commands_at, 0, BusFrame::fd(&f)).unwrap();
    }
    run_all(&mut bus);
    let budget = cycle_budget(&CycleSpec::exchange(7, false), 1000, BitRates::ARM);
    let tl = bus.timeline();
    let ifs = 3_000;
    let last_state = tl.iter().rfind(|e| (0x181..=0x187).contains(&e.id)).unwrap();
    assert_eq!(
        (last_state.end_ns + ifs) * 1000,
        budget.states_done_ps(),
        "the states are in when the calculator says"
    );
    let command = tl.iter().find(|e| e.id == 0x100).unwrap();
    assert_eq!(
        (command.end_ns + ifs) * 1000,
        budget.commands_done_fixed_start_ps(),
        "the commands are on the bus when the calculator says"
    );
    assert!(budget.fits());
}

#[test]
fn extended_and_remote_frames_lose_to_the_data_frame_with_the_same_identifier() {
    let mut bus = arm(ControllerConfig::BOARD, Stuffing::Exact);
    let sync = BusFrame::fd(&Message::Sync(Sync { cycle: 1 }).encode());
    // 29-bit id whose top 11 bits are 0x010, and an RTR on 0x010.
    bus.submit(0, 1, BusFrame::raw(0x010 << 18, true, FrameFormat::Classic, &[1, 2]))
        .unwrap();
    bus.submit(0, 2, BusFrame::raw(0x010, false, FrameFormat::Remote, &[]))
        .unwrap();
    bus.submit(0, 0, sync).unwrap();
    run_all(&mut bus);
    let order: Vec<(u32, bool, FrameFormat)> = bus
        .take_deliveries()
        .filter(|d| d.to == 7)
        .map(|d| (d.frame.id, d.frame.extended, d.frame.format))
        .collect();
    assert_eq!(
        order,
        vec![
            (0x010, false, FrameFormat::Fd { brs: true }),
            (0x010, false, FrameFormat::Remote),
            (0x010 << 18, true, FrameFormat::Classic),
        ]
    );
}

#[test]
fn bit_errors_count_up_to_error_passive_and_bus_off_and_the_controller_recovers() {
    let mut bus = arm(ControllerConfig::BOARD, Stuffing::Exact);
    // Every frame of joint 4 hits a bit error at bit 30.
    bus.set_fault_hook(|_, _, from| {
        if from == 4 {
            BitFault::BitError { bit: 30 }
        } else {
            BitFault::None
        }
    });
    bus.submit(0, 4, state(1, 4)).unwrap();
    let mut t = 0;
    let mut passive_at = None;
    while bus.error_state(4).2 != ErrorState::BusOff {
        let Some(next) = bus.next_event() else { break };
        t = next;
        bus.advance_to(t);
        if passive_at.is_none() && bus.error_state(4).2 == ErrorState::Passive {
            passive_at = Some(bus.stats(4).tx_errors);
        }
        assert!(t < 50_000_000, "never went bus-off");
    }
    let s = bus.stats(4);
    // TEC += 8 per error: passive above 127 (16 errors), bus-off above 255 (32 errors).
    assert_eq!(passive_at, Some(16));
    assert_eq!((s.tx_errors, s.bus_off), (32, 1));
    assert_eq!(bus.submit(t, 4, state(2, 4)), Err(TxRefused::BusOff));
    assert!(bus.timeline().iter().all(|e| e.outcome == Outcome::Error));
    // The others' receive counters went up by one per error frame, and nothing was delivered.
    assert_eq!(bus.error_state(1).1, 32);
    assert_eq!(bus.take_deliveries().count(), 0);
    // 128 × 11 recessive bits later the controller is back, its counters cleared.
    bus.advance_to(t + 128 * 11 * 1_000 + 10_000);
    assert_eq!(bus.error_state(4), (0, 0, ErrorState::Active));
    bus.set_fault_hook(|_, _, _| BitFault::None);
    let back = bus.now() + 1;
    bus.submit(back, 4, state(3, 4)).unwrap();
    run_all(&mut bus);
    assert_eq!(bus.take_deliveries().filter(|d| d.frame.id == 0x184).count(), 7);
}

#[test]
fn a_controller_with_every_tx_buffer_busy_refuses_the_next_frame() {
    let mut bus = arm(ControllerConfig::BOARD, Stuffing::Exact);
    for c in 0..3 {
        bus.submit(0, 1, state(c, 1)).unwrap();
    }
    assert_eq!(bus.submit(0, 1, state(4, 1)), Err(TxRefused::Full));
    assert_eq!(bus.stats(1).tx_full, 1);
    // In FIFO mode a controller sends in the order queued, not by identifier.
    let fifo = ControllerConfig {
        tx_order: TxOrder::Fifo,
        ..ControllerConfig::BOARD
    };
    let mut bus = arm(fifo, Stuffing::Exact);
    bus.submit(0, 1, state(1, 7)).unwrap();
    bus.submit(0, 1, state(1, 2)).unwrap();
    run_all(&mut bus);
    let ids: Vec<u32> = bus
        .take_deliveries()
        .filter(|d| d.to == 0)
        .map(|d| d.frame.id)
        .collect();
    assert_eq!(ids, vec![0x187, 0x182]);
}
