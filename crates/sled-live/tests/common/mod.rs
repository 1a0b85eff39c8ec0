//! A Foxglove WebSocket client for the tests (tungstenite): connect offering the
//! subprotocol, read the server's messages. Socket reads block with a timeout that only
//! bounds a broken test; nothing waits on the clock.
#![allow(clippy::unwrap_used, dead_code)]

use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use serde_json::Value;
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// The bound on any one read: a test that fails, fails within it.
pub const READ_BOUND: Duration = Duration::from_secs(60);

pub type Client = WebSocket<TcpStream>;

/// Connects offering `foxglove.websocket.v1`; the subprotocol the server selected.
pub fn connect(addr: SocketAddr) -> (Client, Option<String>) {
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static("foxglove.websocket.v1"),
    );
    let stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(READ_BOUND)).unwrap();
    let (ws, resp) = tungstenite::client(req, stream).unwrap();
    let proto = resp
        .headers()
        .get("Sec-WebSocket-Protocol")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    (ws, proto)
}

/// What the server sent.
#[derive(Debug)]
pub enum Got {
    Json(Value),
    /// Message Data: subscription id, log time, payload.
    Data(u32, u64, Vec<u8>),
    Closed,
}

/// The next message from the server (pings and pongs skipped).
pub fn next(ws: &mut Client) -> Got {
    loop {
        match ws.read() {
            Ok(Message::Text(t)) => return Got::Json(serde_json::from_str(t.as_str()).unwrap()),
            Ok(Message::Binary(b)) => {
                assert!(b.len() >= 13, "a Message Data frame of {} bytes", b.len());
                assert_eq!(b[0], 0x01, "opcode");
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                return Got::Data(sub, t, b[13..].to_vec());
            }
            Ok(Message::Close(_)) => return Got::Closed,
            Ok(_) => continue,
            Err(
                tungstenite::Error::ConnectionClosed
                | tungstenite::Error::AlreadyClosed
                | tungstenite::Error::Protocol(_),
            ) => return Got::Closed,
            Err(e) => panic!("reading from the live view: {e}"),
        }
    }
}

/// The next JSON message, which must have this `op`.
pub fn next_op(ws: &mut Client, op: &str) -> Value {
    match next(ws) {
        Got::Json(v) if v["op"] == op => v,
        other => panic!("expected {op}, got {other:?}"),
    }
}

pub fn send(ws: &mut Client, v: &Value) {
    ws.send(Message::text(v.to_string())).unwrap();
}
