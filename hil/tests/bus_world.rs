//! The in-process world on the CAN FD bus model: with the controllers configured as the boards
//! configure them, every joint's state reaches the master before its task in every cycle of a
//! 30 s run; with automatic retransmission off, the states lose their arbitrations, the run fails
//! and says why.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use hil::scenario;
use hil::sim::run;
use shared_model::wire::schedule::TASK_START_US;

fn stiffness_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/cartesian_stiffness.toml")
}

#[test]
fn with_the_boards_controller_configuration_every_state_is_in_before_the_task_for_30_s() {
    let s = scenario::load(&stiffness_file()).unwrap();
    assert!(s.bus.auto_retransmit && s.duration_s >= 30.0);
    let out = run(&s, &stiffness_file(), None).unwrap();
    assert!(out.passed, "{:?} {:?}", out.error, out.criteria);
    let b = &out.bus;
    assert!(b.cycles >= 29_000, "{} cycles", b.cycles);
    assert_eq!(b.cycles_missing_states, 0, "{b:?}");
    assert!(b.missing_states.iter().all(|&m| m == 0), "{:?}", b.missing_states);
    // The seven states are in with room to spare before the task's fixed start.
    assert!(
        b.worst_states_done_us > 400.0 && b.worst_states_done_us < f64::from(TASK_START_US),
        "the last state ended {} µs after SYNC",
        b.worst_states_done_us
    );
    // The joints did lose arbitrations (they reply at the same instant) and retried; nothing was
    // lost.
    let lost_arb: u64 = b.controllers.iter().map(|c| c.lost_arbitration).sum();
    let dropped: u64 = b.controllers.iter().map(|c| c.dropped_no_retransmit).sum();
    assert!(lost_arb > 20 * b.cycles, "{lost_arb} lost arbitrations");
    assert_eq!(dropped, 0);
}

#[test]
fn without_automatic_retransmission_the_states_are_lost_and_the_run_fails_saying_why() {
    let text = std::fs::read_to_string(stiffness_file()).unwrap();
    let text = text + "\n[bus]\nauto_retransmit = false\n";
    let s = scenario::parse(&text, &stiffness_file()).unwrap();
    assert!(!s.bus.auto_retransmit);
    let out = run(&s, &stiffness_file(), None).unwrap();
    assert!(!out.passed);
    let err = out.error.as_deref().unwrap_or("");
    assert!(
        err.contains("missed the master's task") && err.contains("automatic retransmission is off"),
        "{err}"
    );
    let b = &out.bus;
    // Every cycle: the seven replies start together, one wins, six are gone.
    assert!(b.cycles_missing_states + 5 >= b.cycles, "{b:?}");
    let dropped: u64 = b.controllers.iter().map(|c| c.dropped_no_retransmit).sum();
    assert!(
        dropped >= 5 * b.cycles,
        "{dropped} frames dropped in {} cycles",
        b.cycles
    );
    // Joint 1 (the lowest identifier) always wins; the others are missing almost always.
    assert!(b.missing_states[0] < 5, "{:?}", b.missing_states);
    assert!(
        b.missing_states[1..].iter().all(|&m| m as u64 + 5 >= b.cycles),
        "{:?}",
        b.missing_states
    );
}
