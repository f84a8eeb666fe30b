//! The nodes' CAN port: SocketCAN FD (vcan0, can0) or the shared-memory bus (iceoryx2, for
//! machines without SocketCAN), with blocking receives and the receive-side fault layer.

use std::time::{Duration, Instant};

use firmware::node::FrameFormat;
use host_sim::ipc::names::event;
use host_sim::ipc::ports::{Ipc, Pub, Sub, err, pubsub};
use host_sim::ipc::{RunIpc, Service};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shared_model::wire::Frame;

use super::spec::{BusFaults, CanSpec};
use crate::bus::faults::{Slot, slot_of};
use crate::bus::socketcan::SocketCanTransport;
use crate::bus::{BusFrame, FdTransport, TransportError};

/// One frame on the shared-memory bus.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("hil::nodes::ShmFrame")]
pub struct ShmFrame {
    /// Sender (process index).
    pub from: u32,
    /// Identifier (11 or 29 bits).
    pub id: u32,
    /// Data length.
    pub len: u32,
    /// Kind: bit 0 a 29-bit identifier; bits 1..=2 the format (0 FD with BRS, 1 FD without, 2
    /// classic, 3 remote).
    pub flags: u32,
    /// Data.
    pub data: [u8; 64],
}

impl ShmFrame {
    fn of(from: u32, f: &BusFrame) -> Self {
        let format = match f.format {
            FrameFormat::Fd { brs: true } => 0,
            FrameFormat::Fd { brs: false } => 1,
            FrameFormat::Classic => 2,
            FrameFormat::Remote | FrameFormat::Error => 3,
        };
        Self {
            from,
            id: f.id,
            len: u32::from(f.len),
            flags: u32::from(f.extended) | (format << 1),
            data: f.data,
        }
    }

    fn frame(&self) -> BusFrame {
        let format = match (self.flags >> 1) & 3 {
            0 => FrameFormat::Fd { brs: true },
            1 => FrameFormat::Fd { brs: false },
            2 => FrameFormat::Classic,
            _ => FrameFormat::Remote,
        };
        let len = usize::try_from(self.len).unwrap_or(0).min(64);
        BusFrame::raw(self.id, self.flags & 1 != 0, format, &self.data[..len])
    }
}

/// Which frames a port takes: the master's (a joint node), the joints' (the master), or all (a
/// monitor). SocketCAN filters in the kernel (`CAN_RAW_FILTER`, like a controller's acceptance
/// filter); the shared-memory bus has one service per direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Listen {
    /// SYNC, master emergency, command and gains frames, parameter requests, master heartbeat.
    MasterFrames,
    /// State replies, joint emergencies, parameter responses and heartbeats.
    JointFrames,
    /// Everything.
    All,
}

impl Listen {
    /// The (id, mask) acceptance filters.
    pub fn filters(self) -> Vec<(u32, u32)> {
        use shared_model::wire::id::{
            COMMAND_BASE, EMCY_BASE, GAINS_BASE, HEARTBEAT_BASE, PARAM_REQUEST_BASE, PARAM_RESPONSE_BASE, STATE_BASE,
            SYNC_ID,
        };
        let exact = 0x7FF;
        let group = 0x7F0;
        match self {
            Listen::MasterFrames => vec![
                (u32::from(SYNC_ID), exact),
                (u32::from(EMCY_BASE), exact),
                (u32::from(COMMAND_BASE), group),
                (u32::from(GAINS_BASE), group),
                (u32::from(PARAM_REQUEST_BASE), group),
                (u32::from(HEARTBEAT_BASE), exact),
            ],
            Listen::JointFrames => vec![
                (u32::from(STATE_BASE), group),
                (u32::from(EMCY_BASE), group),
                (u32::from(PARAM_RESPONSE_BASE), group),
                (u32::from(HEARTBEAT_BASE), group),
            ],
            Listen::All => vec![(0, 0)],
        }
    }
}

struct Direction {
    publisher: Pub<ShmFrame>,
    notifier: Notifier<Ipc>,
}

struct Inbox {
    subscriber: Sub<ShmFrame>,
    listener: Listener<Ipc>,
}

/// An endpoint on the shared-memory bus: master frames on one service, joint frames on another;
/// every frame reaches every endpoint listening to its direction, in order.
pub struct ShmBus {
    me: u32,
    down_tx: Direction,
    up_tx: Direction,
    inboxes: Vec<Inbox>,
    down: bool,
}

