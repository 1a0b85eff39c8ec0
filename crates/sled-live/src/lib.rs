//! The live view: a Foxglove WebSocket server (`foxglove.websocket.v1`) that publishes what
//! a shot's record writes — the same topics, schemas and encoded messages as the MCAP file —
//! so Foxglove shows the pre-shot checks and the shot as they happen.
//!
//! - [`LiveServer`] is the record's tap ([`sled_record::RecordTap`]): give it to the recorder
//!   (`RecordOptions::tap`, or `sled_host::runner::RunOptions::live`). It is called on the
//!   recorder's writer thread, after each message is in the file, and never blocks it: a
//!   message the server cannot take at once is dropped and counted ([`LiveStats::dropped`]).
//!   The control thread never meets it.
//! - Publish-only: the server advertises no capability (no client publishing, parameters,
//!   services, assets); a client that sends anything but a subscription is sent an error
//!   status and disconnected, and the server goes on ([`protocol::parse_text`]).
//! - A client that connects late is advertised every channel and replayed each subscribed
//!   channel's messages so far (bounded, [`LiveOptions::history_bytes`]): [`hub`].
//! - [`EventFeed`] publishes plain log lines (the mock rig, which has no record).
//!
//! The parts: [`protocol`] (the wire format, pure), [`hub`] (channels, history,
//! subscriptions, pure) and `server` (the threads and sockets).

pub mod hub;
pub mod protocol;
mod server;

use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use sled_record::{RecordTap, TapTopic};

use hub::Event;
use server::{Counters, HubMsg, Threads};

/// Where the live view listens unless told otherwise: loopback only, Foxglove's usual port.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// What the live view can fail at (all before the shot: binding, starting its threads).
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("--live {text:?}: {detail}")]
    Address { text: String, detail: String },
    #[error("the live view cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    #[error("the live view cannot start its thread {name}: {source}")]
    Thread {
        name: String,
        #[source]
        source: std::io::Error,
    },
}

pub type Result<T, E = LiveError> = std::result::Result<T, E>;

/// How the live view runs.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// The server's name in its Server Info.
    pub name: String,
    /// Payload bytes kept for late subscribers (a shot's record is megabytes,
    /// docs/performance.md); 0: none.
    pub history_bytes: usize,
    /// Messages that may wait for the hub before the tap drops new ones.
    pub tap_capacity: usize,
    /// Messages that may wait for one client before it is disconnected as too slow.
    pub client_queue: usize,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            name: format!("sledctl {}", env!("CARGO_PKG_VERSION")),
            history_bytes: 64 << 20,
            tap_capacity: 1 << 16,
            client_queue: 1 << 14,
        }
    }
}

/// What the live view has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Clients connected now.
    pub clients: usize,
    /// Messages the record offered.
    pub messages: u64,
    /// Of those, dropped because the server was behind (the record has them all).
    pub dropped: u64,
    /// Clients disconnected for being too slow.
    pub slow_clients_dropped: u64,
    /// Client messages refused (commands, anything but subscriptions).
    pub commands_refused: u64,
}

/// The live view's server; the record's tap. Stops (and disconnects every client) when the
/// last handle to it goes.
#[derive(Debug)]
pub struct LiveServer {
    addr: SocketAddr,
    tap_capacity: usize,
    counters: Arc<Counters>,
    threads: Threads,
}

impl std::fmt::Debug for Threads {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Threads").finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Listens on `addr` (port 0: the OS picks one, [`LiveServer::local_addr`] says which).
    pub fn start(addr: SocketAddr, opts: LiveOptions) -> Result<Arc<LiveServer>> {
        let counters = Arc::new(Counters::default());
        let (bound, threads) = server::start(addr, &opts, counters.clone())?;
        Ok(Arc::new(LiveServer {
            addr: bound,
            tap_capacity: opts.tap_capacity.max(1),
            counters,
            threads,
        }))
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The URL a Foxglove client opens (`ws://127.0.0.1:8765`).
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    pub fn stats(&self) -> LiveStats {
        self.counters.stats()
    }

    fn send(&self, event: Event) {
        let _ = self.threads.hub.send(HubMsg::Event(event));
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.threads.stop(self.addr);
    }
}

impl RecordTap for LiveServer {
    fn begin(&self, record_id: &str) {
        self.send(Event::Begin {
            record_id: record_id.to_string(),
        });
    }

