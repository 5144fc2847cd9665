//! A short soak (the long one is `probelight bench --soak`): frames rendered from scratch, and
//! scenes uploaded again and again, in one process leave the device memory exactly where the
//! first frame left it, and the validation layer silent.

mod common;

use probelight::frame::{self, Output};
use probelight::job::{Job, Overrides};

#[test]
fn device_memory_stays_flat_over_frames_and_uploads() {
    let renderer = common::renderer();
    let job = Job::prepare(
        None,
        &Overrides {
            width: Some(48),
            height: Some(32),
            lights: Some(8),
            ssaa: Some(2),
            ..Overrides::default()
        },
    )
    .unwrap();
    let settings = job.settings(Output::Ldr).unwrap();
    let before_upload = renderer.ctx.device_memory_in_use();
    let mut after_first = None;
    for upload in 0..3 {
        let mut scene = job.upload(&renderer, &settings).unwrap();
        for _ in 0..4 {
            frame::render(&renderer, &scene, &settings).unwrap();
            let in_use = renderer.ctx.device_memory_in_use();
            let first = *after_first.get_or_insert(in_use);
            assert_eq!(in_use, first, "upload {upload}: device memory grew");
        }
        scene.destroy(&renderer.ctx);
        assert_eq!(
            renderer.ctx.device_memory_in_use(),
            before_upload,
            "the scene's memory was not all freed"
        );
    }
    renderer.ctx.check_validation().unwrap();
}
