//! Reports that measure the mapper against the generator's ground truth.

pub mod plot;
pub mod roundtrip;
mod stats;
pub mod table;

pub use roundtrip::{run, MapperChoice, RoundTrip, RoundTripSpec, SampleResult};
pub use stats::{BlendshapeStats, Summary};
