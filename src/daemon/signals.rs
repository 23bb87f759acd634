//! SIGINT / SIGTERM for a long-running walkgen process: the first signal asks for a graceful
//! stop (the daemon steps to double support, then exits 0); a second one ends the process at
//! once with exit status 130. The handler only touches an atomic counter, which is
//! async-signal-safe; the loop polls [`stop_requested`] once per tick.

use std::sync::atomic::{AtomicU32, Ordering};

static SIGNALS: AtomicU32 = AtomicU32::new(0);

/// Exit status after a second signal (the shell convention for "killed by SIGINT").
pub const FORCED_EXIT_STATUS: i32 = 130;

extern "C" fn on_signal(_: libc::c_int) {
    if SIGNALS.fetch_add(1, Ordering::SeqCst) >= 1 {
        // SAFETY: `_exit` is async-signal-safe and never returns.
        unsafe { libc::_exit(FORCED_EXIT_STATUS) };
    }
}

/// Installs the handler for SIGINT and SIGTERM. Returns the OS error if the kernel refuses.
pub fn install() -> std::io::Result<()> {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed `sigaction` is a valid value; the handler is an `extern "C"` function
        // that only performs async-signal-safe operations.
        let rc = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// True once SIGINT or SIGTERM arrived.
pub fn stop_requested() -> bool {
    SIGNALS.load(Ordering::SeqCst) > 0
}
