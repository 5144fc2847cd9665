//! Transient aliasing: a worked example, and a property test over random graphs that two
//! images alive at the same time never share bytes.

mod common;

use common::*;
use probelight_graph::*;
use proptest::prelude::*;

/// a -> b -> c, each pass reading the previous image: a and c never live together.
fn chain(alias_transients: bool) -> Plan {
    let mut graph = RenderGraph::<()>::new();
    let a = graph.create_image("a", rgba8());
    let b = graph.create_image("b", rgba8());
    let c = graph.create_image("c", rgba8());
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let mut pass_a = graph.add_pass("write_a", PassKind::Graphics);
    let a = pass_a.write_color(a, clear_color());
    drop(pass_a);
    let mut pass_b = graph.add_pass("a_to_b", PassKind::Graphics);
    pass_b.read_sampled(&a, FRAGMENT);
    let b = pass_b.write_color(b, clear_color());
    drop(pass_b);
    let mut pass_c = graph.add_pass("b_to_c", PassKind::Graphics);
    pass_c.read_sampled(&b, FRAGMENT);
    let c = pass_c.write_color(c, clear_color());
    drop(pass_c);
    let mut last = graph.add_pass("c_to_out", PassKind::Graphics);
    last.read_sampled(&c, FRAGMENT);
    last.write_color(out, clear_color());
    drop(last);
    let options = CompileOptions {
        alias_transients,
        ..options()
    };
    graph.compile(&options).expect("valid").plan
}

#[test]
fn images_with_disjoint_lifetimes_share_memory() {
    let plan = chain(true);
    let [a, b, c] = [&plan.images[0], &plan.images[1], &plan.images[2]];
    let size = 1280 * 720 * 4;
    assert_eq!(a.alias, Some(AliasSlot { offset: 0, size }));
    assert_eq!(c.alias, a.alias);
    assert_eq!(
        b.alias.unwrap().offset,
        size.next_multiple_of(ESTIMATE_ALIGNMENT)
    );
    assert_eq!(c.previous_occupant, Some(a.id));
    assert_eq!((a.previous_occupant, b.previous_occupant), (None, None));
    assert_eq!(
        plan.memory.aliased_bytes,
        size.next_multiple_of(ESTIMATE_ALIGNMENT) + size
    );
    assert_eq!(
        plan.memory.unaliased_bytes,
        2 * size.next_multiple_of(ESTIMATE_ALIGNMENT) + size
    );
    assert_eq!(plan.memory.heap_bytes, plan.memory.aliased_bytes);
    assert_eq!(plan.memory.transient_images, 3);

    // c's first barrier is an aliasing barrier: undefined contents, after a's last read.
    let barrier = barrier_for(pass(&plan, "b_to_c"), c.id).unwrap();
    assert_eq!(barrier.aliased_from, Some(a.id));
    assert_eq!(barrier.old_layout, vk::ImageLayout::UNDEFINED);
    assert_eq!(barrier.src_stage, vk::PipelineStageFlags2::FRAGMENT_SHADER);
    assert_eq!(barrier.src_access, vk::AccessFlags2::NONE);
    // Other barriers are not aliasing barriers.
    let all = plan.passes.iter().flat_map(|p| &p.image_barriers);
    assert_eq!(all.filter(|b| b.aliased_from.is_some()).count(), 1);
}

#[test]
fn aliasing_off_gives_every_transient_its_own_bytes() {
    let plan = chain(false);
    let offsets: Vec<u64> = plan.images[..3]
        .iter()
        .map(|i| i.alias.unwrap().offset)
        .collect();
    let step = (1280 * 720 * 4u64).next_multiple_of(ESTIMATE_ALIGNMENT);
    assert_eq!(offsets, [0, step, 2 * step]);
    assert!(plan.images.iter().all(|i| i.previous_occupant.is_none()));
    assert_eq!(plan.memory.heap_bytes, plan.memory.unaliased_bytes);
    assert!(!plan.memory.aliasing);
}

#[test]
fn the_device_sizes_memory_when_asked() {
    let ask = |image: &PlannedImage| (u64::from(image.width) * 10, 65536);
    let mut graph = RenderGraph::<()>::new();
    let t = graph.create_image(
        "t",
        ImageDesc::absolute(vk::Format::BC7_UNORM_BLOCK, 100, 100),
    );
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let mut p = graph.add_pass("p", PassKind::Transfer);
    let t = p.write_transfer(t);
    drop(p);
    let mut q = graph.add_pass("q", PassKind::Transfer);
    q.read_transfer(&t);
    q.write_transfer(out);
    drop(q);
    let options = CompileOptions {
        image_memory: Some(&ask),
        ..options()
    };
    let plan = graph.compile(&options).unwrap().plan;
    assert_eq!(
        plan.images[0].alias,
        Some(AliasSlot {
            offset: 0,
            size: 1000
        })
    );
    assert_eq!(plan.memory.heap_alignment, 65536);
}

/// One random pass: which existing images it samples, and how many it writes with which
/// scale; `overwrite` clears an existing image again instead of creating one.
#[derive(Clone, Debug)]
struct RandomPass {
    reads: Vec<usize>,
    writes: Vec<u8>,
    overwrite: Option<usize>,
    side_effect: bool,
}

fn random_pass() -> impl Strategy<Value = RandomPass> {
    (
        prop::collection::vec(0usize..64, 0..4),
        prop::collection::vec(0u8..4, 1..3),
        prop::option::weighted(0.3, 0usize..64),
        prop::bool::weighted(0.1),
    )
        .prop_map(|(reads, writes, overwrite, side_effect)| RandomPass {
            reads,
            writes,
            overwrite,
            side_effect,
        })
}

