//! SAE J211-1 / ISO 6487 channel frequency class (CFC) filters: the
//! standard's phaseless four-pole Butterworth low-pass, realised as its
//! two-pole section run forward and then backward over the record.
//!
//! # The section (SAE J211-1 Appendix C)
//!
//! With T the sample interval and the design frequency ω_d = 2π·CFC·k,
//!
//! ```text
//! ω_a = tan(ω_d·T/2)
//! a0 = ω_a² / (1 + √2·ω_a + ω_a²),  a1 = 2·a0,  a2 = a0
//! b1 = −2·(ω_a² − 1) / (1 + √2·ω_a + ω_a²)
//! b2 = (−1 + √2·ω_a − ω_a²) / (1 + √2·ω_a + ω_a²)
//! y[n] = a0·x[n] + a1·x[n−1] + a2·x[n−2] + b1·y[n−1] + b2·y[n−2]
//! ```
//!
//! J211-1 uses k = 2.0775 ([`Convention::SaeJ211`], the default); ISO 6487
//! writes k = 1.25·5/3 ≈ 2.0833 ([`Convention::Iso6487`], as FlexPro's
//! documentation of the two standards and `pyisomme`'s ISO-6487 method have
//! it). This is the bilinear transform of the analogue two-pole Butterworth,
//! pre-warped to ω_d; forward and backward it has the squared magnitude
//! `1 / (1 + (tan(πf/f_s) / ω_a)⁴)` and no phase shift, and its −3 dB point
//! is `f_s/π · atan(ω_a·(√2 − 1)^¼)`. As f_s → ∞ that tends to
//! 0.8023·k·CFC ≈ 5/3·CFC, the channel's F_N; at finite rates it moves up
//! (CFC 1000 at 10 kHz: 1751 Hz), which [`CfcDesign::warnings`] reports.
//!
//! # The ends of the record
//!
//! A recursive filter needs a past it has not seen. Tools differ here, so
//! the treatment is explicit ([`EndTreatment`]): how the record is extended
//! before each end ([`Extension`], [`PadLength`]) and how each pass's
//! recursion is started ([`StartUp`]). The default,
//! [`EndTreatment::j211_default`], extends each end by 10 ms of its odd
//! (point) reflection — J211-1 asks for at least 10 ms of data or padding
//! beyond the interval of interest — and starts each pass in the steady state
//! of its first sample. It is exactly `scipy.signal.filtfilt(b, a, x,
//! padtype="odd", padlen=round(0.010·f_s))`, which the tests check to 1e-9.

use serde::Serialize;

use crate::corridor::{CorridorReport, ResponseCorridor};
use crate::error::{AnalysisError, Result, check_finite, check_len};

/// A channel frequency class: the number J211-1 and ISO 6487 name a
/// channel's frequency response by (numerically its F_H in Hz).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize)]
#[serde(transparent)]
pub struct Cfc(f64);

impl Cfc {
    /// Vehicle structure and sled acceleration, seat and belt loads.
    pub const CFC_60: Cfc = Cfc(60.0);
    /// Dummy thorax and pelvis accelerations, vehicle structure.
    pub const CFC_180: Cfc = Cfc(180.0);
    /// Dummy forces and moments.
    pub const CFC_600: Cfc = Cfc(600.0);
    /// Dummy head acceleration.
    pub const CFC_1000: Cfc = Cfc(1000.0);

    /// Any class: a positive, finite number.
    pub fn new(class: f64) -> Result<Self> {
        if class.is_finite() && class > 0.0 {
            Ok(Cfc(class))
        } else {
            Err(AnalysisError::InvalidCfc(class))
        }
    }

    /// The class number.
    pub fn class(self) -> f64 {
        self.0
    }
}

impl std::fmt::Display for Cfc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CFC {}", self.0)
    }
}

/// Which standard's design-frequency factor k (ω_d = 2π·CFC·k) to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convention {
    /// SAE J211-1 Appendix C: k = 2.0775.
    #[default]
    SaeJ211,
    /// ISO 6487: k = 1.25·5/3.
    Iso6487,
}

impl Convention {
    /// The names, as `sledctl filter --convention` spells them.
    pub const NAMES: [(&'static str, Convention); 2] = [
        ("j211", Convention::SaeJ211),
        ("iso6487", Convention::Iso6487),
    ];

    /// The convention of a name (`j211`); the error lists the names.
    pub fn parse(text: &str) -> std::result::Result<Convention, String> {
        by_name(&Self::NAMES, text)
    }

    /// The factor k.
    pub fn factor(self) -> f64 {
        match self {
            Convention::SaeJ211 => 2.0775,
            Convention::Iso6487 => 1.25 * 5.0 / 3.0,
        }
    }
}

/// The two-pole section in J211-1's names (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coefficients {
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
    pub b1: f64,
    pub b2: f64,
}

