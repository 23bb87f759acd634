//! The C ABI: the `walkgen_*` functions of `walkgen.h`. Every entry point checks its pointers,
//! runs the call inside `catch_unwind` (a panic becomes [`Code::Panic`], never an unwind into
//! C) and returns a [`Code`]; the message of the last failure on the calling thread is kept
//! for [`walkgen_last_error_message`]. Each topic's function is one line over a generic
//! helper (`take_into`, `publish`), so a new topic adds a line or two here.

use std::cell::RefCell;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Duration;

use walkgen::ipc::IpcSettings;
use walkgen::msg::{
    ComState, DaemonStatus, FootstepPlan, GoalPose, RobotDescription, VelocityCommand,
    WalkingReference,
};

use crate::client::{Client, Ports};
use crate::error::{ClientError, Code};

/// The opaque handle of `walkgen.h` (`WalkgenClient`).
pub type WalkgenClient = Client;

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Runs `call` at the boundary: its code, or the code of its error (the message kept), or
/// [`Code::Panic`] if it panicked.
fn entry(call: impl FnOnce() -> Result<Code, ClientError>) -> i32 {
    let outcome = catch_unwind(AssertUnwindSafe(call)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(ClientError::Panic(what))
    });
    match outcome {
        Ok(code) => code as i32,
        Err(e) => {
            let code = e.code();
            // Formatting the message can only fail by panicking inside Display: ignored.
            let _ = catch_unwind(|| LAST_ERROR.with(|m| *m.borrow_mut() = e.to_string()));
            code as i32
        }
    }
}

/// `client` as a reference, or [`ClientError::NullArgument`].
///
/// # Safety
/// `client` is NULL or a handle from [`walkgen_open`] not yet closed.
unsafe fn client_ref<'a>(client: *const WalkgenClient) -> Result<&'a Client, ClientError> {
    // SAFETY: the caller's contract.
    unsafe { client.as_ref() }.ok_or(ClientError::NullArgument("client"))
}

/// An optional C string argument: NULL is `None`.
///
/// # Safety
/// `s` is NULL or a NUL-terminated string.
unsafe fn optional_str<'a>(
    s: *const c_char,
    argument: &'static str,
) -> Result<Option<&'a str>, ClientError> {
    if s.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller's contract.
    let s = unsafe { CStr::from_ptr(s) };
    s.to_str()
        .map(Some)
        .map_err(|e| ClientError::InvalidArgument {
            argument,
            why: format!("not UTF-8: {e}"),
        })
}

/// Writes the sample of a take or a wait to `out`: [`Code::Ok`], or `none` when there was
/// none (the output untouched).
///
/// # Safety
/// `out` is NULL or valid for a write of `T`.
unsafe fn take_into<T>(
    out: *mut T,
    none: Code,
    take: impl FnOnce() -> Result<Option<T>, ClientError>,
) -> Result<Code, ClientError> {
    if out.is_null() {
        return Err(ClientError::NullArgument("out"));
    }
    Ok(match take()? {
        Some(v) => {
            // SAFETY: non-NULL and valid for a write (the caller's contract).
            unsafe { out.write(v) };
            Code::Ok
        }
        None => none,
    })
}

/// Reads the message of a publish from `message` and hands it to `send`.
///
/// # Safety
/// `message` is NULL or valid for a read of `T`.
unsafe fn publish<T: Copy>(
    message: *const T,
    send: impl FnOnce(&T) -> Result<(), ClientError>,
) -> Result<Code, ClientError> {
    // SAFETY: the caller's contract; the struct is plain data, any bit pattern is a value.
    let message = unsafe { message.as_ref() }.ok_or(ClientError::NullArgument("message"))?;
    send(message)?;
    Ok(Code::Ok)
}

