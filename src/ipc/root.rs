//! A private root path for iceoryx2. Its default is under the world-writable `/tmp`, where any
//! local user who creates the folder first stops the daemon from starting. iceoryx2 0.10 also
//! leaves its domain's management file in `/dev/shm` writable by everyone (0666): a foreign
//! user who overwrites it stops every new walkgen process of the domain from starting.
//!
//! This module makes three guards:
//! - **Default root path**: without `ipc.root_path` the root path is a directory of the
//!   service user, closed to others, created 0700 if missing ([`default_root_path`]).
//! - **Refusal**: a root path, or a file of the domain in `/dev/shm`, that belongs to another
//!   user, is writable by others, or is a symbolic link is refused with a message that names
//!   the path and the fix ([`prepare_root`], [`check_domain_files`]).
//! - **The 0666 file**: after joining, the process takes write access away from others on
//!   the domain's files that it owns ([`guard_domain_files`]). All walkgen processes of an
//!   installation run as one user: iceoryx2's data files are 0600 anyway.

use std::ffi::OsString;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

use super::{IpcError, IpcSettings};

/// Where shared memory lives.
const SHM: &str = "/dev/shm";

/// The root path when `ipc.root_path` is not set, from the environment of the process:
/// `$RUNTIME_DIRECTORY/iceoryx2` (systemd's `RuntimeDirectory=`), else
/// `$XDG_RUNTIME_DIR/walkgen` (a login session's own directory), else `/tmp/walkgen-UID`.
pub fn default_root_path() -> PathBuf {
    default_root_path_of(
        std::env::var_os("RUNTIME_DIRECTORY"),
        std::env::var_os("XDG_RUNTIME_DIR"),
        effective_uid(),
    )
}

/// [`default_root_path`] with the environment given.
pub fn default_root_path_of(
    runtime_directory: Option<OsString>,
    xdg_runtime_dir: Option<OsString>,
    uid: u32,
) -> PathBuf {
    let absolute = |v: Option<OsString>| {
        v.map(PathBuf::from)
            .filter(|p| p.is_absolute() && p.as_os_str().len() > 1)
    };
    // systemd sets RUNTIME_DIRECTORY to a colon-separated list when several are configured.
    let runtime = runtime_directory.and_then(|v| {
        v.to_string_lossy()
            .split(':')
            .next()
            .map(|s| OsString::from(s.to_string()))
    });
    if let Some(dir) = absolute(runtime) {
        return dir.join("iceoryx2");
    }
    if let Some(dir) = absolute(xdg_runtime_dir) {
        return dir.join("walkgen");
    }
    PathBuf::from(format!("/tmp/walkgen-{uid}"))
}

