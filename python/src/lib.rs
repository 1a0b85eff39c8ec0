//! `sledctl._sledctl`: the Python package's native module — thin bindings
//! over the libraries the CLI uses (`sled-study` for runs and sweeps,
//! `sled-record` for records, `sled-analysis` for filters and ratings,
//! `sled-pulse`/`sled-config` for pulses). No logic of its own beyond
//! turning Python arguments into the libraries' typed requests and results
//! into Python values: documents go back as the CLI's JSON text (parsed by
//! `json.loads` in `sledctl/__init__.py`, so every number is the CLI's to
//! the last digit), sample arrays as native-endian `f64` bytes (wrapped by
//! `numpy.frombuffer`, no copy per element, no NumPy C API at build time).
//!
//! Every call catches panics and turns them into `RuntimeError`; bad input
//! is `ValueError` with the library's message. Long calls run with the GIL
//! released (`Python::detach`), so Dask threads and other Python threads
//! go on meanwhile.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use sled_analysis::cfc::{
    Cfc, Convention, EndTreatment, Extension, FilterOptions, FilterSummary, PadLength, StartUp,
    filter_cfc,
};
use sled_analysis::curve::{Curve, TimeBase, resample_linear};
use sled_analysis::iso18571::{Iso18571Params, iso18571};
use sled_model::sweep::DesignSample;
use sled_model::{Method, RunOptions, SeatLaw};
use sled_study::input::{self, CodeValue};
use sled_study::sim::{RunNames, SimOut, SimRequest, named_peaks, peak_quantities, peak_units};
use sled_study::sweep::{SweepRequest, SweepText, plan, row};

/// An error for Python: bad input (`ValueError`) or a failure inside
/// (`RuntimeError`, only for a caught panic).
enum Fail {
    Value(String),
    Panic(String),
}

impl From<Fail> for PyErr {
    fn from(f: Fail) -> PyErr {
        match f {
            Fail::Value(m) => PyValueError::new_err(m),
            Fail::Panic(m) => PyRuntimeError::new_err(format!(
                "internal error in sledctl (please report it): {m}"
            )),
        }
    }
}

type Res<T> = Result<T, Fail>;

/// An error and its causes, `: `-separated, as the CLI prints them
/// (`anyhow`'s `{:#}`).
fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        out.push_str(": ");
        out.push_str(&c.to_string());
        cause = c.source();
    }
    out
}

fn value_err(e: impl std::error::Error + 'static) -> Fail {
    Fail::Value(chain(&e))
}

/// Runs `f` with the GIL released, a panic caught and reported.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> Res<T> + Send) -> PyResult<T> {
    let out = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match out {
        Ok(r) => r.map_err(PyErr::from),
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            Err(Fail::Panic(msg).into())
        }
    }
}

/// `f64`s from native-endian bytes (`numpy.ndarray.tobytes()` of float64).
fn floats(arg: &str, b: &[u8]) -> Res<Vec<f64>> {
    if !b.len().is_multiple_of(8) {
        return Err(Fail::Value(format!(
            "{arg}: {} bytes is not a whole number of float64 values",
            b.len()
        )));
    }
    Ok(b.chunks_exact(8)
        .map(|c| f64::from_ne_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

fn to_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_ne_bytes()).collect()
}

/// A value parsed by one of the CLI's parsers, its message prefixed with
/// the Python argument's name.
fn arg<T>(name: &str, text: &str, parse: impl Fn(&str) -> Result<T, String>) -> Res<T> {
    parse(text).map_err(|e| Fail::Value(format!("{name}=`{text}`: {e}")))
}

fn law(text: &str) -> Res<(SeatLaw, &'static str)> {
    match text {
        "ratchet" => Ok((SeatLaw::Ratchet, "ratchet")),
        "elastic-plastic" => Ok((SeatLaw::ElasticPlastic, "elastic-plastic")),
        other => Err(Fail::Value(format!(
            "law=`{other}`: expected `ratchet` or `elastic-plastic`"
        ))),
    }
}

fn method(text: &str) -> Res<(Method, &'static str)> {
    match text {
        "pc" => Ok((Method::predictor_corrector(), "predictor-corrector")),
        "dp" => Ok((Method::dormand_prince(), "dormand-prince")),
        other => Err(Fail::Value(format!(
            "method=`{other}`: expected `pc` (predictor-corrector) or `dp` (Dormand-Prince 5(4))"
        ))),
    }
}

fn sets(set: &[String]) -> Res<Vec<CodeValue>> {
    set.iter()
        .map(|s| arg("set", s, input::set_arg))
        .collect::<Res<Vec<_>>>()
}

fn catalog(dir: Option<&str>) -> Res<sled_pulse::Catalog> {
    sled_config::load::catalog_with(dir.map(std::path::Path::new))
        .map_err(|e| Fail::Value(format!("reading the pulse catalog: {}", chain(&e))))
}

// ---------------------------------------------------------------- simulate

/// What `simulate` returns: the `sim --json` document, then the series
/// (names, units, native-endian f64 bytes).
type SimResult = (String, Vec<String>, Vec<String>, Vec<Vec<u8>>);

#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (*, test=None, seat=None, pulse=None, pulses_dir=None, load_limiter=None,
    quo=None, slack=None, harness=false, harness_slack=None, set=Vec::new(),
    zero_damping=false, law="ratchet", method="pc", t_end="0.3s", interval="0.5ms"))]
