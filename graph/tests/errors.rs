//! Every way compile() rejects a frame, and that each message names the passes and resources.

mod common;

use common::*;
use probelight_graph::*;

fn graph() -> RenderGraph<()> {
    RenderGraph::new()
}

fn output<C>(graph: &mut RenderGraph<C>) -> ImageHandle {
    graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED)
}

#[test]
fn zero_output_size() {
    let error = *graph()
        .compile(&CompileOptions::new(0, 720))
        .unwrap_err()
        .kind;
    assert_eq!(
        error,
        ErrorKind::InvalidOutputSize {
            width: 0,
            height: 720
        }
    );
}

#[test]
fn invalid_descriptions_name_the_resource() {
    let cases: [(ImageDesc, &str); 5] = [
        (
            ImageDesc::absolute(vk::Format::R8G8B8A8_UNORM, 0, 4),
            "size 0x4 has a zero side",
        ),
        (
            ImageDesc::output_relative(vk::Format::R8G8B8A8_UNORM, -1.0),
            "scale -1 is not a positive number",
        ),
        (
            ImageDesc::output_relative(vk::Format::UNDEFINED, 1.0),
            "format is UNDEFINED",
        ),
        (
            ImageDesc {
                layers: 0,
                ..rgba8()
            },
            "layers must be at least 1",
        ),
        (
            ImageDesc {
                mip_levels: 12,
                ..rgba8()
            },
            "mip_levels 12 is outside 1..=11 for 1280x720",
        ),
    ];
    for (desc, problem) in cases {
        let mut g = graph();
        g.create_image("bad", desc);
        let error = compile_error(g);
        assert_eq!(error.to_string(), format!("resource 'bad': {problem}"));
    }
    let mut g = graph();
    g.create_buffer("empty", BufferDesc { size: 0 });
    assert_eq!(
        compile_error(g).to_string(),
        "resource 'empty': size must be at least 1 byte"
    );
}

#[test]
fn a_handle_from_another_graph() {
    let mut old = graph();
    let stale = old.create_image("last_frame", rgba8());
    let mut g = graph();
    let out = output(&mut g);
    let mut p = g.add_pass("blit", PassKind::Transfer);
    p.read_transfer(&stale);
    p.write_transfer(out);
    drop(p);
    let error = compile_error(g);
    assert!(
        matches!(&error, ErrorKind::ForeignHandle { pass, .. } if pass == "blit"),
        "{error}"
    );
    assert!(error.to_string().contains("another render graph"));
}

#[test]
fn reading_what_nobody_wrote() {
    let mut g = graph();
    let hdr = g.create_image("hdr", rgba8());
    let out = output(&mut g);
    let mut p = g.add_pass("tonemap", PassKind::Graphics);
    p.read_sampled(&hdr, FRAGMENT);
    p.write_color(out, clear_color());
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'tonemap' reads 'hdr', but no pass wrote it"
    );
}

#[test]
fn loading_what_nobody_wrote() {
    let mut g = graph();
    let hdr = g.create_image("hdr", rgba8());
    let mut p = g.add_pass("X", PassKind::Graphics);
    p.write_color(hdr, LoadOp::Load);
    p.side_effect();
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'X' loads 'hdr', but no pass wrote it"
    );
}

#[test]
fn loading_an_imported_image_is_fine() {
    let mut g = graph();
    let out = output(&mut g);
    g.add_pass("blend", PassKind::Graphics)
        .write_color(out, LoadOp::Load);
    assert_eq!(names(&compile(g)), ["blend"]);
}