impl Coefficients {
    /// The same section as `scipy.signal.lfilter`'s `(b, a)`: J211 writes the
    /// feedback terms with a plus sign, scipy with a minus.
    pub fn as_lfilter(&self) -> ([f64; 3], [f64; 3]) {
        ([self.a0, self.a1, self.a2], [1.0, -self.b1, -self.b2])
    }

    /// Magnitude of one pass at `f_hz`, evaluated from the coefficients.
    fn single_pass_gain(&self, f_hz: f64, sample_rate_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * f_hz / sample_rate_hz;
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        let num_re = self.a0 + self.a1 * c1 + self.a2 * c2;
        let num_im = self.a1 * s1 + self.a2 * s2;
        let den_re = 1.0 - self.b1 * c1 - self.b2 * c2;
        let den_im = -self.b1 * s1 - self.b2 * s2;
        (num_re.hypot(num_im)) / (den_re.hypot(den_im))
    }
}

/// A CFC filter designed for one sample rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CfcDesign {
    pub cfc: Cfc,
    pub sample_rate_hz: f64,
    pub convention: Convention,
    pub coefficients: Coefficients,
}

impl CfcDesign {
    /// Designs the section for `cfc` at `sample_rate_hz`. Fails when the
    /// design frequency k·CFC is not below the Nyquist frequency.
    pub fn new(cfc: Cfc, sample_rate_hz: f64, convention: Convention) -> Result<Self> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(AnalysisError::InvalidSampleRate(sample_rate_hz));
        }
        let design_hz = cfc.class() * convention.factor();
        if design_hz >= sample_rate_hz / 2.0 {
            return Err(AnalysisError::SampleRateTooLowForClass {
                cfc: cfc.class(),
                sample_rate_hz,
                design_hz,
                min_rate_hz: 2.0 * design_hz,
            });
        }
        let wd = 2.0 * std::f64::consts::PI * design_hz;
        let t = 1.0 / sample_rate_hz;
        let wa = (wd * t / 2.0).tan();
        let sqrt2 = std::f64::consts::SQRT_2;
        let den = 1.0 + sqrt2 * wa + wa * wa;
        let a0 = wa * wa / den;
        let coefficients = Coefficients {
            a0,
            a1: 2.0 * a0,
            a2: a0,
            b1: -2.0 * (wa * wa - 1.0) / den,
            b2: (-1.0 + sqrt2 * wa - wa * wa) / den,
        };
        Ok(Self {
            cfc,
            sample_rate_hz,
            convention,
            coefficients,
        })
    }

    /// The design frequency k·CFC (Hz).
    pub fn design_frequency_hz(&self) -> f64 {
        self.cfc.class() * self.convention.factor()
    }

    /// ω_a = tan(ω_d·T/2).
    fn warped(&self) -> f64 {
        (std::f64::consts::PI * self.design_frequency_hz() / self.sample_rate_hz).tan()
    }

    /// The forward-and-backward magnitude at `f_hz` (linear), evaluated from
    /// the coefficients.
    pub fn gain(&self, f_hz: f64) -> f64 {
        let g = self
            .coefficients
            .single_pass_gain(f_hz, self.sample_rate_hz);
        g * g
    }

    /// The forward-and-backward magnitude at `f_hz` in dB.
    pub fn gain_db(&self, f_hz: f64) -> f64 {
        20.0 * self.gain(f_hz).log10()
    }

    /// The −3 dB point of the forward-and-backward filter (Hz), exact for the
    /// digital filter: `f_s/π · atan(ω_a·(√2 − 1)^¼)`.
    pub fn minus_3db_hz(&self) -> f64 {
        let ratio = (std::f64::consts::SQRT_2 - 1.0).powf(0.25);
        self.sample_rate_hz / std::f64::consts::PI * (self.warped() * ratio).atan()
    }

    /// The class's corridor.
    pub fn corridor(&self) -> ResponseCorridor {
        ResponseCorridor::for_class(self.cfc)
    }

    /// This design's response at the corridor's check frequencies.
    pub fn check_corridor(&self) -> CorridorReport {
        let corridor = self.corridor();
        CorridorReport::check(
            corridor,
            &corridor.check_frequencies_hz(),
            self.sample_rate_hz,
            |f| self.gain_db(f),
        )
    }

    /// What a user should know about this design at this sample rate: the
    /// −3 dB point more than `tolerance` (a fraction, e.g. 0.03) away from
    /// the class's F_N, and any check frequency where the response is above
    /// the corridor, or below it up to F_N. (Below the lower limit above
    /// F_N — more attenuation than the corridor's −24 dB/octave, which the
    /// pre-warped section has near Nyquist — is in [`Self::check_corridor`]
    /// but not warned about; see [`crate::corridor`].)
    pub fn warnings(&self, tolerance: f64) -> Vec<FilterWarning> {
        let mut warnings = Vec::new();
        let nominal_hz = self.corridor().fn_hz;
        let actual_hz = self.minus_3db_hz();
        let deviation = actual_hz / nominal_hz - 1.0;
        if deviation.abs() > tolerance {
            warnings.push(FilterWarning::CornerShifted {
                cfc: self.cfc,
                sample_rate_hz: self.sample_rate_hz,
                minus_3db_hz: actual_hz,
                nominal_hz,
                deviation,
            });
        }
        let fn_hz = self.corridor().fn_hz;
        let report = self.check_corridor();
        let warned = report
            .points
            .iter()
            .filter(|p| p.above_upper || (p.below_lower && p.frequency_hz <= fn_hz));
        for point in warned {
            warnings.push(FilterWarning::OutsideCorridor {
                cfc: self.cfc,
                sample_rate_hz: self.sample_rate_hz,
                frequency_hz: point.frequency_hz,
                response_db: point.response_db,
                upper_db: point.upper_db,
                lower_db: point.lower_db,
            });
        }
        warnings
    }

    /// Filters `x` (sampled at this design's rate) with the given end
    /// treatment. Returns the filtered samples, the padding used per end,
    /// and the warning if the padding had to be shortened. (Callers use
    /// [`filter_cfc`], which adds the design's own warnings.)
    pub(crate) fn apply(
        &self,
        x: &[f64],
        ends: &EndTreatment,
    ) -> Result<(Vec<f64>, usize, Option<FilterWarning>)> {
        check_len("CFC filter input", x, MIN_SAMPLES)?;
        check_finite("CFC filter input", x)?;
        let n = x.len();
        let requested = ends.requested_samples(self.sample_rate_hz)?;
        let (pad, shortened) = match ends.extension {
            Extension::None => (0, None),
            Extension::Constant => (requested, None),
            Extension::Odd | Extension::Even if requested > n - 1 => (
                n - 1,
                Some(FilterWarning::PaddingShortened {
                    requested_samples: requested,
                    used_samples: n - 1,
                }),
            ),
            Extension::Odd | Extension::Even => (requested, None),
        };
        let mut data = extend(x, ends.extension, pad);
        pass(&self.coefficients, &mut data, ends.start);
        data.reverse();
        pass(&self.coefficients, &mut data, ends.start);
        data.reverse();
        data.truncate(pad + n);
        data.drain(..pad);
        Ok((data, pad, shortened))
    }
}

