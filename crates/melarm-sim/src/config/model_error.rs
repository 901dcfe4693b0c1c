//! The relative errors of the controllers' arm models ([`ModelError`]),
//! and their check.

use serde::{Deserialize, Serialize};

use super::non_negative;
use crate::error::SimError;

/// Relative errors of the controllers' arm models (each parameter's sign
/// drawn from the seed; see [`crate::believed_models`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelError {
    /// Relative error of each link mass.
    pub mass: f64,
    /// Relative error of each centre-of-gravity ratio.
    pub com: f64,
    /// Relative error of each link length.
    pub length: f64,
}

impl Default for ModelError {
    /// 5 % on masses and centres of gravity (links weighed and balanced
    /// with their cabling, hoses and covers guessed), 0.1 % on lengths
    /// (about half a millimetre a link, a measured arm).
    fn default() -> Self {
        ModelError {
            mass: 0.05,
            com: 0.05,
            length: 0.001,
        }
    }
}

impl ModelError {
    /// No model error.
    pub const NONE: ModelError = ModelError {
        mass: 0.0,
        com: 0.0,
        length: 0.0,
    };

    /// Checks each relative error: not negative and below one half.
    pub(super) fn check(&self) -> Result<(), SimError> {
        let me = self;
        for (name, v) in [
            ("model_error.mass", me.mass),
            ("model_error.com", me.com),
            ("model_error.length", me.length),
        ] {
            non_negative(name, v)?;
            if v >= 0.5 {
                return Err(SimError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be below 0.5 (a relative error)",
                });
            }
        }
        Ok(())
    }
}
