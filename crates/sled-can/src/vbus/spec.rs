//! The `vbus:NAME?bitrate=500k&dbitrate=2M&fd=1&own=1` syntax ([`VbusSpec`]).

use super::{BusConfig, check_name};
use crate::transport::Error;

/// Parsed `vbus:NAME?key=value&...`.
#[derive(Debug, Clone, PartialEq)]
pub struct VbusSpec {
    pub name: String,
    /// Bus settings given in the spec (must match an existing bus).
    pub config: Option<BusConfig>,
    pub receive_own: Option<bool>,
}

fn parse_rate(key: &str, v: &str, spec: &str) -> Result<u32, Error> {
    let bad = || Error::BadSpec {
        spec: spec.to_string(),
        reason: format!("{key}={v}: expected a bit rate like 500k, 1M or 1000000"),
    };
    let (num, mult) = match v.strip_suffix(['k', 'K']) {
        Some(n) => (n, 1e3),
        None => match v.strip_suffix('M') {
            Some(n) => (n, 1e6),
            None => (v, 1.0),
        },
    };
    let x: f64 = num.parse().map_err(|_| bad())?;
    let bps = x * mult;
    if !(0.0..=20e6).contains(&bps) || bps.fract() != 0.0 {
        return Err(bad());
    }
    Ok(bps as u32)
}

impl VbusSpec {
    /// Parses the part after `vbus:`. Keys: `bitrate`, `dbitrate`, `fd`
    /// (0/1), `own` (0/1).
    pub fn parse(spec: &str) -> Result<Self, Error> {
        let rest = spec.strip_prefix("vbus:").ok_or_else(|| Error::BadSpec {
            spec: spec.to_string(),
            reason: "a virtual bus is written vbus:NAME".into(),
        })?;
        let (name, query) = rest.split_once('?').unwrap_or((rest, ""));
        check_name(name)?;
        let mut cfg = BusConfig::default();
        let mut any = false;
        let mut own = None;
        for kv in query.split('&').filter(|s| !s.is_empty()) {
            let (k, v) = kv.split_once('=').ok_or_else(|| Error::BadSpec {
                spec: spec.to_string(),
                reason: format!("{kv:?}: expected key=value"),
            })?;
            let flag = |v: &str| match v {
                "1" | "true" | "on" => Ok(true),
                "0" | "false" | "off" => Ok(false),
                _ => Err(Error::BadSpec {
                    spec: spec.to_string(),
                    reason: format!("{k}={v}: expected 0 or 1"),
                }),
            };
            match k {
                "bitrate" => {
                    cfg.nominal_bps = parse_rate(k, v, spec)?;
                    any = true;
                }
                "dbitrate" => {
                    cfg.data_bps = parse_rate(k, v, spec)?;
                    any = true;
                }
                "fd" => {
                    cfg.fd = flag(v)?;
                    any = true;
                }
                "own" => own = Some(flag(v)?),
                _ => {
                    return Err(Error::BadSpec {
                        spec: spec.to_string(),
                        reason: format!("unknown setting {k:?} (bitrate, dbitrate, fd, own)"),
                    });
                }
            }
        }
        Ok(Self {
            name: name.to_string(),
            config: any.then_some(cfg),
            receive_own: own,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        let s = VbusSpec::parse("vbus:rig").unwrap();
        assert_eq!(
            (s.name.as_str(), s.config, s.receive_own),
            ("rig", None, None)
        );
        let s = VbusSpec::parse("vbus:t1?bitrate=500k&dbitrate=2M&fd=0&own=1").unwrap();
        assert_eq!(
            s.config,
            Some(BusConfig {
                nominal_bps: 500_000,
                data_bps: 2_000_000,
                fd: false
            })
        );
        assert_eq!(s.receive_own, Some(true));
        for bad in [
            "vbus:",
            "vbus:a/b",
            "vbus:x?bitrate=fast",
            "vbus:x?speed=1",
            "can0",
            "vbus:x?fd=2",
        ] {
            assert!(VbusSpec::parse(bad).is_err(), "{bad}");
        }
    }
}
