//! A whole co-simulated shot (what `sledctl demo --live 127.0.0.1:0` flies) with the live
//! view on: a Foxglove client connected before the shot is advertised every topic of the
//! record with the record's schemas, subscribes to the measured channels, the host's state
//! and the events as they are advertised, and receives every one of their messages, in order,
//! byte for byte as the MCAP file holds them.
//!
//! Not racy by design: a subscription replays what its channel had before it (the history),
//! then follows it live, so what the client receives does not depend on how fast it
//! subscribed; reads block with a bound only.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::mpsc;

use common::{Got, connect, next, next_op, send};
use serde_json::{Value, json};
use sled_can::vbus::BusConfig;
use sled_config::builtin;
use sled_host::cosim::CoSim;
use sled_host::plan::Plan;
use sled_host::runner::{Outcome, Quiet, RunOptions, run_shot_cosim};
use sled_host::setup;
use sled_live::{LiveOptions, LiveServer};
use sled_mock::config::TestSeat;
use sled_mock::runner::SimRig;
use sled_mock::{MockConfig, Overrides};

/// The standard test on the shipped mock rig, planned as `sledctl demo`
/// plans it.
fn plan() -> Plan {
    let loaded = setup::load_shot(Path::new("mock"), Path::new("standard")).unwrap();
    setup::plan(&loaded, None, None, None).unwrap()
}

fn world() -> CoSim {
    let cfg = MockConfig::resolve(
        &builtin::mock_rig().unwrap(),
        ".".as_ref(),
        &Overrides {
            seed: Some(1),
            bus: Some(sled_host::cosim::BUS_NAME.into()),
            faults: Vec::new(),
            test_seat: Some(TestSeat {
                preset: builtin::seat_preset("B").unwrap(),
                test: builtin::standard_test().unwrap(),
            }),
        },
    )
    .unwrap();
    let mut w = CoSim::new(BusConfig::default()).unwrap();
    let member = w.join().unwrap();
    let node = SimRig::new(cfg, member, w.clock().now()).unwrap();
    w.add_node(Box::new(node));
    w
}

/// Topics the client subscribes to as soon as they are advertised.
fn wanted(topic: &str) -> bool {
    topic.starts_with("/measured/") || topic == "/host/state" || topic == "/events"
}

/// What the client saw, sent to the test as it happens.
enum Seen {
    Channel(Value),
    Data(u32, u64, Vec<u8>),
}