/// The fewest samples the filter accepts.
pub const MIN_SAMPLES: usize = 3;

/// How the record is extended before its first and after its last sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Extension {
    /// Not extended.
    None,
    /// Odd (point) reflection about the end sample, `2·x[0] − x[k]`: keeps
    /// the value and slope at the end, so a straight line passes unchanged
    /// (`scipy` `padtype="odd"`, ISO 6487's example algorithm).
    Odd,
    /// Even (mirror) reflection without repeating the end sample, `x[k]`
    /// (`scipy` `padtype="even"`).
    Even,
    /// The end sample held (`scipy` `padtype="constant"`).
    Constant,
}

/// A value of one of these option enums by its name (`sledctl filter`'s
/// and the Python package's spelling); the error lists the names.
fn by_name<T: Copy>(names: &[(&str, T)], text: &str) -> std::result::Result<T, String> {
    names
        .iter()
        .find(|(n, _)| *n == text)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let all: Vec<&str> = names.iter().map(|(n, _)| *n).collect();
            let (last, rest) = all.split_last().map_or(("", &[][..]), |(l, r)| (*l, r));
            format!("expected {} or {last}", rest.join(", "))
        })
}

impl Extension {
    /// The names, as `sledctl filter --padding` spells them.
    pub const NAMES: [(&'static str, Extension); 4] = [
        ("odd", Extension::Odd),
        ("even", Extension::Even),
        ("constant", Extension::Constant),
        ("none", Extension::None),
    ];

    /// The extension of a name (`odd`); the error lists the names.
    pub fn parse(text: &str) -> std::result::Result<Extension, String> {
        by_name(&Self::NAMES, text)
    }

    /// One line saying what the extension does, for a command's help.
    pub fn help(self) -> &'static str {
        match self {
            Extension::Odd => "Odd (point) reflection about the end sample: keeps value and slope",
            Extension::Even => "Mirror reflection",
            Extension::Constant => "The end sample held",
            Extension::None => "No extension",
        }
    }
}

/// How many samples each end is extended by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PadLength {
    /// A number of samples.
    Samples(usize),
    /// A duration, rounded to the nearest sample.
    Seconds(f64),
    /// `max(10 ms, 100 samples)`, as `pyisomme` 1.1.0's ISO 6487 method has it
    /// (the count truncated, not rounded).
    Iso6487,
}

