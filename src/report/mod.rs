//! Reports that measure the mapper against the generator's ground truth.

mod dense;
pub mod detected;
pub mod detections;
pub mod detector_cv;
pub mod detector_fit;
pub mod fit_set;
pub mod plot;
pub mod roundtrip;
mod sampling;
mod stats;
pub mod table;

pub use roundtrip::{
    run, run_from, DetectorReport, LandmarkSource, MapperConfig, RoundTrip, RoundTripSpec, SampleResult,
};
pub use stats::{BlendshapeStats, Summary};