/// Opens a client on `domain` (NULL: `iox2_`), `root_path` (NULL: walkgen's default,
/// [`walkgen::ipc::root::default_root_path`]) and
/// `service_prefix` (NULL: `walkgen`) with the `WALKGEN_PORT_*` bits of `ports`, and stores
/// the handle in `*out`. Allocates; the other calls do not (but for iceoryx2's `Rc` per
/// published sample).
///
/// # Safety
/// The strings are NULL or NUL-terminated; `out` is valid for a write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_open(
    domain: *const c_char,
    root_path: *const c_char,
    service_prefix: *const c_char,
    ports: u32,
    out: *mut *mut WalkgenClient,
) -> i32 {
    entry(|| {
        if out.is_null() {
            return Err(ClientError::NullArgument("out"));
        }
        let defaults = IpcSettings::default();
        // SAFETY: the caller's contract, for each string.
        let (domain, root, prefix) = unsafe {
            (
                optional_str(domain, "domain")?,
                optional_str(root_path, "root_path")?,
                optional_str(service_prefix, "service_prefix")?,
            )
        };
        let settings = IpcSettings {
            domain: domain.map_or(defaults.domain, str::to_owned),
            service_prefix: prefix.map_or(defaults.service_prefix, str::to_owned),
            root_path: root.map(Into::into),
        };
        let client = Box::new(Client::open(&settings, Ports(ports))?);
        // SAFETY: non-NULL, valid for a write (the caller's contract).
        unsafe { out.write(Box::into_raw(client)) };
        Ok(Code::Ok)
    })
}

/// Closes a client from [`walkgen_open`] (NULL: nothing to do). The handle is invalid after.
///
/// # Safety
/// `client` is NULL or an open handle, closed once.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_close(client: *mut WalkgenClient) {
    entry(|| {
        if !client.is_null() {
            // SAFETY: a handle of walkgen_open, not closed yet (the caller's contract).
            drop(unsafe { Box::from_raw(client) });
        }
        Ok(Code::Ok)
    });
}

/// Copies the newest reference received since the last take into `*out`:
/// `WALKGEN_OK`, or `WALKGEN_NO_DATA` when none came.
///
/// # Safety
/// `client` is an open handle, `out` valid for a write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_take_reference(
    client: *const WalkgenClient,
    out: *mut WalkingReference,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { take_into(out, Code::NoData, || client_ref(client)?.take_reference()) })
}

/// As [`walkgen_take_reference`], but without a reference queued sleeps until the daemon
/// publishes one or `timeout_ns` passes (`WALKGEN_TIMEOUT`).
///
/// # Safety
/// `client` is an open handle, `out` valid for a write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_wait_reference(
    client: *const WalkgenClient,
    timeout_ns: u64,
    out: *mut WalkingReference,
) -> i32 {
    let timeout = Duration::from_nanos(timeout_ns);
    // SAFETY: the caller's contract.
    entry(|| unsafe {
        take_into(out, Code::Timeout, || {
            client_ref(client)?.wait_reference(timeout)
        })
    })
}

/// Copies the newest status received since the last take into `*out` (`WALKGEN_NO_DATA`:
/// none).
///
/// # Safety
/// `client` is an open handle, `out` valid for a write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_take_status(
    client: *const WalkgenClient,
    out: *mut DaemonStatus,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { take_into(out, Code::NoData, || client_ref(client)?.take_status()) })
}

/// Copies the newest robot description received since the last take into `*out`
/// (`WALKGEN_NO_DATA`: none).
///
/// # Safety
/// `client` is an open handle, `out` valid for a write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_take_robot(
    client: *const WalkgenClient,
    out: *mut RobotDescription,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { take_into(out, Code::NoData, || client_ref(client)?.take_robot()) })
}

/// Publishes `*state` on `com_state` (its `version` set by the library) and notifies.
///
/// # Safety
/// `client` is an open handle, `state` valid for a read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_publish_com_state(
    client: *const WalkgenClient,
    state: *const ComState,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { publish(state, |s| client_ref(client)?.publish_com_state(s)) })
}

/// Publishes `*command` on `cmd_vel` (its `version` set by the library) and notifies.
///
/// # Safety
/// `client` is an open handle, `command` valid for a read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_publish_velocity_command(
    client: *const WalkgenClient,
    command: *const VelocityCommand,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { publish(command, |c| client_ref(client)?.publish_velocity_command(c)) })
}

/// Publishes `*plan` on `footstep_plan` (its `version` set by the library) and notifies.
///
/// # Safety
/// `client` is an open handle, `plan` valid for a read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_publish_footstep_plan(
    client: *const WalkgenClient,
    plan: *const FootstepPlan,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { publish(plan, |p| client_ref(client)?.publish_footstep_plan(p)) })
}

