//! The protocol over the in-memory bus with faults: dropped, delayed, corrupted, reordered and
//! duplicated frames are refused and counted by the receivers' validators, never applied.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use hil::bus::mem::{Fault, MemBus, MemEndpoint};
use hil::bus::{FdTransport, demo};
use shared_model::wire::{
    CommandError, CommandRx, JointState, Message, MessageId, Rejection, Sync, Validator, encode_commands,
};

struct Joints {
    ep: MemEndpoint,
    v: Validator,
    rx: Vec<CommandRx>,
    rejections: Vec<Rejection>,
}

impl Joints {
    fn new(ep: MemEndpoint) -> Self {
        Joints {
            ep,
            v: Validator::default(),
            rx: (1..=7).map(CommandRx::new).collect(),
            rejections: vec![],
        }
    }
    /// Handles everything received; replies to SYNC with the 7 states.
    fn poll(&mut self) {
        while let Some(rx) = self.ep.try_recv().unwrap() {
            let f = rx.frame.protocol().expect("a protocol frame");
            match self.v.accept(rx.timestamp_us, f.id, f.payload()) {
                Ok(Message::Sync(s)) => {
                    for j in 1..=7 {
                        let m = Message::State {
                            node: j,
                            state: demo::state(s.cycle, j).to_frame(),
                        };
                        self.ep.send(&m.encode()).unwrap();
                    }
                }
                Ok(m) => self.rx.iter_mut().for_each(|r| r.handle(&m)),
                Err(e) => self.rejections.push(e),
            }
        }
    }
}

struct Master {
    ep: MemEndpoint,
    v: Validator,
    states: Vec<(u8, JointState)>,
    rejections: Vec<Rejection>,
}

impl Master {
    fn new(ep: MemEndpoint) -> Self {
        Master {
            ep,
            v: Validator::default(),
            states: vec![],
            rejections: vec![],
        }
    }
    /// The gains frame that stands in for the command frame of `cycle` (joint 7's gains).
    fn gains(&mut self, cycle: u16) {
        for f in demo::gains_frames(cycle) {
            self.ep.send(&f).unwrap();
        }
    }
    fn sync(&mut self, cycle: u16) {
        self.ep.send(&Message::Sync(Sync { cycle }).encode()).unwrap();
    }
    fn command(&mut self, cycle: u16) {
        for f in encode_commands(cycle, &demo::commands(cycle)) {
            self.ep.send(&f).unwrap();
        }
    }
    fn poll(&mut self) {
        while let Some(rx) = self.ep.try_recv().unwrap() {
            let f = rx.frame.protocol().expect("a protocol frame");
            match self.v.accept(rx.timestamp_us, f.id, f.payload()) {
                Ok(Message::State { node, state }) => self.states.push((node, JointState::from_frame(&state))),
                Ok(_) => {}
                Err(e) => self.rejections.push(e),
            }
        }
    }
}

/// One cycle as the example cycle has it: the gains frame of cycle n (instead of its command
/// frame), SYNC(n), joints reply, master sends the commands for n + 1; µs of bus time per step
/// (the bus model's: SYNC wins the arbitration against the gains frame and ends at 43 µs, the
/// gains frame at about 160 µs, the seven states take about 510 µs, the command frame 127 µs).
fn cycle(bus: &MemBus, m: &mut Master, j: &mut Joints, n: u16) {
    m.gains(n);
    m.sync(n);
    bus.advance(200);
    j.poll();
    bus.advance(600);
    m.poll();
    m.command(n.wrapping_add(1));
    bus.advance(300);
    j.poll();
}

fn setup() -> (MemBus, Master, Joints) {
    let bus = MemBus::new();
    let m = Master::new(bus.endpoint());
    let j = Joints::new(bus.endpoint());
    (bus, m, j)
}

#[test]
fn a_clean_cycle_delivers_every_state_and_every_command() {
    let (bus, mut m, mut j) = setup();
    cycle(&bus, &mut m, &mut j, 100);
    assert_eq!(m.states.len(), 7);
    for (node, s) in &m.states {
        assert_eq!(s.cycle, 100);
        assert!(hil::bus::cycle::state_matches(s, &demo::state(100, *node)));
    }
    for (r, want) in j.rx.iter().zip(demo::commands(101)) {
        let got = r.command_for(101).unwrap();
        assert_eq!((got.joint, got.mode), (want.joint, want.mode));
        if want.mode == shared_model::wire::Mode::Impedance {
            // θ_d from the command slot, the gains from the gains frame of cycle 100.
            assert!((got.theta_d_rad - want.theta_d_rad).abs() <= 1e-6);
            assert!((got.stiffness_nm_per_rad - want.stiffness_nm_per_rad).abs() <= 0.5);
            assert!((got.damping_nms_per_rad - want.damping_nms_per_rad).abs() <= 0.005);
        } else {
            assert!((got.torque_nm - want.torque_nm).abs() <= 0.005);
        }
    }
    assert!(m.rejections.is_empty() && j.rejections.is_empty());
    // Gains + SYNC + 7 states + command.
    assert_eq!(bus.frames_sent(), 10);
}

