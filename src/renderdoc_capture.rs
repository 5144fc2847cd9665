//! `render --renderdoc-capture`: an in-application capture of the frame when probelight runs
//! under RenderDoc (started from its "Launch Application"), so the capture holds exactly the
//! rendered frame with its debug labels, not whatever frame a hotkey happens to hit.

use renderdoc::{RenderDoc, V110};

/// A capture begun on every device and window (RenderDoc's wildcard); `None` with a warning
/// when RenderDoc is not loaded into this process.
pub struct Capture(RenderDoc<V110>);

impl Capture {
    pub fn begin() -> Option<Capture> {
        match RenderDoc::<V110>::new() {
            Ok(mut api) => {
                api.start_frame_capture(std::ptr::null(), std::ptr::null());
                Some(Capture(api))
            }
            Err(e) => {
                log::warn!(
                    "--renderdoc-capture: not running under RenderDoc ({e}); no capture taken \
                     (launch probelight from RenderDoc)"
                );
                None
            }
        }
    }

    /// Ends the capture; RenderDoc writes it where its UI says.
    pub fn end(mut self) {
        self.0.end_frame_capture(std::ptr::null(), std::ptr::null());
    }
}
