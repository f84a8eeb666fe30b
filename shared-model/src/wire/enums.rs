//! The small vocabularies on the wire: modes, node states, control and limit bits, fault codes.
//!
//! Numbers are stable: they go over the bus and into DBC files. A new value needs a new
//! [`PROTOCOL_VERSION`](super::PROTOCOL_VERSION).

use core::fmt;

use serde::{Deserialize, Serialize};

/// A byte that is not a defined value of the type it should encode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InvalidValue(pub u8);

impl fmt::Display for InvalidValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid value {}", self.0)
    }
}

macro_rules! u8_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $value:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(into = "u8", try_from = "u8")]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value),+
        }

        impl $name {
            /// Every value, in wire order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// (name, number) of every value (for DBC value tables).
            pub const VALUES: &'static [(&'static str, u8)] = &[$((stringify!($variant), $value)),+];

            /// The name used in docs, DBC value tables and the bus monitor.
            pub fn name(self) -> &'static str {
                match self { $($name::$variant => stringify!($variant)),+ }
            }
        }

        impl From<$name> for u8 {
            fn from(v: $name) -> u8 {
                v as u8
            }
        }

        impl TryFrom<u8> for $name {
            type Error = InvalidValue;
            fn try_from(v: u8) -> Result<Self, InvalidValue> {
                match v {
                    $($value => Ok($name::$variant),)+
                    _ => Err(InvalidValue(v)),
                }
            }
        }
    };
}

u8_enum!(
    /// What the joint does with its command (one per joint, chosen by the Cartesian tier).
    #[derive(Default)]
    Mode {
        /// No torque: the motor is off (brakes closed on a real arm).
        #[default]
        Disabled = 0,
        /// `torque_nm` is the intermediate input u of the passivity-based controller (seed 002 ch. 7):
        /// τ_m = B B_θ⁻¹ u + (I − B B_θ⁻¹) τ − D_τ τ̇ runs in the joint.
        Torque = 1,
        /// `torque_nm` is the desired joint torque τ_d of the singular-perturbation controller (ch. 5).
        DesiredTorque = 2,
        /// Joint impedance run locally: motor-position PD about `theta_d_rad` (in the command
        /// slot) with the stiffness and damping of the newest gains frame and the supplied
        /// `gravity_nm` (seed 000 Thm. 5.1, seed 002 eq. 7.7); no feed-forward torque.
        Impedance = 3,
        /// Hold: damping plus the last gravity torque.
        Hold = 4,
    }
);

u8_enum!(
    /// The node state machine, CiA 402 style (the joint tier defines the transitions).
    #[derive(Default)]
    NodeState {
        /// Power stage off; waiting for `enable`.
        #[default]
        Disabled = 0,
        /// Healthy and synchronised, power stage off, ready to enable.
        Ready = 1,
        /// Running the commanded mode.
        Enabled = 2,
        /// Holding (watchdog or commanded); a controlled stop follows if commands stay away.
        Hold = 3,
        /// A latched fault; needs `clear_fault`.
        Fault = 4,
    }
);

u8_enum!(
    /// How a node's 3 kHz tick relates to SYNC (reported in the heartbeat).
    SyncStatus {
        /// No SYNC seen since boot.
        NoSync = 0,
        /// Phase-locked: tick 0 of each cycle within the lock window of SYNC.
        Locked = 1,
        /// SYNC missing: ticking on the local clock with the last frequency correction.
        FreeRunning = 2,
    }
);

u8_enum!(
    /// Parameter service operation.
    ParamOp {
        /// Read the value.
        Read = 0,
        /// Write the value.
        Write = 1,
        /// Store the whole configuration in the node's non-volatile memory (motor off); the
        /// parameter field is ignored, the response's value is the store's sequence number.
        Save = 2,
    }
);

u8_enum!(
    /// Result of a parameter request.
    ParamStatus {
        /// Done; `value` holds the (new) value.
        Ok = 0,
        /// The node has no such parameter.
        UnknownParam = 1,
        /// The parameter cannot be written.
        ReadOnly = 2,
        /// The value is outside the parameter's range (NaN and ∞ included).
        OutOfRange = 3,
        /// Not allowed in the node's current state (e.g. gains while Enabled).
        NotAllowedInState = 4,
        /// The node has no non-volatile store, or writing it failed (Save).
        StorageFailed = 5,
    }
);

