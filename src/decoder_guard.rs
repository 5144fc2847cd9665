//! Third-party decoders that panic on malformed input. The loaders' fuzzer (`probelight
//! fuzz`) found the `exr` crate asserting on corrupt files ("line should have been filtered");
//! a user's broken file must still end in one line naming it, not a panic. [`run`] calls a
//! decoder, turning its panic into an error message, and [`install_quiet_hook`] (the command
//! line installs it) keeps such a caught panic from printing its own message.

use std::cell::Cell;
use std::panic::{self, AssertUnwindSafe};

thread_local! {
    /// Whether this thread is inside [`run`]: its panics are caught and reported as errors.
    static GUARDED: Cell<bool> = const { Cell::new(false) };
}

/// `decode()`, or the message of its panic.
pub fn run<T>(decode: impl FnOnce() -> T) -> Result<T, String> {
    let outer = GUARDED.with(|g| g.replace(true));
    let result = panic::catch_unwind(AssertUnwindSafe(decode));
    GUARDED.with(|g| g.set(outer));
    result.map_err(|payload| format!("the decoder failed ({})", panic_message(payload.as_ref())))
}

/// A panic's message on one line (assertion messages span lines).
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into());
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Wraps the panic hook so that panics caught by [`run`] print nothing; every other panic is
/// reported as before.
pub fn install_quiet_hook() {
    let previous = panic::take_hook();
    panic::set_hook(Box::new(move |info| {
        if !GUARDED.with(Cell::get) {
            previous(info);
        }
    }));
}
