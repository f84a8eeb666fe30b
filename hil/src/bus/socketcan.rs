//! SocketCAN FD transport (Linux): any CAN interface, virtual (vcan0) or real (can0).
//!
//! The interface must exist and be up with CAN FD enabled (`ip link set vcan0 mtu 72`; on real
//! hardware `ip link set can0 type can bitrate 1000000 dbitrate 5000000 fd on`).
//! `scripts/vcan-vm` provides vcan0 on machines whose kernel lacks CAN.

use std::io;
use std::os::fd::{AsFd, AsRawFd};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use embedded_can::{ExtendedId, Id, StandardId};
use firmware::node::FrameFormat;
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use nix::sys::socket::{ControlMessageOwned, MsgFlags, recvmsg};
use socketcan::id::FdFlags;
use socketcan::{
    CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, CanRemoteFrame, EmbeddedFrame, Socket, SocketOptions,
};

use super::{BusFrame, FdTransport, Frame, RxFrame, TransportError};

/// A CAN FD raw socket bound to one interface, non-blocking, with kernel receive timestamps.
pub struct SocketCanTransport {
    sock: CanFdSocket,
    iface: String,
    dropped: u32,
}

fn io_err(context: impl Into<String>) -> impl FnOnce(io::Error) -> TransportError {
    let context = context.into();
    move |source| TransportError::Io { context, source }
}

impl SocketCanTransport {
    /// Opens `iface` (e.g. "vcan0"). Fails with the OS error if the interface does not exist or
    /// the kernel has no CAN (errno 19 / 97).
    pub fn open(iface: &str) -> Result<Self, TransportError> {
        let sock = CanFdSocket::open(iface).map_err(io_err(format!("open CAN FD socket on {iface}")))?;
        sock.set_nonblocking(true).map_err(io_err("set non-blocking"))?;
        sock.set_recv_timestamp(true)
            .map_err(io_err("enable receive timestamps"))?;
        nix::sys::socket::setsockopt(&sock, nix::sys::socket::sockopt::RxqOvfl, &1).map_err(|e| {
            TransportError::Io {
                context: "enable the drop counter (SO_RXQ_OVFL)".into(),
                source: io::Error::from(e),
            }
        })?;
        Ok(SocketCanTransport {
            sock,
            iface: iface.to_string(),
            dropped: 0,
        })
    }

    /// The interface name.
    pub fn iface(&self) -> &str {
        &self.iface
    }

    /// Frames the kernel dropped for this socket because its receive queue was full (this
    /// reader did not keep up), as of the last frame read.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// Receive only frames whose identifier matches one of the (id, mask) pairs
    /// (`received & mask == id & mask`), filtered in the kernel like a controller's acceptance
    /// filter; an empty list receives nothing.
    pub fn set_filters(&self, filters: &[(u32, u32)]) -> Result<(), TransportError> {
        let f: Vec<socketcan::CanFilter> = filters
            .iter()
            .map(|&(id, mask)| socketcan::CanFilter::new(id, mask))
            .collect();
        self.sock.set_filters(&f).map_err(io_err("set CAN_RAW_FILTER"))
    }

    /// Also receive the frames this socket sends (off by default, like any other CAN node).
    pub fn set_receive_own(&self, on: bool) -> Result<(), TransportError> {
        self.sock
            .set_recv_own_msgs(on)
            .map_err(io_err("set CAN_RAW_RECV_OWN_MSGS"))
    }

    /// Waits until a frame can be read or `timeout` passes; true if one can be read.
    pub fn wait_readable(&self, timeout: Duration) -> Result<bool, TransportError> {
        let ms = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
        let mut fds = [PollFd::new(self.sock.as_raw_socket().as_fd(), PollFlags::POLLIN)];
        match poll(&mut fds, PollTimeout::from(ms)) {
            Ok(n) => Ok(n > 0),
            Err(nix::errno::Errno::EINTR) => Ok(false),
            Err(e) => Err(TransportError::Io {
                context: "poll".into(),
                source: io::Error::from(e),
            }),
        }
    }

    /// Receives the next frame, waiting at most `timeout`.
    pub fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<RxFrame>, TransportError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(f) = self.try_recv()? {
                return Ok(Some(f));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.wait_readable(left.max(Duration::from_millis(1)))?;
        }
    }
}

fn micros_since_epoch(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_micros()).unwrap_or(u64::MAX))
}

