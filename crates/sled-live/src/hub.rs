//! The live view's state, pure ([`Hub`]): the channels the record has defined, a bounded
//! history of what it wrote, the clients and their subscriptions. Events in (from the
//! record's tap and from the clients), messages for the clients out; no I/O, no clock.
//!
//! A client that connects or subscribes late still sees the record so far: every channel is
//! advertised to it on connection and a subscription first replays the channel's messages
//! kept in the history (bounded in bytes, oldest dropped first), then follows it live. The
//! hub handles one event at a time, so a subscriber gets each message once, in order.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::Arc;

use crate::protocol::{self, Channel, Level};

/// A client's id (the server's connection counter).
pub type ClientId = u64;

/// A message payload as the record holds it, shared by every subscriber and the history.
pub type Payload = Arc<[u8]>;

/// What the hub is told.
#[derive(Debug)]
pub enum Event {
    /// A new record begins: the earlier record's channels are unadvertised.
    Begin {
        record_id: String,
    },
    /// The record defined a topic (its MCAP channel id and the advertisement without an id).
    Topic {
        record_channel: u16,
        channel: Channel,
    },
    Message {
        record_channel: u16,
        log_time_ns: u64,
        payload: Payload,
    },
    /// The record ended; its channels and history stay for late clients.
    End,
    Join {
        client: ClientId,
    },
    Subscribe {
        client: ClientId,
        subscriptions: Vec<(u32, u32)>,
    },
    Unsubscribe {
        client: ClientId,
        subscription_ids: Vec<u32>,
    },
    Leave {
        client: ClientId,
    },
}

/// What a client is sent.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Out {
    Text(String),
    Data {
        subscription_id: u32,
        log_time_ns: u64,
        payload: Payload,
    },
    /// A late subscription's history: (log time, payload) in the order written.
    Replay {
        subscription_id: u32,
        messages: Vec<(u64, Payload)>,
    },
}

#[derive(Debug, Default)]
struct Client {
    /// Subscription id -> channel id.
    subscriptions: BTreeMap<u32, u32>,
}

/// The live view's state.
#[derive(Debug)]
pub struct Hub {
    name: String,
    session_id: String,
    channels: BTreeMap<u32, Channel>,
    by_record: HashMap<u16, u32>,
    next_channel: u32,
    history: VecDeque<(u32, u64, Payload)>,
    history_bytes: usize,
    max_history_bytes: usize,
    clients: BTreeMap<ClientId, Client>,
}

impl Hub {
    /// A hub named `name` (the Server Info's) keeping at most `max_history_bytes` of
    /// payloads for late subscribers (0: none).
    pub fn new(name: &str, session_id: &str, max_history_bytes: usize) -> Hub {
        Hub {
            name: name.to_string(),
            session_id: session_id.to_string(),
            channels: BTreeMap::new(),
            by_record: HashMap::new(),
            next_channel: 1,
            history: VecDeque::new(),
            history_bytes: 0,
            max_history_bytes,
            clients: BTreeMap::new(),
        }
    }

    /// The channels advertised now.
    pub fn channels(&self) -> impl Iterator<Item = &Channel> {
        self.channels.values()
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.clients.len()
    }

