//! The physical model of a CFP slider (docs/model.md §2–7): parameters, the piezoelectric
//! cantilever, the centre-pad air bearing, short-range forces, contact, and the
//! plant right-hand side in physical coordinates.
//!
//! Everything here is in SI units (m, s, N, kg, V) unless a name says otherwise.

pub mod air_bearing;
pub mod cantilever;
pub mod contact;
pub mod linear;
pub mod params;
pub mod plant;
pub mod short_range;

pub use params::{AirBearingLaw, Params};
pub use plant::Plant;
