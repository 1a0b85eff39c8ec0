//! A corridor in the record's form (`sled_record::shot::CorridorMeta` and
//! its time bands), the one conversion a shot's corridor (`sled_host`, on
//! the command pulse) and a replay's (on the measured pulse,
//! [`super::measured_corridor`]) both use.

use sled_model::DesignVariables;
use sled_record::shot::{CorridorDriver, CorridorInput, CorridorMeta, CorridorPeak};

use super::Uncertainty;

impl Uncertainty {
    /// What a record keeps of this corridor: run on `pulse` (`command`,
    /// `measured`), whose start is `start_s` on the record's clock.
    pub fn meta(&self, pulse: &str, start_s: f64) -> CorridorMeta {
        let design = DesignVariables::signals();
        CorridorMeta {
            samples: self.samples,
            seed: self.seed,
            failed: self.failed,
            pulse: pulse.into(),
            start_s,
            inputs: self
                .inputs
                .iter()
                .map(|i| {
                    let unit = i.reading.unit();
                    CorridorInput {
                        code: i.reading.name().into(),
                        unit: if unit == "1" {
                            String::new()
                        } else {
                            unit.into()
                        },
                        distribution: i.describe(),
                        reason: i.reason.clone(),
                    }
                })
                .collect(),
            // The first ten keys of the peaks are the design variables, in
            // the order of `DesignVariables::signals`.
            peaks: self
                .peaks
                .iter()
                .enumerate()
                .map(|(k, p)| CorridorPeak {
                    key: p.key.into(),
                    design: design.get(k).map(|(n, _)| n.to_string()),
                    unit: p.unit.into(),
                    nominal: p.nominal,
                    p05: p.band.p05,
                    p50: p.band.p50,
                    p95: p.band.p95,
                    drivers: p
                        .sensitivity
                        .iter()
                        .map(|s| CorridorDriver {
                            code: s.code.into(),
                            index: s.index,
                        })
                        .collect(),
                })
                .collect(),
        }
    }

    /// The time bands as rows: (s on the record's clock, the run's time
    /// plus `start_s`; the p05 of each design variable; the p95 of each),
    /// as far as every design variable has a band.
    pub fn band_rows(&self, start_s: f64) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
        let n_design = DesignVariables::signals().len();
        let peaks = &self.peaks[..n_design.min(self.peaks.len())];
        let len = peaks
            .iter()
            .map(|p| p.time_band.p05.len())
            .min()
            .unwrap_or(0);
        (0..len)
            .filter_map(|j| {
                let t = self.t_s.get(j)? + start_s;
                let low = peaks.iter().map(|p| p.time_band.p05[j]).collect();
                let high = peaks.iter().map(|p| p.time_band.p95[j]).collect();
                Some((t, low, high))
            })
            .collect()
    }
}
