//! The pulse catalog: named pulses (Figure 17, regulatory, a lab's own) and
//! the Figure 3 families with their default parameters, looked up by id.
//!
//! The catalog's contents are data (`rig-config/pulses/*.toml`, read by
//! `sled-config`); this type only holds and resolves them.

use std::collections::BTreeMap;

use crate::error::PulseError;
use crate::fig3::{self, Fig3Family};
use crate::pulse::{Provenance, Pulse};

/// Defaults and documentation of one Figure 3 family.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig3Entry {
    /// The family.
    pub family: Fig3Family,
    /// One line for people.
    pub title: String,
    /// Default parameters as written (`("ACC1", "20")`, `("T1", "0.1")`).
    pub defaults: Vec<(String, String)>,
    /// Where the family's reading comes from.
    pub provenance: Provenance,
}

/// Pulses by id, and the Figure 3 families.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Catalog {
    pulses: Vec<Pulse>,
    fig3: BTreeMap<Fig3Family, Fig3Entry>,
}

impl Catalog {
    /// An empty catalog.
    pub fn new() -> Catalog {
        Catalog::default()
    }

    /// Adds a pulse; its shape must validate and its id be new
    /// (case-insensitive).
    pub fn add(&mut self, pulse: Pulse) -> Result<(), PulseError> {
        pulse.shape.validate()?;
        if self.get(&pulse.id).is_some() {
            return Err(PulseError::BadId {
                id: pulse.id,
                reason: "already in the catalog".into(),
            });
        }
        self.pulses.push(pulse);
        Ok(())
    }

    /// Sets a Figure 3 family's defaults; they must build a valid shape.
    pub fn set_fig3(&mut self, entry: Fig3Entry) -> Result<(), PulseError> {
        let id = format!("fig3:{}", entry.family.code());
        let params = fig3::params_from_pairs(&id, &entry.defaults)?;
        entry
            .family
            .build(&params)
            .map_err(|reason| PulseError::BadId { id, reason })?;
        self.fig3.insert(entry.family, entry);
        Ok(())
    }

    /// Adds everything of `other`; an id already present is an error.
    pub fn extend(&mut self, other: Catalog) -> Result<(), PulseError> {
        for p in other.pulses {
            self.add(p)?;
        }
        for (_, e) in other.fig3 {
            self.set_fig3(e)?;
        }
        Ok(())
    }

    /// The named pulses, in the order they were added.
    pub fn pulses(&self) -> &[Pulse] {
        &self.pulses
    }

    /// The Figure 3 families that have defaults.
    pub fn fig3_entries(&self) -> impl Iterator<Item = &Fig3Entry> {
        self.fig3.values()
    }

    /// A named pulse by id (case-insensitive).
    pub fn get(&self, id: &str) -> Option<&Pulse> {
        let id = id.trim();
        self.pulses.iter().find(|p| p.id.eq_ignore_ascii_case(id))
    }

    /// The Figure 3 families, each built with its defaults, as pulses.
    pub fn fig3_pulses(&self) -> Vec<Pulse> {
        self.fig3
            .keys()
            .filter_map(|f| self.resolve(&format!("fig3:{}", f.code())).ok())
            .collect()
    }

    /// Resolves an id: a named pulse, or a Figure 3 family with parameters
    /// (`fig3:LL2(ACC1=16,T1=0.02,T2=0.1,T3=0.125)`, defaults filling in
    /// what is left out).
    pub fn resolve(&self, id: &str) -> Result<Pulse, PulseError> {
        let id = id.trim();
        // `get`, not `[..5]`: an id with a non-ASCII character in its first
        // five bytes is an unknown id, not a panic (found by fuzzing).
        if id.get(..5).is_some_and(|p| p.eq_ignore_ascii_case("fig3:")) {
            return self.resolve_fig3(id);
        }
        self.get(id).cloned().ok_or_else(|| PulseError::UnknownId {
            id: id.to_string(),
            hint: self.hint(id),
        })
    }

