//! The one error type of this crate.

/// What went wrong reading or converting a quantity. Messages are written to
/// be shown to a person after a location ("rig.toml:12: sled.stroke: …").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// The text does not start with a number.
    #[error("`{text}` is not a number with a unit (write e.g. `5660 lbf`, `200 ms`, `5 in`)")]
    NotAQuantity {
        /// The text as given.
        text: String,
    },
    /// A symbol is not a known unit.
    #[error("unknown unit `{unit}` in `{text}`{hint}")]
    UnknownUnit {
        /// The unknown symbol.
        unit: String,
        /// The whole text.
        text: String,
        /// Extra advice, starting with "; ", or empty.
        hint: String,
    },
    /// The unit expression does not parse.
    #[error("bad unit `{text}`: {reason}")]
    BadUnit {
        /// The unit text.
        text: String,
        /// Why.
        reason: String,
    },
    /// The quantity has the wrong dimension for where it is used.
    #[error("expected {expected}, got {got}")]
    WrongDimension {
        /// What was expected, e.g. "a force (lbf, N, kN)".
        expected: String,
        /// What was given, e.g. "a length (`5 in`)".
        got: String,
    },
    /// A number without unit where a dimensioned quantity is expected.
    #[error(
        "expected {expected}, got the bare number `{text}`; write it with its unit, e.g. `{text} {example}`"
    )]
    MissingUnit {
        /// What was expected.
        expected: String,
        /// The number as given.
        text: String,
        /// A unit to suggest.
        example: String,
    },
    /// The number is NaN or infinite.
    #[error("`{text}` is not a finite number")]
    NotFinite {
        /// The text as given.
        text: String,
    },
    /// The value is outside what the field allows.
    #[error("`{text}`: {why}")]
    OutOfRange {
        /// The text as given.
        text: String,
        /// What the field allows.
        why: String,
    },
}
