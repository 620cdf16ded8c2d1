//! Packs a glTF JSON document and its binary buffer into a `.glb` container (glTF 2.0 §4.4).

/// The `.glb` bytes: the 12-byte header, the JSON chunk padded with spaces and the BIN chunk
/// padded with zeros to four bytes (the BIN chunk is left out when `bin` is empty).
#[must_use]
pub fn glb_bytes(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let padded = |bytes: &[u8], fill: u8| {
        let mut v = bytes.to_vec();
        v.resize(bytes.len().next_multiple_of(4), fill);
        v
    };
    let (json, bin) = (padded(json, b' '), padded(bin, 0));
    let bin_chunk = if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total = 12 + 8 + json.len() + bin_chunk;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_padded_and_the_length_adds_up() {
        let glb = glb_bytes(b"{\"a\":1}", &[1, 2, 3, 4, 5]);
        assert_eq!(&glb[0..4], b"glTF");
        assert_eq!(u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize, glb.len());
        assert_eq!(u32::from_le_bytes(glb[12..16].try_into().unwrap()), 8, "7 JSON bytes padded to 8");
        assert_eq!(&glb[20..28], b"{\"a\":1} ");
        assert_eq!(u32::from_le_bytes(glb[28..32].try_into().unwrap()), 8, "5 BIN bytes padded to 8");
        assert_eq!(&glb[32..36], b"BIN\0");
        assert_eq!(&glb[36..], &[1, 2, 3, 4, 5, 0, 0, 0]);
        assert_eq!(glb_bytes(b"{}", &[]).len(), 12 + 8 + 4, "no BIN chunk without a buffer");
    }
}
