//! What the HIL tests is what gets flashed: no code in `hil/` or `firmware/boards/` outside the
//! nodes (`firmware::node`), the wire codec (`shared_model::wire`, `firmware::link`) and the bus
//! tools (`hil::bus`, the `hil bus` command, the recorders) builds, parses or acts on a frame.
//! The drivers (board tasks, HIL node processes, the in-process world) only move bytes, samples
//! and torques between a node and its hardware or transport.
//!
//! The check reads the source: every use of the codec's vocabulary (messages, decoders, the
//! validator, command assembly, frame builders, identifiers, the parameter server) outside the
//! allowed places is a finding. Comments do not count.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

/// What building, parsing or acting on frames looks like in this code base.
const CODEC_WORDS: &[&str] = &[
    "Message::",
    "decode(",
    "decode_frame(",
    "Validator",
    "CommandRx",
    "CommandTx",
    "MessageId::",
    "state_frame",
    "emergency_frame",
    "heartbeat_frame",
    "sync_lost_frame",
    "response_frame",
    "params::serve",
    "encode_commands",
    "encode_gains",
    "encode_output",
    "Frame::new(",
    "StateTable",
    "from_frame(",
    "to_frame(",
    "command_from_wire",
    "feedback_of(",
];

/// Places allowed to use the codec: the bus tools, the recorders, the `hil bus` command.
const ALLOWED: &[&str] = &[
    "hil/src/bus/",
    "hil/src/record/",
    "hil/src/cli/bus.rs",
    "hil/src/bin/bus-cycle-joints.rs",
    "hil/src/bin/bus-cycle-master.rs",
];

/// The trees checked. The board images join once their tasks drive the nodes (their link
/// modules still decode frames themselves).
const CHECKED: &[&str] = &["hil/src"];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "target") {
                continue;
            }
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (line comments, doc comments, block comments).
fn code_of(text: &str) -> String {
    let mut out = String::new();
    let mut in_block = false;
    for line in text.lines() {
        let mut l = line;
        if in_block {
            match l.find("*/") {
                Some(i) => {
                    l = &l[i + 2..];
                    in_block = false;
                }
                None => continue,
            }
        }
        if let Some(i) = l.find("/*") {
            in_block = !l[i..].contains("*/");
            l = &l[..i];
        }
        if let Some(i) = l.find("//") {
            l = &l[..i];
        }
        out.push_str(l);
        out.push('\n');
    }
    out
}

/// Every (line number, word) of the codec's vocabulary in `text`'s code.
fn findings(text: &str) -> Vec<(usize, &'static str)> {
    let mut v = Vec::new();
    for (n, line) in code_of(text).lines().enumerate() {
        for w in CODEC_WORDS {
            if line.contains(w) {
                v.push((n + 1, *w));
            }
        }
    }
    v
}

#[test]
fn no_driver_builds_parses_or_acts_on_frames() {
    let root = repo();
    let mut files = Vec::new();
    for d in CHECKED {
        rust_files(&root.join(d), &mut files);
    }
    assert!(files.len() > 20, "found only {} files: wrong root?", files.len());
    let mut bad = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/");
        if ALLOWED.iter().any(|a| rel.starts_with(a)) {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        for (line, word) in findings(&text) {
            bad.push(format!("{rel}:{line}: {word}"));
        }
    }
    assert!(
        bad.is_empty(),
        "frames are the nodes' business (firmware::node); found outside the nodes, the codec and the bus tools:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_check_finds_a_driver_that_parses_a_frame() {
    // The negative test: a driver that decodes and acts on a frame itself is found; the same
    // words in comments are not.
    let driver = r#"
        // A driver must not call decode( itself: Message::Sync is the node's.
        fn on_rx(f: &Frame) {
            if let Ok(Message::Sync(s)) = decode(f.id, f.payload()) {
                start_cycle(s.cycle);
            }
            /* MessageId:: in a block comment */
        }
    "#;
    let found = findings(driver);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(found.iter().all(|(line, _)| *line == 4));
    assert!(findings("fn tick() { node.handle_tick(now, sample); }").is_empty());
}
