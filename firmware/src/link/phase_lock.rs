//! The joint's phase lock to SYNC (`docs/protocol.md`, "Phase lock to SYNC" and "When SYNC is
//! lost"): a bounded digital PLL that trims the period of the 3 kHz tick timer so that tick 0 (the
//! protocol's phase 0) of cycle n falls a fixed offset after the reception of SYNC(n), and that
//! labels every tick with its place in the cycle and the cycle's number.
//!
//! ```text
//!  SYNC(n) SOF stamp s ──┐        offset
//!                        ▼◀──────────────────▶▼ desired tick 0 of cycle n
//!  ticks   ─────┬────────────────┬──────────────┬────────────────┬──
//!            tick k−1         tick k (now)   (error e)        tick k+1
//!  e = (s + offset) − (instant of the tick chosen as tick 0), the chosen tick being the one
//!  nearest the desired instant; e > 0: the local ticks run early → lengthen the periods.
//! ```
//!
//! Per SYNC (once per 1 ms cycle), in counts of the tick timer (1/170 MHz on the STM32G474):
//!
//! * phase detector: e as above, from the age of the SYNC timestamp at the tick that processes it
//!   (`SyncSample::age_counts`); the tick chosen as tick 0 is relabelled 0 and takes SYNC's cycle
//!   number n (ticks are only relabelled, never moved, except once at the very first SYNC: below);
//! * loop filter (proportional-integral, Q8 fixed point): f ← sat(f + k_i·e) (only while |e| ≤ the
//!   outlier bound, against wind-up), trim = sat(f + k_p·e), both limited to ±`trim_max_counts`
//!   per tick = ±0.1 % of a period (±0.33 µs at 3 kHz): one odd SYNC cannot move a tick by more;
//! * the trim lengthens every tick period of the following cycle by `trim` counts (a Σ-Δ on the
//!   fraction, so the average period is exact to 1/256 count); after that cycle only f remains,
//!   so a joint that misses SYNC ticks on with the last frequency correction (**FreeRunning**);
//! * lock detector: **Locked** once |e| < `lock_window_counts` (5 µs) for `lock_after` (10)
//!   consecutive SYNCs; in lock, a SYNC beyond `outlier_counts` (20 µs: e.g. one held up behind a
//!   63 µs frame) is ignored, and only `outliers_to_unlock` (3) in a row drop the lock;
//! * at the first SYNC after boot (**NoSync**) the joint's motor has never run (only a SYNC
//!   releases a command, and enabling takes a command without `enable` first), so the residual
//!   phase (at most half a tick) is removed by one stretched or shortened period instead of a slew
//!   of up to 170 ms.
//!
//! With one sample per cycle and the trim acting on the next periods, the loop (k_p = 43/256,
//! k_i = 5/256 per tick) settles a phase step to 0.5 µs in about 30 cycles when it is not slewing,
//! follows a clock offset of up to ±0.1 % (±1000 ppm; a crystal is ±100 ppm) with zero steady-state
//! phase error, and slews larger phase errors at the trim limit (0.33 µs × 3 per cycle). Tests:
//! `cargo test -p firmware --lib link::phase_lock`.
//!
//! The arithmetic is integer, bounded and panic-free: the tick calls [`PhaseLock::tick`] once per
//! period and programs the returned period into the timer's (preloaded) auto-reload register.

use core::num::NonZeroU64;

use shared_model::wire::SyncStatus;
use shared_model::wire::schedule::PHASE0_OFFSET_US;

