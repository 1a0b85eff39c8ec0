//! Export: CSV read back bit for bit, and ISO-MME read back by the Python
//! `pyisomme` package with the same channels, units and values as the record
//! read by the Python `mcap` package and filtered by scipy.
#![allow(clippy::unwrap_used)]

mod common;

use sled_analysis::cfc::FilterOptions;
use sled_record::SignalKind;
use sled_report::Shot;
use sled_report::export::{TimeZero, export_csv, export_iso_mme};

#[test]
fn csv_files_read_back_to_the_recorded_values() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let dir = common::scratch("export-csv");
    let summary = export_csv(&shot, &dir).unwrap();
    assert_eq!(summary.channels.len(), shot.channels.len());
    for (c, e) in shot.channels.iter().zip(&summary.channels) {
        let text = std::fs::read_to_string(&e.path).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), format!("time_s,value [{}]", c.unit));
        let mut n = 0;
        for ((line, t), v) in lines.zip(&c.time_s).zip(&c.values) {
            let (a, b) = line.split_once(',').unwrap();
            assert_eq!(
                a.parse::<f64>().unwrap().to_bits(),
                t.to_bits(),
                "{}: {line}",
                c.name
            );
            assert_eq!(
                b.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{}: {line}",
                c.name
            );
            n += 1;
        }
        assert_eq!(n, c.values.len());
    }
    let index = std::fs::read_to_string(dir.join("channels.csv")).unwrap();
    assert_eq!(index.lines().count(), shot.channels.len() + 1);
    assert!(index.contains("measured,belt_load,lbf,") && index.contains("11SEBE0000B3FO0D"));
    assert!(dir.join("sim-lockstep/belt_load.csv").exists());
}

const PEER: &str = r#"
import os, sys, json
os.environ["TQDM_DISABLE"] = "1"

import numpy as np
from scipy import signal
import astropy.units as u
from mcap.reader import make_reader
from pyisomme import Isomme
from pyisomme.unit import g0

record, folder = sys.argv[1], sys.argv[2]
# The record, read independently: every measured signal with its metadata.
series, meta, origin = {}, {}, None
with open(record, "rb") as f:
    r = make_reader(f)
    for m in r.iter_metadata():
        if m.name == "sledctl.record":
            origin = int(m.metadata["time_origin_ns"])
    summary = r.get_summary()
    for ch in summary.channels.values():
        if ch.metadata.get("sledctl.signal_kind") == "measured":
            for s in json.loads(ch.metadata["sledctl.signals"]):
                meta[s["name"]] = (ch.topic, s["field"], s["unit"], s.get("metadata", {}))
    # JSON rows (one a message), or protobuf blocks of rows decoded with the schema in the
    # file (mcap-protobuf-support, as Foxglove does).
    from mcap_protobuf.decoder import DecoderFactory
    decoders = {}
    for schema, ch, msg in r.iter_messages(log_time_order=True):
        if ch.metadata.get("sledctl.signal_kind") != "measured":
            continue
        if ch.message_encoding == "protobuf":
            if ch.id not in decoders:
                decoders[ch.id] = DecoderFactory().decoder_for("protobuf", schema)
            m = decoders[ch.id](msg.data)
            t, times = m.block_t0_ns, []
            for dt in m.block_dt_ns:
                t += dt
                times.append(t)
            rows = [(tk, {f.name: getattr(m, f.name)[k] for f in m.DESCRIPTOR.fields
                          if not f.name.startswith("block_")}) for k, tk in enumerate(times)]
        else:
            rows = [(msg.log_time, json.loads(msg.data))]
        for name, (topic, field, unit, md) in meta.items():
            if topic == ch.topic:
                for tk, row in rows:
                    series.setdefault(name, []).append(((tk - origin) / 1e9, row[field]))

CLASS = {"A": 1000, "B": 600, "C": 180, "D": 60}
iso = Isomme().read(folder)
out = {"test_number": iso.test_number,
       "lab_ref": iso.test_info.get("Laboratory test ref. number"),
       "channels": []}