    fn topic(&self, topic: &TapTopic<'_>) {
        self.send(Event::Topic {
            record_channel: topic.channel_id,
            channel: protocol::Channel::from_record(0, topic),
        });
    }

    fn message(&self, channel_id: u16, log_time_ns: u64, data: &[u8]) {
        let c = &self.counters;
        c.messages.fetch_add(1, Ordering::Relaxed);
        // Bounded by a count, not by the channel: an unbounded send never blocks the writer,
        // and topic definitions on the same channel are never dropped.
        if c.waiting.fetch_add(1, Ordering::AcqRel) >= self.tap_capacity {
            c.waiting.fetch_sub(1, Ordering::AcqRel);
            c.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let sent = self.threads.hub.send(HubMsg::Event(Event::Message {
            record_channel: channel_id,
            log_time_ns,
            payload: data.into(),
        }));
        if sent.is_err() {
            c.waiting.fetch_sub(1, Ordering::AcqRel);
        }
    }

    fn end(&self) {
        self.send(Event::End);
    }
}

/// `--live [ADDR]`: `host:port` (a name resolves to its first address), or a bare port on
/// loopback.
pub fn parse_addr(text: &str) -> Result<SocketAddr> {
    let err = |detail: String| LiveError::Address {
        text: text.to_string(),
        detail,
    };
    let t = text.trim();
    if let Ok(port) = t.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    t.to_socket_addrs()
        .map_err(|e| err(format!("expected HOST:PORT, e.g. {DEFAULT_ADDR} ({e})")))?
        .next()
        .ok_or_else(|| err("the name has no address".into()))
}

/// Log lines on one topic of the live view, for a process without a record (the mock rig):
/// each line a `foxglove.Log` message in the record's own JSON encoding and schema.
#[derive(Debug)]
pub struct EventFeed {
    server: Arc<LiveServer>,
    buf: Vec<u8>,
}

/// The feed's channel id on the tap (it is the only record of its server).
const FEED_CHANNEL: u16 = 1;

impl EventFeed {
    /// Advertises `topic` on `server` as one record named `record_id`.
    pub fn new(server: Arc<LiveServer>, record_id: &str, topic: &str) -> EventFeed {
        let schema = sled_record::encode::log_schema();
        server.begin(record_id);
        server.topic(&TapTopic {
            channel_id: FEED_CHANNEL,
            topic,
            encoding: "json",
            schema_name: "foxglove.Log",
            schema_encoding: "jsonschema",
            schema: schema.as_bytes(),
        });
        EventFeed {
            server,
            buf: Vec::new(),
        }
    }

    /// Publishes one line at `t_ns` (ns since the Unix epoch).
    pub fn publish(&mut self, t_ns: u64, level: sled_record::Level, source: &str, text: &str) {
        sled_record::encode::log(&mut self.buf, t_ns, level, source, text);
        self.server.message(FEED_CHANNEL, t_ns, &self.buf);
    }
}

/// Nanoseconds since the Unix epoch now (an [`EventFeed`]'s log time).
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_address_is_host_port_or_a_port_on_loopback() {
        assert_eq!(
            parse_addr("9000").ok(),
            Some(SocketAddr::from(([127, 0, 0, 1], 9000)))
        );
        assert_eq!(
            parse_addr(DEFAULT_ADDR).ok(),
            Some(SocketAddr::from(([127, 0, 0, 1], 8765)))
        );
        let e = parse_addr("nowhere").err().map(|e| e.to_string());
        assert!(
            e.as_deref()
                .is_some_and(|e| e.starts_with("--live \"nowhere\": expected HOST:PORT")),
            "{e:?}"
        );
    }
}