#[test]
fn a_dropped_command_frame_leaves_the_joints_without_a_command() {
    let (bus, mut m, mut j) = setup();
    bus.set_hook(|_, f| {
        if f.id == MessageId::Command(0).raw() {
            Fault::Drop
        } else {
            Fault::Deliver
        }
    });
    cycle(&bus, &mut m, &mut j, 100);
    for r in &j.rx {
        assert_eq!(r.command_for(101), Err(CommandError::Missing { cycle: 101 }));
    }
}

#[test]
fn corrupted_frames_are_refused_by_their_crc_counted_and_never_applied() {
    let (bus, mut m, mut j) = setup();
    let cmd = MessageId::Command(0).raw();
    let imp = MessageId::Gains(0).raw();
    bus.set_hook(move |_, f| match f.id {
        id if id == cmd => Fault::Corrupt { byte: 0, xor: 0x02 }, // the version byte
        id if id == imp => Fault::Corrupt { byte: 3, xor: 0x40 }, // count 7 → 71
        _ => Fault::Deliver,
    });
    cycle(&bus, &mut m, &mut j, 100);
    let c = j.v.counters();
    assert_eq!((c.bad_crc, c.bad_version, c.bad_length), (2, 0, 0), "{c:?}");
    assert!(j.rx.iter().all(|r| r.command_for(101).is_err()));

    // A flipped bit in joint 1's torque (a valid value, which version 1 let through as a torque
    // step) refuses the whole frame: no joint applies it.
    bus.set_hook(move |_, f| {
        if f.id == cmd {
            Fault::Corrupt { byte: 7, xor: 0x40 }
        } else {
            Fault::Deliver
        }
    });
    cycle(&bus, &mut m, &mut j, 101);
    assert_eq!(j.v.counters().bad_crc, 3);
    assert!(j.rx.iter().all(|r| r.command_for(102).is_err()));

    // A flipped cycle number in a state does not make the genuine states after it stale.
    let s2 = MessageId::State(2).raw();
    bus.set_hook(move |_, f| {
        if f.id == s2 {
            Fault::Corrupt { byte: 2, xor: 0x40 }
        } else {
            Fault::Deliver
        }
    });
    cycle(&bus, &mut m, &mut j, 102);
    bus.set_hook(|_, _| Fault::Deliver);
    cycle(&bus, &mut m, &mut j, 103);
    let c = m.v.counters();
    assert_eq!((c.bad_crc, c.stale), (1, 0), "{c:?}");
    let j2: Vec<u16> = m.states.iter().filter(|(n, _)| *n == 2).map(|(_, s)| s.cycle).collect();
    assert_eq!(j2, vec![100, 101, 103]);
}

#[test]
fn a_delayed_state_arriving_after_a_newer_one_is_stale() {
    let (bus, mut m, mut j) = setup();
    // Joint 3's state of cycle 100 arrives 1.5 cycles late, after its state of cycle 101.
    let s3 = MessageId::State(3).raw();
    bus.set_hook(move |n, f| {
        if f.id == s3 && n < 10 {
            Fault::Delay(1_500)
        } else {
            Fault::Deliver
        }
    });
    cycle(&bus, &mut m, &mut j, 100);
    cycle(&bus, &mut m, &mut j, 101);
    bus.advance(1_000);
    m.poll();
    let stale: Vec<_> = m
        .rejections
        .iter()
        .filter(|r| matches!(r, Rejection::Stale { .. }))
        .collect();
    assert_eq!(stale.len(), 1, "{:?}", m.rejections);
    assert!(matches!(
        stale[0],
        Rejection::Stale {
            cycle: 100,
            last: 101,
            ..
        }
    ));
    // The master never took the late state: joint 3 has only cycle 101.
    let j3: Vec<u16> = m.states.iter().filter(|(n, _)| *n == 3).map(|(_, s)| s.cycle).collect();
    assert_eq!(j3, vec![101]);
}

#[test]
fn reordered_and_duplicated_frames_are_refused_as_stale() {
    let (bus, mut m, mut j) = setup();
    // The command frame of cycle 101 is held back and delivered after the one of cycle 102
    // (two cycles' commands sent back to back), and SYNC is duplicated.
    let cmd = MessageId::Command(0).raw();
    let mut held = false;
    bus.set_hook(move |_, f| match f.id {
        id if id == cmd && !held => {
            held = true;
            Fault::SwapWithNext
        }
        0x010 => Fault::Duplicate,
        _ => Fault::Deliver,
    });
    m.sync(100);
    bus.advance(100);
    j.poll();
    m.ep.send(&encode_commands(101, &demo::commands(101))[0]).unwrap();
    m.ep.send(&encode_commands(102, &demo::commands(102))[0]).unwrap();
    // STATE 1 (sent on SYNC) is on the bus first; the two command frames follow it (0x100 beats
    // the other states), 127 µs each.
    bus.advance(500);
    j.poll();
    let stale: Vec<u16> = j
        .rejections
        .iter()
        .filter_map(|r| {
            if let Rejection::Stale { cycle, .. } = r {
                Some(*cycle)
            } else {
                None
            }
        })
        .collect();
    // The duplicate SYNC (100) and the overtaken command (101).
    assert_eq!(stale, vec![100, 101]);
    assert!(j.rx[0].command_for(101).is_err());
    assert_eq!(j.rx[0].command_for(102).unwrap().cycle, 102);
}