impl PadLength {
    /// `10 ms`, `0.01 s`, `100 samples`: what `sledctl filter --pad-length`
    /// and the Python package's `pad_length` take (the messages name the
    /// flag, as the command line shows them).
    pub fn parse(text: &str) -> std::result::Result<PadLength, String> {
        let t = text.trim();
        let split = t.find(|c: char| {
            !(c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-')
        });
        let (number, unit) = match split {
            Some(i) => (t[..i].trim(), t[i..].trim()),
            None => (t, ""),
        };
        let usage = "(10 ms, 0.01 s, 100 samples)";
        let value: f64 = number
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| {
                format!("--pad-length '{text}': expected a non-negative number with a unit {usage}")
            })?;
        match unit {
            "samples" | "sample" if value.fract() == 0.0 => Ok(PadLength::Samples(value as usize)),
            "samples" | "sample" => Err(format!(
                "--pad-length '{text}': a number of samples must be whole"
            )),
            "" => Err(format!("--pad-length '{text}': say the unit {usage}")),
            // A duration in any unit of time, read by `sled-units`.
            _ => sled_units::parse_as(t, &sled_units::Expected::dim(sled_units::Dimension::TIME))
                .map(|q| PadLength::Seconds(q.value_si()))
                .map_err(|e| match e {
                    sled_units::UnitError::UnknownUnit { unit, .. } => format!(
                        "--pad-length '{text}': unknown unit '{unit}' (use a time such as s, ms, us, or samples)"
                    ),
                    e => format!("--pad-length '{text}': {e} (or a number of samples)"),
                }),
        }
    }
}

/// How each pass's recursion is started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartUp {
    /// From rest: the past inputs and outputs are zero (`scipy.signal.lfilter`
    /// without `zi`). A record that does not start at zero rings.
    Rest,
    /// In the steady state of the first sample, as if it had been held
    /// forever (`scipy.signal.filtfilt`'s `lfilter_zi · x[0]`).
    SteadyState,
    /// The first two outputs set to the mean of the first ten inputs and the
    /// recursion run from the third sample, as ISO 6487's example algorithm
    /// (as `pyisomme` 1.1.0 implements it).
    MeanOfFirstTen,
}

impl StartUp {
    /// The names, as `sledctl filter --start` spells them.
    pub const NAMES: [(&'static str, StartUp); 3] = [
        ("steady", StartUp::SteadyState),
        ("rest", StartUp::Rest),
        ("mean-of-ten", StartUp::MeanOfFirstTen),
    ];

    /// The start-up of a name (`steady`); the error lists the names.
    pub fn parse(text: &str) -> std::result::Result<StartUp, String> {
        by_name(&Self::NAMES, text)
    }

    /// One line saying how a pass starts, for a command's help.
    pub fn help(self) -> &'static str {
        match self {
            StartUp::SteadyState => "In the steady state of the first sample (scipy's filtfilt)",
            StartUp::Rest => "From zero state",
            StartUp::MeanOfFirstTen => {
                "First two outputs at the mean of the first ten inputs (ISO 6487 example)"
            }
        }
    }
}

/// The end treatment: extension, its length, and the start-up of each pass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EndTreatment {
    pub extension: Extension,
    pub length: PadLength,
    pub start: StartUp,
}

impl Default for EndTreatment {
    fn default() -> Self {
        Self::j211_default()
    }
}

impl EndTreatment {
    /// The default: 10 ms of odd reflection at each end, each pass started in
    /// the steady state of its first sample. Equal to `scipy.signal.filtfilt`
    /// with `padtype="odd"` and `padlen` = 10 ms of samples. (If the record
    /// is shorter than that, the reflection is shortened to the record and a
    /// warning says so.)
    pub fn j211_default() -> Self {
        Self {
            extension: Extension::Odd,
            length: PadLength::Seconds(0.010),
            start: StartUp::SteadyState,
        }
    }

    /// No extension, each pass started from rest: the bare recursion, what a
    /// filter with no end handling does.
    pub fn none() -> Self {
        Self {
            extension: Extension::None,
            length: PadLength::Samples(0),
            start: StartUp::Rest,
        }
    }

    /// ISO 6487's example algorithm as `pyisomme` 1.1.0 implements it: odd
    /// reflection over max(10 ms, 100 samples) (at most the record less one
    /// sample), each pass started from the mean of its first ten samples.
    /// Use with [`Convention::Iso6487`] to reproduce `pyisomme`.
    pub fn iso6487_annex_a() -> Self {
        Self {
            extension: Extension::Odd,
            length: PadLength::Iso6487,
            start: StartUp::MeanOfFirstTen,
        }
    }

    /// `scipy.signal.filtfilt(b, a, x, padtype, padlen)` (method "pad").
    pub fn scipy(extension: Extension, padlen: usize) -> Self {
        Self {
            extension,
            length: PadLength::Samples(padlen),
            start: StartUp::SteadyState,
        }
    }