for ch in iso.channels:
    code = str(ch.code)
    name = next(n for n, (_, _, _, md) in meta.items() if md.get("iso_mme") == code)
    t_rec, x_rec = map(np.array, zip(*series[name]))
    fs = 1.0 / np.median(np.diff(t_rec))
    cfc = CLASS.get(code[15])
    if cfc:
        b, a = signal.butter(2, 2.0775 * cfc, fs=fs)
        x_rec = signal.filtfilt(b, a, x_rec, padtype="odd", padlen=int(round(0.01 * fs)))
    rec_unit = meta[name][2]
    # The international pound-force: avoirdupois pound × standard gravity, exactly.
    # (astropy's own `imperial.lbf` comes from a rounded slug and is 1.4e-8 off.)
    lbf = u.imperial.lb * g0
    astro = {"lbf": lbf, "g": g0}[rec_unit] if rec_unit in ("lbf", "g") else u.Unit(rec_unit)
    data = ch.data.iloc[:, 0].to_numpy()
    in_rec_unit = ch.unit.to(astro, data)
    t_iso = ch.data.index.to_numpy()
    out["channels"].append({
        "code": code, "name": name, "unit": ch.unit.to_isomme(), "samples": len(data),
        "recorded_samples": len(x_rec),
        "max_time_error_s": float(np.max(np.abs(t_iso - t_rec))),
        "max_value_error": float(np.max(np.abs(in_rec_unit - x_rec)) / np.max(np.abs(x_rec))),
        "cfc": cfc,
    })
print(json.dumps(out))
"#;

#[test]
fn iso_mme_folder_is_read_back_by_pyisomme() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let dir = common::scratch("export-iso");
    let summary = export_iso_mme(&shot, &dir, &FilterOptions::default(), TimeZero::Fire).unwrap();
    let coded: Vec<&str> = shot
        .of_kind(SignalKind::Measured)
        .filter_map(|c| c.iso_mme())
        .collect();
    assert_eq!(summary.channels.len(), coded.len());
    assert_eq!(
        summary.skipped.len(),
        shot.of_kind(SignalKind::Measured).count() - coded.len()
    );
    assert!(
        summary
            .skipped
            .iter()
            .all(|s| s.why.contains("no ISO-MME code"))
    );
    let out = sled_testkit::run_python(
        PEER,
        &[
            fixture.path.to_str().unwrap(),
            summary.dir.to_str().unwrap(),
        ],
    );
    let v: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(v["test_number"], "fixture-standard");
    assert_eq!(v["lab_ref"], "fixture-standard");
    let chans = v["channels"].as_array().unwrap();
    assert_eq!(chans.len(), coded.len());
    for c in chans {
        eprintln!("{c}");
        let code = c["code"].as_str().unwrap();
        assert!(coded.contains(&code), "{code}");
        let want_unit = match &code[12..14] {
            "FO" => "N",
            "AC" => "g",
            other => panic!("unexpected dimension {other}"),
        };
        assert_eq!(c["unit"], want_unit, "{c}");
        assert_eq!(c["samples"], c["recorded_samples"], "{c}");
        assert!(c["max_time_error_s"].as_f64().unwrap() < 1e-9, "{c}");
        assert!(c["max_value_error"].as_f64().unwrap() < 1e-9, "{c}");
    }
    assert!(
        chans
            .iter()
            .any(|c| c["code"] == "11SEBE0000B3FO0D" && c["cfc"] == 60)
    );
}

#[test]
fn iso_mme_time_zero_at_the_onset() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let dir = common::scratch("export-iso-onset");
    let fire = export_iso_mme(
        &shot,
        &dir.join("fire"),
        &FilterOptions::default(),
        TimeZero::Fire,
    )
    .unwrap();
    let onset = export_iso_mme(
        &shot,
        &dir.join("onset"),
        &FilterOptions::default(),
        TimeZero::Onset,
    )
    .unwrap();
    let first = |p: &std::path::Path| -> f64 {
        let text = std::fs::read_to_string(p).unwrap();
        let line = text
            .lines()
            .find(|l| l.starts_with("Time of first sample"))
            .unwrap();
        line.split_once(':').unwrap().1.trim().parse().unwrap()
    };
    let shift = first(&fire.channels[0].path) - first(&onset.channels[0].path);
    assert!((shift - fixture.hold_end_s).abs() < 0.02, "{shift}");
}