fn simulate(
    py: Python<'_>,
    test: Option<PathBuf>,
    seat: Option<String>,
    pulse: Option<String>,
    pulses_dir: Option<String>,
    load_limiter: Option<String>,
    quo: Option<f64>,
    slack: Option<String>,
    harness: bool,
    harness_slack: Option<String>,
    set: Vec<String>,
    zero_damping: bool,
    law: &str,
    method: &str,
    t_end: &str,
    interval: &str,
) -> PyResult<SimResult> {
    let (seat_law, law_name) = self::law(law)?;
    let (method, method_name) = self::method(method)?;
    let req = SimRequest {
        test,
        seat,
        pulse,
        load_limiter: load_limiter
            .as_deref()
            .map(|t| arg("load_limiter", t, input::load_limiter_arg))
            .transpose()?,
        quo,
        slack_in: slack
            .as_deref()
            .map(|t| arg("slack", t, input::length_in_arg))
            .transpose()?,
        harness,
        harness_slack_in: harness_slack
            .as_deref()
            .map(|t| arg("harness_slack", t, input::length_in_arg))
            .transpose()?,
        set: sets(&set)?,
        zero_damping,
        seat_law,
    };
    let t_end_s = arg("t_end", t_end, input::time_s_arg)?;
    let interval_s = arg("interval", interval, input::time_s_arg)?;
    detached(py, move || {
        let catalog = catalog(pulses_dir.as_deref())?;
        let s = sled_study::sim::setup(&req, &catalog).map_err(value_err)?;
        // Where the integrator stops to sample changes its steps, and so the
        // last digits: the peaks and the document are those of the run
        // `sim --json` makes (no samples), the series those of the run
        // `sim --csv` writes (sampled every `interval`).
        let opts = RunOptions {
            method,
            t_end_s,
            output_interval_s: 0.0,
        };
        let (trace, wall_s) = sled_study::sim::run(&s, &opts).map_err(value_err)?;
        let sampled = RunOptions {
            output_interval_s: interval_s,
            ..opts
        };
        let (series, _) = sled_study::sim::run(&s, &sampled).map_err(value_err)?;
        let names = RunNames {
            seat_law: law_name,
            method: method_name,
            t_end_s,
        };
        let doc =
            serde_json::to_string(&SimOut::new(&s, names, &trace, wall_s)).map_err(value_err)?;
        // time_s, floor_decel_g, then every key of "peaks" in its order.
        let keys = named_peaks(&trace.peaks).map(|(k, _)| k);
        let mut cols: Vec<Vec<f64>> =
            vec![Vec::with_capacity(series.samples.len()); 2 + keys.len()];
        for smp in &series.samples {
            cols[0].push(smp.t_s);
            cols[1].push(DesignSample::from_sample(smp).pulse_g);
            for (c, v) in cols[2..].iter_mut().zip(peak_quantities(smp)) {
                c.push(v);
            }
        }
        let mut names = vec!["time_s".to_string(), "floor_decel_g".to_string()];
        names.extend(keys.iter().map(|k| k.to_string()));
        let mut units = vec!["s".to_string(), "G".to_string()];
        units.extend(peak_units().iter().map(|u| u.to_string()));
        Ok((
            doc,
            names,
            units,
            cols.iter().map(|c| to_bytes(c)).collect(),
        ))
    })
}