    fn requested_samples(&self, sample_rate_hz: f64) -> Result<usize> {
        if self.extension == Extension::None {
            return Ok(0);
        }
        match self.length {
            PadLength::Samples(n) => Ok(n),
            PadLength::Seconds(s) if s.is_finite() && s >= 0.0 => {
                // Saturating: a padding longer than the record is shortened
                // later anyway.
                Ok((s * sample_rate_hz).round().min(usize::MAX as f64) as usize)
            }
            PadLength::Seconds(s) => Err(AnalysisError::InvalidParameter {
                name: "padding length",
                problem: format!("{s} s is not a non-negative duration"),
            }),
            PadLength::Iso6487 => Ok((0.01 / (1.0 / sample_rate_hz)).max(100.0) as usize),
        }
    }
}

/// Extends `x` by `pad` samples at each end.
fn extend(x: &[f64], extension: Extension, pad: usize) -> Vec<f64> {
    let n = x.len();
    let mut out = Vec::with_capacity(n + 2 * pad);
    let (first, last) = (x[0], x[n - 1]);
    match extension {
        Extension::None => {}
        Extension::Odd => out.extend((1..=pad).rev().map(|k| 2.0 * first - x[k])),
        Extension::Even => out.extend((1..=pad).rev().map(|k| x[k])),
        Extension::Constant => out.extend(std::iter::repeat_n(first, pad)),
    }
    out.extend_from_slice(x);
    match extension {
        Extension::None => {}
        Extension::Odd => out.extend((1..=pad).map(|k| 2.0 * last - x[n - 1 - k])),
        Extension::Even => out.extend((1..=pad).map(|k| x[n - 1 - k])),
        Extension::Constant => out.extend(std::iter::repeat_n(last, pad)),
    }
    out
}

/// One forward pass of the J211 section over `data`, in place. The sum is
/// formed in the standard's order (inputs, then outputs).
fn pass(c: &Coefficients, data: &mut [f64], start: StartUp) {
    let Coefficients { a0, a1, a2, b1, b2 } = *c;
    let (mut x1, mut x2, mut y1, mut y2, from) = match start {
        StartUp::Rest => (0.0, 0.0, 0.0, 0.0, 0),
        StartUp::SteadyState => (data[0], data[0], data[0], data[0], 0),
        StartUp::MeanOfFirstTen => {
            let m = data.len().min(10);
            let mean = data[..m].iter().sum::<f64>() / m as f64;
            let (x_first, x_second) = (data[0], data[1]);
            data[0] = mean;
            data[1] = mean;
            (x_second, x_first, mean, mean, 2)
        }
    };
    for v in &mut data[from..] {
        let x0 = *v;
        let y0 = a0 * x0 + a1 * x1 + a2 * x2 + b1 * y1 + b2 * y2;
        *v = y0;
        x2 = x1;
        x1 = x0;
        y2 = y1;
        y1 = y0;
    }
}

/// Something the caller should tell the user; the filtering still happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FilterWarning {
    /// The sample rate is low for the class: the digital filter's −3 dB
    /// point is away from the class's F_N by more than the tolerance.
    CornerShifted {
        cfc: Cfc,
        sample_rate_hz: f64,
        minus_3db_hz: f64,
        nominal_hz: f64,
        /// `minus_3db_hz / nominal_hz − 1`.
        deviation: f64,
    },
    /// The design's response leaves the class's corridor at a check
    /// frequency.
    OutsideCorridor {
        cfc: Cfc,
        sample_rate_hz: f64,
        frequency_hz: f64,
        response_db: f64,
        upper_db: f64,
        lower_db: Option<f64>,
    },
    /// The record is shorter than the requested reflection.
    PaddingShortened {
        requested_samples: usize,
        used_samples: usize,
    },
}

impl std::fmt::Display for FilterWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FilterWarning::CornerShifted {
                cfc,
                sample_rate_hz,
                minus_3db_hz,
                nominal_hz,
                deviation,
            } => write!(
                f,
                "sample rate {sample_rate_hz} Hz is low for {cfc}: the filter's -3 dB point is \
                 {minus_3db_hz:.0} Hz instead of {nominal_hz:.0} Hz ({:+.1} %)",
                deviation * 100.0
            ),
            FilterWarning::OutsideCorridor {
                cfc,
                sample_rate_hz,
                frequency_hz,
                response_db,
                upper_db,
                lower_db,
            } => {
                write!(
                    f,
                    "{cfc} at {sample_rate_hz} Hz leaves the J211/ISO 6487 corridor at {frequency_hz:.1} Hz: \
                     {response_db:.2} dB, limits {upper_db:+.2} dB"
                )?;
                match lower_db {
                    Some(l) => write!(f, " / {l:+.2} dB"),
                    None => Ok(()),
                }
            }
            FilterWarning::PaddingShortened {
                requested_samples,
                used_samples,
            } => write!(
                f,
                "the record is shorter than the requested end padding: reflected {used_samples} \
                 samples instead of {requested_samples}"
            ),
        }
    }
}

/// Options of [`filter_cfc`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FilterOptions {
    pub convention: Convention,
    pub ends: EndTreatment,
    /// How far (as a fraction) the −3 dB point may move from F_N before a
    /// [`FilterWarning::CornerShifted`] is returned.
    pub corner_tolerance: f64,
}

