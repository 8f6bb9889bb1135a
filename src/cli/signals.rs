//! SIGINT and SIGTERM during a run: the first sets the runner's stop flag (the run ends
//! after the current iteration, the trace and the report are written, exit 130 or 143);
//! a second one ends the process at once with the same codes.

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

pub struct Signals {
    /// Set by the first signal; the runner checks it at the start of every iteration.
    pub stop: Arc<AtomicBool>,
    /// The exit code of the last signal received (128 + its number), 0 before.
    code: Arc<AtomicUsize>,
}

impl Signals {
    /// Installs the handlers. A handler that cannot be installed leaves the signal's
    /// default action (the run then dies without a report, as before).
    pub fn install() -> Signals {
        let stop = Arc::new(AtomicBool::new(false));
        let code = Arc::new(AtomicUsize::new(0));
        for (sig, exit) in [(SIGINT, 130), (SIGTERM, 143)] {
            // The order matters: the shutdown must see the flag as it was before this signal.
            let _ = flag::register_conditional_shutdown(sig, exit, stop.clone())
                .and_then(|_| flag::register_usize(sig, code.clone(), exit as usize))
                .and_then(|_| flag::register(sig, stop.clone()));
        }
        Signals { stop, code }
    }

    /// 130 (SIGINT) or 143 (SIGTERM) once a signal arrived.
    pub fn exit_code(&self) -> Option<u8> {
        match self.code.load(Ordering::SeqCst) {
            0 => None,
            c => u8::try_from(c).ok(),
        }
    }

    pub fn name(&self) -> &'static str {
        match self.exit_code() {
            Some(143) => "SIGTERM",
            _ => "SIGINT",
        }
    }
}
