//! A replay's corridor on the measured sled acceleration, end to end on a
//! synthetic shot record: deterministic for a seed, on the record's clock,
//! holding the replay's own peaks, and what the replay judges and the
//! report draws.
#![allow(clippy::unwrap_used)]

use sled_report::fixture::{FixtureOptions, write_shot};
use sled_report::replay::replay;
use sled_report::sim::SimSetup;
use sled_report::{ReportOptions, Shot};
use sled_study::uncertainty::{measured_corridor, replay_options};

#[test]
fn the_corridor_on_the_measured_pulse_holds_the_replay_and_is_what_it_judges() {
    let dir = tempfile::tempdir().unwrap();
    let fixture = write_shot(dir.path(), &FixtureOptions::default()).unwrap();
    let shot = Shot::open(&fixture.path).unwrap();
    let setup = SimSetup::from_shot(&shot).unwrap();
    let quiet = |_: usize, _: usize| {};
    let opts = ReportOptions::default();

    let c = measured_corridor(&shot, &setup, &opts, 16, 5, &quiet).unwrap();
    assert_eq!(c.meta.pulse, "measured");
    assert_eq!((c.meta.samples, c.meta.seed, c.meta.failed), (16, 5, 0));
    assert_eq!(
        c,
        measured_corridor(&shot, &setup, &opts, 16, 5, &quiet).unwrap()
    );
    assert_ne!(
        c.meta.peaks,
        measured_corridor(&shot, &setup, &opts, 16, 6, &quiet)
            .unwrap()
            .meta
            .peaks
    );
    // Twenty time bands (p05 and p95 of each design variable) on the
    // record's clock, from the replay's first input sample.
    assert_eq!(c.bands.len(), 20);
    let belt_lo = c.bands.iter().find(|b| b.name == "belt_load_p05").unwrap();
    let belt_hi = c.bands.iter().find(|b| b.name == "belt_load_p95").unwrap();
    assert!(belt_lo.time_s.len() > 100, "{}", belt_lo.time_s.len());
    assert!((belt_lo.time_s[0] - c.meta.start_s).abs() < 1e-12);
    assert!(
        belt_lo
            .values
            .iter()
            .zip(&belt_hi.values)
            .all(|(a, b)| a <= b)
    );

    let (r, report) = replay(&shot, &setup, &ReportOptions::default(), Some(&c)).unwrap();
    let summary = r.corridor.as_ref().unwrap();
    assert_eq!(summary.pulse, "measured");
    assert_eq!((summary.samples, summary.seed), (16, 5));
    assert!(summary.banded >= 4, "{summary:?}");
    assert_eq!(report.corridor.as_ref().unwrap().pulse, "measured");
    // The band of the belt load holds the replay's own re-simulated peak:
    // the corridor's nominal member runs on the same measured pulse.
    let belt = r.channels.iter().find(|c| c.name == "belt_load").unwrap();
    let band = belt.band.unwrap();
    let replayed = belt.lockstep.as_ref().unwrap().simulated_peak.value;
    assert!(band.p05 < band.p95, "{band:?}");
    assert!(
        band.p05 <= replayed && replayed <= band.p95,
        "replayed {replayed} outside {band:?}"
    );
    assert!(
        r.text(None)
            .contains("corridor on the measured pulse: 90 % bands from 16 samples (seed 5)")
    );
    let html = sled_report::html::page(&report, &[]);
    assert!(
        html.contains("The replay ran the simulator 16 times"),
        "no replay corridor in the HTML"
    );

    // Without one, the replay judges against the corridor the host
    // recorded (none in this record) and says nothing of a corridor.
    let (plain, _) = replay(&shot, &setup, &ReportOptions::default(), None).unwrap();
    assert!(plain.corridor.is_none());
    assert!(plain.channels.iter().all(|c| c.band.is_none()));
    // Samples and seed: asked for, else the record's, else 200 and 1967;
    // 0 is none.
    assert_eq!(replay_options(&shot, None, None), Some((200, 1967)));
    assert_eq!(replay_options(&shot, Some(8), Some(2)), Some((8, 2)));
    assert_eq!(replay_options(&shot, Some(0), None), None);
}