#[test]
fn reading_a_stale_clone_names_both_passes() {
    let mut g = graph();
    let hdr = g.create_image("hdr", rgba8());
    let out = output(&mut g);
    let mut light = g.add_pass("light", PassKind::Graphics);
    let hdr = light.write_color(hdr, clear_color());
    drop(light);
    let kept = hdr.clone();
    let mut glow = g.add_pass("glow", PassKind::Graphics);
    let hdr = glow.write_color(hdr, LoadOp::Load);
    drop(glow);
    let mut tonemap = g.add_pass("tonemap", PassKind::Graphics);
    tonemap.read_sampled(&kept, FRAGMENT); // version 1, but "glow" made version 2
    tonemap.read_sampled(&hdr, FRAGMENT);
    tonemap.write_color(out, clear_color());
    drop(tonemap);
    let error = compile_error(g);
    assert_eq!(
        error,
        ErrorKind::StaleVersion {
            pass: "tonemap".into(),
            resource: "hdr".into(),
            version: 1,
            superseded_by: "glow".into()
        }
    );
    assert!(error.to_string().contains("'tonemap'") && error.to_string().contains("'glow'"));
}

#[test]
fn two_writers_of_one_version() {
    let mut g = graph();
    let out = output(&mut g);
    let copy = out.clone();
    g.add_pass("first", PassKind::Graphics)
        .write_color(out, clear_color());
    g.add_pass("second", PassKind::Graphics)
        .write_color(copy, clear_color());
    assert_eq!(
        compile_error(g).to_string(),
        "passes 'first' and 'second' both write version 1 of 'out'"
    );
}

#[test]
fn a_pass_reading_its_own_output_is_a_cycle() {
    let mut g = graph();
    let image = g.create_image("feedback", rgba8());
    let mut p = g.add_pass("loop", PassKind::Compute);
    let written = p.write_storage(image, COMPUTE);
    p.read_storage(&written, COMPUTE);
    p.side_effect();
    drop(p);
    let error = compile_error(g);
    assert_eq!(
        error,
        ErrorKind::Cycle {
            passes: vec!["loop".into()]
        }
    );
    assert_eq!(error.to_string(), "dependency cycle: 'loop' -> 'loop'");
}

#[test]
fn a_forgotten_builder_leaves_an_unknown_version() {
    let mut g = graph();
    let image = g.create_image("image", rgba8());
    let mut lost = g.add_pass("lost", PassKind::Graphics);
    let image = lost.write_color(image, clear_color());
    std::mem::forget(lost);
    let out = output(&mut g);
    let mut p = g.add_pass("reader", PassKind::Graphics);
    p.read_sampled(&image, FRAGMENT);
    p.write_color(out, clear_color());
    drop(p);
    assert!(
        matches!(compile_error(g), ErrorKind::UnknownVersion { pass, version: 1, .. } if pass == "reader")
    );
}

#[test]
fn conflicting_layouts_in_one_pass() {
    let mut g = graph();
    let image = g.create_image("image", rgba8());
    let mut w = g.add_pass("make", PassKind::Graphics);
    let image = w.write_color(image, clear_color());
    drop(w);
    let mut p = g.add_pass("mixed", PassKind::Compute);
    p.read_sampled(&image, COMPUTE);
    p.read_storage(&image, COMPUTE);
    p.side_effect();
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'mixed' uses 'image' incompatibly: used as sampled image (READ_ONLY_OPTIMAL) and as \
         storage image (read) (GENERAL) in one pass"
    );
}

#[test]
fn sampling_the_depth_being_written_is_a_feedback_loop() {
    let mut g = graph();
    let depth = g.create_image("depth", full(vk::Format::D32_SFLOAT));
    let mut first = g.add_pass("prepass", PassKind::Graphics);
    let depth = first.write_depth(depth, clear_depth());
    drop(first);
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.read_sampled(&depth, FRAGMENT);
    p.write_depth(depth, LoadOp::Load);
    p.side_effect();
    drop(p);
    let error = compile_error(g);
    assert!(
        matches!(&error, ErrorKind::IncompatibleUsage { pass, resource, .. } if pass == "draw" && resource == "depth"),
        "{error}"
    );
}

#[test]
fn writing_one_version_twice_in_a_pass() {
    let mut g = graph();
    let out = output(&mut g);
    let copy = out.clone();
    let mut p = g.add_pass("twice", PassKind::Compute);
    p.write_storage(out, COMPUTE);
    p.write_storage(copy, COMPUTE);
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'twice' uses 'out' incompatibly: version 0 is written twice"
    );
}

