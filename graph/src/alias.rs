//! Placing transient images in one allocation. Two images may share bytes only when their
//! lifetimes (first to last schedule position, inclusive) do not overlap.

/// One transient to place.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct Interval {
    pub lifetime: (usize, usize),
    pub size: u64,
    /// At least 1.
    pub alignment: u64,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Placement {
    /// Offset of each interval, in input order.
    pub offsets: Vec<u64>,
    pub heap_bytes: u64,
}

fn align_up(offset: u64, alignment: u64) -> u64 {
    offset.div_ceil(alignment) * alignment
}

pub(crate) fn lifetimes_overlap(a: (usize, usize), b: (usize, usize)) -> bool {
    a.0 <= b.1 && b.0 <= a.1
}

fn bytes_overlap(a_offset: u64, a_size: u64, b_offset: u64, b_size: u64) -> bool {
    a_offset < b_offset + b_size && b_offset < a_offset + a_size
}

/// Greedy: largest first, each at the lowest aligned offset clear of every placed interval
/// that is alive at the same time.
pub(crate) fn place_aliased(intervals: &[Interval]) -> Placement {
    let mut by_size: Vec<usize> = (0..intervals.len()).collect();
    by_size.sort_by_key(|&i| {
        (
            std::cmp::Reverse(intervals[i].size),
            intervals[i].lifetime.0,
            i,
        )
    });
    let mut offsets = vec![0u64; intervals.len()];
    let mut placed: Vec<usize> = Vec::new();
    for &i in &by_size {
        let item = intervals[i];
        let mut conflicts: Vec<usize> = placed
            .iter()
            .copied()
            .filter(|&p| lifetimes_overlap(intervals[p].lifetime, item.lifetime))
            .collect();
        conflicts.sort_by_key(|&p| offsets[p]);
        let mut offset = 0;
        for &p in &conflicts {
            if offset + item.size <= offsets[p] {
                break; // fits in the gap below `p`; everything after starts higher still
            }
            offset = offset.max(align_up(offsets[p] + intervals[p].size, item.alignment));
        }
        offsets[i] = offset;
        placed.push(i);
    }
    Placement {
        heap_bytes: heap_end(intervals, &offsets),
        offsets,
    }
}

/// No sharing: one after the other, in input order.
pub(crate) fn place_consecutive(intervals: &[Interval]) -> Placement {
    let mut end = 0;
    let offsets: Vec<u64> = intervals
        .iter()
        .map(|item| {
            let offset = align_up(end, item.alignment);
            end = offset + item.size;
            offset
        })
        .collect();
    Placement {
        heap_bytes: heap_end(intervals, &offsets),
        offsets,
    }
}

fn heap_end(intervals: &[Interval], offsets: &[u64]) -> u64 {
    intervals
        .iter()
        .zip(offsets)
        .map(|(item, offset)| offset + item.size)
        .max()
        .unwrap_or(0)
}

/// The intervals whose bytes `k` reuses: they overlap it in memory and end before it starts.
/// Sorted by when they end, so the last is the previous occupant.
pub(crate) fn earlier_occupants(intervals: &[Interval], offsets: &[u64], k: usize) -> Vec<usize> {
    let item = intervals[k];
    let mut earlier: Vec<usize> = (0..intervals.len())
        .filter(|&o| {
            let other = intervals[o];
            o != k
                && other.lifetime.1 < item.lifetime.0
                && bytes_overlap(offsets[o], other.size, offsets[k], item.size)
        })
        .collect();
    earlier.sort_by_key(|&o| (intervals[o].lifetime.1, o));
    earlier
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interval(first: usize, last: usize, size: u64) -> Interval {
        Interval {
            lifetime: (first, last),
            size,
            alignment: 256,
        }
    }

    #[test]
    fn disjoint_lifetimes_share_offset_zero() {
        let intervals = [interval(0, 1, 1000), interval(2, 3, 1000)];
        let placement = place_aliased(&intervals);
        assert_eq!(placement.offsets, vec![0, 0]);
        assert_eq!(placement.heap_bytes, 1000);
        assert_eq!(
            earlier_occupants(&intervals, &placement.offsets, 1),
            vec![0]
        );
    }

    #[test]
    fn overlapping_lifetimes_are_stacked_and_aligned() {
        let intervals = [interval(0, 2, 1000), interval(1, 3, 500)];
        let placement = place_aliased(&intervals);
        assert_eq!(placement.offsets, vec![0, 1024]);
        assert_eq!(placement.heap_bytes, 1524);
    }

    #[test]
    fn a_small_interval_fills_a_gap() {
        // 0 and 1 live together; 2 overlaps 1 only and fits where 0 was.
        let intervals = [
            interval(0, 1, 1000),
            interval(1, 3, 1000),
            interval(2, 3, 500),
        ];
        let placement = place_aliased(&intervals);
        assert_eq!(placement.offsets, vec![0, 1024, 0]);
    }

    #[test]
    fn consecutive_placement_sums_aligned_sizes() {
        let placement = place_consecutive(&[interval(0, 0, 1000), interval(1, 1, 10)]);
        assert_eq!(placement.offsets, vec![0, 1024]);
        assert_eq!(placement.heap_bytes, 1034);
    }
}
