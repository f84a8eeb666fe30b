//! The node's clock: nanoseconds since an origin the driver chooses (boot on a board, the start of
//! the run in a simulation). Every `handle_*` call takes the time as an argument (sans-IO, after
//! quinn-proto): the node never reads a clock itself.

/// A point in time on the node's clock (ns).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Instant(u64);

impl Instant {
    /// The origin.
    pub const ZERO: Instant = Instant(0);

    /// `ns` nanoseconds after the origin.
    pub const fn from_nanos(ns: u64) -> Self {
        Instant(ns)
    }

    /// `us` microseconds after the origin.
    pub const fn from_micros(us: u64) -> Self {
        Instant(us.saturating_mul(1_000))
    }

    /// Nanoseconds since the origin.
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// Whole microseconds since the origin.
    pub const fn as_micros(self) -> u64 {
        self.0 / 1_000
    }

    /// Nanoseconds from `earlier` to `self` (0 if `earlier` is later).
    pub const fn nanos_since(self, earlier: Instant) -> u64 {
        self.0.saturating_sub(earlier.0)
    }

    /// `ns` nanoseconds later.
    #[must_use]
    pub const fn plus_nanos(self, ns: u64) -> Self {
        Instant(self.0.saturating_add(ns))
    }

    /// `ns` nanoseconds earlier (not before the origin).
    #[must_use]
    pub const fn minus_nanos(self, ns: u64) -> Self {
        Instant(self.0.saturating_sub(ns))
    }
}
