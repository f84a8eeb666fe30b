//! The byte layout of every message as data: the single table that `docs/protocol.md` and the
//! DBC files in `docs/can/` are generated from (`hil bus dbc`, `hil bus doc`), and that the
//! tests check against what postcard actually writes.
//!
//! Bit positions count from bit 0 of byte 0 (the version byte), little endian (DBC `@1`).
//! Every frame ends with the end-to-end CRC ([`crc_signal`], [`super::crc`]) in its last two
//! bytes, after the padding; [`MessageLayout::frame_len`] is the length on the bus.

use super::codec::frame_len;
use super::crc::CRC_LEN;
use super::enums::{ControlWord, LimitFlags, Mode, NodeState, ParamOp, ParamStatus, SyncStatus};
use super::fixed::{CentiNm, CentiNmsPerRad, DeciNmPerS, MicroRad24, MilliRadPerS, NmPerRad};
use super::id::{JOINTS_PER_COMMAND_FRAME, JOINTS_PER_GAINS_FRAME, MessageId};

/// How a signal's raw bits are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalType {
    /// Unsigned integer.
    Unsigned,
    /// Two's complement integer.
    Signed,
    /// IEEE 754 single.
    Float32,
}

/// One field: where it is, how to read it, what it means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal {
    /// Name (DBC signal name; slots prefix `J<n>_`).
    pub name: &'static str,
    /// First bit, counted from bit 0 of byte 0 (of the slot, for slot signals).
    pub start_bit: u16,
    /// Width in bits.
    pub bits: u8,
    /// Raw type.
    pub ty: SignalType,
    /// physical = raw × scale.
    pub scale: f64,
    /// SI unit ("" if none).
    pub unit: &'static str,
    /// Names of values (enums) or of set bits (flags: one entry per bit), if any.
    pub values: &'static [(&'static str, u8)],
    /// The raw value that means NaN (fixed-point fields), if any.
    pub invalid: Option<i64>,
    /// One line of meaning.
    pub doc: &'static str,
    /// The slot modes (values of the slot's `mode` signal, its multiplexor) in which the signal
    /// is present; empty: always.
    pub modes: &'static [u8],
}

/// The repeated part of a command or gains frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotLayout {
    /// Bytes per slot.
    pub size: u8,
    /// Most slots per frame.
    pub max: u8,
    /// Byte offset of the first slot.
    pub first: u8,
    /// The signals of one slot (bit positions relative to the slot).
    pub signals: &'static [Signal],
}

/// One message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageLayout {
    /// Name (DBC message name stem).
    pub name: &'static str,
    /// Bytes before the slots, or the whole message, version included.
    pub header_len: u8,
    /// The header signals (the whole message for fixed-size ones).
    pub header: &'static [Signal],
    /// The slots, for command and gains frames.
    pub slot: Option<SlotLayout>,
}

const fn u(name: &'static str, start_bit: u16, bits: u8, doc: &'static str) -> Signal {
    Signal {
        name,
        start_bit,
        bits,
        ty: SignalType::Unsigned,
        scale: 1.0,
        unit: "",
        values: &[],
        invalid: None,
        doc,
        modes: &[],
    }
}
const fn e(
    name: &'static str,
    start_bit: u16,
    bits: u8,
    values: &'static [(&'static str, u8)],
    doc: &'static str,
) -> Signal {
    Signal {
        name,
        start_bit,
        bits,
        ty: SignalType::Unsigned,
        scale: 1.0,
        unit: "",
        values,
        invalid: None,
        doc,
        modes: &[],
    }
}
/// A fixed-point type's raw format.
struct Q {
    bits: u8,
    signed: bool,
    scale: f64,
    unit: &'static str,
    invalid: i64,
}

