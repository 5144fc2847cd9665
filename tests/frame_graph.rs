//! The real frame's render graph on lavapipe: poisoned transient memory changes nothing (no pass
//! reads what it did not write, aliased or not), synchronization validation finds nothing,
//! aliasing saves memory, culling follows the output, and every Vulkan object is destroyed.

mod common;

use std::sync::atomic::Ordering;

use common::{job, render_with, renderer};
use probelight::frame::Output;
use probelight::job::Overrides;

#[test]
fn poisoned_transients_change_nothing() {
    let r = renderer();
    // Glow and SSAA on, so that the most passes and transients take part.
    let job = job(
        "spot_studio.toml",
        &Overrides {
            ssaa: Some(2),
            batch: Some(8),
            ..Default::default()
        },
    );
    let mut settings = job.settings(Output::Hdr).unwrap();
    settings.glow = Some(Default::default());
    let clean = render_with(&r, &job, &settings);
    settings.poison_transients = Some(probelight::vk::Poison::default());
    let poisoned = render_with(&r, &job, &settings);
    assert!(
        poisoned.rgb.iter().flatten().all(|v| v.is_finite()),
        "a pass read poisoned (NaN) memory"
    );
    assert_eq!(
        clean, poisoned,
        "poisoning transient memory changed the image"
    );
}

#[test]
fn aliasing_saves_memory_and_culling_follows_the_output() {
    let r = renderer();
    let job = job(
        "spot_studio.toml",
        &Overrides {
            batch: Some(8),
            ..Default::default()
        },
    );
    let plan = |output| {
        let settings = job.settings(output).unwrap();
        let mut scene = job.upload(&r, &settings).unwrap();
        let declared =
            probelight::frame::declare(&r, &scene, &settings, &mut Default::default()).unwrap();
        let compiled = probelight::frame::compile(&r, declared.graph, &settings, None);
        scene.destroy(&r.ctx);
        compiled.unwrap().plan
    };
    let hdr = plan(Output::Hdr);
    let ldr = plan(Output::Ldr);
    let names =
        |p: &probelight_graph::Plan| p.passes.iter().map(|p| p.name.clone()).collect::<Vec<_>>();
    assert!(
        !names(&hdr).contains(&"tonemap".to_string()),
        "tone mapping runs for an EXR: {:?}",
        names(&hdr)
    );
    assert!(
        hdr.culled.iter().any(|c| c.name == "tonemap"),
        "the DOT/JSON must show tonemap as culled"
    );
    assert!(names(&ldr).contains(&"tonemap".to_string()));
    assert_eq!(
        names(&ldr)
            .iter()
            .filter(|n| n.starts_with("light_batch_"))
            .count(),
        4
    );
    assert!(
        ldr.memory.aliased_bytes < ldr.memory.unaliased_bytes,
        "aliasing saved nothing: {:?}",
        ldr.memory
    );
}

/// An executor keeps the transient images of the frame shapes it switches between (a window
/// goes from a moving camera to still frames to an exposure change and back), all in one
/// allocation: switching back makes nothing, a larger shape replaces the allocation, and the
/// images stay those of frames rendered from scratch.
#[test]
fn an_executor_keeps_the_transients_of_the_shapes_it_switches_between() {
    use probelight::frame::{self, FrameCaches};
    use probelight::vk::Executor;
    let r = renderer();
    let small = Overrides {
        width: Some(48),
        height: Some(40),
        lights: Some(8),
        ..Default::default()
    };
    let job = job("spot_studio.toml", &small);
    let plain = job.settings(Output::Hdr).unwrap();
    let mut glow = plain.clone();
    glow.glow = Some(Default::default());
    let mut supersampled = glow.clone();
    supersampled.ssaa = 2;
    let mut scene = job.upload(&r, &supersampled).unwrap();
    let mut executor = Executor::new();
    let mut counts = Vec::new();
    // glow, plain (fewer images: fits), glow, plain (both kept), SSAA 2 (larger: a new
    // allocation, the kept sets gone), glow (made again, into the larger allocation).
    for settings in [&glow, &plain, &glow, &plain, &supersampled, &glow] {
        let mut caches = FrameCaches {
            shadows: None,
            mean: None,
            executor: Some(&mut executor),
        };
        let kept = frame::render_cached(&r, &scene, settings, &mut caches).unwrap();
        let fresh = frame::render(&r, &scene, settings).unwrap();
        assert_eq!(
            kept.hdr_rgb, fresh.hdr_rgb,
            "kept transients change the image"
        );
        counts.push((
            executor.transient_sets_created(),
            executor.transient_allocations(),
        ));
    }
    executor.destroy(&r.ctx);
    scene.destroy(&r.ctx);
    assert_eq!(
        counts,
        [(1, 1), (2, 1), (2, 1), (2, 1), (3, 2), (4, 2)],
        "(sets of transient images created, allocations) after each frame"
    );
    common::assert_no_validation_messages(&r);
}

#[test]
fn every_object_is_destroyed_at_exit() {
    let r = renderer();
    let counter = r.ctx.validation_counter();
    let job = job("spot_studio.toml", &Overrides::default());
    common::render_job(&r, &job);
    drop(r);
    assert_eq!(
        counter.load(Ordering::SeqCst),
        0,
        "the validation layer reported objects left alive (see the log)"
    );
}

/// A pass may look up only what it declared: asking the recorder for another pass's image is
/// a panic that names both (debug builds; the tests are one).
#[test]
#[should_panic(expected = "pass 'second' looked up image 'first_target', which it did not declare")]
fn a_pass_cannot_look_up_what_it_did_not_declare() {
    use probelight::vk::{execute, ExecuteOptions, Imports, RecordCtx};
    use probelight_graph::{
        vk, ClearValue, CompileOptions, ImageDesc, LoadOp, PassKind, RenderGraph,
    };
    let r = renderer();
    let mut graph = RenderGraph::<RecordCtx>::new();
    let desc = ImageDesc::absolute(vk::Format::R8G8B8A8_UNORM, 4, 4);
    let first = graph.create_image("first_target", desc);
    let second = graph.create_image("second_target", desc);
    let mut pass = graph.add_pass("first", PassKind::Graphics);
    let first = pass.write_color(first, LoadOp::Clear(ClearValue::Color([0.0; 4])));
    pass.side_effect();
    pass.execute(|_| {});
    let first_id = first.id();
    let mut pass = graph.add_pass("second", PassKind::Graphics);
    pass.write_color(second, LoadOp::Clear(ClearValue::Color([0.0; 4])));
    pass.side_effect();
    pass.execute(move |rec: &mut RecordCtx| {
        let _ = rec.view(first_id);
    });
    // The device's real image sizes, as `frame::compile` asks for them.
    let sizes = |image: &probelight_graph::PlannedImage| {
        let req = probelight::vk::executor::image_memory_requirements(&r.ctx, image);
        (req.size, req.alignment)
    };
    let options = CompileOptions {
        image_memory: Some(&sizes),
        ..CompileOptions::new(4, 4)
    };
    let mut compiled = graph.compile(&options).unwrap();
    execute(
        &r.ctx,
        &mut compiled,
        &Imports::default(),
        &ExecuteOptions::default(),
    )
    .unwrap();
}
