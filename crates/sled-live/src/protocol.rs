//! The Foxglove WebSocket protocol (`foxglove.websocket.v1`), the part a publish-only server
//! speaks, pure: the server's messages as JSON text or binary frames, and the client's
//! messages read into [`ClientOp`] — where everything but subscribing and unsubscribing is a
//! command, refused.
//!
//! Spec: the `foxglove/ws-protocol` repository, `docs/spec.md`.

use serde::Serialize;
use serde_json::{Value, json};

/// The WebSocket subprotocol the server selects (the client must offer it).
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Opcode of a binary Message Data frame (server to client).
pub const OP_MESSAGE_DATA: u8 = 0x01;

/// Bytes of a Message Data frame before the payload: opcode, subscription id, log time.
pub const MESSAGE_DATA_HEADER_BYTES: usize = 1 + 4 + 8;

/// Status levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info = 0,
    Warning = 1,
    Error = 2,
}

/// One advertised channel, as the advertisement carries it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Channel {
    pub id: u32,
    pub topic: String,
    pub encoding: String,
    pub schema_name: String,
    /// Protobuf: the `FileDescriptorSet`, base64; JSON schema: its text.
    pub schema: String,
    pub schema_encoding: String,
}

impl Channel {
    /// A channel from the record's topic: a protobuf schema (bytes in the file) goes base64,
    /// a JSON schema as its text.
    pub fn from_record(id: u32, t: &sled_record::TapTopic<'_>) -> Channel {
        let schema = if t.schema_encoding == sled_record::proto::ENCODING {
            data_encoding::BASE64.encode(t.schema)
        } else {
            String::from_utf8_lossy(t.schema).into_owned()
        };
        Channel {
            id,
            topic: t.topic.to_string(),
            encoding: t.encoding.to_string(),
            schema_name: t.schema_name.to_string(),
            schema,
            schema_encoding: t.schema_encoding.to_string(),
        }
    }
}

/// The Server Info message: no capability at all (no client publishing, parameters,
/// services, assets or connection graph), so a conforming client sends only subscriptions.
pub fn server_info(name: &str, session_id: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {},
        "sessionId": session_id,
    })
    .to_string()
}

pub fn advertise(channels: &[&Channel]) -> String {
    json!({"op": "advertise", "channels": channels}).to_string()
}

pub fn unadvertise(ids: &[u32]) -> String {
    json!({"op": "unadvertise", "channelIds": ids}).to_string()
}

pub fn status(level: Level, message: &str) -> String {
    json!({"op": "status", "level": level as u8, "message": message}).to_string()
}

/// A binary Message Data frame: opcode 0x01, the subscription id (u32 LE), the log time
/// (u64 LE, ns), the payload as the record holds it.
pub fn message_data(out: &mut Vec<u8>, subscription_id: u32, log_time_ns: u64, payload: &[u8]) {
    out.clear();
    out.reserve(MESSAGE_DATA_HEADER_BYTES + payload.len());
    out.push(OP_MESSAGE_DATA);
    out.extend_from_slice(&subscription_id.to_le_bytes());
    out.extend_from_slice(&log_time_ns.to_le_bytes());
    out.extend_from_slice(payload);
}

/// What a client message asks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ClientOp {
    /// (subscription id, channel id) pairs.
    Subscribe(Vec<(u32, u32)>),
    Unsubscribe(Vec<u32>),
    /// Anything else: a command (publish, parameters, services, ...) or not the protocol;
    /// the text says what, for the status the client is sent before it is closed.
    Refused(String),
}

/// Reads a client's text message.
pub fn parse_text(text: &str) -> ClientOp {
    let v: Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => return ClientOp::Refused(format!("not a JSON message ({e})")),
    };
    let Some(op) = v.get("op").and_then(Value::as_str) else {
        return ClientOp::Refused("a message without an `op`".into());
    };
    match op {
        "subscribe" => {
            let Some(subs) = v.get("subscriptions").and_then(Value::as_array) else {
                return ClientOp::Refused("`subscribe` without `subscriptions`".into());
            };
            let mut out = Vec::with_capacity(subs.len());
            for s in subs {
                let id = s.get("id").and_then(Value::as_u64).and_then(to_u32);
                let channel = s.get("channelId").and_then(Value::as_u64).and_then(to_u32);
                match (id, channel) {
                    (Some(id), Some(channel)) => out.push((id, channel)),
                    _ => {
                        return ClientOp::Refused(
                            "a subscription without a 32-bit `id` and `channelId`".into(),
                        );
                    }
                }
            }
            ClientOp::Subscribe(out)
        }
        "unsubscribe" => {
            let ids = v.get("subscriptionIds").and_then(Value::as_array).map(|a| {
                a.iter()
                    .map(|x| x.as_u64().and_then(to_u32))
                    .collect::<Option<Vec<u32>>>()
            });
            match ids {
                Some(Some(ids)) => ClientOp::Unsubscribe(ids),
                _ => ClientOp::Refused("`unsubscribe` without 32-bit `subscriptionIds`".into()),
            }
        }
        other => ClientOp::Refused(format!(
            "`{other}`: the live view is publish-only and accepts no command"
        )),
    }
}