    fn resolve_fig3(&self, id: &str) -> Result<Pulse, PulseError> {
        let (family, given) = fig3::parse_id(id)?;
        let entry = self.fig3.get(&family);
        let mut pairs: Vec<(String, String)> =
            entry.map(|e| e.defaults.clone()).unwrap_or_default();
        for (name, value) in given {
            match pairs.iter_mut().find(|(n, _)| *n == name) {
                Some(slot) => slot.1 = value,
                None => pairs.push((name, value)),
            }
        }
        // DV given by the user replaces the defaults' amplitude, not their DV.
        let params = fig3::params_from_pairs(id, &pairs)?;
        let shape = family.build(&params).map_err(|reason| PulseError::BadId {
            id: id.to_string(),
            reason,
        })?;
        let canonical = fig3::canonical_id(family, &params);
        let provenance = entry
            .map(|e| e.provenance.clone())
            .unwrap_or_else(|| Provenance {
                source: "USAAVLABS TR 67-17, Figure 3 and Table I (codes LL, ACC1-6, T1-5, DV)"
                    .into(),
                stated: vec!["seven coded pulse shapes selected by LL".into()],
                reconstructed: Vec::new(),
            });
        Ok(Pulse {
            id: canonical,
            title: format!("Figure 3 code {}: {}", family.code(), family.description()),
            shape,
            provenance,
            acceptance: None,
        })
    }

    fn hint(&self, id: &str) -> String {
        let lower = id.to_ascii_lowercase();
        if let Some(n) = lower.strip_prefix("fig17:") {
            return match n.parse::<u32>() {
                Ok(_) => "; Figure 17 has pulses fig17:1 to fig17:31".into(),
                Err(_) => "; Figure 17 pulses are numbered: fig17:1 to fig17:31".into(),
            };
        }
        let prefix = lower.split(':').next().unwrap_or("");
        let same: Vec<&str> = self
            .pulses
            .iter()
            .map(|p| p.id.as_str())
            .filter(|p| p.to_ascii_lowercase().starts_with(prefix) && !prefix.is_empty())
            .collect();
        if !same.is_empty() {
            return format!("; known: {}", same.join(", "));
        }
        "; `sledctl pulse list` shows the catalog, and a path to a .csv or .toml file is a pulse too"
            .into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Shape;

    fn cat() -> Catalog {
        let mut c = Catalog::new();
        c.add(Pulse::from_shape(
            "fig17:3",
            "pulse 3",
            Shape::triangle(20.0, 0.2),
        ))
        .unwrap();
        c.set_fig3(Fig3Entry {
            family: Fig3Family::LL1,
            title: "triangle".into(),
            defaults: vec![
                ("ACC1".into(), "20".into()),
                ("T1".into(), "0.1".into()),
                ("T2".into(), "0.2".into()),
            ],
            provenance: Provenance::default(),
        })
        .unwrap();
        c
    }

    #[test]
    fn resolves_named_and_parametric() {
        let c = cat();
        assert_eq!(c.resolve("FIG17:3").unwrap().id, "fig17:3");
        let p = c.resolve("fig3:LL1(T1=0.05)").unwrap();
        assert_eq!(p.id, "fig3:LL1(ACC1=20,T1=0.05,T2=0.2)");
        assert_eq!(p.shape.peak(), (0.05, 20.0));
        assert_eq!(c.fig3_pulses().len(), 1);
    }

    #[test]
    fn a_non_ascii_id_is_unknown_not_a_panic() {
        // The fuzz target `config` found `pulse = "fig1\u{FFFD}:3"` in a test
        // file panicking on a byte slice inside the character.
        for id in [
            "fig1\u{FFFD}:3",
            "fig3\u{e9}",
            "\u{e9}\u{e9}\u{e9}",
            "fi\u{1F600}",
        ] {
            assert!(
                matches!(cat().resolve(id), Err(PulseError::UnknownId { .. })),
                "{id}"
            );
        }
    }

    #[test]
    fn unknown_ids_get_hints() {
        let mut c = cat();
        let e = c.resolve("fig17:32").unwrap_err().to_string();
        assert!(e.contains("fig17:1 to fig17:31"), "{e}");
        assert!(
            c.add(Pulse::from_shape(
                "FIG17:3",
                "dup",
                Shape::triangle(1.0, 1.0)
            ))
            .is_err()
        );
    }
}
