//! Reloading the shaders (the window's hot reload, `Renderer::reload_shaders`): only the
//! pipelines whose SPIR-V changed are built again, and a broken shader, or one that no longer
//! fits its pass's bindings, keeps the old ones.

mod common;

use std::path::Path;

use probelight::frame::Output;
use probelight::job::Overrides;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

fn append(path: &Path, text: &str) {
    let mut source = std::fs::read_to_string(path).unwrap();
    source.push_str(text);
    std::fs::write(path, source).unwrap();
}

/// The pipelines in use render a small frame without a validation message.
fn renders_a_small_frame(r: &probelight::renderer::Renderer) {
    let small = Overrides {
        width: Some(32),
        height: Some(32),
        lights: Some(4),
        ..Default::default()
    };
    let job = common::job("spot_studio.toml", &small);
    let settings = job.settings(Output::Hdr).unwrap();
    common::render_with(r, &job, &settings);
    common::assert_no_validation_messages(r);
}

#[test]
fn a_shader_reload_rebuilds_what_changed_and_an_error_keeps_the_pipelines() {
    let copy = common::temp_dir("pipelines-reload");
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders"),
        &copy,
    );
    let mut r = common::renderer();
    let count = r.pipeline_count();
    // From the built-in SPIR-V to the folder's, then the same folder again: nothing changed.
    r.reload_shaders(&copy).unwrap();
    assert_eq!(
        r.reload_shaders(&copy).unwrap(),
        0,
        "an unchanged folder rebuilds nothing"
    );
    // The vignette's shader is used by one pipeline, tone mapping's by two.
    append(&copy.join("vignette.frag"), "// an edit\n");
    assert_eq!(r.reload_shaders(&copy).unwrap(), 1);
    append(&copy.join("tonemap.frag"), "// an edit\n");
    assert_eq!(r.reload_shaders(&copy).unwrap(), 2);
    assert_eq!(r.pipeline_count(), count);
    // An include is part of the files that include it: post.glsl of the accumulation's,
    // the glow composite's, the resolve's three, tone mapping's two and the vignette's.
    append(&copy.join("include/post.glsl"), "// an edit\n");
    assert_eq!(r.reload_shaders(&copy).unwrap(), 8);

    // The vignette is built anew before tone mapping fails: the failed reload destroys it
    // and keeps every pipeline in use.
    append(&copy.join("vignette.frag"), "// another edit\n");
    append(&copy.join("tonemap.frag"), "not glsl\n");
    let error = format!("{:#}", r.reload_shaders(&copy).unwrap_err());
    assert!(error.contains("tonemap.frag:"), "{error}");
    // The pipelines in use still render, without a validation message.
    renders_a_small_frame(&r);
}

/// A shader edited to stop reading one of its bindings (the compiler then leaves the binding
/// out of the SPIR-V) no longer fits what its pass binds: the reload says which file and
/// binding, and the pipelines in use still render.
#[test]
fn a_shader_that_stops_reading_a_binding_is_refused() {
    let copy = common::temp_dir("pipelines-binding");
    copy_dir(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders"),
        &copy,
    );
    let file = copy.join("glow_combine.frag");
    let source = std::fs::read_to_string(&file).unwrap();
    let edited = source.replace("texture(coarse, uv).rgb", "vec3(0.0)");
    assert_ne!(edited, source, "the glow's coarse level is read");
    std::fs::write(&file, edited).unwrap();
    let mut r = common::renderer();
    let error = format!("{:#}", r.reload_shaders(&copy).unwrap_err());
    assert!(
        error.contains("glow_combine.frag") && error.contains("binding 1 declares nothing"),
        "{error}"
    );
    assert!(!error.contains('\n'), "{error}");
    renders_a_small_frame(&r);
}

#[test]
fn every_light_batch_variant_builds_and_frames_build_only_theirs() {
    let r = common::renderer();
    let at_start = r.pipeline_count();
    renders_a_small_frame(&r);
    let after_a_frame = r.pipeline_count();
    // At most its light-batch variant and its coverage resolve (specialised to the frame's
    // sample counts).
    assert!(
        after_a_frame <= at_start + 3,
        "a frame built {} pipelines",
        after_a_frame - at_start
    );
    let setup = r.pass_setup();
    let variants = r.passes.light_batch.build_every_variant(&setup).unwrap();
    assert_eq!(variants, 54);
    // The default variant and the frame's were built already, once (+1: the frame's coverage
    // resolve).
    assert!(r.pipeline_count() < at_start + variants + 1);
    renders_a_small_frame(&r);
}
