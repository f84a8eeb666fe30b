//! A CAN FD bus model: what a real bus does to the frames of its nodes, on a virtual clock (ns).
//!
//! * Each frame takes its bit-accurate time (`shared_model::wire::busload`): arbitration and
//!   control bits at the nominal rate, the data phase at the data rate, stuff bits counted on the
//!   frame's actual bits ([`Stuffing::Exact`]) or at their worst case ([`Stuffing::WorstCase`], for
//!   comparing with the bus-load calculator).
//! * Frames pending when the bus goes idle (after the intermission) arbitrate by identifier: the
//!   lowest wins (an 11-bit identifier beats an extended one with the same 11 bits, a data frame
//!   a remote one); the others wait for the next idle, or are dropped by a controller whose
//!   automatic retransmission is off (FDCAN's `CCCR.DAR`).
//! * Each controller has a bounded transmit queue (FDCAN: 3 Tx buffers) sent in identifier order
//!   (Tx queue mode) or in order (FIFO), and the fault confinement of ISO 11898-1: transmit and
//!   receive error counters, error passive above 127, bus-off above 255 (its queue cleared,
//!   recovery after 128 × 11 recessive bits if enabled).
//! * A fault hook may put a bit error into a frame: the frame is aborted by an error frame at
//!   that bit, the counters move, and the transmitter retransmits it (if it may).
//!
//! Receivers get every frame at its end of frame, stamped with its start of frame (what FDCAN's
//! timestamp gives): [`Delivery`]. The model keeps a timeline of every frame on the bus
//! ([`BusEvent`]) for the run folder.

use std::collections::VecDeque;

use firmware::node::FrameFormat;
use shared_model::wire::busload::{BitRates, FrameBits, frame_bits, frame_bits_exact};

pub use super::frame::BusFrame;

/// How stuff bits are counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stuffing {
    /// On the frame's actual bits (what a real bus does).
    Exact,
    /// The most a frame of its length can have (the bus-load calculator's worst case).
    WorstCase,
}

/// The bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusConfig {
    /// Bit rates.
    pub rates: BitRates,
    /// Stuff bits.
    pub stuffing: Stuffing,
}

impl BusConfig {
    /// The arm's bus: 1 / 5 Mbit/s, exact stuffing.
    pub const ARM: BusConfig = BusConfig {
        rates: BitRates::ARM,
        stuffing: Stuffing::Exact,
    };
}

/// The order a controller sends its queued frames in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TxOrder {
    /// Lowest identifier first (FDCAN Tx queue mode, `TXBC.TFQM = 1`).
    Priority,
    /// As queued (FDCAN Tx FIFO mode).
    Fifo,
}

/// One node's CAN controller, as configured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControllerConfig {
    /// Transmit buffers (FDCAN: 3): a frame submitted while all are full is refused.
    pub tx_buffers: usize,
    /// Automatic retransmission after a lost arbitration or an error (`CCCR.DAR = 0`).
    pub auto_retransmit: bool,
    /// Send order of the buffers.
    pub tx_order: TxOrder,
    /// Leave bus-off by itself after 128 × 11 recessive bits (the driver restarts the controller).
    pub bus_off_recovery: bool,
}

impl ControllerConfig {
    /// What the board images configure: 3 Tx buffers in queue mode, automatic retransmission on,
    /// bus-off recovery by the driver.
    pub const BOARD: ControllerConfig = ControllerConfig {
        tx_buffers: 3,
        auto_retransmit: true,
        tx_order: TxOrder::Priority,
        bus_off_recovery: true,
    };
}

/// Time of a frame on the bus, intermission included (ps).
pub fn frame_time_ps(f: &BusFrame, rates: BitRates, stuffing: Stuffing) -> u64 {
    bits_of(f, stuffing).duration_ps(rates)
}