// ---------------------------------------------------------------- sweeps

/// The sweep request of the Python arguments (comma lists, as
/// `sledctl sweep` reads them).
#[allow(clippy::too_many_arguments)]
fn sweep_request(
    study: Option<String>,
    pulses: Option<String>,
    seats: Option<String>,
    load_limiters: Option<String>,
    slack: Option<String>,
    quo: Option<String>,
    vary: Option<String>,
    set: &[String],
    zero_damping: bool,
    harness: bool,
    harness_slack: Option<&str>,
    law: &str,
) -> Res<SweepRequest> {
    let text = SweepText {
        study,
        pulses,
        seat: seats,
        load_limiter: load_limiters,
        slack,
        quo,
        vary,
        set: sets(set)?,
        zero_damping,
        harness,
        harness_slack_in: harness_slack
            .map(|t| arg("harness_slack", t, input::length_in_arg))
            .transpose()?,
        seat_law: self::law(law)?.0,
        x: None,
    };
    SweepRequest::from_text(&text).map_err(value_err)
}

/// Plans a sweep (as `sledctl sweep` does) and runs the cases `indices`
/// of it (all when `None`) on `threads` worker threads (all cores when
/// `None`): the `sweep --json` rows of those cases, as JSON text, in the
/// order of `indices`, and the number of cases in the whole plan.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (*, study=None, pulses=None, seats=None, load_limiters=None, slack=None,
    quo=None, vary=None, set=Vec::new(), zero_damping=false, harness=false,
    harness_slack=None, law="ratchet", method="pc", t_end="0.3s", pulses_dir=None,
    indices=None, threads=None))]
fn sweep_cases(
    py: Python<'_>,
    study: Option<String>,
    pulses: Option<String>,
    seats: Option<String>,
    load_limiters: Option<String>,
    slack: Option<String>,
    quo: Option<String>,
    vary: Option<String>,
    set: Vec<String>,
    zero_damping: bool,
    harness: bool,
    harness_slack: Option<String>,
    law: &str,
    method: &str,
    t_end: &str,
    pulses_dir: Option<String>,
    indices: Option<Vec<usize>>,
    threads: Option<usize>,
) -> PyResult<(String, usize, f64)> {
    let req = sweep_request(
        study,
        pulses,
        seats,
        load_limiters,
        slack,
        quo,
        vary,
        &set,
        zero_damping,
        harness,
        harness_slack.as_deref(),
        law,
    )?;
    let (method, _) = self::method(method)?;
    let t_end_s = arg("t_end", t_end, input::time_s_arg)?;
    if threads == Some(0) {
        return Err(Fail::Value("threads=0: need at least one worker thread".into()).into());
    }
    detached(py, move || {
        let catalog = catalog(pulses_dir.as_deref())?;
        let plan = plan(&req, &catalog).map_err(value_err)?;
        let n = plan.cases.len();
        let indices = indices.unwrap_or_else(|| (0..n).collect());
        if let Some(bad) = indices.iter().find(|&&i| i >= n) {
            return Err(Fail::Value(format!(
                "indices: case {bad} is not in the plan of {n} cases"
            )));
        }
        let cases: Vec<_> = indices.iter().map(|&i| plan.cases[i].clone()).collect();
        let opts = RunOptions {
            method,
            t_end_s,
            output_interval_s: 0.0,
        };
        let ran = sled_study::run::run_cases(&cases, &opts, threads, &|_| {}).map_err(value_err)?;
        let rows: Vec<_> = indices
            .iter()
            .zip(&ran.results)
            .map(|(&i, r)| row(&plan, i, r))
            .collect();
        let json = serde_json::to_string(&rows).map_err(value_err)?;
        Ok((json, n, ran.wall.as_secs_f64()))
    })
}

// ---------------------------------------------------------------- records

