//! Progress on a terminal for the long jobs (batch, compare, bench): a bar on standard error,
//! drawn only where that is a terminal, and not at all under the CLI's `-q`.

use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

static HIDDEN: AtomicBool = AtomicBool::new(false);

/// Hide every bar from now on (`-q`).
pub fn hide(hidden: bool) {
    HIDDEN.store(hidden, Ordering::Relaxed);
}

/// A bar of `len` steps; `template` is indicatif's (`{pos}`, `{len}`, `{bytes}`, `{msg}`, ...).
pub fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if HIDDEN.load(Ordering::Relaxed) {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}