macro_rules! u8_bits {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $flag:ident = $bit:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
        #[serde(into = "u8", try_from = "u8")]
        pub struct $name(u8);

        impl $name {
            $($(#[$vmeta])* pub const $flag: $name = $name(1 << $bit);)+
            /// The defined bits; the others are reserved and must be zero.
            pub const DEFINED: u8 = 0 $(| (1 << $bit))+;
            /// (name, bit) of every defined bit.
            pub const BITS: &'static [(&'static str, u8)] = &[$((stringify!($flag), $bit)),+];

            /// No bit set.
            pub const fn empty() -> Self {
                $name(0)
            }
            /// The raw byte.
            pub const fn bits(self) -> u8 {
                self.0
            }
            /// From a raw byte; `None` if a reserved bit is set.
            pub const fn from_bits(b: u8) -> Option<Self> {
                if b & !Self::DEFINED == 0 { Some($name(b)) } else { None }
            }
            /// From a raw byte, reserved bits cleared.
            pub const fn from_bits_truncate(b: u8) -> Self {
                $name(b & Self::DEFINED)
            }
            /// Whether every bit of `other` is set.
            pub const fn contains(self, other: Self) -> bool {
                self.0 & other.0 == other.0
            }
            /// Both sets of bits.
            #[must_use]
            pub const fn union(self, other: Self) -> Self {
                $name(self.0 | other.0)
            }
        }

        impl core::ops::BitOr for $name {
            type Output = $name;
            fn bitor(self, rhs: $name) -> $name {
                self.union(rhs)
            }
        }

        impl core::ops::BitOrAssign for $name {
            fn bitor_assign(&mut self, rhs: $name) {
                *self = self.union(rhs);
            }
        }

        impl From<$name> for u8 {
            fn from(v: $name) -> u8 {
                v.0
            }
        }

        impl TryFrom<u8> for $name {
            type Error = InvalidValue;
            fn try_from(v: u8) -> Result<Self, InvalidValue> {
                $name::from_bits(v).ok_or(InvalidValue(v))
            }
        }
    };
}

u8_bits!(
    /// The control word of a joint command (CiA 402 style): edge- or level-triggered requests.
    ControlWord {
        /// Level: the joint may run its mode (Ready → Enabled); cleared → Disabled.
        ENABLE = 0,
        /// Rising edge: clear a latched fault (Fault → Disabled).
        CLEAR_FAULT = 1,
        /// Level: controlled stop now, then hold (overrides the mode).
        QUICK_STOP = 2,
    }
);

u8_bits!(
    /// Limits acting in the joint this tick (reported in the state; not faults).
    LimitFlags {
        /// Joint torque |τ| at its limit.
        TORQUE = 0,
        /// Velocity |θ̇| at its limit.
        VELOCITY = 1,
        /// Position θ at a soft limit.
        POSITION = 2,
        /// Motor torque τ_m saturated.
        MOTOR_TORQUE = 3,
        /// The command was clamped to a configured limit.
        COMMAND_CLAMPED = 4,
        /// No fresh command for more than one command period: the joint runs on the last one.
        COMMAND_LATE = 5,
    }
);

/// A fault code (u8, stable numbers in bands, in the style of moteus `errc`).
///
/// * 0: no fault.
/// * 1..=31: communication conditions (SYNC, commands, protocol): reported while they last,
///   not latched.
/// * 32..=95: latched faults (need `clear_fault`).
/// * 96..=127: notices (reported, not latched).
/// * 128..=255: reserved for board-specific codes.
///
/// A newtype rather than an enum, so a receiver can still report a code that a newer node
/// sends; [`FaultCode::name`] knows the defined ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct FaultCode(pub u8);