const Q_URAD24: Q = Q {
    bits: 24,
    signed: true,
    scale: MicroRad24::LSB,
    unit: "rad",
    invalid: MicroRad24::INVALID as i64,
};
const Q_CNM: Q = Q {
    bits: 16,
    signed: true,
    scale: CentiNm::LSB,
    unit: "Nm",
    invalid: CentiNm::INVALID as i64,
};
const Q_MRADS: Q = Q {
    bits: 16,
    signed: true,
    scale: MilliRadPerS::LSB,
    unit: "rad/s",
    invalid: MilliRadPerS::INVALID as i64,
};
const Q_DNMS: Q = Q {
    bits: 16,
    signed: true,
    scale: DeciNmPerS::LSB,
    unit: "Nm/s",
    invalid: DeciNmPerS::INVALID as i64,
};
const Q_NMRAD: Q = Q {
    bits: 16,
    signed: false,
    scale: NmPerRad::LSB,
    unit: "Nm/rad",
    invalid: NmPerRad::INVALID as i64,
};
const Q_CNMS: Q = Q {
    bits: 16,
    signed: false,
    scale: CentiNmsPerRad::LSB,
    unit: "Nm.s/rad",
    invalid: CentiNmsPerRad::INVALID as i64,
};

const fn fx(name: &'static str, start_bit: u16, q: Q, doc: &'static str) -> Signal {
    let ty = if q.signed {
        SignalType::Signed
    } else {
        SignalType::Unsigned
    };
    Signal {
        name,
        start_bit,
        bits: q.bits,
        ty,
        scale: q.scale,
        unit: q.unit,
        values: &[],
        invalid: Some(q.invalid),
        doc,
        modes: &[],
    }
}

/// `sig`, present only in the slot modes `modes` (multiplexed by the slot's `mode`).
const fn only_in(sig: Signal, modes: &'static [u8]) -> Signal {
    Signal { modes, ..sig }
}
const fn f32s(name: &'static str, start_bit: u16, unit: &'static str, doc: &'static str) -> Signal {
    Signal {
        name,
        start_bit,
        bits: 32,
        ty: SignalType::Float32,
        scale: 1.0,
        unit,
        values: &[],
        invalid: None,
        doc,
        modes: &[],
    }
}

const VERSION: Signal = u("version", 0, 8, "protocol version (5)");

/// The end-to-end CRC of a frame of `frame_len` bytes: its last two bytes, little endian.
pub fn crc_signal(frame_len: u8) -> Signal {
    let start = u16::from(frame_len).saturating_sub(CRC_LEN as u16) * 8;
    u(
        "crc",
        start,
        16,
        "CRC-16/CCITT-FALSE over the identifier (2 bytes, little endian) and every byte before it",
    )
}

const SYNC: &[Signal] = &[VERSION, u("cycle", 8, 16, "cycle counter")];

const SLOT_HEADER: &[Signal] = &[
    VERSION,
    u("cycle", 8, 16, "cycle whose SYNC applies the frame"),
    u("count", 24, 8, "joints in this frame"),
];

const COMMAND_SLOT: &[Signal] = &[
    e("mode", 0, 3, Mode::VALUES, "mode"),
    e(
        "control",
        3,
        3,
        ControlWord::BITS,
        "control word: bit 0 enable, bit 1 clear fault, bit 2 quick stop (byte bits 3-5)",
    ),
    fx(
        "gravity",
        8,
        Q_CNM,
        "gravity torque: g(q) (torque modes, Hold), g(q_d) (Impedance)",
    ),
    only_in(fx("torque", 24, Q_CNM, "u (Torque) / tau_d (DesiredTorque)"), &[1, 2]),
    only_in(
        fx("theta_d", 24, Q_URAD24, "motor-side position set-point (Impedance)"),
        &[3],
    ),
];

const GAINS_SLOT: &[Signal] = &[
    fx("stiffness", 0, Q_NMRAD, "joint stiffness of the impedance law"),
    fx("damping", 16, Q_CNMS, "joint damping of the impedance law"),
];

const STATE: &[Signal] = &[
    VERSION,
    u("cycle", 8, 16, "SYNC cycle whose phase-0 tick sampled the state"),
    e("node_state", 24, 4, NodeState::VALUES, "node state"),
    e("mode", 28, 4, Mode::VALUES, "active mode"),
    u("fault", 32, 8, "fault code (see the fault table)"),
    e(
        "limits",
        40,
        8,
        LimitFlags::BITS,
        "limit flags: bit 0 torque, 1 velocity, 2 position, 3 motor torque, 4 command clamped",
    ),
    u("rejected", 48, 4, "rejected commands, mod 16"),
    u("faults", 52, 4, "faults, mod 16"),
    fx("theta", 56, Q_URAD24, "theta = motor angle / gear ratio"),
    fx("tau", 80, Q_CNM, "joint torque (sensor)"),
    fx("theta_dot", 96, Q_MRADS, "filtered theta velocity"),
    fx("tau_dot", 112, Q_DNMS, "filtered torque rate"),
    fx("tau_m", 128, Q_CNM, "applied motor torque x gear ratio"),
];

