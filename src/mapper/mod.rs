//! The mapper stage: landmarks → blendshape weights and head pose.

pub mod solve;
