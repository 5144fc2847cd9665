//! Phase 9 of `compile()`: placing transient images in one allocation. Two images may share
//! bytes only when their lifetimes (first to last schedule position, inclusive) do not
//! overlap.

use super::{CompileOptions, ESTIMATE_ALIGNMENT};
use crate::error::ErrorKind;
use crate::plan::{AliasSlot, MemoryReport, PlannedImage};
use crate::resource::ResourceId;
use crate::usage::texel_bytes;

/// For each image, the transients that used its memory earlier in the frame (latest last).
pub(crate) type Occupancy = Vec<Vec<ResourceId>>;

/// Places the used transients in one allocation, sharing memory where lifetimes allow (if
/// enabled), and reports the bytes with and without aliasing.
pub(crate) fn place_transients(
    images: &mut [PlannedImage],
    options: &CompileOptions,
) -> Result<(MemoryReport, Occupancy), ErrorKind> {
    let transients: Vec<usize> = (0..images.len())
        .filter(|&i| !images[i].imported && images[i].lifetime.is_some())
        .collect();
    let intervals = transients
        .iter()
        .map(|&i| {
            let image = &images[i];
            let (size, alignment) = match options.image_memory {
                Some(ask_device) => ask_device(image),
                None => estimate_memory(image)?,
            };
            let lifetime = image.lifetime.unwrap_or_default();
            Ok(Interval {
                lifetime,
                size,
                alignment: alignment.max(1),
            })
        })
        .collect::<Result<Vec<_>, ErrorKind>>()?;
    let aliased = place_aliased(&intervals);
    let unaliased = place_consecutive(&intervals);
    let chosen = if options.alias_transients {
        &aliased
    } else {
        &unaliased
    };
    let mut occupancy: Occupancy = vec![Vec::new(); images.len()];
    for (k, &i) in transients.iter().enumerate() {
        let earlier: Vec<ResourceId> = earlier_occupants(&intervals, &chosen.offsets, k)
            .into_iter()
            .map(|other| images[transients[other]].id)
            .collect();
        images[i].alias = Some(AliasSlot {
            offset: chosen.offsets[k],
            size: intervals[k].size,
        });
        images[i].previous_occupant = earlier.last().copied();
        occupancy[i] = earlier;
    }
    let memory = MemoryReport {
        aliasing: options.alias_transients,
        aliased_bytes: aliased.heap_bytes,
        unaliased_bytes: unaliased.heap_bytes,
        heap_bytes: chosen.heap_bytes,
        heap_alignment: intervals.iter().map(|i| i.alignment).max().unwrap_or(1),
        transient_images: transients.len(),
    };
    Ok((memory, occupancy))
}

/// Texel size times texels over all mips and layers; alignment [`ESTIMATE_ALIGNMENT`].
fn estimate_memory(image: &PlannedImage) -> Result<(u64, u64), ErrorKind> {
    let texel = texel_bytes(image.format).ok_or_else(|| ErrorKind::UnknownFormatSize {
        image: image.name.clone(),
        format: format!("{:?}", image.format),
    })?;
    let texels: u64 = (0..image.mip_levels)
        .map(|level| {
            let side = |s: u32| u64::from((s >> level).max(1));
            side(image.width).saturating_mul(side(image.height))
        })
        .fold(0, u64::saturating_add);
    Ok((
        texel
            .saturating_mul(texels)
            .saturating_mul(u64::from(image.layers)),
        ESTIMATE_ALIGNMENT,
    ))
}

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
    offset.div_ceil(alignment).saturating_mul(alignment)
}

pub(crate) fn lifetimes_overlap(a: (usize, usize), b: (usize, usize)) -> bool {
    a.0 <= b.1 && b.0 <= a.1
}

fn bytes_overlap(a_offset: u64, a_size: u64, b_offset: u64, b_size: u64) -> bool {
    a_offset < b_offset.saturating_add(b_size) && b_offset < a_offset.saturating_add(a_size)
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
        let mut offset = 0u64;
        for &p in &conflicts {
            if offset.saturating_add(item.size) <= offsets[p] {
                break; // fits in the gap below `p`; everything after starts higher still
            }
            let end = offsets[p].saturating_add(intervals[p].size);
            offset = offset.max(align_up(end, item.alignment));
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
            end = offset.saturating_add(item.size);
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
        .map(|(item, offset)| offset.saturating_add(item.size))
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