#[test]
fn a_client_receives_the_shots_channels_as_the_record_holds_them() {
    let server = LiveServer::start(
        SocketAddr::from(([127, 0, 0, 1], 0)),
        LiveOptions {
            // Room for the whole shot: nothing is dropped, nothing leaves the history.
            history_bytes: 1 << 30,
            tap_capacity: 1 << 24,
            client_queue: 1 << 24,
            ..LiveOptions::default()
        },
    )
    .unwrap();
    let (mut ws, _) = connect(server.local_addr());
    next_op(&mut ws, "serverInfo");
    assert_eq!(next_op(&mut ws, "advertise")["channels"], json!([]));

    // The client: subscribes to each wanted channel when it is advertised (subscription id
    // = channel id + 1000) and passes on what it sees, until the connection closes.
    let (tx, rx) = mpsc::channel();
    let client = std::thread::spawn(move || {
        loop {
            match next(&mut ws) {
                Got::Json(v) if v["op"] == "advertise" => {
                    for c in v["channels"].as_array().unwrap() {
                        if wanted(c["topic"].as_str().unwrap()) {
                            let id = c["id"].as_u64().unwrap();
                            send(
                                &mut ws,
                                &json!({"op": "subscribe",
                                        "subscriptions": [{"id": id + 1000, "channelId": id}]}),
                            );
                        }
                        if tx.send(Seen::Channel(c.clone())).is_err() {
                            return;
                        }
                    }
                }
                Got::Json(_) => {}
                Got::Data(sub, t, b) => {
                    if tx.send(Seen::Data(sub, t, b)).is_err() {
                        return;
                    }
                }
                Got::Closed => return,
            }
        }
    });

    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out_dir: dir.path().to_path_buf(),
        yes: true,
        record_id: Some("live".into()),
        live: Some(server.clone() as sled_record::SharedTap),
        // A small corridor, so its topics (the layout plots them) are in the record too.
        corridor: Some(sled_host::corridor::CorridorOptions {
            samples: 2,
            seed: 1,
        }),
        ..RunOptions::default()
    };
    let r = run_shot_cosim(&plan(), &opts, &mut world(), &mut Quiet).unwrap();
    assert_eq!(r.outcome, Outcome::Completed, "{:?}", r.warnings);
    drop(opts);

    // What the record holds: every channel, and the wanted channels' messages in order.
    let bytes = std::fs::read(r.record.as_ref().unwrap()).unwrap();
    let mut schemas = BTreeMap::new();
    let mut expected: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let s = m.channel.schema.as_ref().unwrap();
        schemas.insert(
            m.channel.topic.clone(),
            (
                m.channel.message_encoding.clone(),
                s.name.clone(),
                s.encoding.clone(),
                s.data.to_vec(),
            ),
        );
        if wanted(&m.channel.topic) {
            expected
                .entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, m.data.to_vec()));
        }
    }
    let total: usize = expected.values().map(Vec::len).sum();
    assert!(
        expected
            .keys()
            .filter(|t| t.starts_with("/measured/"))
            .count()
            >= 2,
        "{:?}",
        expected.keys()
    );
    assert!(expected["/measured/seat_daq"].len() > 100);

    // What the client received (each read bounded; the count is known, no waiting on time).
    let mut by_sub: BTreeMap<u64, String> = BTreeMap::new();
    let mut advertised = BTreeMap::new();
    let mut got: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    let mut received = 0;
    while received < total {
        match rx.recv_timeout(common::READ_BOUND).unwrap() {
            Seen::Channel(c) => {
                let topic = c["topic"].as_str().unwrap().to_string();
                by_sub.insert(c["id"].as_u64().unwrap() + 1000, topic.clone());
                advertised.insert(topic, c);
            }
            Seen::Data(sub, t, b) => {
                let topic = by_sub[&u64::from(sub)].clone();
                got.entry(topic).or_default().push((t, b));
                received += 1;
            }
        }
    }
    assert_eq!(server.stats().dropped, 0);
    for (topic, msgs) in &expected {
        assert!(
            got.get(topic) == Some(msgs),
            "{topic}: {} messages recorded, {} received or different",
            msgs.len(),
            got.get(topic).map_or(0, Vec::len)
        );
    }

    // The same topics with the same schemas as the record (protobuf ones base64).
    for (topic, (encoding, name, schema_encoding, data)) in &schemas {
        let c = advertised
            .get(topic)
            .unwrap_or_else(|| panic!("{topic} not advertised"));
        assert_eq!(c["encoding"], *encoding, "{topic}");
        assert_eq!(c["schemaName"], *name, "{topic}");
        assert_eq!(c["schemaEncoding"], *schema_encoding, "{topic}");
        let schema = c["schema"].as_str().unwrap().as_bytes();
        let schema = if schema_encoding == "protobuf" {
            data_encoding::BASE64.decode(schema).unwrap()
        } else {
            schema.to_vec()
        };
        assert_eq!(&schema, data, "{topic}");
    }

    // The shipped Foxglove layout (docs/foxglove-layout.json) names only the record's
    // topics and fields.
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/foxglove-layout.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let mut named = 0;
    for (panel, cfg) in layout["configById"].as_object().unwrap() {
        let mut paths: Vec<&str> = cfg["paths"]
            .as_array()
            .map(|a| a.iter().map(|p| p["value"].as_str().unwrap()).collect())
            .unwrap_or_default();
        paths.extend(cfg["topicPath"].as_str());
        paths.extend(cfg["topicToRender"].as_str());
        for p in paths {
            let (topic, field) = match p.split_once('.') {
                Some((t, f)) => (t, Some(f.trim_end_matches("[0]"))),
                None => (p, None),
            };
            let (_, _, _, schema) = schemas
                .get(topic)
                .unwrap_or_else(|| panic!("{panel}: {topic} is not a topic of the record"));
            if let Some(f) = field {
                assert!(
                    schema.windows(f.len()).any(|w| w == f.as_bytes()),
                    "{panel}: {topic} has no field {f}"
                );
            }
            named += 1;
        }
    }
    assert!(named >= 15, "{named} paths in the layout");

    drop(server);
    client.join().unwrap();
}
