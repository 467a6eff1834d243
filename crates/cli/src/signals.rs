//! SIGINT (Ctrl-C) and SIGTERM → the library's stop token: a long run stops after its step in progress, so its
//! files hold whole steps and `--resume` continues them. The exit code is the conventional 128 + signal number.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use bedding::stop::StopToken;

/// The signals seen during a run, and the stop token they set.
pub(crate) struct StopFlags {
    interrupt: Arc<AtomicBool>,
    terminate: Arc<AtomicBool>,
    token: StopToken,
}

/// Why a run stopped early: the signal's name and the conventional exit code 128 + signal number.
#[derive(Debug)]
pub(crate) struct Interrupted {
    pub(crate) signal: &'static str,
    pub(crate) exit_code: u8,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted by {}", self.signal)
    }
}

impl StopFlags {
    /// Installs the handlers (safe `signal_hook::flag` API). A second signal of the same kind while a step
    /// finishes exits at once with the same code; the files then end at a step boundary or in a torn line, which
    /// `--resume` drops.
    pub(crate) fn register() -> Result<StopFlags> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let flags = StopFlags {
            interrupt: Arc::new(AtomicBool::new(false)),
            terminate: Arc::new(AtomicBool::new(false)),
            token: StopToken::new(),
        };
        for (signal, flag, code) in [
            (SIGINT, &flags.interrupt, 130),
            (SIGTERM, &flags.terminate, 143),
        ] {
            // Order matters: the conditional exit sees the flag before this signal sets it.
            signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(flag))
                .and_then(|_| signal_hook::flag::register(signal, Arc::clone(flag)))
                .and_then(|_| signal_hook::flag::register(signal, flags.token.flag()))
                .map_err(|e| anyhow::anyhow!("cannot install the signal handlers: {e}"))?;
        }
        Ok(flags)
    }

    /// The token the library polls.
    pub(crate) fn token(&self) -> &StopToken {
        &self.token
    }

    /// The signal seen so far, if any.
    pub(crate) fn raised(&self) -> Option<Interrupted> {
        if self.terminate.load(Ordering::SeqCst) {
            Some(Interrupted {
                signal: "SIGTERM",
                exit_code: 143,
            })
        } else if self.interrupt.load(Ordering::SeqCst) {
            Some(Interrupted {
                signal: "SIGINT",
                exit_code: 130,
            })
        } else {
            None
        }
    }
}
