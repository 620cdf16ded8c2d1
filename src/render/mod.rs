//! The BVH ray tracer: a posed mesh becomes a [`Scene`] (obvhs BVH2, our traversal), which
//! [`render`] turns into a [`Film`] of linear beauty and AOVs through a shared [`Camera`].
//! [`Renderer`] is the frame renderer every caller uses: it poses an avatar and refits one scene.
//!
//! [`Camera`]: crate::camera::Camera

mod beam;
pub mod brdf;
pub mod film;
pub mod framing;
pub mod integrator_direct;
pub mod integrator_path;
pub mod lights;
pub mod packet;
pub mod ray;
pub mod renderer;
pub mod sampling;
pub mod scene;
pub mod settings;
pub mod shapes;
mod stack;
pub mod trace;
pub mod traverse;
pub mod triangles;

pub use film::Film;
pub use lights::{DirectionalLight, Environment};
pub use renderer::{Frame, FrontalPose, Renderer};
pub use scene::{BuildPreset, Scene, ShadingModel};
pub use settings::{Integrator, Settings};
pub use trace::{render, RenderError};