    /// Handles one event; what each client is sent, in order.
    pub fn handle(&mut self, event: Event) -> Vec<(ClientId, Out)> {
        let mut out = Vec::new();
        match event {
            Event::Begin { record_id } => {
                let ids: Vec<u32> = self.channels.keys().copied().collect();
                self.channels.clear();
                self.by_record.clear();
                self.history.clear();
                self.history_bytes = 0;
                for (&id, c) in &mut self.clients {
                    c.subscriptions.clear();
                    if !ids.is_empty() {
                        out.push((id, Out::Text(protocol::unadvertise(&ids))));
                    }
                    out.push((
                        id,
                        Out::Text(protocol::status(
                            Level::Info,
                            &format!("record {record_id} begins"),
                        )),
                    ));
                }
            }
            Event::Topic {
                record_channel,
                mut channel,
            } => {
                let id = self.next_channel;
                self.next_channel = self.next_channel.wrapping_add(1).max(1);
                channel.id = id;
                let text = protocol::advertise(&[&channel]);
                self.by_record.insert(record_channel, id);
                self.channels.insert(id, channel);
                for &client in self.clients.keys() {
                    out.push((client, Out::Text(text.clone())));
                }
            }
            Event::Message {
                record_channel,
                log_time_ns,
                payload,
            } => {
                let Some(&channel) = self.by_record.get(&record_channel) else {
                    return out;
                };
                for (&client, c) in &self.clients {
                    for (&sub, &ch) in &c.subscriptions {
                        if ch == channel {
                            out.push((
                                client,
                                Out::Data {
                                    subscription_id: sub,
                                    log_time_ns,
                                    payload: payload.clone(),
                                },
                            ));
                        }
                    }
                }
                self.keep(channel, log_time_ns, payload);
            }
            Event::End => {
                for &client in self.clients.keys() {
                    out.push((
                        client,
                        Out::Text(protocol::status(Level::Info, "the record has ended")),
                    ));
                }
            }
            Event::Join { client } => {
                self.clients.insert(client, Client::default());
                out.push((
                    client,
                    Out::Text(protocol::server_info(&self.name, &self.session_id)),
                ));
                let all: Vec<&Channel> = self.channels.values().collect();
                out.push((client, Out::Text(protocol::advertise(&all))));
            }
            Event::Subscribe {
                client,
                subscriptions,
            } => self.subscribe(client, subscriptions, &mut out),
            Event::Unsubscribe {
                client,
                subscription_ids,
            } => {
                if let Some(c) = self.clients.get_mut(&client) {
                    for id in subscription_ids {
                        c.subscriptions.remove(&id);
                    }
                }
            }
            Event::Leave { client } => {
                self.clients.remove(&client);
            }
        }
        out
    }

    fn subscribe(
        &mut self,
        client: ClientId,
        subscriptions: Vec<(u32, u32)>,
        out: &mut Vec<(ClientId, Out)>,
    ) {
        let Some(c) = self.clients.get_mut(&client) else {
            return;
        };
        for (sub, channel) in subscriptions {
            if !self.channels.contains_key(&channel) {
                out.push((
                    client,
                    Out::Text(protocol::status(
                        Level::Warning,
                        &format!("subscription {sub}: no channel {channel}"),
                    )),
                ));
                continue;
            }
            if c.subscriptions.contains_key(&sub) {
                out.push((
                    client,
                    Out::Text(protocol::status(
                        Level::Warning,
                        &format!("subscription {sub} is in use: ignored"),
                    )),
                ));
                continue;
            }
            c.subscriptions.insert(sub, channel);
            let messages: Vec<(u64, Payload)> = self
                .history
                .iter()
                .filter(|(ch, _, _)| *ch == channel)
                .map(|(_, t, p)| (*t, p.clone()))
                .collect();
            if !messages.is_empty() {
                out.push((
                    client,
                    Out::Replay {
                        subscription_id: sub,
                        messages,
                    },
                ));
            }
        }
    }

