//! The crate's one error type: every way an analysis input can be unusable,
//! each naming the input (`what`) and the problem, so the binary can report
//! it once with its own context (file, channel) in front.

/// Why an analysis could not be done. Nothing is half-computed: a function
/// that returns an error has produced no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// A channel frequency class that is not a positive, finite number.
    #[error("channel frequency class must be a positive finite number, got {0}")]
    InvalidCfc(f64),

    /// A sample rate that is not a positive, finite number.
    #[error("sample rate must be a positive finite number of Hz, got {0}")]
    InvalidSampleRate(f64),

    /// The filter's design frequency is at or above the Nyquist frequency,
    /// where the J211 coefficient formulas have no meaning.
    #[error(
        "CFC {cfc} cannot be realised at {sample_rate_hz} Hz: its design frequency \
         {design_hz:.1} Hz must be below half the sample rate (need more than {min_rate_hz:.1} Hz)"
    )]
    SampleRateTooLowForClass {
        cfc: f64,
        sample_rate_hz: f64,
        design_hz: f64,
        min_rate_hz: f64,
    },

    /// Too few samples for the operation.
    #[error("{what}: needs at least {needed} samples, got {got}")]
    TooShort {
        what: &'static str,
        needed: usize,
        got: usize,
    },

    /// A NaN or infinite sample.
    #[error("{what}: sample {index} is not a finite number ({value})")]
    NotFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },

    /// Two sequences that must pair up sample by sample do not.
    #[error("{what}: lengths differ ({left} and {right} samples)")]
    LengthMismatch {
        what: &'static str,
        left: usize,
        right: usize,
    },

    /// Time that does not strictly increase.
    #[error(
        "{what}: time must increase, but sample {index} ({time_s} s) does not follow {previous_s} s"
    )]
    TimeNotIncreasing {
        what: &'static str,
        index: usize,
        time_s: f64,
        previous_s: f64,
    },

    /// A threshold the data never reaches (no time zero, no pulse).
    #[error("{what}: never reaches {threshold}")]
    ThresholdNotReached { what: &'static str, threshold: f64 },

    /// The data already exceed the threshold at their first sample, so the
    /// crossing (and the time zero it defines) lies before the record.
    #[error(
        "{what}: already at or above {threshold} at the first sample ({first_value}); the crossing is before the record"
    )]
    StartsAboveThreshold {
        what: &'static str,
        threshold: f64,
        first_value: f64,
    },

    /// Two curves that do not overlap in time (after alignment).
    #[error(
        "{what}: the curves do not overlap in time (one ends at {end_s} s, the other starts at {start_s} s)"
    )]
    NoOverlap {
        what: &'static str,
        start_s: f64,
        end_s: f64,
    },

    /// A negative value where only magnitudes make sense (HIC takes a
    /// resultant acceleration).
    #[error("{what}: sample {index} is negative ({value}); expected a magnitude")]
    Negative {
        what: &'static str,
        index: usize,
        value: f64,
    },

    /// A reference curve that is zero everywhere, against which no relative
    /// error or corridor can be formed.
    #[error("{what}: the reference curve is zero everywhere")]
    ZeroReference { what: &'static str },

    /// A `time_s,value` table that is not one uniformly sampled channel
    /// ([`crate::channel_csv`]); `line` is 1-based when one line is at fault.
    #[error("{}{problem}", line.map(|l| format!("line {l}: ")).unwrap_or_default())]
    ChannelCsv {
        line: Option<usize>,
        problem: String,
    },

    /// A parameter outside its meaningful range.
    #[error("invalid parameter {name}: {problem}")]
    InvalidParameter { name: &'static str, problem: String },
}

/// Shorthand used throughout the crate.
pub type Result<T> = std::result::Result<T, AnalysisError>;

/// Rejects NaN and infinite samples, naming the first bad one.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(AnalysisError::NotFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Rejects sequences shorter than `needed`.
pub(crate) fn check_len(what: &'static str, values: &[f64], needed: usize) -> Result<()> {
    if values.len() < needed {
        Err(AnalysisError::TooShort {
            what,
            needed,
            got: values.len(),
        })
    } else {
        Ok(())
    }
}
