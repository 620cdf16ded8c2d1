//! The shape predictor's leaf values (65 MB for dlib's 68-point model) in one block the kernel
//! is asked to back with 2 MB pages.
//!
//! A prediction reads 7,500 leaves scattered over the whole table; with 4 KB pages nearly every
//! read also misses the TLB, and those page walks cost as much as the reads themselves. Linux
//! gives huge pages to anonymous memory only when asked (`transparent_hugepage=madvise`), which
//! std's allocator never does, hence the mapping. Where mapping fails the values stay on the heap.

/// The leaf values, read-only after construction.
pub(crate) struct LeafTable {
    storage: Storage,
    len: usize,
}

enum Storage {
    Mapped(memmap2::MmapMut),
    Heap(Vec<f32>),
}

/// Huge pages are 2 MB; a mapping that is a whole number of them can be backed entirely.
const HUGE_PAGE_BYTES: usize = 2 << 20;

impl LeafTable {
    /// A table holding `values`.
    pub(crate) fn new(values: Vec<f32>) -> Self {
        let len = values.len();
        let bytes = (len * 4).next_multiple_of(HUGE_PAGE_BYTES).max(HUGE_PAGE_BYTES);
        let storage = match memmap2::MmapMut::map_anon(bytes) {
            Ok(mut map) => {
                // Advice only: where the kernel declines, the table still works on small pages.
                let _ = map.advise(memmap2::Advice::HugePage);
                let target: &mut [f32] = bytemuck::cast_slice_mut(&mut map[..len * 4]);
                target.copy_from_slice(&values);
                Storage::Mapped(map)
            }
            Err(_) => Storage::Heap(values),
        };
        Self { storage, len }
    }

    /// The values.
    pub(crate) fn values(&self) -> &[f32] {
        match &self.storage {
            Storage::Mapped(map) => bytemuck::cast_slice(&map[..self.len * 4]),
            Storage::Heap(values) => values,
        }
    }
}

impl Clone for LeafTable {
    fn clone(&self) -> Self {
        Self::new(self.values().to_vec())
    }
}

impl std::fmt::Debug for LeafTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LeafTable({} values)", self.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_holds_exactly_its_values() {
        let values: Vec<f32> = (0..1_000_003).map(|i| i as f32 * 0.5 - 7.0).collect();
        let table = LeafTable::new(values.clone());
        assert_eq!(table.values(), &values[..]);
        assert_eq!(table.clone().values(), &values[..]);
        assert!(LeafTable::new(Vec::new()).values().is_empty());
    }
}
