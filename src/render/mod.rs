//! The BVH ray tracer: a posed mesh becomes a [`Scene`] (obvhs BVH2, our traversal), which
//! [`render`] turns into a [`Film`] of linear beauty and AOVs through a shared [`Camera`].
//! [`Renderer`] is the frame renderer every caller uses: it poses an avatar and refits one scene.
//!
//! [`Camera`]: crate::camera::Camera

mod beam;
pub(crate) mod brdf;
pub mod film;
pub mod framing;
pub(crate) mod integrator_direct;
pub(crate) mod integrator_path;
pub mod lights;
pub(crate) mod packet;
pub mod ray;
pub mod renderer;
pub(crate) mod sampling;
pub mod scene;
pub mod settings;
pub mod shapes;
mod stack;
pub(crate) mod trace;
pub(crate) mod traverse;
pub(crate) mod triangles;

pub use film::Film;
pub use lights::{DirectionalLight, Environment};
pub use ray::{Hit, Ray};
pub use renderer::{Frame, FrontalPose, Renderer};
pub use scene::{BuildPreset, Scene, ShadingModel};
pub use settings::{Integrator, Settings};
pub use trace::{render, RenderError};
