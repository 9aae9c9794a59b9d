//! Partition of the particle range for race-free, thread-count-independent force accumulation.

/// Chunk boundaries `s_0 = 0 < s_1 < … < s_K = N` such that every pair `(i, j)` of the half list
/// with `i` in chunk `k` has `j < s_{k+2}`: the pairs of chunk `k` write only to chunks `k` and
/// `k + 1`. All even chunks can then run at once, then all odd chunks, each chunk serially; the
/// order in which any particle receives its contributions is fixed by the list alone, whatever
/// the number of threads.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ForceChunks {
    bounds: Vec<u32>,
}

impl ForceChunks {
    /// Builds the partition from a CSR half list (`offsets.len() == N + 1`, neighbours `j > i`).
    /// Chunks hold at least `min_size` particles (except the last).
    pub fn from_half_list(offsets: &[u32], neighbors: &[u32], min_size: usize) -> Self {
        let n = offsets.len().saturating_sub(1);
        let min_size = min_size.max(1);
        let mut bounds = vec![0u32];
        if n == 0 {
            return Self { bounds };
        }
        let reach = |i: usize| -> usize {
            let s = &neighbors[offsets[i] as usize..offsets[i + 1] as usize];
            s.iter().copied().max().map_or(i + 1, |j| j as usize + 1)
        };
        let mut lo = 0usize;
        let mut hi = min_size.min(n);
        bounds.push(hi as u32);
        while hi < n {
            let m = (lo..hi).map(reach).max().unwrap_or(hi);
            let next = m.max(hi + min_size).min(n);
            bounds.push(next as u32);
            lo = hi;
            hi = next;
        }
        Self { bounds }
    }

    /// Heap bytes held (capacity of the boundaries).
    pub fn memory_bytes(&self) -> usize {
        self.bounds.capacity() * std::mem::size_of::<u32>()
    }

    /// Boundaries `s_0..=s_K`.
    pub fn bounds(&self) -> &[u32] {
        &self.bounds
    }

    /// Number of chunks `K`.
    pub fn len(&self) -> usize {
        self.bounds.len() - 1
    }

    /// `true` for an empty particle range.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Particle range of chunk `k`.
    pub fn chunk(&self, k: usize) -> std::ops::Range<usize> {
        self.bounds[k] as usize..self.bounds[k + 1] as usize
    }

    /// Range chunk `k` may write to: chunks `k` and `k + 1`.
    pub fn write_range(&self, k: usize) -> std::ops::Range<usize> {
        let end = self.bounds[(k + 2).min(self.len())] as usize;
        self.bounds[k] as usize..end
    }
}
