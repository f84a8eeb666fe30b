//! The master's side of the parameter service, for `hil bus param`: one request to a joint, its
//! response (matched by node and sequence number), with a timeout. The joint's side is
//! `firmware::link::params`.

use std::time::{Duration, Instant};

use shared_model::wire::param::ParamInfo;
use shared_model::wire::{Frame, Message, ParamId, ParamOp, ParamRequest, ParamResponse, decode};

use super::{FdTransport, TransportError};

/// A parameter by name (case-insensitive, as in `ParamId::DEFINED`) or by number (`0x0100`,
/// `256`).
pub fn parse_param(s: &str) -> Option<ParamId> {
    if let Some(p) = ParamId::DEFINED.iter().find(|p| p.name.eq_ignore_ascii_case(s)) {
        return Some(p.id);
    }
    let n = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u16::from_str_radix(hex, 16).ok()?,
        None => s.parse().ok()?,
    };
    Some(ParamId(n))
}

/// The request frame to joint `node`.
pub fn request_frame(node: u8, req: &ParamRequest) -> Frame {
    Message::ParamRequest { node, req: *req }.encode()
}

/// The response to `req` from joint `node` in a received frame, if it is one.
pub fn response_in(node: u8, req: &ParamRequest, id: u16, payload: &[u8]) -> Option<ParamResponse> {
    match decode(id, payload) {
        Ok(Message::ParamResponse { node: n, resp }) if n == node && resp.seq == req.seq && resp.param == req.param => {
            Some(resp)
        }
        _ => None,
    }
}

/// Why a request got no response.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The transport failed.
    #[error("bus: {0}")]
    Bus(#[from] TransportError),
    /// Nothing came back in time.
    #[error("joint {node} did not answer within {timeout:?} (is it on the bus, with this node id?)")]
    Timeout {
        /// The joint asked.
        node: u8,
        /// How long we waited.
        timeout: Duration,
    },
}

/// Sends `req` to joint `node` and waits up to `timeout` for its response (other traffic is
/// skipped).
pub fn request(
    bus: &mut impl FdTransport,
    node: u8,
    req: &ParamRequest,
    timeout: Duration,
) -> Result<ParamResponse, ParamError> {
    bus.send(&request_frame(node, req))?;
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        match bus.try_recv()? {
            Some(rx) => {
                if let Some(f) = rx.frame.protocol()
                    && let Some(resp) = response_in(node, req, f.id, f.payload())
                {
                    return Ok(resp);
                }
            }
            None => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    Err(ParamError::Timeout { node, timeout })
}

/// One line for a response: `NAME = value unit (status)`.
pub fn describe(resp: &ParamResponse) -> String {
    let info: Option<&ParamInfo> = resp.param.info();
    let name = info.map_or_else(|| format!("0x{:04X}", resp.param.0), |p| p.name.to_string());
    let unit = info.map_or("", |p| p.unit);
    let op = match resp.op {
        ParamOp::Read => "read",
        ParamOp::Write => "write",
        ParamOp::Save => "save",
    };
    format!("{name} = {} {unit} ({op}: {})", resp.value, resp.status.name())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_model::wire::ParamStatus;

    #[test]
    fn parameters_parse_by_name_and_number() {
        assert_eq!(parse_param("watchdog_time"), Some(ParamId::WATCHDOG_TIME));
        assert_eq!(parse_param("0x0400"), Some(ParamId::WATCHDOG_TIME));
        assert_eq!(parse_param("1024"), Some(ParamId::WATCHDOG_TIME));
        assert_eq!(
            parse_param("0x1234"),
            Some(ParamId(0x1234)),
            "unknown numbers go to the node"
        );
        assert_eq!(parse_param("NO_SUCH_PARAM"), None);
    }

    #[test]
    fn only_the_matching_response_is_taken() {
        let req = ParamRequest {
            seq: 7,
            op: ParamOp::Read,
            param: ParamId::HOLD_TIME,
            value: 0.0,
        };
        let resp = |node, seq| {
            Message::ParamResponse {
                node,
                resp: ParamResponse {
                    seq,
                    op: ParamOp::Read,
                    status: ParamStatus::Ok,
                    param: ParamId::HOLD_TIME,
                    value: 0.5,
                },
            }
            .encode()
        };
        let ok = resp(3, 7);
        assert_eq!(response_in(3, &req, ok.id, ok.payload()).map(|r| r.value), Some(0.5));
        let other_node = resp(4, 7);
        assert!(response_in(3, &req, other_node.id, other_node.payload()).is_none());
        let old = resp(3, 6);
        assert!(response_in(3, &req, old.id, old.payload()).is_none());
        let f = request_frame(3, &req);
        assert_eq!(f.id, 0x603);
    }
}
