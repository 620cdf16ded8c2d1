//! yanimoji: facial landmarks to avatar blendshapes, proven with pictures.
//!
//! Data flows one way; each arrow is one call. The generator and the mapper both stand on the
//! shared [`landmark_model`] and neither uses the other (`docs/architecture.md` draws the modules):
//!
//! ```text
//! FaceParams ─face::Generator─▶ FaceSample { landmarks, truth: Weights }
//! image ─detect─▶ Landmarks ─mapper─▶ Weights + HeadPose   (seed algorithm, model-based solver)
//! Avatar (avatar::load validates) + Weights ─morph─▶ PosedMesh
//! PosedMesh ─render::Scene─▶ BVH ─render::trace─▶ Film (linear beauty + AOVs)
//! Film ─output::{exr, png} (atomic)─▶ files;  image + golden ─compare─▶ verdict
//! ```
//!
//! Conventions (stated once, pinned by tests):
//! - model and world space: right-handed, metres, +Y up, the avatar looks along +Z, so **+X is
//!   the subject's left**;
//! - `_L`/`_R` blendshapes are the **subject's** left/right (ARKit's convention); in an unmirrored
//!   image the subject's left appears image-right;
//! - landmarks are image pixels, origin top-left, x right, y down; pixel (i, j) covers
//!   [i, i+1) × [j, j+1);
//! - head pose angles: see [`pose`];
//! - colours are linear (scene-referred) until a PNG is written, which encodes sRGB.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod avatar;
#[doc(hidden)]
pub mod bench_api;
pub mod blendshape;
pub mod camera;
pub mod compare;
pub mod detect;
pub mod face;
#[doc(hidden)]
pub mod fuzz_api;
pub mod golden;
pub mod input;
pub mod landmark_model;
pub mod landmarks;
pub mod mapper;
pub mod output;
pub mod pose;
pub mod render;
pub mod report;
pub mod sheet;
#[cfg(test)]
mod test_scratch;

pub use avatar::{load as load_avatar, Avatar, MorphWeights, PosedMesh};
pub use blendshape::{Blendshape, Weights};
pub use camera::Camera;
pub use compare::{compare, Raster, Tolerance, Verdict};
pub use detect::{FaceBox, FaceDetector, GreyImage, LandmarkDetector, ShapePredictor};
pub use face::{FaceParams, FaceSample, Generator};
pub use landmark_model::{Identity, LandmarkModel};
pub use landmarks::Landmarks;
pub use mapper::solve::{DetectorProfile, Solve, SolveCalibration, SolveSettings};
pub use mapper::{Calibration, Mapper, MapperKind, MapperOutput, Profile, Seed, Smoothing};
pub use pose::HeadPose;
pub use render::{Film, Renderer};