/// Parameters of the lock, in counts of the tick timer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseLockConfig {
    /// Counts per bus cycle at the nominal timer clock (170 MHz × 1 ms = 170 000).
    pub cycle_counts: u32,
    /// Ticks per bus cycle (3).
    pub ticks_per_cycle: u8,
    /// Tick 0 falls this long after the SYNC timestamp (counts): the SYNC frame itself (49 µs
    /// worst case with its CRC, when stamped at its start of frame) plus the receive interrupt.
    pub offset_counts: u32,
    /// Largest trim of one period (counts), ±.
    pub trim_max_counts: u32,
    /// |e| below this counts towards the lock (counts).
    pub lock_window_counts: u32,
    /// Consecutive SYNCs inside the window before the lock is reported.
    pub lock_after: u8,
    /// In lock, a SYNC with |e| beyond this is ignored (counts); it also bounds the integration.
    pub outlier_counts: u32,
    /// Consecutive ignored SYNCs that drop the lock.
    pub outliers_to_unlock: u8,
    /// Proportional gain, trim counts per count of phase error, ×256.
    pub kp_q8: i32,
    /// Integral gain, trim counts per count of phase error per cycle, ×256.
    pub ki_q8: i32,
}

impl PhaseLockConfig {
    /// The protocol's lock for a tick timer clocked at `timer_hz` (1 kHz bus, 3 ticks per cycle):
    /// offset 70 µs (`wire::schedule::PHASE0_OFFSET_US`), trim ±0.1 %, lock window 5 µs for 10 SYNCs, outliers beyond 20 µs, 3 to
    /// unlock, k_p = 43/256, k_i = 5/256.
    pub const fn protocol(timer_hz: u32) -> Self {
        let per_us = timer_hz / 1_000_000;
        let cycle_counts = timer_hz / 1_000;
        Self {
            cycle_counts,
            ticks_per_cycle: 3,
            offset_counts: PHASE0_OFFSET_US * per_us,
            trim_max_counts: cycle_counts / 3 / 1_000,
            lock_window_counts: 5 * per_us,
            lock_after: 10,
            outlier_counts: 20 * per_us,
            outliers_to_unlock: 3,
            kp_q8: 43,
            ki_q8: 5,
        }
    }
}

/// Why a configuration is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseLockError {
    /// `ticks_per_cycle` is 0, or a tick would be shorter than 1000 counts.
    TickTooShort,
    /// The offset is not inside one cycle.
    OffsetOutsideCycle,
    /// The trim is 0 or more than 1/8 of a tick.
    TrimOutOfRange,
    /// A gain is negative or above 256 (one count of trim per count of error).
    GainOutOfRange,
    /// The lock window is 0 or beyond the outlier bound, or the outlier bound beyond half a tick.
    WindowsOutOfOrder,
}

/// How the tick relates to SYNC (the wire's [`SyncStatus`] has no "acquiring": see
/// [`LockStatus::to_wire`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LockStatus {
    /// No SYNC since boot: nominal period, cycle numbers counted locally from 0.
    #[default]
    NoSync,
    /// SYNC present, phase error not (yet) inside the lock window for long enough.
    Acquiring,
    /// Tick 0 within the lock window of SYNC for the last `lock_after` SYNCs.
    Locked,
    /// SYNC missing: ticking on the local clock with the last frequency correction, counting
    /// cycles locally.
    FreeRunning,
}

impl LockStatus {
    /// The heartbeat's value: Acquiring is reported as NoSync (not locked, no correction to hold).
    pub fn to_wire(self) -> SyncStatus {
        match self {
            Self::NoSync | Self::Acquiring => SyncStatus::NoSync,
            Self::Locked => SyncStatus::Locked,
            Self::FreeRunning => SyncStatus::FreeRunning,
        }
    }
}

/// A received SYNC as the tick sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SyncSample {
    /// SYNC's cycle number.
    pub cycle: u16,
    /// From SYNC's timestamp to this tick's timestamp (counts of the tick timer; the tick that
    /// processes it comes after the reception, so it is never negative).
    pub age_counts: u32,
}

/// What the tick does, and what it programs into the timer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickPlan {
    /// This tick's place in its cycle: 0 is the cycle's first tick (phase 0: when locked, the
    /// first tick after SYNC, where the command SYNC released applies and after which the joint
    /// sends its STATE); phases 1 and 2 follow with no new command.
    pub index: u8,
    /// The cycle this tick belongs to (SYNC's numbering once a SYNC was seen; wraps).
    pub cycle: u16,
    /// The period to program now (counts; the auto-reload value is this − 1). With the
    /// auto-reload preload on, it takes effect at the next update, i.e. it is the length of the
    /// period that starts at the next tick.
    pub next_period_counts: u32,
    /// The lock state after this tick.
    pub status: LockStatus,
}

