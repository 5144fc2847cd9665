//! Barrier minimality and the hazard kinds: no barrier between two reads in one layout, a
//! memory barrier after a write, an execution dependency alone before a write that follows
//! reads.

mod common;

use common::*;
use probelight_graph::*;

use vk::AccessFlags2 as A;
use vk::ImageLayout as L;
use vk::PipelineStageFlags2 as S;

/// "produce" writes `shared`; then `readers` passes sample it (each writing its own output),
/// with the given stages.
fn fan_out(stages: &[S]) -> (Plan, ResourceId) {
    let mut graph = RenderGraph::<()>::new();
    let shared = graph.create_image("shared", rgba8());
    let id = shared.id();
    let mut produce = graph.add_pass("produce", PassKind::Graphics);
    let shared = produce.write_color(shared, clear_color());
    drop(produce);
    for (index, &stage) in stages.iter().enumerate() {
        let name = format!("reader{index}");
        let out = graph.import_image(&name, rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
        let mut reader = graph.add_pass(&name, PassKind::Graphics);
        reader.read_sampled(&shared, stage);
        reader.write_color(out, clear_color());
    }
    (compile(graph), id)
}

#[test]
fn no_barrier_between_two_reads_in_the_same_layout() {
    let (plan, shared) = fan_out(&[S::FRAGMENT_SHADER, S::FRAGMENT_SHADER, S::FRAGMENT_SHADER]);
    assert!(barrier_for(pass(&plan, "reader0"), shared).is_some());
    assert!(barrier_for(pass(&plan, "reader1"), shared).is_none());
    assert!(barrier_for(pass(&plan, "reader2"), shared).is_none());
}

#[test]
fn the_first_read_barrier_covers_every_reader_stage() {
    let (plan, shared) = fan_out(&[S::FRAGMENT_SHADER, S::COMPUTE_SHADER]);
    let barrier = barrier_for(pass(&plan, "reader0"), shared).unwrap();
    assert_eq!(barrier.dst_stage, S::FRAGMENT_SHADER | S::COMPUTE_SHADER);
    assert_eq!(barrier.dst_access, A::SHADER_SAMPLED_READ);
    assert!(barrier_for(pass(&plan, "reader1"), shared).is_none());
}

#[test]
fn write_after_read_is_an_execution_dependency_only() {
    let mut graph = RenderGraph::<()>::new();
    let image = graph.create_image("image", rgba8());
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let mut write = graph.add_pass("write", PassKind::Compute);
    let image = write.write_storage(image, S::COMPUTE_SHADER);
    drop(write);
    let mut read = graph.add_pass("read", PassKind::Compute);
    read.read_storage(&image, S::COMPUTE_SHADER);
    let out = read.write_storage(out, S::COMPUTE_SHADER);
    drop(read);
    let mut overwrite = graph.add_pass("overwrite", PassKind::Compute);
    let image = overwrite.write_storage(image, S::COMPUTE_SHADER);
    drop(overwrite);
    let mut again = graph.add_pass("write_again", PassKind::Compute);
    again.read_storage(&image, S::COMPUTE_SHADER);
    again.read_storage(&out, S::COMPUTE_SHADER);
    again.write_storage(out, S::COMPUTE_SHADER);
    drop(again);
    let plan = compile(graph);
    let id = ResourceId(0);

    // Read after write, same layout (GENERAL): a memory barrier, no transition.
    let raw = barrier_for(pass(&plan, "read"), id).unwrap();
    assert_eq!((raw.old_layout, raw.new_layout), (L::GENERAL, L::GENERAL));
    assert_eq!(
        (raw.src_access, raw.dst_access),
        (A::SHADER_STORAGE_WRITE, A::SHADER_STORAGE_READ)
    );
    // Write after read: wait for the reads, nothing to make available.
    let war = barrier_for(pass(&plan, "overwrite"), id).unwrap();
    assert_eq!(
        (war.src_stage, war.src_access),
        (S::COMPUTE_SHADER, A::NONE)
    );
    assert_eq!(war.dst_access, A::SHADER_STORAGE_WRITE);
    // Read-modify-write of `out` merges into one use: read and write access together.
    let rmw = barrier_for(pass(&plan, "write_again"), ResourceId(1)).unwrap();
    assert_eq!(rmw.src_access, A::SHADER_STORAGE_WRITE);
    assert_eq!(
        rmw.dst_access,
        A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE
    );
}

#[test]
fn write_after_write_is_a_memory_barrier() {
    let mut graph = RenderGraph::<()>::new();
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let mut first = graph.add_pass("first", PassKind::Graphics);
    let out = first.write_color(out, clear_color());
    drop(first);
    let mut second = graph.add_pass("second", PassKind::Graphics);
    second.write_color(out, LoadOp::Load);
    drop(second);
    let plan = compile(graph);
    let waw = barrier_for(pass(&plan, "second"), ResourceId(0)).unwrap();
    assert_eq!(
        (waw.old_layout, waw.new_layout),
        (L::ATTACHMENT_OPTIMAL, L::ATTACHMENT_OPTIMAL)
    );
    assert_eq!(waw.src_access, A::COLOR_ATTACHMENT_WRITE);
    assert_eq!(
        waw.dst_access,
        A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE
    );
}

#[test]
fn imported_images_start_in_their_initial_state_and_end_in_their_final_one() {
    let mut graph = RenderGraph::<()>::new();
    let read_only = ImageState {
        layout: L::READ_ONLY_OPTIMAL,
        stage: S::FRAGMENT_SHADER,
        access: A::SHADER_SAMPLED_READ,
    };
    let history = graph.import_image("history", rgba8(), read_only, read_only);
    let environment = graph.import_image("environment", rgba8(), read_only, read_only);
    let mut accumulate = graph.add_pass("accumulate", PassKind::Graphics);
    accumulate.read_sampled(&environment, S::FRAGMENT_SHADER);
    accumulate.write_color(history, LoadOp::Load);
    drop(accumulate);
    let plan = compile(graph);

    let accumulate = pass(&plan, "accumulate");
    // Already readable: sampling the environment needs nothing.
    assert!(barrier_for(accumulate, ResourceId(1)).is_none());
    let before = barrier_for(accumulate, ResourceId(0)).unwrap();
    assert_eq!(
        (before.old_layout, before.new_layout),
        (L::READ_ONLY_OPTIMAL, L::ATTACHMENT_OPTIMAL)
    );
    assert_eq!(
        (before.src_stage, before.src_access),
        (S::FRAGMENT_SHADER, A::NONE)
    );
    assert_eq!(plan.final_barriers.len(), 1);
    let after = &plan.final_barriers[0];
    assert_eq!(after.image, ResourceId(0));
    assert_eq!(
        (after.old_layout, after.new_layout),
        (L::ATTACHMENT_OPTIMAL, L::READ_ONLY_OPTIMAL)
    );
    assert_eq!(
        (after.src_stage, after.src_access),
        (S::COLOR_ATTACHMENT_OUTPUT, A::COLOR_ATTACHMENT_WRITE)
    );
    assert_eq!(
        (after.dst_stage, after.dst_access),
        (S::FRAGMENT_SHADER, A::SHADER_SAMPLED_READ)
    );
}

#[test]
fn buffers_get_memory_barriers_and_readback_is_made_visible_to_the_host() {
    let mut graph = RenderGraph::<()>::new();
    let image = graph.create_image("image", rgba8());
    let lights = graph.create_buffer("lights", BufferDesc { size: 1024 });
    let readback = graph.import_buffer(
        "readback",
        BufferDesc {
            size: 1280 * 720 * 4,
        },
    );
    let mut upload = graph.add_pass("upload", PassKind::Transfer);
    let lights = upload.write_buffer(lights, S::ALL_TRANSFER, A::TRANSFER_WRITE);
    drop(upload);
    let mut shade = graph.add_pass("shade", PassKind::Graphics);
    shade.read_buffer(&lights, S::FRAGMENT_SHADER, A::UNIFORM_READ);
    let image = shade.write_color(image, clear_color());
    drop(shade);
    let mut copy = graph.add_pass("copy", PassKind::Transfer);
    copy.read_transfer(&image);
    copy.write_buffer(readback, S::ALL_TRANSFER, A::TRANSFER_WRITE);
    drop(copy);
    let plan = compile(graph);

    assert!(pass(&plan, "upload").buffer_barriers.is_empty());
    let shade = pass(&plan, "shade");
    assert_eq!(shade.buffer_barriers.len(), 1);
    let b = shade.buffer_barriers[0];
    assert_eq!(
        (b.src_stage, b.src_access),
        (S::ALL_TRANSFER, A::TRANSFER_WRITE)
    );
    assert_eq!(
        (b.dst_stage, b.dst_access),
        (S::FRAGMENT_SHADER, A::UNIFORM_READ)
    );
    assert!(pass(&plan, "copy").buffer_barriers.is_empty());
    assert_eq!(plan.final_buffer_barriers.len(), 1);
    let host = plan.final_buffer_barriers[0];
    assert_eq!(
        (host.buffer, host.dst_stage, host.dst_access),
        (ResourceId(1), S::HOST, A::HOST_READ)
    );
    use vk::BufferUsageFlags as U;
    assert_eq!(plan.buffers[0].usage, U::TRANSFER_DST | U::UNIFORM_BUFFER);
    assert_eq!(plan.buffers[1].usage, U::TRANSFER_DST);
}