/// Bits of a frame on the bus (intermission included).
fn bits_of(f: &BusFrame, stuffing: Stuffing) -> FrameBits {
    match f.format {
        FrameFormat::Fd { brs } if !f.extended => match stuffing {
            Stuffing::Exact => frame_bits_exact(f.id as u16, f.payload(), brs).unwrap_or_else(|| {
                frame_bits(f.payload().len(), brs, shared_model::wire::busload::Stuffing::WorstCase)
            }),
            Stuffing::WorstCase => frame_bits(f.payload().len(), brs, shared_model::wire::busload::Stuffing::WorstCase),
        },
        // Rare on this bus (injected or foreign frames): a classic-length estimate with worst-case
        // stuffing, at the nominal rate. Classic data: SOF, id, RTR, IDE, r0, DLC, data, CRC 15 +
        // delimiter, ACK 2, EOF 7, IFS 3; an extended identifier adds 20 bits (SRR, IDE, 18 id
        // bits); an FD frame with an extended id its 18 extra id bits and SRR.
        _ => {
            let data = 8 * u32::from(f.len);
            let ext = if f.extended { 20 } else { 0 };
            let stuffed = 34 + ext + data;
            let fd_extra = if matches!(f.format, FrameFormat::Fd { .. }) {
                30
            } else {
                0
            };
            FrameBits {
                data_len: f.len,
                brs: false,
                arbitration: stuffed + fd_extra,
                arbitration_stuff: (stuffed - 1) / 4,
                esi_dlc: 0,
                data: 0,
                data_stuff: 0,
                stuff_count: 0,
                crc: 0,
                fixed_stuff: 0,
                crc_delimiter: 1 + 15,
                ack_eof: 9,
                ifs: 3,
            }
        }
    }
}

/// Fault confinement state (ISO 11898-1 §12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ErrorState {
    /// Counters ≤ 127.
    Active,
    /// A counter above 127: passive error flags, 8 bits of suspend after sending.
    Passive,
    /// The transmit counter above 255: off the bus.
    BusOff,
}

/// What one controller counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ControllerStats {
    /// Frames sent successfully.
    pub sent: u64,
    /// Frames received.
    pub received: u64,
    /// Arbitrations lost (each retry counts).
    pub lost_arbitration: u64,
    /// Frames dropped after a lost arbitration or an error because retransmission is off.
    pub dropped_no_retransmit: u64,
    /// Frames refused at submission: every Tx buffer busy.
    pub tx_full: u64,
    /// Frames this controller's transmission ended in an error frame.
    pub tx_errors: u64,
    /// Frames cleared by a bus-off.
    pub cleared_by_bus_off: u64,
    /// Times it went bus-off.
    pub bus_off: u64,
    /// Times it entered error passive.
    pub error_passive: u64,
    /// Largest transmit error counter seen.
    pub max_tec: u16,
}

#[derive(Debug, Clone)]
struct Pending {
    frame: BusFrame,
    at: u64,
    seq: u64,
}

#[derive(Debug, Clone)]
struct Controller {
    cfg: ControllerConfig,
    queue: Vec<Pending>,
    tec: u16,
    rec: u16,
    state: ErrorState,
    /// Bus-off until (ns), or suspended after a passive transmission until (ns).
    off_until: Option<u64>,
    suspend_until: u64,
    stats: ControllerStats,
}

impl Controller {
    /// The frame this controller presents at an arbitration at `t`: the best of those requested
    /// by then (lowest identifier in queue mode, the oldest in FIFO mode).
    fn head(&self, t: u64) -> Option<usize> {
        let ready = (0..self.queue.len()).filter(|&i| self.queue[i].at <= t);
        match self.cfg.tx_order {
            TxOrder::Fifo => ready.min_by_key(|&i| self.queue[i].seq),
            TxOrder::Priority => ready.min_by_key(|&i| (self.queue[i].frame.priority(), self.queue[i].seq)),
        }
    }

    /// When this controller can next take part in an arbitration.
    fn ready_at(&self) -> Option<u64> {
        self.queue.iter().map(|p| p.at).min().map(|t| t.max(self.suspend_until))
    }

    fn update_state(&mut self) {
        let was = self.state;
        self.state = if self.tec > 255 {
            ErrorState::BusOff
        } else if self.tec > 127 || self.rec > 127 {
            ErrorState::Passive
        } else {
            ErrorState::Active
        };
        if self.state == ErrorState::Passive && was == ErrorState::Active {
            self.stats.error_passive += 1;
        }
        self.stats.max_tec = self.stats.max_tec.max(self.tec);
    }
}