impl Default for FilterOptions {
    fn default() -> Self {
        Self {
            convention: Convention::SaeJ211,
            ends: EndTreatment::j211_default(),
            corner_tolerance: DEFAULT_CORNER_TOLERANCE,
        }
    }
}

impl FilterOptions {
    /// The options as `sledctl filter` and the Python package take them:
    /// ISO 6487's example algorithm (`iso6487`: its convention and end
    /// treatment, [`EndTreatment::iso6487_annex_a`]) or the given ones, with
    /// the corner tolerance in percent.
    pub fn chosen(
        iso6487: bool,
        convention: Convention,
        ends: EndTreatment,
        corner_tolerance_pct: f64,
    ) -> Self {
        let corner_tolerance = corner_tolerance_pct / 100.0;
        if iso6487 {
            return Self {
                convention: Convention::Iso6487,
                ends: EndTreatment::iso6487_annex_a(),
                corner_tolerance,
            };
        }
        Self {
            convention,
            ends,
            corner_tolerance,
        }
    }
}

/// What was done to a filtered channel, as `sledctl filter --json` and the
/// Python package's `filter_cfc` report it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FilterSummary {
    pub samples: usize,
    pub sample_rate_hz: f64,
    pub cfc: f64,
    pub convention: Convention,
    pub ends: EndTreatment,
    pub pad_samples: usize,
    pub design_frequency_hz: f64,
    pub minus_3db_hz: f64,
    pub warnings: Vec<String>,
}

impl FilterSummary {
    /// The summary of `filtered`, `samples` long at `sample_rate_hz`, filtered
    /// with `cfc` and `options`; `warnings` are the caller's (the filter's
    /// own and any about the input).
    pub fn of(
        samples: usize,
        sample_rate_hz: f64,
        cfc: Cfc,
        options: &FilterOptions,
        filtered: &Filtered,
        warnings: Vec<String>,
    ) -> Self {
        Self {
            samples,
            sample_rate_hz,
            cfc: cfc.class(),
            convention: options.convention,
            ends: options.ends,
            pad_samples: filtered.pad_samples,
            design_frequency_hz: filtered.design.design_frequency_hz(),
            minus_3db_hz: filtered.minus_3db_hz,
            warnings,
        }
    }
}

/// The default [`FilterOptions::corner_tolerance`]: 3 %. CFC 1000 at
/// 10 kHz (+6.1 %) is warned about, at 20 kHz (+2.3 %) it is not.
pub const DEFAULT_CORNER_TOLERANCE: f64 = 0.03;

/// A filtered channel and what was done to it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Filtered {
    pub values: Vec<f64>,
    pub design: CfcDesign,
    pub ends: EndTreatment,
    /// Samples of extension used at each end.
    pub pad_samples: usize,
    /// The digital filter's −3 dB point (Hz).
    pub minus_3db_hz: f64,
    pub warnings: Vec<FilterWarning>,
}