impl ShmBus {
    /// Opens the run's bus for process `me` on `node`, taking the frames `listen` selects.
    pub fn open(node: &Node<Ipc>, run: &RunIpc, me: u32, listen: Listen) -> Result<Self, String> {
        let dir = |svc: Service, wake: Service| -> Result<(Direction, Inbox), String> {
            let ps = pubsub::<ShmFrame>(node, run, svc)?;
            let ev = host_sim::ipc::ports::event(node, run, wake)?;
            Ok((
                Direction {
                    publisher: ps.publisher_builder().create().map_err(err("bus publisher"))?,
                    notifier: ev.notifier_builder().create().map_err(err("bus notifier"))?,
                },
                Inbox {
                    subscriber: ps.subscriber_builder().create().map_err(err("bus subscriber"))?,
                    listener: ev.listener_builder().create().map_err(err("bus listener"))?,
                },
            ))
        };
        let (down_tx, down_rx) = dir(Service::ShmBus, Service::BusWake)?;
        let (up_tx, up_rx) = dir(Service::ShmBusUp, Service::BusWakeUp)?;
        let inboxes = match listen {
            Listen::MasterFrames => vec![down_rx],
            Listen::JointFrames => vec![up_rx],
            Listen::All => vec![down_rx, up_rx],
        };
        Ok(Self {
            me,
            down_tx,
            up_tx,
            inboxes,
            down: false,
        })
    }
}

/// The CAN port of a node.
pub enum CanPort {
    /// SocketCAN FD.
    Socket(SocketCanTransport),
    /// The shared-memory bus.
    Shm(Box<ShmBus>),
}

fn down_error() -> TransportError {
    TransportError::Io {
        context: "shared-memory bus: interface down (ENETDOWN)".into(),
        source: std::io::Error::from_raw_os_error(nix::libc::ENETDOWN),
    }
}

impl CanPort {
    /// Opens the port `spec` for process `me`, taking the frames `listen` selects.
    pub fn open(spec: &CanSpec, node: &Node<Ipc>, run: &RunIpc, me: u32, listen: Listen) -> Result<Self, String> {
        match spec {
            CanSpec::SocketCan { iface } => {
                let t = SocketCanTransport::open(iface).map_err(|e| format!("{e} (is {iface} up? see docs/hil.md)"))?;
                if listen != Listen::All {
                    t.set_filters(&listen.filters()).map_err(|e| e.to_string())?;
                }
                Ok(CanPort::Socket(t))
            }
            CanSpec::Shm => ShmBus::open(node, run, me, listen).map(|b| CanPort::Shm(Box::new(b))),
        }
    }

    /// Takes the shared-memory bus down or up (the supervisor's "interface down" fault there).
    pub fn set_down(&mut self, down: bool) {
        if let CanPort::Shm(b) = self {
            b.down = down;
        }
    }

    /// Sends one protocol frame, retrying a full queue for up to 50 ms.
    pub fn send(&mut self, f: &Frame) -> Result<(), TransportError> {
        self.send_any(&BusFrame::fd(f))
    }

    /// Sends any frame (a tool injecting foreign traffic; the nodes send protocol frames).
    pub fn send_any(&mut self, f: &BusFrame) -> Result<(), TransportError> {
        match self {
            CanPort::Socket(s) => {
                let deadline = Instant::now() + Duration::from_millis(50);
                loop {
                    let sent = match f.protocol() {
                        Some(p) => s.send(&p),
                        None => s.send_raw(f),
                    };
                    match sent {
                        Err(TransportError::WouldBlock) if Instant::now() < deadline => {
                            std::thread::sleep(Duration::from_micros(50));
                        }
                        other => return other,
                    }
                }
            }
            CanPort::Shm(b) => {
                if b.down {
                    return Err(down_error());
                }
                let bf = ShmFrame::of(b.me, f);
                let tx = if crate::bus::faults::is_master_frame(f.id) {
                    &b.down_tx
                } else {
                    &b.up_tx
                };
                tx.publisher.send_copy(bf).map_err(|e| TransportError::Io {
                    context: format!("shared-memory bus send: {e:?}"),
                    source: std::io::Error::other("iceoryx2"),
                })?;
                let _ = tx.notifier.notify_with_custom_event_id(EventId::new(event::BUS));
                Ok(())
            }
        }
    }

    /// The next frame of any kind, waiting at most `timeout` (zero: do not wait).
    pub fn recv(&mut self, timeout: Duration) -> Result<Option<BusFrame>, TransportError> {
        match self {
            CanPort::Socket(s) => {
                if timeout.is_zero() {
                    s.try_recv().map(|r| r.map(|r| r.frame))
                } else {
                    s.recv_timeout(timeout).map(|r| r.map(|r| r.frame))
                }
            }
            CanPort::Shm(b) => {
                let deadline = Instant::now() + timeout;
                loop {
                    if b.down {
                        return Err(down_error());
                    }
                    for inbox in &b.inboxes {
                        while let Ok(Some(s)) = inbox.subscriber.receive() {
                            if s.from != b.me {
                                return Ok(Some(s.frame()));
                            }
                        }
                    }
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        return Ok(None);
                    }
                    // One direction: block on its event; both (a monitor): poll both briefly.
                    match b.inboxes.as_slice() {
                        [one] => {
                            let _ = one.listener.timed_wait(|_| {}, left);
                        }
                        many => {
                            for i in many {
                                let _ = i.listener.try_wait(|_| {});
                            }
                            std::thread::sleep(left.min(Duration::from_millis(1)));
                        }
                    }
                }
            }
        }
    }
}

