//! probelight: real-time HDR image-based lighting with deferred shading (Horsch 2008) on Vulkan.
//!
//! The way data flows through a frame:
//! environment file -> [`env`](mod@env) (cleaned map, N lights) -> [`scene`] (meshes, camera) ->
//! [`job`] (options resolved) -> [`frame`] (the frame declared as a render graph of
//! [`passes`]) -> `probelight_graph::compile` (a plain-data plan) -> [`vk::executor`]
//! (records and submits it) -> readback -> EXR/PNG.

pub mod accumulate;
pub mod bench;
pub mod budget;
pub mod decoder_guard;
pub mod env;
pub mod frame;
pub mod fuzz;
pub mod job;
pub mod metrics;
pub mod output;
pub mod passes;
pub mod profile;
pub mod progress;
pub mod renderer;
pub mod scene;
pub mod shadows;
pub mod view;
pub mod vk;

/// An error and its causes on one line, the outermost first, as the command line prints them.
/// A cause whose text the line already ends with is left out: errors that print their source
/// in their own message (`"{path}: cannot read: {source}"`) would repeat it.
pub fn error_line(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.ends_with(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::error_line;

    #[test]
    fn an_error_line_names_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let printed_inside = anyhow::Error::new(io).context("x.exr: cannot read: no such file");
        assert_eq!(
            error_line(&printed_inside),
            "x.exr: cannot read: no such file"
        );
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let separate = anyhow::Error::new(io).context("x.exr: cannot read");
        assert_eq!(error_line(&separate), "x.exr: cannot read: no such file");
    }
}