/// Counters of the lock (telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LockStats {
    /// SYNCs used by the loop.
    pub syncs: u32,
    /// SYNCs ignored as outliers while locked.
    pub outliers: u32,
    /// SYNCs ignored because their stamp was more than a cycle old.
    pub stale: u32,
    /// SYNCs that moved the tick labels (a different tick became tick 0).
    pub relabels: u32,
    /// Times the lock was lost (bad SYNCs or SYNC missing).
    pub lock_losses: u32,
    /// Cycles that passed without SYNC (after the first one).
    pub missed: u32,
    /// The last phase error used (counts).
    pub last_error_counts: i32,
}

/// The phase lock of one joint's tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseLock {
    cfg: PhaseLockConfig,
    ticks: u8,
    base: u32,
    rem: u32,
    index: u8,
    cycle: u16,
    status: LockStatus,
    good: u8,
    bad_in_row: u8,
    miss_countdown: u8,
    prop_ticks_left: u8,
    freq_q8: i32,
    prop_q8: i32,
    acc_q8: i32,
    step_counts: i32,
    stats: LockStats,
}

impl PhaseLock {
    /// A lock in NoSync; the first [`PhaseLock::tick`] is tick 0 of cycle 0.
    pub fn new(cfg: PhaseLockConfig) -> Result<Self, PhaseLockError> {
        let ticks = cfg.ticks_per_cycle;
        let base = cfg.cycle_counts.checked_div(u32::from(ticks)).unwrap_or(0);
        if ticks == 0 || base < 1_000 {
            return Err(PhaseLockError::TickTooShort);
        }
        if cfg.offset_counts >= cfg.cycle_counts {
            return Err(PhaseLockError::OffsetOutsideCycle);
        }
        if cfg.trim_max_counts == 0 || cfg.trim_max_counts > base / 8 {
            return Err(PhaseLockError::TrimOutOfRange);
        }
        if !(0..=256).contains(&cfg.kp_q8) || !(0..=256).contains(&cfg.ki_q8) {
            return Err(PhaseLockError::GainOutOfRange);
        }
        if cfg.lock_window_counts == 0 || cfg.lock_window_counts > cfg.outlier_counts || cfg.outlier_counts > base / 2 {
            return Err(PhaseLockError::WindowsOutOfOrder);
        }
        Ok(Self {
            cfg,
            ticks,
            base,
            rem: cfg.cycle_counts - base * u32::from(ticks),
            index: ticks - 1,
            cycle: u16::MAX,
            status: LockStatus::NoSync,
            good: 0,
            bad_in_row: 0,
            miss_countdown: ticks.saturating_add(2),
            prop_ticks_left: 0,
            freq_q8: 0,
            prop_q8: 0,
            acc_q8: 0,
            step_counts: 0,
            stats: LockStats::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PhaseLockConfig {
        &self.cfg
    }

    /// The lock state.
    pub fn status(&self) -> LockStatus {
        self.status
    }

    /// The cycle of the last tick.
    pub fn status_cycle(&self) -> u16 {
        self.cycle
    }

    /// The counters.
    pub fn stats(&self) -> &LockStats {
        &self.stats
    }

    /// The frequency correction (counts per tick, ×256): what FreeRunning keeps.
    pub fn frequency_q8(&self) -> i32 {
        self.freq_q8
    }

    /// The nominal period of the tick at `index` (the cycle's counts spread over its ticks).
    pub fn nominal_period(&self, index: u8) -> u32 {
        self.base + u32::from(u32::from(index) < self.rem)
    }

    /// One tick, at its start: `sync` is the SYNC received since the last tick, if any.
    pub fn tick(&mut self, sync: Option<SyncSample>) -> TickPlan {
        self.index += 1;
        if self.index >= self.ticks {
            self.index = 0;
            self.cycle = self.cycle.wrapping_add(1);
        }
        if let Some(s) = sync {
            self.on_sync(s);
        }
        // SYNC is due once per cycle; a cycle and a tick without it (one tick of slack for a
        // late receive interrupt) is a missed SYNC, and so is every further cycle without it.
        self.miss_countdown = self.miss_countdown.saturating_sub(1);
        if self.miss_countdown == 0 {
            self.miss_countdown = self.ticks;
            if self.status != LockStatus::NoSync {
                self.stats.missed = self.stats.missed.wrapping_add(1);
            }
            if self.status == LockStatus::Locked {
                self.stats.lock_losses = self.stats.lock_losses.wrapping_add(1);
            }
            if matches!(self.status, LockStatus::Acquiring | LockStatus::Locked) {
                self.status = LockStatus::FreeRunning;
            }
        }
        TickPlan {
            index: self.index,
            cycle: self.cycle,
            next_period_counts: self.next_period(),
            status: self.status,
        }
    }

    /// The period that starts at the next tick: nominal + this tick's trim (+ the one-off step).
    fn next_period(&mut self) -> u32 {
        let trim_q8 = if self.prop_ticks_left > 0 {
            self.prop_ticks_left -= 1;
            self.freq_q8.saturating_add(self.prop_q8)
        } else {
            self.freq_q8
        };
        let max_q8 = self.trim_max_q8();
        let total_q8 = self.acc_q8.saturating_add(trim_q8.clamp(-max_q8, max_q8));
        self.acc_q8 = total_q8 & 0xff;
        let whole = (total_q8 >> 8).saturating_add(core::mem::take(&mut self.step_counts));
        let next_index = if self.index + 1 >= self.ticks {
            0
        } else {
            self.index + 1
        };
        let nominal = self.nominal_period(next_index);
        let half = i64::from(self.base / 2);
        let p = i64::from(nominal) + i64::from(whole).clamp(-half, half);
        u32::try_from(p).unwrap_or(nominal)
    }

    fn trim_max_q8(&self) -> i32 {
        i32::try_from(self.cfg.trim_max_counts.saturating_mul(256)).unwrap_or(i32::MAX)
    }

    fn on_sync(&mut self, s: SyncSample) {
        // Where tick 0 should be, relative to this tick.
        let rel = i64::from(self.cfg.offset_counts) - i64::from(s.age_counts);
        let Some(base) = NonZeroU64::new(u64::from(self.base)) else {
            return;
        };
        let mag = rel.unsigned_abs();
        let steps = (mag + u64::from(self.base / 2)) / base;
        let ticks = i64::from(self.ticks);
        let j = if rel < 0 { -(steps as i64) } else { steps as i64 };
        if j.abs() > ticks {
            // More than a cycle old: its tick is long gone; the next SYNC will do.
            self.stats.stale = self.stats.stale.wrapping_add(1);
            return;
        }
        let e64 = rel - j * i64::from(self.base);
        let e = i32::try_from(e64).unwrap_or(if e64 < 0 { i32::MIN } else { i32::MAX });
        let outlier = e.unsigned_abs() > self.cfg.outlier_counts;
        if self.status == LockStatus::Locked && outlier {
            self.bad_in_row = self.bad_in_row.saturating_add(1);
            if self.bad_in_row < self.cfg.outliers_to_unlock {
                // SYNC is there, only its timing is odd: neither the loop nor the labels use it.
                self.stats.outliers = self.stats.outliers.wrapping_add(1);
                self.miss_countdown = self.ticks.saturating_add(2);
                return;
            }
            self.stats.lock_losses = self.stats.lock_losses.wrapping_add(1);
            self.status = LockStatus::Acquiring;
            self.good = 0;
        }
        self.bad_in_row = 0;
        self.miss_countdown = self.ticks.saturating_add(2);
        self.stats.syncs = self.stats.syncs.wrapping_add(1);
        self.stats.last_error_counts = e;
        self.relabel(j, s.cycle);
        if self.status == LockStatus::NoSync {
            // First SYNC since boot: no command was ever applied; align in one period.
            self.step_counts = e;
            self.status = LockStatus::Acquiring;
            self.good = 0;
            return;
        }
        let max_q8 = self.trim_max_q8();
        if !outlier {
            self.freq_q8 = self
                .freq_q8
                .saturating_add(self.cfg.ki_q8.saturating_mul(e))
                .clamp(-max_q8, max_q8);
        }
        self.prop_q8 = self.cfg.kp_q8.saturating_mul(e).clamp(-max_q8, max_q8);
        self.prop_ticks_left = self.ticks;
        if e.unsigned_abs() < self.cfg.lock_window_counts {
            self.good = self.good.saturating_add(1);
        } else {
            if self.status == LockStatus::Locked {
                self.stats.lock_losses = self.stats.lock_losses.wrapping_add(1);
            }
            self.good = 0;
        }
        self.status = if self.good >= self.cfg.lock_after {
            LockStatus::Locked
        } else {
            LockStatus::Acquiring
        };
    }

    /// Makes the tick `j` ticks from this one tick 0 of `cycle` (|j| ≤ ticks per cycle).
    fn relabel(&mut self, j: i64, cycle: u16) {
        let ticks = i64::from(self.ticks);
        let mut index = -j;
        let mut c = i64::from(cycle);
        // Bounded: |j| ≤ ticks, so at most two steps each way.
        for _ in 0..2 {
            if index < 0 {
                index += ticks;
                c -= 1;
            }
            if index >= ticks {
                index -= ticks;
                c += 1;
            }
        }
        let index = u8::try_from(index).unwrap_or(0);
        let c = c as u16; // wraps, as cycle numbers do
        if (index, c) != (self.index, self.cycle) && self.status != LockStatus::NoSync {
            self.stats.relabels = self.stats.relabels.wrapping_add(1);
        }
        self.index = index;
        self.cycle = c;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    //! A simulated bus: the master sends SYNC every 1 ms of true time; the joint's tick timer
    //! runs at 170 MHz × (1 + ρ), programmed with the plan's periods through a preloaded
    //! auto-reload (one period of delay, as on the chip); SYNC is stamped at its start of frame by
    //! a timer at a tenth of the tick timer's clock (the G474's TIM3 at 17 MHz) and processed at
    //! the first tick at least 55 µs later (the 49 µs frame and the receive interrupt).
    extern crate std;
    use std::vec::Vec;

    use super::*;

    const HZ: u32 = 170_000_000;
    /// The protocol's offset of tick 0 after SYNC's start of frame (s).
    const OFFSET_S: f64 = 70e-6;

    struct Bus {
        lock: PhaseLock,
        /// The joint clock's error (1e-6 = 1 ppm fast).
        rho: f64,
        /// True time of the next tick (s).
        t_tick: f64,
        /// The auto-reload preload register: the length of the period that starts at the next
        /// update.
        preload: u32,
        /// SYNCs: true time of the next one's start of frame, and its number.
        t_sync: f64,
        sync_cycle: u16,
        pending: Option<(u16, f64)>,
        /// SYNC on the bus (false: lost).
        sync_on: bool,
        /// Extra delay of individual SYNCs (s), by cycle number.
        late: Option<(u16, f64)>,
        /// Uniform stamp jitter (s), from a fixed LCG.
        jitter_s: f64,
        seed: u64,
        /// (true time, plan) of each tick 0.
        tick0: Vec<(f64, TickPlan)>,
        /// Every programmed period.
        periods: Vec<u32>,
        /// Every SYNC the master sent or would have sent (cycle, start of frame).
        syncs_sent: Vec<(u16, f64)>,
    }

    impl Bus {
        fn new(rho: f64, first_sync_s: f64) -> Self {
            let lock = PhaseLock::new(PhaseLockConfig::protocol(HZ)).unwrap();
            let p = lock.nominal_period(0);
            Self {
                lock,
                rho,
                t_tick: 0.0,
                preload: p,
                t_sync: first_sync_s,
                sync_cycle: 500,
                pending: None,
                sync_on: true,
                late: None,
                jitter_s: 0.0,
                seed: 0x2545_f491_4f6c_dd1d,
                tick0: Vec::new(),
                periods: Vec::new(),
                syncs_sent: Vec::new(),
            }
        }

        fn joint_counts(&self, t: f64) -> f64 {
            t * f64::from(HZ) * (1.0 + self.rho)
        }

        fn noise(&mut self) -> f64 {
            self.seed = self.seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            ((self.seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * self.jitter_s
        }

        /// Runs until true time `t_end`.
        fn run(&mut self, t_end: f64) {
            while self.t_tick < t_end {
                // SYNCs sent before this tick (and processable: 55 µs after their SOF).
                loop {
                    let mut t = self.t_sync;
                    if let Some((c, d)) = self.late
                        && c == self.sync_cycle
                    {
                        t += d;
                    }
                    if t + 55e-6 > self.t_tick {
                        break;
                    }
                    self.syncs_sent.push((self.sync_cycle, self.t_sync));
                    if self.sync_on {
                        t += self.noise();
                        self.pending = Some((self.sync_cycle, t));
                    }
                    self.t_sync += 1e-3;
                    self.sync_cycle = self.sync_cycle.wrapping_add(1);
                }
                // The stamps: a 16-bit counter at HZ / 10.
                let stamp = |c: f64| ((c / 10.0).floor() as u64 & 0xffff) as u16;
                let now = stamp(self.joint_counts(self.t_tick));
                let sample = self.pending.take().map(|(cycle, t)| SyncSample {
                    cycle,
                    age_counts: u32::from(now.wrapping_sub(stamp(self.joint_counts(t)))) * 10,
                });
                let plan = self.lock.tick(sample);
                if plan.index == 0 {
                    self.tick0.push((self.t_tick, plan));
                }
                self.periods.push(plan.next_period_counts);
                // This period was programmed at the last tick (loaded at this tick's update);
                // the one just programmed starts at the next tick.
                let this_period = self.preload;
                self.preload = plan.next_period_counts;
                self.t_tick += f64::from(this_period) / (f64::from(HZ) * (1.0 + self.rho));
            }
        }

        /// Phase error (s) of each tick 0 after `from_s` against its cycle's SYNC + offset, and
        /// whether its cycle number is SYNC's.
        fn errors_after(&self, from_s: f64) -> Vec<(f64, bool)> {
            self.tick0
                .iter()
                .filter(|(t, _)| *t >= from_s)
                .map(|(t, p)| {
                    // The SYNC whose desired tick 0 is nearest.
                    let (c, ts) = self
                        .syncs_sent
                        .iter()
                        .copied()
                        .min_by(|a, b| {
                            (a.1 + OFFSET_S - t)
                                .abs()
                                .partial_cmp(&(b.1 + OFFSET_S - t).abs())
                                .unwrap()
                        })
                        .unwrap_or((0, 0.0));
                    (t - (ts + OFFSET_S), c == p.cycle)
                })
                .collect()
        }

        fn first_locked(&self) -> Option<f64> {
            self.tick0
                .iter()
                .find(|(_, p)| p.status == LockStatus::Locked)
                .map(|(t, _)| *t)
        }
    }

    fn max_abs(v: &[(f64, bool)]) -> f64 {
        v.iter().map(|(e, _)| e.abs()).fold(0.0, f64::max)
    }

    #[test]
    fn config_is_checked() {
        let good = PhaseLockConfig::protocol(HZ);
        assert_eq!(good.cycle_counts, 170_000);
        assert_eq!(good.trim_max_counts, 56, "0.1 % of a 56 667-count tick");
        assert_eq!(f64::from(good.offset_counts) / f64::from(HZ), OFFSET_S);
        assert!(PhaseLock::new(good).is_ok());
        let bad = [
            (
                PhaseLockConfig {
                    ticks_per_cycle: 0,
                    ..good
                },
                PhaseLockError::TickTooShort,
            ),
            (
                PhaseLockConfig {
                    offset_counts: 170_000,
                    ..good
                },
                PhaseLockError::OffsetOutsideCycle,
            ),
            (
                PhaseLockConfig {
                    trim_max_counts: 0,
                    ..good
                },
                PhaseLockError::TrimOutOfRange,
            ),
            (
                PhaseLockConfig {
                    trim_max_counts: 8_000,
                    ..good
                },
                PhaseLockError::TrimOutOfRange,
            ),
            (PhaseLockConfig { kp_q8: -1, ..good }, PhaseLockError::GainOutOfRange),
            (PhaseLockConfig { ki_q8: 300, ..good }, PhaseLockError::GainOutOfRange),
            (
                PhaseLockConfig {
                    lock_window_counts: 0,
                    ..good
                },
                PhaseLockError::WindowsOutOfOrder,
            ),
            (
                PhaseLockConfig {
                    outlier_counts: 40_000,
                    ..good
                },
                PhaseLockError::WindowsOutOfOrder,
            ),
        ];
        for (cfg, e) in bad {
            assert_eq!(PhaseLock::new(cfg).err(), Some(e), "{cfg:?}");
        }
    }

    #[test]
    fn free_running_without_sync_keeps_the_exact_nominal_rate_and_counts_cycles() {
        let mut l = PhaseLock::new(PhaseLockConfig::protocol(HZ)).unwrap();
        let mut sum = 0u64;
        for k in 0..3_000u32 {
            let p = l.tick(None);
            assert_eq!(u32::from(p.index), k % 3);
            assert_eq!(u32::from(p.cycle), k / 3);
            assert_eq!(p.status, LockStatus::NoSync);
            sum += u64::from(p.next_period_counts);
        }
        assert_eq!(sum, 1_000 * 170_000, "3 000 ticks are exactly 1 s at 170 MHz");
    }

    #[test]
    fn locks_in_from_any_initial_offset() {
        // The first SYNC anywhere in the first cycle (the joint booted at an arbitrary instant).
        for first_us in [0.0, 123.0, 166.0, 170.0, 333.0, 499.0, 501.0, 777.0, 999.0] {
            let mut bus = Bus::new(0.0, first_us * 1e-6);
            bus.run(0.2);
            let locked = bus.first_locked().unwrap_or_else(|| panic!("{first_us} µs: no lock"));
            // Aligned by the step at the first SYNC, then 10 SYNCs in the window.
            assert!(locked < 0.015, "{first_us} µs: locked at {locked} s");
            let e = bus.errors_after(0.02);
            assert!(max_abs(&e) < 0.1e-6, "{first_us} µs: phase error {} s", max_abs(&e));
            assert!(
                e.iter().all(|(_, same)| *same),
                "{first_us} µs: tick 0 carries SYNC's number"
            );
            assert_eq!(bus.lock.stats().lock_losses, 0);
        }
    }

    #[test]
    fn reacquires_a_phase_step_by_slewing_at_the_trim_limit() {
        let mut bus = Bus::new(0.0, 300e-6);
        bus.run(0.05);
        assert_eq!(bus.lock.status(), LockStatus::Locked);
        // The master's SYNC jumps 100 µs later for good (e.g. a master restarted its timer).
        bus.t_sync += 100e-6;
        let n_before = bus.periods.len();
        bus.run(0.5);
        // Slewed, not stepped: every period within 0.1 % of nominal after the first SYNC.
        for p in &bus.periods[n_before..] {
            assert!((56_610..=56_723).contains(p), "period {p}");
        }
        // 100 µs at 3 × 0.33 µs per cycle: about 100 ms, then locked again.
        let e = bus.errors_after(0.25);
        // Coming out of the slew, the tick overshoots by less than half the lock window (measured
        // 1.8 µs; the error is negative while the ticks are early).
        let overshoot = bus.errors_after(0.1).iter().map(|x| x.0).fold(0.0, f64::max);
        assert!(overshoot < 2.5e-6, "overshoot {overshoot} s");
        assert!(max_abs(&e) < 0.1e-6, "{}", max_abs(&e));
        assert_eq!(bus.lock.status(), LockStatus::Locked);
        assert!(bus.lock.stats().lock_losses >= 1);
    }

    #[test]
    fn tolerates_clock_offsets_up_to_the_trim_limit() {
        for ppm in [-900.0, -500.0, -100.0, 100.0, 500.0, 900.0] {
            let mut bus = Bus::new(ppm * 1e-6, 400e-6);
            bus.run(0.5);
            assert_eq!(bus.lock.status(), LockStatus::Locked, "{ppm} ppm");
            let e = bus.errors_after(0.3);
            assert!(max_abs(&e) < 0.1e-6, "{ppm} ppm: {} s", max_abs(&e));
            // The integral holds the frequency: a fast joint clock lengthens every period.
            let f = f64::from(bus.lock.frequency_q8()) / 256.0;
            let expect = ppm * 1e-6 * 170_000.0 / 3.0;
            assert!(
                (f - expect).abs() < 0.5,
                "{ppm} ppm: trim {f} counts, expected {expect}"
            );
        }
    }

    #[test]
    fn cannot_lock_beyond_the_trim_limit_and_stays_bounded() {
        let mut bus = Bus::new(1500e-6, 400e-6);
        bus.run(0.3);
        assert_ne!(bus.lock.status(), LockStatus::Locked);
        // Every period within the trim but the one step at the first SYNC.
        let outside = bus.periods.iter().filter(|p| !(56_610..=56_723).contains(*p)).count();
        assert!(outside <= 1, "{outside} periods beyond the trim");
    }

    #[test]
    fn stays_locked_through_jitter_and_ignores_a_late_sync() {
        let mut bus = Bus::new(100e-6, 250e-6);
        bus.jitter_s = 1e-6;
        bus.late = Some((700, 63e-6)); // held up behind a 63 µs frame
        bus.run(0.4);
        assert_eq!(bus.lock.status(), LockStatus::Locked);
        assert_eq!(bus.lock.stats().lock_losses, 0);
        assert_eq!(bus.lock.stats().outliers, 1);
        let e = bus.errors_after(0.05);
        assert!(max_abs(&e) < 1.5e-6, "{}", max_abs(&e));
        assert!(e.iter().all(|(_, same)| *same));
    }

    #[test]
    fn sync_loss_free_runs_on_the_learned_frequency_and_relocks_without_a_jump() {
        let mut bus = Bus::new(100e-6, 600e-6);
        bus.run(0.3);
        assert_eq!(bus.lock.status(), LockStatus::Locked);
        let f = bus.lock.frequency_q8();
        bus.sync_on = false;
        bus.run(0.5);
        assert_eq!(bus.lock.status(), LockStatus::FreeRunning);
        assert_eq!(bus.lock.frequency_q8(), f, "the last frequency correction is kept");
        assert!(bus.lock.stats().missed >= 195, "{}", bus.lock.stats().missed);
        // 200 ms on the learned frequency: the phase has not wandered.
        let drift = bus.errors_after(0.49);
        assert!(max_abs(&drift) < 0.2e-6, "{}", max_abs(&drift));
        // Cycles were counted locally: tick 0 still carries the number SYNC would have.
        assert!(drift.iter().all(|(_, same)| *same));
        let relabels = bus.lock.stats().relabels;
        bus.sync_on = true;
        bus.run(0.55);
        assert_eq!(bus.lock.status(), LockStatus::Locked);
        assert_eq!(bus.lock.stats().relabels, relabels, "no tick became tick 0 anew");
    }

    #[test]
    fn without_the_learned_frequency_the_phase_would_drift() {
        // The counter-check of the test above: at nominal period, 100 ppm drifts 0.1 µs per
        // cycle, 20 µs in 200 ms, outside the 5 µs lock window.
        let mut bus = Bus::new(100e-6, 600e-6);
        bus.run(0.3);
        bus.lock.freq_q8 = 0;
        bus.sync_on = false;
        bus.run(0.5);
        let drift = bus.errors_after(0.49);
        assert!(max_abs(&drift) > 15e-6, "{}", max_abs(&drift));
    }
}
