//! Expression sheets: grids of rendered, labelled tiles of one avatar, and round-trip sheets.

pub mod expression;
pub mod grid;
pub mod roundtrip;
pub mod roundtrip_animation;
pub mod tiles;

pub use expression::{blendshape_entries, preset_entries, render_sheet, Entry, LandmarkOverlay, Sheet};
pub use roundtrip::render_roundtrip_sheet;
pub use roundtrip_animation::{RoundtripAnimator, RoundtripFrame};
pub use tiles::TileRenderer;