    fn keep(&mut self, channel: u32, log_time_ns: u64, payload: Payload) {
        if payload.len() > self.max_history_bytes {
            return;
        }
        self.history_bytes += payload.len();
        self.history.push_back((channel, log_time_ns, payload));
        while self.history_bytes > self.max_history_bytes {
            match self.history.pop_front() {
                Some((_, _, p)) => self.history_bytes -= p.len(),
                None => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(topic: &str) -> Channel {
        Channel {
            id: 0,
            topic: topic.into(),
            encoding: "json".into(),
            schema_name: "x".into(),
            schema: "{}".into(),
            schema_encoding: "jsonschema".into(),
        }
    }

    fn msg(record_channel: u16, t: u64, bytes: &[u8]) -> Event {
        Event::Message {
            record_channel,
            log_time_ns: t,
            payload: bytes.into(),
        }
    }

    fn data(out: &[(ClientId, Out)]) -> Vec<(ClientId, u32, u64, Vec<u8>)> {
        let mut v = Vec::new();
        for (c, o) in out {
            match o {
                Out::Data {
                    subscription_id,
                    log_time_ns,
                    payload,
                } => v.push((*c, *subscription_id, *log_time_ns, payload.to_vec())),
                Out::Replay {
                    subscription_id,
                    messages,
                } => {
                    for (t, p) in messages {
                        v.push((*c, *subscription_id, *t, p.to_vec()));
                    }
                }
                Out::Text(_) => {}
            }
        }
        v
    }

    #[test]
    fn a_late_subscriber_gets_the_history_then_live_messages_once_each() {
        let mut hub = Hub::new("t", "1", 1 << 20);
        hub.handle(Event::Begin {
            record_id: "r".into(),
        });
        hub.handle(Event::Topic {
            record_channel: 4,
            channel: channel("/a"),
        });
        hub.handle(Event::Topic {
            record_channel: 5,
            channel: channel("/b"),
        });
        hub.handle(msg(4, 10, b"a1"));
        hub.handle(msg(5, 11, b"b1"));
        let joined = hub.handle(Event::Join { client: 9 });
        assert!(matches!(&joined[0].1, Out::Text(t) if t.contains("serverInfo")));
        assert!(
            matches!(&joined[1].1, Out::Text(t) if t.contains("\"/a\"") && t.contains("\"/b\""))
        );
        let id_a = hub.channels().find(|c| c.topic == "/a").map(|c| c.id);
        let replay = hub.handle(Event::Subscribe {
            client: 9,
            subscriptions: vec![(3, id_a.unwrap_or(0))],
        });
        assert_eq!(data(&replay), vec![(9, 3, 10, b"a1".to_vec())]);
        assert_eq!(
            data(&hub.handle(msg(4, 12, b"a2"))),
            vec![(9, 3, 12, b"a2".to_vec())]
        );
        assert!(data(&hub.handle(msg(5, 13, b"b2"))).is_empty());
        hub.handle(Event::Unsubscribe {
            client: 9,
            subscription_ids: vec![3],
        });
        assert!(data(&hub.handle(msg(4, 14, b"a3"))).is_empty());
    }

    #[test]
    fn a_new_record_unadvertises_the_old_channels_and_forgets_their_history() {
        let mut hub = Hub::new("t", "1", 1 << 20);
        hub.handle(Event::Topic {
            record_channel: 1,
            channel: channel("/a"),
        });
        hub.handle(msg(1, 1, b"old"));
        hub.handle(Event::Join { client: 1 });
        let out = hub.handle(Event::Begin {
            record_id: "second".into(),
        });
        assert!(matches!(&out[0].1, Out::Text(t) if t.contains("unadvertise")));
        let adv = hub.handle(Event::Topic {
            record_channel: 1,
            channel: channel("/a"),
        });
        let new_id = hub.channels().next().map(|c| c.id).unwrap_or(0);
        assert_ne!(new_id, 1, "a channel id is never reused across records");
        assert_eq!(adv.len(), 1);
        let sub = hub.handle(Event::Subscribe {
            client: 1,
            subscriptions: vec![(1, new_id)],
        });
        assert!(data(&sub).is_empty(), "the old record's history is gone");
    }

    #[test]
    fn the_history_is_bounded_in_bytes_oldest_first() {
        let mut hub = Hub::new("t", "1", 4);
        hub.handle(Event::Topic {
            record_channel: 1,
            channel: channel("/a"),
        });
        for (t, p) in [(1, b"ab"), (2, b"cd"), (3, b"ef")] {
            hub.handle(msg(1, t, p));
        }
        hub.handle(Event::Join { client: 1 });
        let id = hub.channels().next().map(|c| c.id).unwrap_or(0);
        let sub = hub.handle(Event::Subscribe {
            client: 1,
            subscriptions: vec![(0, id), (1, 999), (0, id)],
        });
        assert_eq!(
            data(&sub),
            vec![(1, 0, 2, b"cd".to_vec()), (1, 0, 3, b"ef".to_vec())]
        );
        let warnings = sub
            .iter()
            .filter(|(_, o)| matches!(o, Out::Text(t) if t.contains("\"level\":1")))
            .count();
        assert_eq!(warnings, 2, "an unknown channel and a reused id: {sub:?}");
    }
}
