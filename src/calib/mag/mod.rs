//! The magnetometer's calibration from the same multi-position session.
//!
//! - [`model`]: the model `h = R S (m - o)` and its parameters.
pub mod model;

pub use model::MagParams;