/// What the fault hook does to one frame on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BitFault {
    /// Nothing.
    None,
    /// A bit error at bit `bit` of the frame (0 = SOF): an error frame aborts it there.
    BitError {
        /// The bit.
        bit: u32,
    },
}

/// The fault hook: (frame index since the bus started, the frame, its sender) → what happens.
pub type FaultHook = Box<dyn FnMut(u64, &BusFrame, usize) -> BitFault + Send>;

/// How a frame's time on the bus ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Outcome {
    /// Received by every other node.
    Delivered,
    /// Aborted by an error frame.
    Error,
}

/// One frame on the bus (the timeline).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BusEvent {
    /// The sender's controller.
    pub from: usize,
    /// Identifier.
    pub id: u32,
    /// Data length.
    pub len: u8,
    /// Start of frame (ns).
    pub sof_ns: u64,
    /// End of frame, or of the error frame (ns; the intermission follows).
    pub end_ns: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Controllers that lost the arbitration to it.
    pub beaten: u32,
}

/// A frame for one receiver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Delivery {
    /// The receiving controller.
    pub to: usize,
    /// The frame.
    pub frame: BusFrame,
    /// Its start of frame (ns).
    pub sof_ns: u64,
    /// Its end of frame: when the receiver has it (ns).
    pub eof_ns: u64,
}

#[derive(Debug, Clone)]
struct InFlight {
    from: usize,
    pending: Pending,
    sof: u64,
    /// When the frame (or its error frame) ends, intermission excluded.
    end: u64,
    /// When the bus is idle again (after the intermission).
    idle: u64,
    error: bool,
    beaten: u32,
}

/// Why a submission was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TxRefused {
    /// Every Tx buffer is busy.
    Full,
    /// The controller is bus-off.
    BusOff,
    /// No such controller.
    NoController,
}

/// The bus and its controllers.
pub struct CanFdBus {
    cfg: BusConfig,
    now: u64,
    idle_at: u64,
    controllers: Vec<Controller>,
    in_flight: Option<InFlight>,
    deliveries: VecDeque<Delivery>,
    timeline: Vec<BusEvent>,
    keep_timeline: bool,
    hook: Option<FaultHook>,
    frames: u64,
    seq: u64,
}

impl CanFdBus {
    /// An idle bus at time 0 without controllers.
    pub fn new(cfg: BusConfig) -> Self {
        Self {
            cfg,
            now: 0,
            idle_at: 0,
            controllers: Vec::new(),
            in_flight: None,
            deliveries: VecDeque::new(),
            timeline: Vec::new(),
            keep_timeline: true,
            hook: None,
            frames: 0,
            seq: 0,
        }
    }

    /// Adds a node's controller; returns its index.
    pub fn add_controller(&mut self, cfg: ControllerConfig) -> usize {
        self.controllers.push(Controller {
            cfg,
            queue: Vec::new(),
            tec: 0,
            rec: 0,
            state: ErrorState::Active,
            off_until: None,
            suspend_until: 0,
            stats: ControllerStats::default(),
        });
        self.controllers.len() - 1
    }

    /// Installs the fault hook.
    pub fn set_fault_hook(&mut self, hook: impl FnMut(u64, &BusFrame, usize) -> BitFault + Send + 'static) {
        self.hook = Some(Box::new(hook));
    }

    /// Keep (default) or stop keeping the timeline.
    pub fn keep_timeline(&mut self, on: bool) {
        self.keep_timeline = on;
    }

    /// The model's clock (ns).
    pub fn now(&self) -> u64 {
        self.now
    }

    /// Bit time at the nominal rate (ns).
    fn nominal_bit_ns(&self) -> u64 {
        1_000_000_000 / u64::from(self.cfg.rates.nominal_bps.max(1))
    }

