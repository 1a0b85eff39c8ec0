//! The live view's server over a real socket, driven through its record tap: a Foxglove
//! client gets Server Info and the advertisements, subscribes and receives each message
//! with its subscription id, log time and bytes; a client that tries to command is sent an
//! error and disconnected while the server goes on serving the others.
#![allow(clippy::unwrap_used)]

mod common;

use std::net::SocketAddr;

use common::{Got, connect, next, next_op, send};
use serde_json::json;
use sled_live::{LiveOptions, LiveServer};
use sled_record::{RecordTap, TapTopic};

fn server() -> std::sync::Arc<LiveServer> {
    LiveServer::start(
        SocketAddr::from(([127, 0, 0, 1], 0)),
        LiveOptions::default(),
    )
    .unwrap()
}

const PROTO_SCHEMA: &[u8] = &[0x0a, 0x05, b'x', b'.', b'p', b'r', b'o'];

fn define(s: &LiveServer) {
    s.begin("test-record");
    s.topic(&TapTopic {
        channel_id: 3,
        topic: "/measured/seat_daq",
        encoding: "protobuf",
        schema_name: "sledctl.measured.seat_daq",
        schema_encoding: "protobuf",
        schema: PROTO_SCHEMA,
    });
    s.topic(&TapTopic {
        channel_id: 4,
        topic: "/events",
        encoding: "json",
        schema_name: "foxglove.Log",
        schema_encoding: "jsonschema",
        schema: br#"{"type":"object"}"#,
    });
}

#[test]
fn a_client_subscribes_and_receives_each_message_with_its_id_time_and_bytes() {
    let s = server();
    define(&s);
    let (mut ws, proto) = connect(s.local_addr());
    assert_eq!(proto.as_deref(), Some("foxglove.websocket.v1"));
    let info = next_op(&mut ws, "serverInfo");
    assert_eq!(info["capabilities"], json!([]), "no capability: {info}");
    let adv = next_op(&mut ws, "advertise");
    let chans = adv["channels"].as_array().unwrap();
    assert_eq!(chans.len(), 2, "{adv}");
    let seat = chans
        .iter()
        .find(|c| c["topic"] == "/measured/seat_daq")
        .unwrap();
    assert_eq!(seat["encoding"], "protobuf");
    assert_eq!(seat["schemaEncoding"], "protobuf");
    assert_eq!(seat["schemaName"], "sledctl.measured.seat_daq");
    assert_eq!(
        data_encoding::BASE64
            .decode(seat["schema"].as_str().unwrap().as_bytes())
            .unwrap(),
        PROTO_SCHEMA
    );
    let events = chans.iter().find(|c| c["topic"] == "/events").unwrap();
    assert_eq!(events["schemaEncoding"], "jsonschema");
    assert_eq!(events["schema"], r#"{"type":"object"}"#);

    // One message before the subscription (replayed to it), two after; one on the other
    // channel (not subscribed: never sent).
    s.message(3, 1_000, b"first");
    send(
        &mut ws,
        &json!({"op": "subscribe", "subscriptions": [{"id": 42, "channelId": seat["id"]}]}),
    );
    s.message(4, 1_500, b"not subscribed");
    s.message(3, 2_000, b"second");
    s.message(3, u64::MAX - 1, &[0u8, 255, 7]);
    let mut got = Vec::new();
    while got.len() < 3 {
        match next(&mut ws) {
            Got::Data(sub, t, bytes) => got.push((sub, t, bytes)),
            other => panic!("expected message data, got {other:?}"),
        }
    }
    assert_eq!(
        got,
        vec![
            (42, 1_000, b"first".to_vec()),
            (42, 2_000, b"second".to_vec()),
            (42, u64::MAX - 1, vec![0, 255, 7]),
        ]
    );
    let st = s.stats();
    assert_eq!((st.messages, st.dropped, st.clients), (4, 0, 1));
}

#[test]
fn a_client_that_tries_to_command_is_refused_and_the_server_goes_on() {
    let s = server();
    define(&s);
    let (mut watcher, _) = connect(s.local_addr());
    next_op(&mut watcher, "serverInfo");
    let adv = next_op(&mut watcher, "advertise");
    let events_id = adv["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["topic"] == "/events")
        .unwrap()["id"]
        .clone();
    send(
        &mut watcher,
        &json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": events_id}]}),
    );

    let commands: Vec<tungstenite::Message> = vec![
        tungstenite::Message::text(
            json!({"op": "advertise", "channels": [{"id": 1, "topic": "/host/fire",
                "encoding": "json", "schemaName": "x"}]})
            .to_string(),
        ),
        tungstenite::Message::binary(vec![0x01, 1, 0, 0, 0, b'{', b'}']),
        tungstenite::Message::text(
            json!({"op": "setParameters", "parameters": [{"name": "arm", "value": true}]})
                .to_string(),
        ),
        tungstenite::Message::binary(vec![0x02, 0, 0, 0, 0]),
    ];
    for cmd in commands {
        let (mut c, _) = connect(s.local_addr());
        next_op(&mut c, "serverInfo");
        next_op(&mut c, "advertise");
        c.send(cmd.clone()).unwrap();
        let st = next_op(&mut c, "status");
        assert_eq!(st["level"], 2, "{st}");
        assert!(
            st["message"].as_str().unwrap().starts_with("refused: "),
            "{st}"
        );
        assert!(matches!(next(&mut c), Got::Closed), "after {cmd:?}");
    }
    assert_eq!(s.stats().commands_refused, 4);

    // The watcher is still served, and a new client still gets in.
    s.message(4, 7, b"still here");
    match next(&mut watcher) {
        Got::Data(1, 7, b) => assert_eq!(b, b"still here"),
        other => panic!("{other:?}"),
    }
    let (mut late, _) = connect(s.local_addr());
    next_op(&mut late, "serverInfo");
    assert_eq!(
        next_op(&mut late, "advertise")["channels"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
}

#[test]
fn a_client_that_does_not_speak_the_foxglove_protocol_is_turned_away() {
    let s = server();
    let stream = std::net::TcpStream::connect(s.local_addr()).unwrap();
    stream.set_read_timeout(Some(common::READ_BOUND)).unwrap();
    let r = tungstenite::client(format!("ws://{}", s.local_addr()), stream);
    match r {
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(resp))) => {
            assert_eq!(resp.status(), 400)
        }
        other => panic!("expected a 400, got {:?}", other.map(|_| ())),
    }
}
