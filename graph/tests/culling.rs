//! Passes whose outputs reach no sink are removed; the plan says which and why.

mod common;

use common::*;
use probelight_graph::*;

#[test]
fn passes_nobody_reads_are_culled_transitively() {
    let mut graph = RenderGraph::<()>::new();
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let scene = graph.create_image("scene", rgba8());
    let debug_input = graph.create_image("debug_input", rgba8());
    let debug_view = graph.create_image("debug_view", rgba8());

    let mut draw = graph.add_pass("draw", PassKind::Graphics);
    let scene = draw.write_color(scene, clear_color());
    drop(draw);
    // A chain that ends nowhere: both of its passes go.
    let mut prepare = graph.add_pass("prepare_debug", PassKind::Graphics);
    let debug_input = prepare.write_color(debug_input, clear_color());
    drop(prepare);
    let mut debug = graph.add_pass("debug", PassKind::Graphics);
    debug.read_sampled(&debug_input, FRAGMENT);
    debug.read_sampled(&scene, FRAGMENT);
    debug.write_color(debug_view, clear_color());
    drop(debug);
    let mut blit = graph.add_pass("blit", PassKind::Transfer);
    blit.read_transfer(&scene);
    blit.write_transfer(out);
    drop(blit);

    let plan = compile(graph);
    assert_eq!(names(&plan), ["draw", "blit"]);
    let culled: Vec<(&str, Vec<String>)> = plan
        .culled
        .iter()
        .map(|c| (c.name.as_str(), c.unread_outputs.clone()))
        .collect();
    assert_eq!(
        culled,
        [
            ("prepare_debug", vec!["debug_input".to_owned()]),
            ("debug", vec!["debug_view".to_owned()])
        ]
    );
    // Culled passes keep their declared edges for DOT.
    let debug = &plan.culled[1];
    assert_eq!(debug.reads.len(), 2);
    assert_eq!(debug.writes.len(), 1);
    // Their images are unused: no lifetime, no memory.
    let unused = &plan.images[debug.writes[0].0 as usize];
    assert_eq!((unused.lifetime, unused.alias), (None, None));
    assert!(unused.usage.is_empty());
    // scene's sampled use by the culled pass does not count.
    assert_eq!(
        plan.images[1].usage,
        vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC
    );
}

#[test]
fn culled_passes_never_record() {
    let mut graph = RenderGraph::<Vec<&'static str>>::new();
    let unused = graph.create_image("unused", rgba8());
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let mut dead = graph.add_pass("dead", PassKind::Graphics);
    dead.write_color(unused, clear_color());
    dead.execute(|log| log.push("dead"));
    let mut live = graph.add_pass("live", PassKind::Graphics);
    live.write_color(out, clear_color());
    live.execute(|log| log.push("live"));
    let mut compiled = graph.compile(&options()).unwrap();
    let mut log = Vec::new();
    compiled.record_pass(PassId(0), &mut log);
    compiled.record_pass(PassId(1), &mut log);
    assert_eq!(log, ["live"]);
}

#[test]
fn side_effects_and_presents_are_sinks() {
    let mut graph = RenderGraph::<()>::new();
    let counters = graph.create_buffer("counters", BufferDesc { size: 256 });
    let swapchain = import_swapchain(&mut graph);

    let mut query = graph.add_pass("gpu_query", PassKind::Compute);
    query.write_buffer(counters, COMPUTE, vk::AccessFlags2::SHADER_STORAGE_WRITE);
    query.side_effect();
    drop(query);
    let mut draw = graph.add_pass("draw", PassKind::Graphics);
    let swapchain = draw.write_color(swapchain, clear_color());
    drop(draw);
    graph
        .add_pass("present", PassKind::Graphics)
        .present(swapchain);

    let plan = compile(graph);
    assert_eq!(names(&plan), ["gpu_query", "draw", "present"]);
}

#[test]
fn only_the_final_version_of_an_imported_image_is_a_sink() {
    let mut graph = RenderGraph::<()>::new();
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let mut first = graph.add_pass("first", PassKind::Graphics);
    let out = first.write_color(out, clear_color());
    drop(first);
    // Clearing again throws the first pass's work away.
    let mut second = graph.add_pass("second", PassKind::Graphics);
    let out = second.write_color(out, clear_color());
    drop(second);
    // Loading keeps it: "third" needs "second".
    let mut third = graph.add_pass("third", PassKind::Graphics);
    third.write_color(out, LoadOp::Load);
    drop(third);

    let plan = compile(graph);
    assert_eq!(names(&plan), ["second", "third"]);
    assert_eq!(plan.culled[0].name, "first");
}

#[test]
fn attachments_read_only_by_culled_passes_are_not_stored() {
    let mut graph = RenderGraph::<()>::new();
    let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
    let depth = graph.create_image("depth", full(vk::Format::D32_SFLOAT));
    let view = graph.create_image("depth_view", rgba8());
    let mut draw = graph.add_pass("draw", PassKind::Graphics);
    draw.write_color(out, clear_color());
    let depth = draw.write_depth(depth, clear_depth());
    drop(draw);
    let mut visualise = graph.add_pass("visualise_depth", PassKind::Graphics);
    visualise.read_sampled(&depth, FRAGMENT);
    visualise.write_color(view, clear_color());
    drop(visualise);

    let plan = compile(graph);
    let draw = pass(&plan, "draw");
    assert!(draw.color_attachments[0].store, "imported: always stored");
    assert!(
        !draw.depth_attachment.as_ref().unwrap().store,
        "only a culled pass reads it"
    );
}
