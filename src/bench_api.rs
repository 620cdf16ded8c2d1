//! Internals that the benchmarks time and a few tests pin, reachable from outside the crate only
//! here. Not part of the API: no documentation, no stability promise.

pub use crate::render::sampling::{hash, unit_f32};
pub use crate::render::trace::ray_epsilon;

/// The generator's counter-based uniform draws (`face::rng::unit`).
pub use crate::face::rng::unit as generator_unit;
