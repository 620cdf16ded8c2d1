//! The landmark model's fingerprint (a 64-bit FNV-1a hash of its numbers): what a calibration file
//! or a detector profile was made for. The same hash serves the detector profile's own fingerprint.

use super::LandmarkModel;

impl LandmarkModel {
    /// A 64-bit FNV-1a hash of the neutral anchors, the 51 anchor deltas and the head pivot (as f32
    /// bits), in hex.
    #[must_use]
    pub fn fingerprint(&self) -> String {
        let pivot = self.head_pivot;
        let points = self.neutral_anchors.iter().chain(self.anchor_deltas.iter().flatten());
        let bytes = points
            .chain(std::iter::once(&pivot))
            .flat_map(|p| p.to_array())
            .flat_map(|v| v.to_bits().to_le_bytes());
        format!("fnv1a64:{:016x}", fnv1a64(bytes))
    }
}

/// The 64-bit FNV-1a hash of `bytes`.
pub(crate) fn fnv1a64(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes
        .into_iter()
        .fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}
