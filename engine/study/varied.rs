//! What changes from run to run: a key drawn from a distribution
//! ([`Varied`], `[vary]`) or set in turn ([`Swept`], `[sweep]`).

use super::dist::Dist;
use super::keys::Key;

/// A varied input: a key and its distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct Varied {
    /// The key.
    pub key: Key,
    /// Its distribution (file units).
    pub dist: Dist,
}

/// A swept key and its values (file units).
#[derive(Clone, Debug, PartialEq)]
pub struct Swept {
    /// The key.
    pub key: Key,
    /// Values, one per sweep coordinate.
    pub values: Vec<f64>,
}
