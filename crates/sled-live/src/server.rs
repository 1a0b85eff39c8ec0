//! The server's threads: one accepting connections, one per client (the WebSocket
//! handshake, then writing what the hub sends it and reading what the client says), and the
//! hub's ([`crate::hub::Hub`]), fed by the record's tap and the clients over one channel.
//!
//! Nothing here can hold up the record's writer: the tap only counts and sends on an
//! unbounded channel, and drops a message (counted) once [`LiveOptions::tap_capacity`]
//! messages wait for the hub. The hub never waits on a client: a client whose queue is full
//! is disconnected (a Foxglove client reconnects and is replayed the history).

use std::collections::BTreeMap;
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

use crate::hub::{ClientId, Event, Hub, Out};
use crate::protocol::{self, ClientOp, Level};
use crate::{LiveError, LiveOptions, LiveStats, Result};

/// How long a client thread waits for the client between looks at its queue: the live
/// view's added latency at most, and the rate an idle client thread wakes at.
const CLIENT_POLL: Duration = Duration::from_millis(2);
/// The most time the handshake, or one write to a client, may take before it is dropped.
const CLIENT_IO_TIMEOUT: Duration = Duration::from_secs(5);

pub(crate) enum HubMsg {
    Event(Event),
    Join(ClientId, SyncSender<Out>),
    Stop,
}

#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub(crate) messages: AtomicU64,
    pub(crate) dropped: AtomicU64,
    pub(crate) waiting: AtomicUsize,
    pub(crate) clients: AtomicUsize,
    pub(crate) kicked: AtomicU64,
    pub(crate) refused: AtomicU64,
}

impl Counters {
    pub(crate) fn stats(&self) -> LiveStats {
        LiveStats {
            clients: self.clients.load(Ordering::Relaxed),
            messages: self.messages.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
            slow_clients_dropped: self.kicked.load(Ordering::Relaxed),
            commands_refused: self.refused.load(Ordering::Relaxed),
        }
    }
}

pub(crate) struct Threads {
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) hub: Sender<HubMsg>,
    pub(crate) handles: Arc<Mutex<Vec<JoinHandle<()>>>>,
}

/// Binds `addr` and starts the accepting and hub threads.
pub(crate) fn start(
    addr: SocketAddr,
    opts: &LiveOptions,
    counters: Arc<Counters>,
) -> Result<(SocketAddr, Threads)> {
    let listener = TcpListener::bind(addr).map_err(|e| LiveError::Bind { addr, source: e })?;
    let bound = listener
        .local_addr()
        .map_err(|e| LiveError::Bind { addr, source: e })?;
    let (hub_tx, hub_rx) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let handles = Arc::new(Mutex::new(Vec::new()));
    let session = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos().to_string())
        .unwrap_or_default();
    let hub = Hub::new(&opts.name, &session, opts.history_bytes);
    let queue = opts.client_queue.max(1);
    let c = counters.clone();
    let hub_thread = spawn("live-hub", move || hub_loop(hub, hub_rx, queue, &c))?;
    let accept = {
        let (stop, hub_tx, handles) = (stop.clone(), hub_tx.clone(), handles.clone());
        spawn("live-accept", move || {
            accept_loop(listener, &stop, &hub_tx, &handles, &counters, queue)
        })?
    };
    if let Ok(mut h) = handles.lock() {
        h.push(hub_thread);
        h.push(accept);
    }
    Ok((
        bound,
        Threads {
            stop,
            hub: hub_tx,
            handles,
        },
    ))
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|e| LiveError::Thread {
            name: name.into(),
            source: e,
        })
}

impl Threads {
    /// Stops every thread and waits for them: the accepting thread is woken by a connection
    /// of our own, each client thread sees the flag within [`CLIENT_POLL`].
    pub(crate) fn stop(&self, bound: SocketAddr) {
        self.stop.store(true, Ordering::Release);
        let _ = self.hub.send(HubMsg::Stop);
        let mut wake = bound;
        if wake.ip().is_unspecified() {
            wake.set_ip(match wake {
                SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
                SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
            });
        }
        let _ = TcpStream::connect_timeout(&wake, CLIENT_IO_TIMEOUT);
        // Client threads are added while the accepting thread runs: take until none is left.
        loop {
            let batch: Vec<JoinHandle<()>> = match self.handles.lock() {
                Ok(mut h) => h.drain(..).collect(),
                Err(_) => return,
            };
            if batch.is_empty() {
                return;
            }
            for h in batch {
                let _ = h.join();
            }
        }
    }
}