/// One channel of a record: path, name, unit, kind, topic, metadata (JSON),
/// time and values as native-endian f64 bytes.
type ChannelOut = (
    String,
    String,
    String,
    String,
    String,
    String,
    Vec<u8>,
    Vec<u8>,
);
/// `read_record`: the `log info --json` document, the channels, the events
/// and the state transitions (JSON), the attachments (name, media type, data).
type RecordOut = (
    String,
    Vec<ChannelOut>,
    String,
    String,
    Vec<(String, String, Vec<u8>)>,
);

#[pyfunction]
fn read_record(py: Python<'_>, path: PathBuf) -> PyResult<RecordOut> {
    detached(py, move || {
        let rec = sled_record::Record::open(&path).map_err(value_err)?;
        let info =
            serde_json::to_string(&sled_record::describe::info_json(&rec)).map_err(value_err)?;
        let mut channels = Vec::new();
        for topic in rec.topics().iter().filter(|t| !t.signals.is_empty()) {
            let series = rec.group_series(&topic.topic).map_err(value_err)?;
            for (s, info) in series.iter().zip(&topic.signals) {
                channels.push((
                    info.path(),
                    s.name.clone(),
                    s.unit.clone(),
                    serde_json::to_value(s.kind)
                        .ok()
                        .and_then(|v| v.as_str().map(str::to_string))
                        .unwrap_or_default(),
                    s.topic.clone(),
                    serde_json::to_string(&info.metadata).map_err(value_err)?,
                    to_bytes(&s.time_s),
                    to_bytes(&s.values),
                ));
            }
        }
        let events = serde_json::to_string(&rec.events()).map_err(value_err)?;
        let states = serde_json::to_string(&rec.state_transitions()).map_err(value_err)?;
        let attachments = rec
            .attachments()
            .iter()
            .map(|a| (a.name.clone(), a.media_type.clone(), a.data.clone()))
            .collect();
        Ok((info, channels, events, states, attachments))
    })
}

// ---------------------------------------------------------------- analysis

#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (values, rate_hz, cfc, *, padding="odd", pad_length="10 ms",
    start="steady", convention="j211", iso6487=false, corner_tolerance_pct=3.0))]
fn filter_cfc_raw<'py>(
    py: Python<'py>,
    values: &[u8],
    rate_hz: f64,
    cfc: f64,
    padding: &str,
    pad_length: &str,
    start: &str,
    convention: &str,
    iso6487: bool,
    corner_tolerance_pct: f64,
) -> PyResult<(Bound<'py, PyBytes>, String)> {
    let x = floats("values", values)?;
    let class = Cfc::new(cfc).map_err(|e| Fail::Value(format!("cfc={cfc}: {}", chain(&e))))?;
    let named =
        |what: &str, text: &str, why: String| Fail::Value(format!("{what}=`{text}`: {why}"));
    let ends = if iso6487 {
        EndTreatment::iso6487_annex_a()
    } else {
        EndTreatment {
            extension: Extension::parse(padding).map_err(|why| named("padding", padding, why))?,
            length: PadLength::parse(pad_length).map_err(Fail::Value)?,
            start: StartUp::parse(start).map_err(|why| named("start", start, why))?,
        }
    };
    let convention = if iso6487 {
        Convention::Iso6487
    } else {
        Convention::parse(convention).map_err(|why| named("convention", convention, why))?
    };
    let options = FilterOptions::chosen(iso6487, convention, ends, corner_tolerance_pct);
    let (out, summary) = detached(py, move || {
        let f = filter_cfc(&x, rate_hz, class, &options)
            .map_err(|e| Fail::Value(format!("cannot filter with {class}: {}", chain(&e))))?;
        let warnings = f.warnings.iter().map(ToString::to_string).collect();
        let summary = FilterSummary::of(x.len(), rate_hz, class, &options, &f, warnings);
        let summary = serde_json::to_string(&summary)
            .map_err(|e| Fail::Value(format!("the filter summary: {e}")))?;
        Ok((to_bytes(&f.values), summary))
    })?;
    Ok((PyBytes::new(py, &out), summary))
}