#[test]
fn buffer_access_must_match_read_or_write() {
    let mut g = graph();
    let buffer = g.import_buffer("readback", BufferDesc { size: 16 });
    g.add_pass("copy", PassKind::Transfer).write_buffer(
        buffer,
        vk::PipelineStageFlags2::ALL_TRANSFER,
        vk::AccessFlags2::TRANSFER_READ,
    );
    let error = compile_error(g).to_string();
    assert_eq!(error, "pass 'copy' uses 'readback' incompatibly: write_buffer names no write access (TRANSFER_READ)");
}

#[test]
fn a_usage_without_stages() {
    let mut g = graph();
    let out = output(&mut g);
    g.add_pass("clear", PassKind::Compute)
        .write_storage(out, vk::PipelineStageFlags2::NONE);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'clear' uses 'out' incompatibly: no pipeline stage named for the storage image (write)"
    );
}

#[test]
fn colour_usage_of_a_depth_format_and_back() {
    let mut g = graph();
    let depth = g.create_image("depth", full(vk::Format::D32_SFLOAT));
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.write_color(depth, clear_color());
    p.side_effect();
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'draw' uses 'depth' as colour attachment, which needs a colour format, but its format is D32_SFLOAT"
    );

    let mut g = graph();
    let colour = g.create_image("albedo", rgba8());
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.write_depth(colour, clear_depth());
    p.side_effect();
    drop(p);
    let error = compile_error(g);
    assert!(
        matches!(&error, ErrorKind::FormatMismatch { expected: "depth", resource, .. } if resource == "albedo"),
        "{error}"
    );
}

#[test]
fn attachments_of_different_sizes() {
    let mut g = graph();
    let colour = g.create_image("hdr", rgba8());
    let depth = g.create_image(
        "half_depth",
        ImageDesc::output_relative(vk::Format::D32_SFLOAT, 0.5),
    );
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.write_color(colour, clear_color());
    p.write_depth(depth, clear_depth());
    p.side_effect();
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'draw': attachments 'hdr' (1280x720) and 'half_depth' (640x360) differ in size"
    );
}

#[test]
fn two_depth_attachments() {
    let mut g = graph();
    let a = g.create_image("depth_a", full(vk::Format::D32_SFLOAT));
    let b = g.create_image("depth_b", full(vk::Format::D32_SFLOAT));
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.write_depth(a, clear_depth());
    p.write_depth(b, clear_depth());
    p.side_effect();
    drop(p);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'draw' has two depth attachments, 'depth_a' and 'depth_b'"
    );
}

#[test]
fn one_image_as_two_attachments() {
    let mut g = graph();
    let out = output(&mut g);
    let copy = out.clone();
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.write_color(out, clear_color());
    p.read_depth(&copy);
    drop(p);
    // read_depth of a colour image fails on the format first.
    assert!(matches!(compile_error(g), ErrorKind::FormatMismatch { .. }));

    let mut g = graph();
    let depth = g.create_image("depth", full(vk::Format::D32_SFLOAT));
    let mut w = g.add_pass("prepass", PassKind::Graphics);
    let depth = w.write_depth(depth, clear_depth());
    drop(w);
    let mut p = g.add_pass("draw", PassKind::Graphics);
    p.read_depth(&depth);
    p.read_depth(&depth);
    p.side_effect();
    drop(p);
    let error = compile_error(g).to_string();
    assert!(error.contains("bound as two attachments"), "{error}");
}

#[test]
fn no_memory_estimate_for_compressed_formats() {
    let mut g = graph();
    let t = g.create_image(
        "bc7",
        ImageDesc::absolute(vk::Format::BC7_UNORM_BLOCK, 64, 64),
    );
    let mut p = g.add_pass("upload", PassKind::Transfer);
    p.write_transfer(t);
    p.side_effect();
    drop(p);
    let error = compile_error(g);
    assert!(
        matches!(&error, ErrorKind::UnknownFormatSize { image, .. } if image == "bc7"),
        "{error}"
    );
}