macro_rules! fault_codes {
    ($($(#[$vmeta:meta])* $name:ident = $value:literal),+ $(,)?) => {
        impl FaultCode {
            $($(#[$vmeta])* pub const $name: FaultCode = FaultCode($value);)+
            /// Every defined code with its name.
            pub const DEFINED: &'static [(&'static str, u8)] = &[$((stringify!($name), $value)),+];

            /// The name of a defined code.
            pub fn name(self) -> Option<&'static str> {
                match self.0 {
                    $($value => Some(stringify!($name)),)+
                    _ => None,
                }
            }
        }
    };
}

fault_codes!(
    /// No fault.
    NONE = 0,
    /// SYNC missing for the sync timeout (parameter `SYNC_TIMEOUT`, default 5 cycles) after it had
    /// been seen: in the STATE frames' fault field while it lasts (unless a fault is latched) and
    /// in one EMCY when it starts; cleared by the next SYNC. Not a latched fault: the command
    /// watchdog's Hold is the safety reaction, the notice says why the commands stopped.
    SYNC_LOST = 1,
    /// No valid command for the watchdog time.
    COMMAND_TIMEOUT = 2,
    /// Frames of a different protocol version are arriving.
    PROTOCOL_VERSION = 3,
    /// The master sent an emergency stop (EMCY from node 0).
    MASTER_EMERGENCY = 4,
    /// The node's CAN controller was bus-off and is back (the value: bus-off events so far).
    BUS_OFF_RECOVERED = 5,
    /// |τ| beyond the fault limit.
    OVER_TORQUE = 32,
    /// |θ̇| beyond the fault limit.
    OVER_VELOCITY = 33,
    /// θ beyond the hard position limit.
    POSITION_LIMIT = 34,
    /// Torque sensor stuck (no change while the motor torque changes).
    TORQUE_SENSOR_STUCK = 35,
    /// Torque sensor at its measuring range.
    TORQUE_SENSOR_SATURATED = 36,
    /// Torque sensor jump larger than physically possible.
    TORQUE_SENSOR_JUMP = 37,
    /// Encoder jump larger than physically possible.
    ENCODER_JUMP = 38,
    /// Motor over current.
    OVER_CURRENT = 39,
    /// Over temperature.
    OVER_TEMPERATURE = 40,
    /// Supply under voltage.
    UNDER_VOLTAGE = 41,
    /// Supply over voltage.
    OVER_VOLTAGE = 42,
    /// The 3 kHz tick missed its deadline.
    TIMING_VIOLATION = 43,
    /// Internal inconsistency (bad configuration, failed self test).
    INTERNAL = 44,
    /// The torque sensor flagged its sample invalid, or the value is NaN/∞.
    TORQUE_SENSOR_INVALID = 45,
    /// The torque reading disagrees with the motor dynamics (momentum residual too large).
    TORQUE_SENSOR_IMPLAUSIBLE = 46,
    /// The motor encoder flagged its sample invalid, or the value is NaN/∞.
    ENCODER_INVALID = 47,
    /// The link-side position sensor disagrees with q = θ − K⁻¹τ.
    LINK_ENCODER_MISMATCH = 48,
    /// At power-up the absolute link position disagrees with the motor side through the gear.
    ABSOLUTE_POSITION_MISMATCH = 49,
    /// Notice: a configured limit is clamping the command.
    NOTICE_LIMIT_ACTIVE = 96,
    /// Notice: commands are being rejected (see the rejected counter).
    NOTICE_COMMAND_REJECTED = 97,
    /// Notice: the node has (re)started; the value is its reset cause (board-specific code:
    /// power-on, pin, watchdog, software, brown-out).
    NOTICE_BOOT = 98,
    /// Notice: the CAN controller's receive FIFO overflowed; the value is the frames lost since
    /// the last notice.
    NOTICE_RX_OVERRUN = 99,
);

impl ControlWord {
    /// The ENABLE bit.
    pub const fn enable(self) -> bool {
        self.contains(ControlWord::ENABLE)
    }
    /// The CLEAR_FAULT bit.
    pub const fn clear_fault(self) -> bool {
        self.contains(ControlWord::CLEAR_FAULT)
    }
    /// The QUICK_STOP bit.
    pub const fn quick_stop(self) -> bool {
        self.contains(ControlWord::QUICK_STOP)
    }
    /// The word with ENABLE set to `on` and the other bits unchanged.
    #[must_use]
    pub const fn with_enable(self, on: bool) -> Self {
        if on {
            self.union(ControlWord::ENABLE)
        } else {
            ControlWord(self.0 & !1)
        }
    }
}

impl Mode {
    /// True for the modes that run the torque loop on a commanded input (not Disabled, not Hold).
    pub fn is_operating(self) -> bool {
        matches!(self, Mode::Torque | Mode::DesiredTorque | Mode::Impedance)
    }
}

impl NodeState {
    /// True in the states in which the power stage may produce torque (Enabled, Hold).
    pub fn motor_on(self) -> bool {
        matches!(self, NodeState::Enabled | NodeState::Hold)
    }
}

impl FaultCode {
    /// True for a latched fault (band 32..=95): it stays until `clear_fault`.
    pub fn is_latched(self) -> bool {
        (32..=95).contains(&self.0)
    }

    /// True for the faults of the motor encoder, after which θ̇ cannot be trusted.
    pub fn is_encoder_fault(self) -> bool {
        matches!(self, FaultCode::ENCODER_INVALID | FaultCode::ENCODER_JUMP)
    }

    /// The defined name, or "UNKNOWN" (for logs and reports).
    pub fn name_or_unknown(self) -> &'static str {
        self.name().unwrap_or("UNKNOWN")
    }
}