/// ISO/TS 18571 of `comparison` against `reference`, sampled at `rate_hz`:
/// resampled onto 10 kHz (the standard's rate, what the reports rate on)
/// when sampled otherwise. The rating as JSON.
#[pyfunction]
fn iso18571_raw(
    py: Python<'_>,
    reference: &[u8],
    comparison: &[u8],
    rate_hz: f64,
) -> PyResult<String> {
    let r = floats("reference", reference)?;
    let c = floats("comparison", comparison)?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(Fail::Value(format!(
            "rate_hz={rate_hz}: must be a positive number of Hz"
        ))
        .into());
    }
    if r.len() != c.len() {
        return Err(Fail::Value(format!(
            "comparison: {} samples, the reference has {}: the curves must share one time base",
            c.len(),
            r.len()
        ))
        .into());
    }
    detached(py, move || {
        let step_s = sled_analysis::compare::ISO18571_STEP_S;
        let (r, c) = if (rate_hz * step_s - 1.0).abs() < 1e-12 {
            (r, c)
        } else {
            let t: Vec<f64> = (0..r.len()).map(|k| k as f64 / rate_hz).collect();
            let end = t.last().copied().unwrap_or(0.0);
            let base = TimeBase::spanning(0.0, end, step_s).map_err(value_err)?;
            let rc = Curve::new(&t, &r).map_err(|e| Fail::Value(format!("reference: {e}")))?;
            let cc = Curve::new(&t, &c).map_err(|e| Fail::Value(format!("comparison: {e}")))?;
            (
                resample_linear(rc, 0.0, &base).map_err(value_err)?,
                resample_linear(cc, 0.0, &base).map_err(value_err)?,
            )
        };
        let rating = iso18571(&r, &c, &Iso18571Params::default()).map_err(value_err)?;
        serde_json::to_string(&rating).map_err(value_err)
    })
}

/// HIC of a resultant head acceleration in G (`time_s`, `accel_g` as f64
/// bytes) over intervals up to `window` (`15 ms`): the `Hic` as JSON.
#[pyfunction]
fn hic_raw(py: Python<'_>, time_s: &[u8], accel_g: &[u8], window: &str) -> PyResult<String> {
    let window_s = arg("window", window, input::time_s_arg)?;
    let t = floats("time_s", time_s)?;
    let a = floats("accel_g", accel_g)?;
    detached(py, move || {
        let curve = Curve::new(&t, &a).map_err(|e| Fail::Value(format!("accel_g: {e}")))?;
        let h = sled_analysis::hic(curve, window_s).map_err(value_err)?;
        serde_json::to_string(&h).map_err(value_err)
    })
}

/// A pulse of the catalog (or a pulse file): `pulse show --json`'s summary
/// and the pulse sampled at `rate_hz` (time, G) as f64 bytes.
#[pyfunction]
#[pyo3(signature = (id, *, rate_hz=10000.0, pulses_dir=None))]
fn pulse_raw(
    py: Python<'_>,
    id: String,
    rate_hz: f64,
    pulses_dir: Option<String>,
) -> PyResult<(String, Vec<u8>, Vec<u8>)> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(Fail::Value(format!(
            "rate_hz={rate_hz}: must be a positive number of Hz"
        ))
        .into());
    }
    detached(py, move || {
        let catalog = catalog(pulses_dir.as_deref())?;
        let p = input::pulse(&id, &catalog)
            .map_err(|e| Fail::Value(format!("pulse `{id}`: {}", chain(&e))))?;
        let summary = serde_json::to_string(&p.summary()).map_err(value_err)?;
        let s = p.shape.sample(rate_hz).map_err(value_err)?;
        let t: Vec<f64> = (0..s.len()).map(|k| s.time_s(k)).collect();
        Ok((summary, to_bytes(&t), to_bytes(&s.values_g)))
    })
}

/// Table II: every code and the unit a bare number for it is in.
#[pyfunction]
fn table2_codes() -> BTreeMap<&'static str, &'static str> {
    sled_model::table2::CODES
        .iter()
        .map(|c| (c.code, c.unit))
        .collect()
}

#[pymodule]
fn _sledctl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_cases, m)?)?;
    m.add_function(wrap_pyfunction!(read_record, m)?)?;
    m.add_function(wrap_pyfunction!(filter_cfc_raw, m)?)?;
    m.add_function(wrap_pyfunction!(iso18571_raw, m)?)?;
    m.add_function(wrap_pyfunction!(hic_raw, m)?)?;
    m.add_function(wrap_pyfunction!(pulse_raw, m)?)?;
    m.add_function(wrap_pyfunction!(table2_codes, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