/// Publishes `*goal` on `goal` (its `version` set by the library) and notifies.
///
/// # Safety
/// `client` is an open handle, `goal` valid for a read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_publish_goal(
    client: *const WalkgenClient,
    goal: *const GoalPose,
) -> i32 {
    // SAFETY: the caller's contract.
    entry(|| unsafe { publish(goal, |g| client_ref(client)?.publish_goal(g)) })
}

/// The C name of a result code (`"WALKGEN_ERR_SERVICE"`), or `"WALKGEN_UNKNOWN"`; a static
/// string.
#[unsafe(no_mangle)]
pub extern "C" fn walkgen_error_name(code: i32) -> *const c_char {
    let name = Code::ALL
        .iter()
        .find(|c| **c as i32 == code)
        .map_or("WALKGEN_UNKNOWN\0", |c| c.c_name());
    name.as_ptr().cast()
}

/// Copies the message of the last failed call on this thread (NUL-terminated, truncated to
/// `len` bytes) into `buf`, and returns its full length; 0 when no call failed yet.
///
/// # Safety
/// `buf` is NULL (with any `len`: only the length is returned) or valid for `len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn walkgen_last_error_message(buf: *mut c_char, len: usize) -> usize {
    catch_unwind(|| {
        LAST_ERROR.with(|m| {
            let m = m.borrow();
            if !buf.is_null() && len > 0 {
                let n = m.len().min(len - 1);
                // SAFETY: `buf` is valid for `len` > n bytes (the caller's contract).
                unsafe {
                    std::ptr::copy_nonoverlapping(m.as_ptr(), buf.cast(), n);
                    buf.add(n).write(0);
                }
            }
            m.len()
        })
    })
    .unwrap_or(0)
}

/// `CLOCK_MONOTONIC` now, ns: the clock of every `stamp_ns`.
#[unsafe(no_mangle)]
pub extern "C" fn walkgen_monotonic_now_ns() -> u64 {
    walkgen::rt::monotonic_now_ns()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_code_and_a_message() {
        let code = entry(|| panic!("boom"));
        assert_eq!(code, Code::Panic as i32);
        let mut buf = [0 as c_char; 64];
        // SAFETY: a buffer of 64 bytes.
        let n = unsafe { walkgen_last_error_message(buf.as_mut_ptr(), buf.len()) };
        // SAFETY: NUL-terminated by the call.
        let text = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap();
        assert_eq!((text, n), ("panic in walkgen-client: boom", text.len()));
    }

    #[test]
    fn null_arguments_are_refused() {
        let mut out = std::ptr::null_mut();
        // SAFETY: NULL pointers are part of the contract.
        unsafe {
            assert_eq!(
                walkgen_take_reference(std::ptr::null(), &mut std::mem::zeroed()),
                Code::NullArgument as i32
            );
            assert_eq!(
                walkgen_publish_com_state(std::ptr::null(), std::ptr::null()),
                Code::NullArgument as i32
            );
            assert_eq!(
                walkgen_open(
                    c"x".as_ptr(),
                    std::ptr::null(),
                    std::ptr::null(),
                    0,
                    std::ptr::null_mut()
                ),
                Code::NullArgument as i32
            );
            assert_eq!(
                walkgen_open(
                    c"bad/domain".as_ptr(),
                    std::ptr::null(),
                    std::ptr::null(),
                    0,
                    &mut out
                ),
                Code::InvalidArgument as i32
            );
        }
        assert!(out.is_null());
    }

    #[test]
    fn every_code_has_its_name() {
        for code in Code::ALL {
            // SAFETY: a static NUL-terminated string.
            let name = unsafe { CStr::from_ptr(walkgen_error_name(code as i32)) };
            assert_eq!(name.to_bytes_with_nul(), code.c_name().as_bytes());
        }
        // SAFETY: as above.
        let unknown = unsafe { CStr::from_ptr(walkgen_error_name(42)) };
        assert_eq!(unknown, c"WALKGEN_UNKNOWN");
    }
}