const EMERGENCY: &[Signal] = &[
    VERSION,
    u("code", 8, 8, "fault code"),
    e("state", 16, 8, NodeState::VALUES, "sender's node state"),
    u("cycle", 24, 16, "cycle of the event"),
    f32s("value", 40, "", "the value that tripped it (SI), NaN if none"),
];

const HEARTBEAT: &[Signal] = &[
    VERSION,
    e("state", 8, 8, NodeState::VALUES, "node state"),
    e("sync", 16, 8, SyncStatus::VALUES, "SYNC lock"),
    u("uptime_ms", 24, 32, "milliseconds since boot"),
];

const PARAM_REQUEST: &[Signal] = &[
    VERSION,
    u("seq", 8, 8, "request number, echoed"),
    e("op", 16, 8, ParamOp::VALUES, "read, write or save"),
    u("param", 24, 16, "parameter number"),
    f32s("value", 40, "", "value to write (SI)"),
];

const PARAM_RESPONSE: &[Signal] = &[
    VERSION,
    u("seq", 8, 8, "request number"),
    e("op", 16, 8, ParamOp::VALUES, "read, write or save"),
    e("status", 24, 8, ParamStatus::VALUES, "result"),
    u("param", 32, 16, "parameter number"),
    f32s("value", 48, "", "value in force (SI)"),
];

/// The layout of a message.
pub fn layout(id: MessageId) -> MessageLayout {
    let fixed = |name, header: &'static [Signal], len: u8| MessageLayout {
        name,
        header_len: len,
        header,
        slot: None,
    };
    match id {
        MessageId::Sync => fixed("SYNC", SYNC, 3),
        MessageId::Emergency(_) => fixed("EMCY", EMERGENCY, 9),
        MessageId::Heartbeat(_) => fixed("HEARTBEAT", HEARTBEAT, 7),
        MessageId::State(_) => fixed("STATE", STATE, 18),
        MessageId::ParamRequest(_) => fixed("PARAM_REQ", PARAM_REQUEST, 9),
        MessageId::ParamResponse(_) => fixed("PARAM_RESP", PARAM_RESPONSE, 10),
        MessageId::Command(_) => MessageLayout {
            name: "COMMAND",
            header_len: 4,
            header: SLOT_HEADER,
            slot: Some(SlotLayout {
                size: 6,
                max: JOINTS_PER_COMMAND_FRAME,
                first: 4,
                signals: COMMAND_SLOT,
            }),
        },
        MessageId::Gains(_) => MessageLayout {
            name: "GAINS",
            header_len: 4,
            header: SLOT_HEADER,
            slot: Some(SlotLayout {
                size: 4,
                max: JOINTS_PER_GAINS_FRAME,
                first: 4,
                signals: GAINS_SLOT,
            }),
        },
    }
}

impl MessageLayout {
    /// Encoded bytes (version included, padding and CRC not) with `slots` joint slots (ignored
    /// by fixed-size messages).
    pub fn encoded_len(&self, slots: u8) -> usize {
        usize::from(self.header_len) + self.slot.map_or(0, |s| usize::from(s.size) * usize::from(slots))
    }

    /// The length on the bus: the encoding plus the CRC, padded to a CAN FD length.
    pub fn frame_len(&self, slots: u8) -> u8 {
        u8::try_from(frame_len(self.encoded_len(slots))).unwrap_or(0)
    }
}

impl Signal {
    /// The raw value of this signal in `data`, the signal starting at bit `base` + `start_bit`;
    /// `None` if the data is too short. Floats are returned as their bit pattern.
    pub fn raw(&self, data: &[u8], base: u16) -> Option<i64> {
        let start = usize::from(base + self.start_bit);
        let mut v: u64 = 0;
        for i in 0..usize::from(self.bits) {
            let bit = start + i;
            let byte = *data.get(bit / 8)?;
            v |= u64::from((byte >> (bit % 8)) & 1) << i;
        }
        Some(match self.ty {
            SignalType::Signed if self.bits < 64 && self.bits > 0 => {
                let shift = 64 - u32::from(self.bits);
                ((v << shift) as i64) >> shift
            }
            _ => v as i64,
        })
    }
}
