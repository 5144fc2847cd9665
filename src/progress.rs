//! Progress bars for slow commands (sweeps, accumulation), on stderr; hidden when stderr is not
//! a terminal (indicatif's default), so scripted runs and tests print nothing extra.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps with `message` beside it.
pub fn bar(len: u64, message: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:40} {pos}/{len} [{elapsed_precise}, about {eta} left] {msg}",
    ) {
        bar.set_style(style);
    }
    bar.set_message(message.to_owned());
    bar
}