fn hub_loop(mut hub: Hub, rx: Receiver<HubMsg>, queue: usize, counters: &Counters) {
    let mut clients: BTreeMap<ClientId, SyncSender<Out>> = BTreeMap::new();
    while let Ok(msg) = rx.recv() {
        let event = match msg {
            HubMsg::Stop => break,
            HubMsg::Join(id, tx) => {
                clients.insert(id, tx);
                Event::Join { client: id }
            }
            HubMsg::Event(e) => {
                if matches!(e, Event::Message { .. }) {
                    counters.waiting.fetch_sub(1, Ordering::AcqRel);
                }
                if let Event::Leave { client } = &e {
                    clients.remove(client);
                }
                e
            }
        };
        let mut slow = Vec::new();
        for (client, out) in hub.handle(event) {
            let Some(tx) = clients.get(&client) else {
                continue;
            };
            match tx.try_send(out) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    slow.push(client)
                }
            }
        }
        for client in slow {
            // Dropping its sender tells the client thread to close the connection.
            if clients.remove(&client).is_some() {
                counters.kicked.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(
                    client,
                    queue,
                    "live view: a client too slow for the shot was disconnected"
                );
            }
            hub.handle(Event::Leave { client });
        }
        counters.clients.store(hub.clients(), Ordering::Relaxed);
    }
}

fn accept_loop(
    listener: TcpListener,
    stop: &Arc<AtomicBool>,
    hub: &Sender<HubMsg>,
    handles: &Arc<Mutex<Vec<JoinHandle<()>>>>,
    counters: &Arc<Counters>,
    queue: usize,
) {
    let mut next: ClientId = 1;
    for stream in listener.incoming() {
        if stop.load(Ordering::Acquire) {
            return;
        }
        let Ok(stream) = stream else { continue };
        let id = next;
        next += 1;
        let (stop, hub, counters) = (stop.clone(), hub.clone(), counters.clone());
        let thread = std::thread::Builder::new()
            .name(format!("live-client-{id}"))
            .spawn(move || client(id, stream, queue, &stop, &hub, &counters));
        match thread {
            Ok(h) => {
                if let Ok(mut all) = handles.lock() {
                    all.retain(|h| !h.is_finished());
                    all.push(h);
                }
            }
            Err(e) => tracing::warn!(error = %e, "live view: cannot start a client thread"),
        }
    }
}

/// The handshake's answer: the Foxglove subprotocol, or 400 for a client that does not
/// offer it.
#[allow(clippy::result_large_err)] // tungstenite's callback signature
fn select_subprotocol(
    req: &Request,
    mut resp: Response,
) -> std::result::Result<Response, ErrorResponse> {
    let offered = req
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == protocol::SUBPROTOCOL);
    if offered {
        resp.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            HeaderValue::from_static(protocol::SUBPROTOCOL),
        );
        Ok(resp)
    } else {
        let mut err = ErrorResponse::new(Some(format!(
            "the live view speaks only the {} subprotocol",
            protocol::SUBPROTOCOL
        )));
        *err.status_mut() = StatusCode::BAD_REQUEST;
        Err(err)
    }
}

