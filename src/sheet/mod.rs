//! Expression sheets: grids of rendered tiles with labels, and round-trip sheets.

pub mod grid;