fn random_graph(passes: &[RandomPass]) -> Plan {
    let formats = [
        vk::Format::R8G8B8A8_UNORM,
        vk::Format::R16G16B16A16_SFLOAT,
        vk::Format::R32_SFLOAT,
        vk::Format::B10G11R11_UFLOAT_PACK32,
    ];
    let mut graph = RenderGraph::<()>::new();
    let mut images: Vec<Option<ImageHandle>> = Vec::new();
    for (index, spec) in passes.iter().enumerate() {
        let created: Vec<ImageHandle> = spec
            .writes
            .iter()
            .enumerate()
            .map(|(w, &kind)| {
                let scale = [1.0, 0.5, 0.25, 2.0][kind as usize];
                let desc = ImageDesc::output_relative(formats[(index + w) % formats.len()], scale);
                graph.create_image(&format!("t{index}_{w}"), desc)
            })
            .collect();
        let written: Vec<usize> = spec
            .overwrite
            .filter(|_| !images.is_empty())
            .map(|o| o % images.len())
            .into_iter()
            .collect();
        let reads: Vec<usize> = if images.is_empty() {
            Vec::new()
        } else {
            let mut reads: Vec<usize> = spec
                .reads
                .iter()
                .map(|r| r % images.len())
                .filter(|r| !written.contains(r))
                .collect();
            reads.dedup();
            reads
        };
        let mut pass = graph.add_pass(&format!("p{index}"), PassKind::Compute);
        for &r in &reads {
            if let Some(handle) = &images[r] {
                pass.read_sampled(handle, COMPUTE);
            }
        }
        for &w in &written {
            if let Some(handle) = images[w].take() {
                images[w] = Some(pass.write_storage(handle, COMPUTE));
            }
        }
        for handle in created {
            images.push(Some(pass.write_storage(handle, COMPUTE)));
        }
        if spec.side_effect || index + 1 == passes.len() {
            pass.side_effect();
        }
    }
    graph
        .compile(&options())
        .expect("random graphs are valid")
        .plan
}

fn overlaps(a: (u64, u64), b: (u64, u64)) -> bool {
    a.0 < b.0 + b.1 && b.0 < a.0 + a.1
}

fn lifetimes_overlap(a: (usize, usize), b: (usize, usize)) -> bool {
    a.0 <= b.1 && b.0 <= a.1
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn live_images_never_share_memory(passes in prop::collection::vec(random_pass(), 1..14)) {
        let plan = random_graph(&passes);
        let placed: Vec<(&PlannedImage, (usize, usize), AliasSlot)> = plan
            .images
            .iter()
            .filter_map(|i| Some((i, i.lifetime?, i.alias?)))
            .collect();
        for (i, (a, a_life, a_slot)) in placed.iter().enumerate() {
            prop_assert_eq!(a_slot.offset % ESTIMATE_ALIGNMENT, 0);
            prop_assert!(a_slot.offset + a_slot.size <= plan.memory.heap_bytes);
            for (b, b_life, b_slot) in &placed[i + 1..] {
                if lifetimes_overlap(*a_life, *b_life) {
                    prop_assert!(
                        !overlaps((a_slot.offset, a_slot.size), (b_slot.offset, b_slot.size)),
                        "'{}' {:?} and '{}' {:?} are alive together but share memory",
                        a.name, a_slot, b.name, b_slot
                    );
                }
            }
        }
        prop_assert!(plan.memory.aliased_bytes <= plan.memory.unaliased_bytes);
        let sum: u64 = placed.iter().map(|(_, _, slot)| slot.size).sum();
        prop_assert!(plan.memory.unaliased_bytes >= sum);
    }

    #[test]
    fn aliasing_barriers_follow_the_previous_occupant(passes in prop::collection::vec(random_pass(), 1..14)) {
        let plan = random_graph(&passes);
        for image in &plan.images {
            let Some(previous) = image.previous_occupant else { continue };
            let before = &plan.images[previous.0 as usize];
            let (slot, prev_slot) = (image.alias.unwrap(), before.alias.unwrap());
            prop_assert!(overlaps((slot.offset, slot.size), (prev_slot.offset, prev_slot.size)));
            prop_assert!(before.lifetime.unwrap().1 < image.lifetime.unwrap().0);
            let first = image.lifetime.unwrap().0;
            let barrier = barrier_for(&plan.passes[first], image.id).unwrap();
            prop_assert_eq!(barrier.aliased_from, Some(previous));
            prop_assert_eq!(barrier.old_layout, vk::ImageLayout::UNDEFINED);
        }
    }

    #[test]
    fn no_barrier_between_reads_in_one_layout(passes in prop::collection::vec(random_pass(), 1..14)) {
        let plan = random_graph(&passes);
        for image in &plan.images {
            let uses: Vec<(usize, &ImageUse, bool)> = plan.passes.iter().enumerate().filter_map(|(at, p)| {
                let u = p.image_uses.iter().find(|u| u.image == image.id)?;
                Some((at, u, p.writes.contains(&image.id)))
            }).collect();
            for pair in uses.windows(2) {
                let ((_, first, first_writes), (at, second, second_writes)) = (pair[0], pair[1]);
                if !first_writes && !second_writes && first.layout == second.layout {
                    prop_assert!(barrier_for(&plan.passes[at], image.id).is_none());
                }
                if first_writes {
                    prop_assert!(barrier_for(&plan.passes[at], image.id).is_some(), "read after write needs a barrier");
                }
            }
        }
    }
}