/// The process's effective user id.
pub fn effective_uid() -> u32 {
    // SAFETY: geteuid(2) has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

fn unsafe_path(path: &Path, problem: String, fix: String) -> IpcError {
    IpcError::Unsafe {
        path: path.to_path_buf(),
        problem,
        fix,
    }
}

const ROOT_FIX: &str =
    "or set `ipc.root_path` (`--ipc-root DIR`) to a directory of this user with mode 0700";

/// Checks that `meta` (of `path`) belongs to this user and is not writable by others.
fn check_owned(
    path: &Path,
    meta: &std::fs::Metadata,
    what: &str,
    fix: &str,
) -> Result<(), IpcError> {
    let me = effective_uid();
    if meta.file_type().is_symlink() {
        return Err(unsafe_path(
            path,
            format!("{what} is a symbolic link"),
            format!("remove it, {fix}"),
        ));
    }
    if meta.uid() != me {
        return Err(unsafe_path(
            path,
            format!(
                "{what} belongs to uid {}, not to this process's user (uid {me}): that user \
                 could stop or impersonate walkgen's processes",
                meta.uid()
            ),
            format!(
                "remove it (as root: `rm {}{}`), {fix}",
                if meta.is_dir() { "-r " } else { "" },
                path.display()
            ),
        ));
    }
    let mode = meta.mode() & 0o7777;
    if mode & 0o002 != 0 {
        return Err(unsafe_path(
            path,
            format!("{what} is writable by others (mode {mode:04o})"),
            format!("`chmod o-w {}`, {fix}", path.display()),
        ));
    }
    Ok(())
}

/// Creates the root path `root` with mode 0700 if it is missing (its parents too, 0700),
/// and refuses one that belongs to another user, is writable by others or is a symbolic link.
pub fn prepare_root(root: &Path) -> Result<(), IpcError> {
    match std::fs::symlink_metadata(root) {
        Ok(meta) => {
            check_owned(root, &meta, "the iceoryx2 root path", ROOT_FIX)?;
            if !meta.is_dir() {
                return Err(unsafe_path(
                    root,
                    "the iceoryx2 root path is not a directory".into(),
                    format!("remove it, {ROOT_FIX}"),
                ));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(root)
            .map_err(|e| {
                unsafe_path(
                    root,
                    format!("the iceoryx2 root path cannot be created: {e}"),
                    ROOT_FIX.trim_start_matches("or ").into(),
                )
            }),
        Err(e) => Err(unsafe_path(
            root,
            format!("the iceoryx2 root path cannot be read: {e}"),
            ROOT_FIX.trim_start_matches("or ").into(),
        )),
    }
}

fn domain_files(settings: &IpcSettings) -> Vec<(PathBuf, std::fs::Metadata)> {
    let Ok(entries) = std::fs::read_dir(SHM) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(&settings.domain)
        })
        .filter_map(|e| Some((e.path(), std::fs::symlink_metadata(e.path()).ok()?)))
        .collect()
}

/// Refuses a file of the domain in `/dev/shm` that belongs to another user or is a symbolic
/// link (one of ours that others may write is tightened by [`guard_domain_files`]).
pub fn check_domain_files(settings: &IpcSettings) -> Result<(), IpcError> {
    let fix = format!("or choose another `ipc.domain` (now {:?})", settings.domain);
    for (path, meta) in domain_files(settings) {
        if meta.file_type().is_symlink() || meta.uid() != effective_uid() {
            check_owned(&path, &meta, "a file of the iceoryx2 domain", &fix)?;
        }
    }
    Ok(())
}

/// Takes write access away from group and others on the domain's files in `/dev/shm` that
/// this user owns (iceoryx2 0.10 creates its management file 0666). Best effort.
pub fn guard_domain_files(settings: &IpcSettings) {
    for (path, meta) in domain_files(settings) {
        let mode = meta.mode() & 0o7777;
        if meta.is_file() && meta.uid() == effective_uid() && mode & 0o022 != 0 {
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode & !0o022));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_root_path_is_the_service_users() {
        let os = |s: &str| Some(OsString::from(s));
        assert_eq!(
            default_root_path_of(os("/run/walkgen"), os("/run/user/1000"), 1000),
            Path::new("/run/walkgen/iceoryx2")
        );
        assert_eq!(
            default_root_path_of(os("/run/a:/run/b"), None, 1000),
            Path::new("/run/a/iceoryx2")
        );
        assert_eq!(
            default_root_path_of(None, os("/run/user/1000"), 1000),
            Path::new("/run/user/1000/walkgen")
        );
        assert_eq!(
            default_root_path_of(os(""), os("relative"), 42),
            Path::new("/tmp/walkgen-42")
        );
    }

    #[test]
    fn a_root_path_open_to_others_is_refused_with_the_fix() {
        let dir = std::env::temp_dir().join(format!("wgroot{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let root = dir.join("a/b");
        prepare_root(&root).unwrap();
        let mode = std::fs::metadata(&root).unwrap().mode() & 0o777;
        assert_eq!(mode, 0o700);
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
        let e = prepare_root(&root).unwrap_err().to_string();
        assert!(e.contains(&root.display().to_string()), "{e}");
        assert!(
            e.contains("writable by others") && e.contains("chmod o-w"),
            "{e}"
        );
        let link = dir.join("link");
        std::os::unix::fs::symlink(&root, &link).unwrap();
        let e = prepare_root(&link).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