/// Reads a client's binary message: every one (client message data 0x01, a service call
/// request 0x02, ...) is a command.
pub fn parse_binary(data: &[u8]) -> ClientOp {
    match data.first() {
        Some(0x01) => ClientOp::Refused(
            "client message data (binary opcode 0x01): the live view accepts no published message"
                .into(),
        ),
        Some(0x02) => ClientOp::Refused(
            "a service call request (binary opcode 0x02): the live view offers no service".into(),
        ),
        Some(op) => ClientOp::Refused(format!("binary opcode {op:#04x}: not accepted")),
        None => ClientOp::Refused("an empty binary message".into()),
    }
}

fn to_u32(x: u64) -> Option<u32> {
    u32::try_from(x).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_data_is_opcode_subscription_time_payload_little_endian() {
        let mut out = Vec::new();
        message_data(&mut out, 0x0102_0304, 0x1122_3344_5566_7788, b"abc");
        assert_eq!(
            out,
            [
                0x01, 0x04, 0x03, 0x02, 0x01, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11, b'a',
                b'b', b'c'
            ]
        );
    }

    #[test]
    fn subscriptions_are_read_and_commands_are_refused() {
        assert_eq!(
            parse_text(r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":3}]}"#),
            ClientOp::Subscribe(vec![(7, 3)])
        );
        assert_eq!(
            parse_text(r#"{"op":"unsubscribe","subscriptionIds":[7, 8]}"#),
            ClientOp::Unsubscribe(vec![7, 8])
        );
        for cmd in [
            r#"{"op":"advertise","channels":[{"id":1,"topic":"/cmd","encoding":"json","schemaName":"x"}]}"#,
            r#"{"op":"setParameters","parameters":[{"name":"fire","value":true}]}"#,
            r#"{"op":"getParameters","parameterNames":[]}"#,
            r#"{"op":"subscribeConnectionGraph"}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":3}]}"#,
            r#"{"no":"op"}"#,
            "not json",
        ] {
            assert!(
                matches!(parse_text(cmd), ClientOp::Refused(_)),
                "{cmd} was not refused"
            );
        }
        assert!(matches!(
            parse_binary(&[0x01, 0, 0, 0, 0]),
            ClientOp::Refused(_)
        ));
        assert!(matches!(parse_binary(&[0x02]), ClientOp::Refused(_)));
        assert!(matches!(parse_binary(&[]), ClientOp::Refused(_)));
    }

    #[test]
    fn server_info_offers_no_capability() {
        let v: Value = serde_json::from_str(&server_info("sledctl", "1")).unwrap_or_default();
        assert_eq!(v["op"], "serverInfo");
        assert_eq!(v["capabilities"], json!([]));
    }

    #[test]
    fn a_protobuf_schema_goes_base64_and_a_json_schema_as_text() {
        let proto = sled_record::TapTopic {
            channel_id: 1,
            topic: "/a",
            encoding: "protobuf",
            schema_name: "sledctl.X",
            schema_encoding: "protobuf",
            schema: &[0xff, 0x00, 0x10],
        };
        assert_eq!(Channel::from_record(5, &proto).schema, "/wAQ");
        let js = sled_record::TapTopic {
            encoding: "json",
            schema_encoding: "jsonschema",
            schema: br#"{"type":"object"}"#,
            ..proto
        };
        let c = Channel::from_record(6, &js);
        assert_eq!(c.schema, r#"{"type":"object"}"#);
        let v: Value = serde_json::from_str(&advertise(&[&c])).unwrap_or_default();
        assert_eq!(v["channels"][0]["schemaEncoding"], "jsonschema");
        assert_eq!(v["channels"][0]["schemaName"], "sledctl.X");
        assert_eq!(v["channels"][0]["id"], 6);
    }
}
