//! Raw, non-blocking keyboard input on a terminal (termios), restored on drop.

use std::io::Read;

/// The terminal in raw mode; the previous mode comes back on drop.
pub struct RawTerminal {
    saved: libc::termios,
}

impl RawTerminal {
    /// Puts stdin in raw mode (no echo, no line buffering, non-blocking reads).
    pub fn enter() -> std::io::Result<Self> {
        // SAFETY: tcgetattr/tcsetattr on fd 0 with a zero-initialised termios, as documented.
        unsafe {
            let mut saved: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(0, &mut saved) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let mut raw = saved;
            libc::cfmakeraw(&mut raw);
            raw.c_oflag |= libc::OPOST | libc::ONLCR;
            raw.c_cc[libc::VMIN] = 0;
            raw.c_cc[libc::VTIME] = 0;
            if libc::tcsetattr(0, libc::TCSANOW, &raw) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(Self { saved })
        }
    }

    /// Waits up to `timeout_ms` for a key, then reads what was typed (0 bytes if nothing).
    pub fn read(&mut self, buf: &mut [u8], timeout_ms: i32) -> usize {
        let mut fd = libc::pollfd {
            fd: 0,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: poll(2) on one valid pollfd.
        let ready = unsafe { libc::poll(&mut fd, 1, timeout_ms) };
        if ready <= 0 {
            return 0;
        }
        std::io::stdin().read(buf).unwrap_or(0)
    }
}

impl Drop for RawTerminal {
    fn drop(&mut self) {
        // SAFETY: restores the mode saved by `enter`.
        unsafe {
            libc::tcsetattr(0, libc::TCSANOW, &self.saved);
        }
    }
}
