//! What every procedural generator shares, 3-D ([`crate::procedural`]) and 2-D
//! ([`crate::procedural2d`]): the error type, the size limit and the parsers of parameter values.
//! It stands below both, so the 2-D generators do not reach up into the table that lists them.
//! Its public items are re-exported from [`crate::procedural`].

use crate::scene::SceneError;
use crate::spec::{parse_value, SpecError};

/// Largest triangle count a generator will produce (a guard against typos like `tris=1e12`).
pub const MAX_PROCEDURAL_TRIANGLES: usize = 1 << 27;

/// Why a procedural scene could not be generated; messages list the valid choices.
#[derive(Debug, thiserror::Error)]
pub enum ProcError {
    /// The text is not `NAME[:key=value,...]`.
    #[error("malformed scene spec {spec:?}: {reason} (expected NAME[:key=value,...])")]
    Malformed {
        /// The spec.
        spec: String,
        /// What is wrong.
        reason: String,
    },
    /// No generator of that name.
    #[error("unknown scene generator {name:?}; generators: {valid}")]
    UnknownGenerator {
        /// The name given.
        name: String,
        /// Comma-separated generator names.
        valid: String,
    },
    /// Unknown key or bad value (the message names the generator and lists valid keys).
    #[error("{0}")]
    Param(SpecError),
    /// The parameters are individually valid but inconsistent.
    #[error("{spec}: {reason}")]
    Invalid {
        /// The spec.
        spec: String,
        /// What is wrong.
        reason: String,
    },
    /// The generated mesh was rejected (e.g. too large).
    #[error(transparent)]
    Scene(#[from] SceneError),
}

/// Parse an integer in `min..=max`.
pub(crate) fn parse_count(v: &str, min: u64, max: u64) -> Result<u64, String> {
    let x: u64 = parse_value(v, &format!("an integer in {min}..={max}"))?;
    if x < min || x > max {
        return Err(format!("expected an integer in {min}..={max}"));
    }
    Ok(x)
}

/// Parse a finite number in `(0, max]`.
pub(crate) fn parse_pos(v: &str, max: f64) -> Result<f64, String> {
    let what = format!("a finite number in (0, {max}]");
    let x: f64 = parse_value(v, &what)?;
    if !(x.is_finite() && x > 0.0 && x <= max) {
        return Err(format!("expected {what}"));
    }
    Ok(x)
}

/// Parse a finite number in `[0, max]`.
pub(crate) fn parse_nonneg(v: &str, max: f64) -> Result<f64, String> {
    let what = format!("a finite number in [0, {max}]");
    let x: f64 = parse_value(v, &what)?;
    if !(x.is_finite() && (0.0..=max).contains(&x)) {
        return Err(format!("expected {what}"));
    }
    Ok(x)
}

/// Refuse a scene of more than [`MAX_PROCEDURAL_TRIANGLES`] triangles before it is generated.
pub(crate) fn check_size(spec: &str, tris: usize) -> Result<(), ProcError> {
    if tris > MAX_PROCEDURAL_TRIANGLES {
        return Err(ProcError::Invalid {
            spec: spec.to_string(),
            reason: format!("{tris} triangles requested, the limit is {MAX_PROCEDURAL_TRIANGLES}"),
        });
    }
    Ok(())
}