/// Counts of what the fault layer did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FaultCounts {
    /// Frames that passed the layer untouched.
    pub passed: u64,
    /// Frames lost.
    pub dropped: u64,
    /// Frames with a flipped bit.
    pub corrupted: u64,
    /// Frames delivered late.
    pub delayed: u64,
}

/// The receive-side fault layer: drop, corrupt or delay each frame with the configured
/// probabilities, drawn from one random stream per sender identifier (so the outcome does not
/// depend on how frames of different senders interleave).
pub struct RxFaults {
    cfg: BusFaults,
    receiver: u64,
    streams: Vec<(u16, Xoshiro256PlusPlus)>,
    delayed: Vec<(u64, BusFrame)>,
    /// What happened so far.
    pub counts: FaultCounts,
}

fn uniform(r: &mut Xoshiro256PlusPlus) -> f64 {
    (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

impl RxFaults {
    /// A layer for receiver `receiver` (its process index).
    pub fn new(cfg: BusFaults, receiver: u32) -> Self {
        Self {
            cfg,
            receiver: u64::from(receiver),
            streams: Vec::new(),
            delayed: Vec::new(),
            counts: FaultCounts::default(),
        }
    }

    fn stream(&mut self, id: u16) -> &mut Xoshiro256PlusPlus {
        let i = match self.streams.iter().position(|(k, _)| *k == id) {
            Some(i) => i,
            None => {
                let seed = self.cfg.seed ^ (self.receiver << 32) ^ (u64::from(id) << 8) ^ 0x9E37_79B9_7F4A_7C15;
                self.streams.push((id, Xoshiro256PlusPlus::seed_from_u64(seed)));
                self.streams.len() - 1
            }
        };
        &mut self.streams[i].1
    }

    /// Passes a received frame through the layer at receiver time `now_us` (sim time `t_s`):
    /// `Some` to handle it now, `None` if it was lost or is held back.
    pub fn filter(&mut self, now_us: u64, t_s: f64, f: BusFrame) -> Option<BusFrame> {
        self.filter_tagged(now_us, t_s, f).0
    }

    /// [`Self::filter`], also saying which lockstep slot the layer took (dropped, corrupted or
    /// held back) from the receiver: a lockstep driver that waits for SYNC or for the states of
    /// a cycle counts that slot as arrived, as the frame was on the wire (the layer models
    /// what happens to it after).
    pub fn filter_tagged(&mut self, now_us: u64, t_s: f64, f: BusFrame) -> (Option<BusFrame>, Option<Slot>) {
        let slot = slot_of(f.id);
        let out = self.apply(now_us, t_s, f);
        let touched = out.as_ref().is_none_or(|g| g.data != f.data);
        (out, touched.then_some(slot))
    }

    fn apply(&mut self, now_us: u64, t_s: f64, f: BusFrame) -> Option<BusFrame> {
        let c = self.cfg.clone();
        if !c.any() || t_s < c.from_s || t_s >= c.to_s {
            self.counts.passed += 1;
            return Some(f);
        }
        let r = self.stream(f.id as u16);
        let (u_drop, u_corrupt, u_delay, u_byte, u_bit) =
            (uniform(r), uniform(r), uniform(r), r.next_u64(), r.next_u64());
        if u_drop < c.drop_rate {
            self.counts.dropped += 1;
            return None;
        }
        let mut f = f;
        if u_corrupt < c.corrupt_rate && f.len > 0 {
            let byte = (u_byte % u64::from(f.len)) as usize;
            f.data[byte] ^= 1 << (u_bit % 8);
            self.counts.corrupted += 1;
        }
        if u_delay < c.delay_rate && c.delay_us > 0 {
            self.counts.delayed += 1;
            self.delayed.push((now_us + c.delay_us, f));
            return None;
        }
        self.counts.passed += 1;
        Some(f)
    }

    /// The held-back frames due at `now_us`, in the order they were held.
    pub fn due(&mut self, now_us: u64) -> Vec<BusFrame> {
        let (due, keep): (Vec<_>, Vec<_>) = self.delayed.drain(..).partition(|(t, _)| *t <= now_us);
        self.delayed = keep;
        due.into_iter().map(|(_, f)| f).collect()
    }
}
