//! A real 68-point landmark detector: dlib's ensemble-of-regression-trees shape predictor and
//! its fHOG frontal face detector, ported to Rust and checked against dlib's own outputs.

mod serialize;
mod types;

pub use types::{Detection, FaceBox, GreyImage};