    /// Queues `frame` on controller `c` at time `at` (not before the model's clock).
    pub fn submit(&mut self, at: u64, c: usize, frame: BusFrame) -> Result<(), TxRefused> {
        let seq = self.seq;
        let ctl = self.controllers.get_mut(c).ok_or(TxRefused::NoController)?;
        if ctl.state == ErrorState::BusOff {
            return Err(TxRefused::BusOff);
        }
        if ctl.queue.len() >= ctl.cfg.tx_buffers {
            ctl.stats.tx_full += 1;
            return Err(TxRefused::Full);
        }
        ctl.queue.push(Pending {
            frame,
            at: at.max(self.now),
            seq,
        });
        self.seq += 1;
        Ok(())
    }

    /// When the next thing happens on the bus (a frame ends, or one can start), if anything is
    /// pending.
    pub fn next_event(&self) -> Option<u64> {
        if let Some(f) = &self.in_flight {
            return Some(f.end.max(self.now));
        }
        self.next_start()
    }

    /// When the next arbitration can start: the bus idle and a frame ready.
    fn next_start(&self) -> Option<u64> {
        self.controllers
            .iter()
            .filter(|c| c.state != ErrorState::BusOff)
            .filter_map(Controller::ready_at)
            .min()
            .map(|t| t.max(self.idle_at).max(self.now))
    }

    /// Runs the bus up to and including time `t`; what arrives goes to [`Self::take_deliveries`].
    pub fn advance_to(&mut self, t: u64) {
        // Bounded: every iteration ends a frame or starts one.
        loop {
            self.recover_bus_off(t);
            match &self.in_flight {
                Some(f) if f.end <= t => {
                    self.finish();
                    continue;
                }
                Some(_) => break,
                None => {}
            }
            match self.next_start() {
                Some(s) if s <= t => self.start(s),
                _ => break,
            }
        }
        self.now = self.now.max(t);
    }

    fn recover_bus_off(&mut self, t: u64) {
        for c in &mut self.controllers {
            if let Some(until) = c.off_until
                && until <= t
                && c.state == ErrorState::BusOff
            {
                c.off_until = None;
                c.tec = 0;
                c.rec = 0;
                c.update_state();
            }
        }
    }

    fn start(&mut self, at: u64) {
        // The contenders: every controller whose head frame is ready at `at`.
        let mut contenders: Vec<(usize, usize)> = Vec::new();
        for (i, c) in self.controllers.iter().enumerate() {
            if c.state == ErrorState::BusOff || c.suspend_until > at {
                continue;
            }
            if let Some(h) = c.head(at) {
                contenders.push((i, h));
            }
        }
        let Some(&(win_c, win_h)) = contenders.iter().min_by_key(|(c, h)| {
            (
                self.controllers[*c].queue[*h].frame.priority(),
                self.controllers[*c].queue[*h].seq,
            )
        }) else {
            return;
        };
        let mut beaten = 0u32;
        for &(c, h) in &contenders {
            if c == win_c {
                continue;
            }
            beaten |= 1 << c.min(31);
            let ctl = &mut self.controllers[c];
            ctl.stats.lost_arbitration += 1;
            if !ctl.cfg.auto_retransmit {
                ctl.queue.remove(h);
                ctl.stats.dropped_no_retransmit += 1;
            }
        }
        let pending = self.controllers[win_c].queue.remove(win_h);
        let bits = bits_of(&pending.frame, self.cfg.stuffing);
        let whole = bits.duration_ps(self.cfg.rates) / 1000;
        let ifs = u64::from(bits.ifs) * self.nominal_bit_ns();
        let fault = match self.hook.as_mut() {
            Some(h) => h(self.frames, &pending.frame, win_c),
            None => BitFault::None,
        };
        self.frames += 1;
        let (end, idle, error) = match fault {
            BitFault::BitError { bit } => {
                // Up to the bad bit (nominal-rate bits before the switch, data-rate after: the
                // simple bound is the nominal rate), then the error flag (6), the echo (≤ 6),
                // the delimiter (8) and the intermission (3), all at the nominal rate.
                let nb = self.nominal_bit_ns();
                let to_error = (u64::from(bit) * nb).min(whole);
                let end = at + to_error + 20 * nb;
                (end, end + 3 * nb, true)
            }
            BitFault::None => (at + whole - ifs, at + whole, false),
        };
        self.in_flight = Some(InFlight {
            from: win_c,
            pending,
            sof: at,
            end,
            idle,
            error,
            beaten,
        });
    }