impl FdTransport for SocketCanTransport {
    fn send(&mut self, frame: &Frame) -> Result<(), TransportError> {
        let id = StandardId::new(frame.id).ok_or_else(|| TransportError::NotData(format!("id 0x{:X}", frame.id)))?;
        let f = CanFdFrame::with_flags(id, frame.payload(), FdFlags::BRS | FdFlags::FDF)
            .ok_or_else(|| TransportError::NotData(format!("{} data bytes", frame.len)))?;
        match self.sock.write_frame(&f) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::WouldBlock || e.raw_os_error() == Some(nix::libc::ENOBUFS) => {
                Err(TransportError::WouldBlock)
            }
            Err(e) => Err(TransportError::Io {
                context: format!("send on {}", self.iface),
                source: e,
            }),
        }
    }

    fn try_recv(&mut self) -> Result<Option<RxFrame>, TransportError> {
        // recvmsg with the kernel's receive timestamp and the socket's drop counter
        // (SO_RXQ_OVFL): every kind of frame is delivered, for the node to refuse.
        let mut buf = [0u8; CANFD_MTU];
        let mut cmsg = nix::cmsg_space!(nix::sys::time::TimeVal, u32);
        let fd = self.sock.as_raw_fd();
        let (n, ts, drops) = {
            let mut iov = [std::io::IoSliceMut::new(&mut buf)];
            let msg = match recvmsg::<()>(fd, &mut iov, Some(&mut cmsg), MsgFlags::MSG_DONTWAIT) {
                Ok(m) => m,
                Err(nix::errno::Errno::EAGAIN | nix::errno::Errno::EINTR) => return Ok(None),
                Err(e) => {
                    return Err(TransportError::Io {
                        context: format!("receive on {}", self.iface),
                        source: io::Error::from(e),
                    });
                }
            };
            let (mut ts, mut drops) = (None, None);
            if let Ok(cmsgs) = msg.cmsgs() {
                for c in cmsgs {
                    match c {
                        ControlMessageOwned::ScmTimestamp(tv) => {
                            ts = Some(tv.tv_sec() as u64 * 1_000_000 + tv.tv_usec() as u64);
                        }
                        ControlMessageOwned::RxqOvfl(d) => drops = Some(d),
                        _ => {}
                    }
                }
            }
            (msg.bytes, ts, drops)
        };
        if let Some(d) = drops {
            self.dropped = self.dropped.max(d);
        }
        let Some(frame) = parse_raw(&buf[..n]) else {
            return Err(TransportError::NotData(format!("{n}-byte read")));
        };
        Ok(Some(RxFrame {
            frame,
            timestamp_us: ts.unwrap_or_else(|| micros_since_epoch(SystemTime::now())),
        }))
    }
}

/// A `struct canfd_frame` (72 bytes) or `struct can_frame` (16 bytes) as the kernel delivers it.
fn parse_raw(b: &[u8]) -> Option<BusFrame> {
    const EFF: u32 = 0x8000_0000;
    const RTR: u32 = 0x4000_0000;
    const ERR: u32 = 0x2000_0000;
    const CANFD_BRS: u8 = 0x01;
    let word = u32::from_ne_bytes(b.get(..4)?.try_into().ok()?);
    let extended = word & EFF != 0;
    let id = if extended { word & 0x1FFF_FFFF } else { word & 0x7FF };
    let len = usize::from(*b.get(4)?);
    let format = if word & ERR != 0 {
        FrameFormat::Error
    } else if b.len() == CANFD_MTU {
        FrameFormat::Fd {
            brs: b.get(5).is_some_and(|f| f & CANFD_BRS != 0),
        }
    } else if word & RTR != 0 {
        FrameFormat::Remote
    } else {
        FrameFormat::Classic
    };
    let data = b.get(8..8 + len.min(b.len().saturating_sub(8)))?;
    Some(BusFrame::raw(id, extended, format, data))
}

/// `sizeof(struct canfd_frame)`.
const CANFD_MTU: usize = 72;

impl SocketCanTransport {
    /// Sends any data or remote frame (FD or classic, 11- or 29-bit identifier): for tools that
    /// inject foreign traffic (`hil bus inject`). An error frame cannot be sent.
    pub fn send_raw(&mut self, f: &BusFrame) -> Result<(), TransportError> {
        let id: Id = if f.extended {
            ExtendedId::new(f.id)
                .map(Id::Extended)
                .ok_or_else(|| TransportError::NotData(format!("extended id 0x{:X}", f.id)))?
        } else {
            u16::try_from(f.id)
                .ok()
                .and_then(StandardId::new)
                .map(Id::Standard)
                .ok_or_else(|| TransportError::NotData(format!("id 0x{:X}", f.id)))?
        };
        let bad = |what: &str| TransportError::NotData(format!("{what} {:?}", f.format));
        let any: CanAnyFrame = match f.format {
            FrameFormat::Fd { brs } => {
                let flags = if brs { FdFlags::BRS | FdFlags::FDF } else { FdFlags::FDF };
                CanAnyFrame::Fd(CanFdFrame::with_flags(id, f.payload(), flags).ok_or_else(|| bad("FD frame"))?)
            }
            FrameFormat::Classic => {
                CanAnyFrame::Normal(CanDataFrame::new(id, f.payload()).ok_or_else(|| bad("classic frame"))?)
            }
            FrameFormat::Remote => {
                CanAnyFrame::Remote(CanRemoteFrame::new_remote(id, 0).ok_or_else(|| bad("remote frame"))?)
            }
            FrameFormat::Error => return Err(bad("cannot send an error frame:")),
        };
        self.sock.write_frame(&any).map_err(|e| TransportError::Io {
            context: format!("send on {}", self.iface),
            source: e,
        })
    }
}