/// Filters a uniformly sampled channel with a CFC filter: the function the
/// reports, the `sledctl filter` command and everything else use.
pub fn filter_cfc(
    x: &[f64],
    sample_rate_hz: f64,
    cfc: Cfc,
    options: &FilterOptions,
) -> Result<Filtered> {
    if !(options.corner_tolerance.is_finite() && options.corner_tolerance >= 0.0) {
        return Err(AnalysisError::InvalidParameter {
            name: "corner tolerance",
            problem: format!(
                "{} is not a non-negative fraction",
                options.corner_tolerance
            ),
        });
    }
    let design = CfcDesign::new(cfc, sample_rate_hz, options.convention)?;
    let (values, pad_samples, shortened) = design.apply(x, &options.ends)?;
    let mut warnings = design.warnings(options.corner_tolerance);
    warnings.extend(shortened);
    Ok(Filtered {
        values,
        design,
        ends: options.ends,
        pad_samples,
        minus_3db_hz: design.minus_3db_hz(),
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(cfc: f64, fs: f64) -> CfcDesign {
        CfcDesign::new(Cfc::new(cfc).unwrap(), fs, Convention::SaeJ211).unwrap()
    }

    #[test]
    fn pad_lengths_carry_units() {
        assert_eq!(PadLength::parse("10 ms").unwrap(), PadLength::Seconds(0.01));
        assert_eq!(PadLength::parse("0.02s").unwrap(), PadLength::Seconds(0.02));
        assert_eq!(
            PadLength::parse("100 samples").unwrap(),
            PadLength::Samples(100)
        );
        assert!(PadLength::parse("100").is_err());
        assert!(PadLength::parse("1.5 samples").is_err());
        assert!(PadLength::parse("10 furlongs").is_err());
        assert!(PadLength::parse("-1 ms").is_err());
        // Any unit of time, through sled-units.
        assert_eq!(
            PadLength::parse("10000 us").unwrap(),
            PadLength::Seconds(0.01)
        );
        assert_eq!(
            PadLength::parse("10000 µs").unwrap(),
            PadLength::Seconds(0.01)
        );
        let e = PadLength::parse("10 kg").unwrap_err();
        assert!(
            e.starts_with("--pad-length '10 kg': expected a time"),
            "{e}"
        );
        assert!(
            PadLength::parse("100")
                .unwrap_err()
                .contains("say the unit")
        );
        let e = PadLength::parse("10 furlongs").unwrap_err();
        assert!(
            e.starts_with("--pad-length '10 furlongs': unknown unit 'furlongs'"),
            "{e}"
        );
    }

    #[test]
    fn iso6487_replaces_the_convention_and_the_ends() {
        let ends = EndTreatment::scipy(Extension::Even, 7);
        let given = FilterOptions::chosen(false, Convention::SaeJ211, ends, 5.0);
        assert_eq!(given.ends, ends);
        assert_eq!(given.convention, Convention::SaeJ211);
        assert!((given.corner_tolerance - 0.05).abs() < 1e-15);
        let iso = FilterOptions::chosen(true, Convention::SaeJ211, ends, 3.0);
        assert_eq!(iso.convention, Convention::Iso6487);
        assert_eq!(iso.ends, EndTreatment::iso6487_annex_a());
        assert_eq!(iso.corner_tolerance, 0.03);
    }

    #[test]
    fn the_summary_says_what_was_done() {
        let x: Vec<f64> = (0..200).map(|i| f64::from(i % 7)).collect();
        let opts = FilterOptions::default();
        let cfc = Cfc::new(60.0).unwrap();
        let f = filter_cfc(&x, 10_000.0, cfc, &opts).unwrap();
        let s = FilterSummary::of(x.len(), 10_000.0, cfc, &opts, &f, vec!["w".into()]);
        assert_eq!(
            (s.samples, s.cfc, s.pad_samples),
            (200, 60.0, f.pad_samples)
        );
        assert_eq!(s.design_frequency_hz, f.design.design_frequency_hz());
        assert_eq!(s.minus_3db_hz, f.minus_3db_hz);
        assert_eq!(s.warnings, ["w"]);
    }

    #[test]
    fn option_names_have_help() {
        for (_, e) in Extension::NAMES {
            assert!(!e.help().is_empty());
        }
        assert_eq!(Extension::Even.help(), "Mirror reflection");
        assert_eq!(StartUp::Rest.help(), "From zero state");
    }

    #[test]
    fn cfc_1000_at_10_khz_has_its_corner_near_1750_hz_and_warns() {
        let d = design(1000.0, 10_000.0);
        let f3 = d.minus_3db_hz();
        assert!((f3 - 1751.04).abs() < 0.01, "{f3}");
        // The closed form is the −3 dB point of the coefficients' response.
        assert!((d.gain_db(f3) + 10.0 * 2f64.log10()).abs() < 1e-9);
        let w = d.warnings(DEFAULT_CORNER_TOLERANCE);
        assert!(
            matches!(w.as_slice(), [FilterWarning::CornerShifted { deviation, .. }] if (*deviation - 0.0612).abs() < 1e-3),
            "{w:?}"
        );
        assert!(
            w[0].to_string().contains("1751 Hz instead of 1650 Hz"),
            "{}",
            w[0]
        );
    }

    #[test]
    fn cfc_1000_at_20_khz_does_not_warn() {
        let d = design(1000.0, 20_000.0);
        assert!((d.minus_3db_hz() / 1650.0 - 1.023).abs() < 1e-3);
        assert_eq!(d.warnings(DEFAULT_CORNER_TOLERANCE), vec![]);
    }

    #[test]
    fn corner_tends_to_five_thirds_cfc_at_high_rates() {
        for cfc in [60.0, 180.0, 600.0, 1000.0] {
            let f3 = design(cfc, 1e7).minus_3db_hz();
            let analog = 2.0775 * cfc * (2f64.sqrt() - 1.0).powf(0.25);
            assert!((f3 / analog - 1.0).abs() < 1e-6, "{cfc}: {f3} vs {analog}");
            assert!((f3 / (cfc * 5.0 / 3.0) - 1.0).abs() < 1e-3);
        }
    }

    #[test]
    fn design_rejects_a_class_above_nyquist() {
        let e = CfcDesign::new(Cfc::CFC_1000, 4000.0, Convention::SaeJ211).unwrap_err();
        assert!(
            matches!(e, AnalysisError::SampleRateTooLowForClass { .. }),
            "{e}"
        );
        assert!(CfcDesign::new(Cfc::CFC_60, 0.0, Convention::SaeJ211).is_err());
        assert!(Cfc::new(-1.0).is_err() && Cfc::new(f64::NAN).is_err());
    }

    #[test]
    fn unity_gain_at_dc_and_the_coefficients_sum_to_one() {
        for conv in [Convention::SaeJ211, Convention::Iso6487] {
            let d = CfcDesign::new(Cfc::CFC_180, 10_000.0, conv).unwrap();
            let c = d.coefficients;
            assert!((c.a0 + c.a1 + c.a2 + c.b1 + c.b2 - 1.0).abs() < 1e-14);
            assert!((d.gain(0.0) - 1.0).abs() < 1e-12, "{}", d.gain(0.0));
        }
    }

    #[test]
    fn a_straight_line_passes_once_the_start_up_has_settled() {
        // Odd reflection continues a line as a line; what is left is the
        // steady-state start's transient (it assumes the line was flat),
        // which has decayed by e^(−ζω·pad). With CFC 60's 2-pole section at
        // 10 kHz, 10 ms of padding leaves ~1e-4 of the slope's lag; 50 ms
        // leaves nothing visible.
        let fs = 10_000.0;
        let x: Vec<f64> = (0..2000).map(|i| 3.0 + 50.0 * i as f64 / fs).collect();
        let worst = |ends: EndTreatment| {
            let options = FilterOptions {
                ends,
                ..FilterOptions::default()
            };
            let out = filter_cfc(&x, fs, Cfc::CFC_60, &options).unwrap();
            x.iter()
                .zip(&out.values)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let short = worst(EndTreatment::j211_default());
        assert!(short > 1e-5 && short < 1e-3, "{short}");
        let long = worst(EndTreatment {
            length: PadLength::Seconds(0.05),
            ..EndTreatment::j211_default()
        });
        assert!(long < 1e-9, "{long}");
        // In the middle the line is untouched even with the short padding.
        let out = filter_cfc(&x, fs, Cfc::CFC_60, &FilterOptions::default()).unwrap();
        assert_eq!(out.pad_samples, 100);
        assert!((out.values[1000] - x[1000]).abs() < 1e-9);
    }

    #[test]
    fn from_rest_a_constant_record_rings_at_the_start() {
        let x = vec![5.0; 1000];
        let rest = CfcDesign::new(Cfc::CFC_60, 10_000.0, Convention::SaeJ211)
            .unwrap()
            .apply(&x, &EndTreatment::none())
            .unwrap()
            .0;
        assert!((rest[0] - 5.0).abs() > 1.0);
        let steady = filter_cfc(&x, 10_000.0, Cfc::CFC_60, &FilterOptions::default()).unwrap();
        assert!(steady.values.iter().all(|v| (v - 5.0).abs() < 1e-12));
    }

    #[test]
    fn a_short_record_shortens_the_reflection_and_says_so() {
        let x: Vec<f64> = (0..20).map(|i| (i as f64).sin()).collect();
        let out = filter_cfc(&x, 10_000.0, Cfc::CFC_60, &FilterOptions::default()).unwrap();
        assert_eq!(out.pad_samples, 19);
        assert!(out.warnings.contains(&FilterWarning::PaddingShortened {
            requested_samples: 100,
            used_samples: 19
        }));
        assert!(filter_cfc(&x[..2], 10_000.0, Cfc::CFC_60, &FilterOptions::default()).is_err());
        let mut bad = x.clone();
        bad[7] = f64::NAN;
        assert!(matches!(
            filter_cfc(&bad, 10_000.0, Cfc::CFC_60, &FilterOptions::default()),
            Err(AnalysisError::NotFinite { index: 7, .. })
        ));
    }

    #[test]
    fn extensions_follow_scipys_definitions() {
        let x = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(
            extend(&x, Extension::Odd, 2),
            vec![-2.0, 0.0, 1.0, 2.0, 4.0, 8.0, 12.0, 14.0]
        );
        assert_eq!(
            extend(&x, Extension::Even, 2),
            vec![4.0, 2.0, 1.0, 2.0, 4.0, 8.0, 4.0, 2.0]
        );
        assert_eq!(
            extend(&x, Extension::Constant, 2),
            vec![1.0, 1.0, 1.0, 2.0, 4.0, 8.0, 8.0, 8.0]
        );
        assert_eq!(extend(&x, Extension::None, 0), x.to_vec());
    }
}

#[cfg(test)]
mod option_names {
    use super::*;

    #[test]
    fn every_option_name_parses_to_its_value_and_an_unknown_one_lists_them() {
        for (n, v) in Extension::NAMES {
            assert_eq!(Extension::parse(n), Ok(v));
        }
        for (n, v) in StartUp::NAMES {
            assert_eq!(StartUp::parse(n), Ok(v));
        }
        for (n, v) in Convention::NAMES {
            assert_eq!(Convention::parse(n), Ok(v));
        }
        assert_eq!(
            Extension::parse("mirror"),
            Err("expected odd, even, constant or none".to_string())
        );
        assert_eq!(
            StartUp::parse(""),
            Err("expected steady, rest or mean-of-ten".to_string())
        );
        assert_eq!(
            Convention::parse("J211"),
            Err("expected j211 or iso6487".to_string())
        );
    }
}