    fn finish(&mut self) {
        let Some(f) = self.in_flight.take() else {
            return;
        };
        self.idle_at = f.idle;
        self.now = self.now.max(f.end);
        if self.keep_timeline {
            self.timeline.push(BusEvent {
                from: f.from,
                id: f.pending.frame.id,
                len: f.pending.frame.len,
                sof_ns: f.sof,
                end_ns: f.end,
                outcome: if f.error { Outcome::Error } else { Outcome::Delivered },
                beaten: f.beaten,
            });
        }
        let n = self.controllers.len();
        let bus_off_bits = 128 * 11 * self.nominal_bit_ns();
        if f.error {
            for i in 0..n {
                let c = &mut self.controllers[i];
                if c.state == ErrorState::BusOff {
                    continue;
                }
                if i == f.from {
                    c.tec = c.tec.saturating_add(8);
                    c.stats.tx_errors += 1;
                } else {
                    c.rec = c.rec.saturating_add(1);
                }
                c.update_state();
            }
            let c = &mut self.controllers[f.from];
            if c.state == ErrorState::BusOff {
                c.stats.bus_off += 1;
                c.stats.cleared_by_bus_off += c.queue.len() as u64 + 1;
                c.queue.clear();
                c.off_until = c.cfg.bus_off_recovery.then_some(f.idle + bus_off_bits);
            } else if c.cfg.auto_retransmit {
                // Retransmitted at the next idle, as the same buffer.
                c.queue.push(f.pending);
            } else {
                c.stats.dropped_no_retransmit += 1;
            }
            return;
        }
        for i in 0..n {
            let c = &mut self.controllers[i];
            if c.state == ErrorState::BusOff {
                continue;
            }
            if i == f.from {
                c.tec = c.tec.saturating_sub(1);
                c.stats.sent += 1;
                if c.state == ErrorState::Passive {
                    // Suspend transmission: 8 more recessive bits before it may start again.
                    c.suspend_until = f.idle + 8 * (1_000_000_000 / u64::from(self.cfg.rates.nominal_bps.max(1)));
                }
            } else {
                c.rec = if c.rec > 127 { 120 } else { c.rec.saturating_sub(1) };
                c.stats.received += 1;
                self.deliveries.push_back(Delivery {
                    to: i,
                    frame: f.pending.frame,
                    sof_ns: f.sof,
                    eof_ns: f.end,
                });
            }
            c.update_state();
        }
    }

    /// The frames received so far, in the order they arrived.
    pub fn take_deliveries(&mut self) -> std::collections::vec_deque::Drain<'_, Delivery> {
        self.deliveries.drain(..)
    }

    /// Frames waiting in controller `c`'s Tx buffers.
    pub fn pending(&self, c: usize) -> usize {
        self.controllers.get(c).map_or(0, |x| x.queue.len())
    }

    /// Controller `c`'s counters.
    pub fn stats(&self, c: usize) -> ControllerStats {
        self.controllers.get(c).map(|x| x.stats).unwrap_or_default()
    }

    /// Controller `c`'s error counters (TEC, REC) and state.
    pub fn error_state(&self, c: usize) -> (u16, u16, ErrorState) {
        self.controllers
            .get(c)
            .map_or((0, 0, ErrorState::BusOff), |x| (x.tec, x.rec, x.state))
    }

    /// Every frame the bus carried (while the timeline is kept).
    pub fn timeline(&self) -> &[BusEvent] {
        &self.timeline
    }

    /// Takes the timeline so far (the model keeps recording).
    pub fn take_timeline(&mut self) -> Vec<BusEvent> {
        std::mem::take(&mut self.timeline)
    }

    /// The configuration.
    pub fn config(&self) -> &BusConfig {
        &self.cfg
    }
}
