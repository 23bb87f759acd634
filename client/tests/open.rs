//! `walkgen_open` refuses a root path that others may write with `WALKGEN_ERR_UNSAFE_ROOT`,
//! and `walkgen_last_error_message` names the path and the fix (`src/ipc/root.rs`).

use std::ffi::CString;
use std::os::unix::fs::PermissionsExt;

use walkgen_client::abi::*;
use walkgen_client::client::Ports;
use walkgen_client::error::Code;

#[test]
fn a_root_path_others_may_write_is_refused_with_its_code_and_message() {
    let root = std::env::temp_dir().join(format!("wgco{}_open", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir(&root).unwrap();
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
    let c_domain = CString::new(format!("wgco{}_", std::process::id())).unwrap();
    let c_root = CString::new(root.to_str().unwrap()).unwrap();
    let mut client = std::ptr::null_mut();
    // SAFETY: valid strings and out pointer.
    let opened = unsafe {
        walkgen_open(
            c_domain.as_ptr(),
            c_root.as_ptr(),
            std::ptr::null(),
            Ports::TRACKER,
            &mut client,
        )
    };
    let mut buf = [0u8; 512];
    // SAFETY: `buf` is valid for its length.
    let n = unsafe { walkgen_last_error_message(buf.as_mut_ptr().cast(), buf.len()) };
    let message = String::from_utf8_lossy(&buf[..n.min(buf.len() - 1)]).into_owned();
    let _ = std::fs::remove_dir_all(&root);
    assert_eq!(opened, Code::UnsafeRoot as i32, "{message}");
    assert!(client.is_null());
    assert!(
        message.contains(root.to_str().unwrap())
            && message.contains("writable by others")
            && message.contains("Fix: `chmod o-w"),
        "{message}"
    );
}