fn client(
    id: ClientId,
    stream: TcpStream,
    queue: usize,
    stop: &AtomicBool,
    hub: &Sender<HubMsg>,
    counters: &Counters,
) {
    let peer = stream
        .peer_addr()
        .map(|a| a.to_string())
        .unwrap_or_default();
    if stream.set_read_timeout(Some(CLIENT_IO_TIMEOUT)).is_err()
        || stream.set_write_timeout(Some(CLIENT_IO_TIMEOUT)).is_err()
        || stream.set_nodelay(true).is_err()
    {
        return;
    }
    let mut ws = match tungstenite::accept_hdr(stream, select_subprotocol) {
        Ok(ws) => ws,
        Err(e) => {
            if !stop.load(Ordering::Acquire) {
                tracing::info!(%peer, error = %e, "live view: handshake refused");
            }
            return;
        }
    };
    if ws.get_ref().set_read_timeout(Some(CLIENT_POLL)).is_err() {
        return;
    }
    tracing::info!(%peer, client = id, "live view: client connected");
    let (tx, rx) = mpsc::sync_channel(queue);
    if hub.send(HubMsg::Join(id, tx)).is_err() {
        return;
    }
    let why = serve(id, &mut ws, &rx, stop, hub, counters);
    let _ = hub.send(HubMsg::Event(Event::Leave { client: id }));
    tracing::info!(%peer, client = id, why = %why, "live view: client gone");
}

/// Serves one client until it goes, is refused, is too slow or the server stops; why.
fn serve(
    id: ClientId,
    ws: &mut WebSocket<TcpStream>,
    rx: &Receiver<Out>,
    stop: &AtomicBool,
    hub: &Sender<HubMsg>,
    counters: &Counters,
) -> String {
    let mut frame = Vec::new();
    loop {
        if stop.load(Ordering::Acquire) {
            close(ws, CloseCode::Away, "the live view is stopping");
            return "the server stopped".into();
        }
        let mut wrote = false;
        loop {
            let out = match rx.try_recv() {
                Ok(o) => o,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    let _ = ws.write(Message::text(protocol::status(
                        Level::Error,
                        "too slow for the shot: disconnected (reconnect to see it again)",
                    )));
                    close(ws, CloseCode::Again, "too slow");
                    return "too slow".into();
                }
            };
            if let Err(e) = write(ws, out, &mut frame) {
                return format!("writing failed: {e}");
            }
            wrote = true;
        }
        if wrote && let Err(e) = ws.flush() {
            return format!("writing failed: {e}");
        }
        let op = match ws.read() {
            Ok(Message::Text(t)) => protocol::parse_text(t.as_str()),
            Ok(Message::Binary(b)) => protocol::parse_binary(&b),
            Ok(Message::Close(_)) => return "closed by the client".into(),
            Ok(_) => continue,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => return format!("reading failed: {e}"),
        };
        let event = match op {
            ClientOp::Subscribe(subscriptions) => Event::Subscribe {
                client: id,
                subscriptions,
            },
            ClientOp::Unsubscribe(subscription_ids) => Event::Unsubscribe {
                client: id,
                subscription_ids,
            },
            ClientOp::Refused(why) => {
                counters.refused.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(client = id, %why, "live view: a client's command refused; disconnected");
                let _ = ws.write(Message::text(protocol::status(
                    Level::Error,
                    &format!("refused: {why}; the connection is closed"),
                )));
                close(ws, CloseCode::Policy, "the live view accepts no command");
                return format!("refused: {why}");
            }
        };
        if hub.send(HubMsg::Event(event)).is_err() {
            return "the server stopped".into();
        }
    }
}

fn write(ws: &mut WebSocket<TcpStream>, out: Out, frame: &mut Vec<u8>) -> tungstenite::Result<()> {
    match out {
        Out::Text(t) => ws.write(Message::text(t)),
        Out::Data {
            subscription_id,
            log_time_ns,
            payload,
        } => {
            protocol::message_data(frame, subscription_id, log_time_ns, &payload);
            ws.write(Message::binary(frame.clone()))
        }
        Out::Replay {
            subscription_id,
            messages,
        } => {
            for (t, p) in messages {
                protocol::message_data(frame, subscription_id, t, &p);
                ws.write(Message::binary(frame.clone()))?;
            }
            Ok(())
        }
    }
}

fn close(ws: &mut WebSocket<TcpStream>, code: CloseCode, reason: &str) {
    let _ = ws.close(Some(CloseFrame {
        code,
        reason: reason.to_string().into(),
    }));
    let _ = ws.flush();
}