#[test]
fn presenting_a_transient_image() {
    let mut g = graph();
    let image = g.create_image("offscreen", rgba8());
    let mut p = g.add_pass("draw", PassKind::Graphics);
    let image = p.write_color(image, clear_color());
    drop(p);
    g.add_pass("present", PassKind::Graphics).present(image);
    assert_eq!(
        compile_error(g).to_string(),
        "pass 'present' uses 'offscreen' incompatibly: only an imported (swapchain) image can be presented"
    );
}

#[test]
fn absurd_sizes_do_not_panic() {
    let mut g = graph();
    let huge = g.create_image(
        "huge",
        ImageDesc::output_relative(vk::Format::R32G32B32A32_SFLOAT, 1e30),
    );
    let mut p = g.add_pass("fill", PassKind::Transfer);
    p.write_transfer(huge);
    p.side_effect();
    drop(p);
    let plan = compile(g);
    assert_eq!(plan.images[0].width, u32::MAX);
    assert_eq!(plan.memory.aliased_bytes, u64::MAX);
}

/// `file:line` of a declaration in this file.
fn here(line: u32) -> String {
    format!("{}:{line}", file!())
}

#[test]
fn errors_point_at_the_lines_that_declared_what_they_name() {
    let mut g = graph();
    let (hdr, hdr_line) = (g.create_image("hdr", rgba8()), line!());
    let out = output(&mut g);
    let (mut light, light_line) = (g.add_pass("light", PassKind::Graphics), line!());
    let hdr = light.write_color(hdr, clear_color());
    drop(light);
    let kept = hdr.clone();
    let (mut glow, glow_line) = (g.add_pass("glow", PassKind::Graphics), line!());
    let (hdr, glow_use_line) = (glow.write_color(hdr, LoadOp::Load), line!());
    drop(glow);
    let (mut tonemap, tonemap_line) = (g.add_pass("tonemap", PassKind::Graphics), line!());
    let stale_line = line!();
    tonemap.read_sampled(&kept, FRAGMENT);
    tonemap.read_sampled(&hdr, FRAGMENT);
    tonemap.write_color(out, clear_color());
    drop(tonemap);
    let error = located_compile_error(g);
    assert_eq!(
        error.to_string(),
        format!(
            "pass 'tonemap' uses version 1 of 'hdr', but pass 'glow' already wrote a newer \
             version (the handle is a stale clone) [pass 'tonemap' at {}; its use of 'hdr' at \
             {}; pass 'glow' at {}; its use of 'hdr' at {}; image 'hdr' at {}]",
            here(tonemap_line),
            here(stale_line + 1),
            here(glow_line),
            here(glow_use_line),
            here(hdr_line),
        )
    );
    assert!(!error.to_string().contains(&here(light_line)), "{error}");
}

#[test]
fn passes_declared_in_a_loop_point_at_the_loop() {
    let mut g = graph();
    let mut target = g.create_image("target", rgba8());
    let out = output(&mut g);
    let mut loop_line = 0;
    for i in 0..3 {
        // Each batch adds onto "target"; the first loads what nobody wrote.
        let mut batch = g.add_pass(&format!("batch_{i}"), PassKind::Graphics);
        loop_line = line!() - 1;
        target = batch.write_color(target, LoadOp::Load);
    }
    let mut copy = g.add_pass("copy", PassKind::Transfer);
    copy.read_transfer(&target);
    copy.write_transfer(out);
    drop(copy);
    let error = located_compile_error(g);
    assert_eq!(
        *error.kind,
        ErrorKind::LoadBeforeWrite {
            pass: "batch_0".into(),
            resource: "target".into()
        }
    );
    let text = error.to_string();
    assert!(
        text.contains(&format!("pass 'batch_0' at {}", here(loop_line))),
        "{text}"
    );
    assert!(
        text.contains(&format!("its use of 'target' at {}", here(loop_line + 2))),
        "{text}"
    );
}
