//! The private IPC root (`src/ipc/root.rs`): a process refuses a root path that others may
//! write or that another user owns, and a file of its domain in `/dev/shm` that another user
//! owns, naming the path and the fix; without `ipc.root_path` it uses a directory of its user
//! (`XDG_RUNTIME_DIR` here), created 0700; and the domain's 0666 management file that
//! iceoryx2 leaves in `/dev/shm` is closed to others once a walkgen process has joined.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::process::{Command, Output, Stdio};

use crate::live::{repo, scratch};

fn teleop(args: &[&str], envs: &[(&str, &std::path::Path)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_walkgen"));
    c.args(["teleop", "--vx", "0", "--duration-s", "0.2", "--config"])
        .arg(repo().join("config/walkgen.toml"))
        .args(args)
        .env_remove("RUNTIME_DIRECTORY")
        .stdin(Stdio::null());
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn shm_files(domain: &str) -> Vec<std::path::PathBuf> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(domain))
        .map(|e| e.path())
        .collect()
}

fn remove_shm(domain: &str) {
    for f in shm_files(domain) {
        let _ = std::fs::remove_file(f);
    }
}

#[test]
fn a_root_path_others_may_write_is_refused_with_its_path_and_the_fix() {
    let dir = scratch("ipc-root-open");
    let root = dir.join("open");
    std::fs::create_dir(&root).unwrap();
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
    let domain = format!("wgr{}o_", std::process::id());
    let o = teleop(
        &[
            "--domain",
            &domain,
            "--ipc-root",
            &root.display().to_string(),
        ],
        &[],
    );
    remove_shm(&domain);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.contains(&root.display().to_string()), "{e}");
    assert!(e.contains("writable by others (mode 0777)"), "{e}");
    assert!(e.contains("Fix: `chmod o-w"), "{e}");
}

#[test]
fn without_a_root_path_a_private_one_is_made_and_the_0666_file_closed() {
    let dir = scratch("ipc-root-default");
    let domain = format!("wgr{}d_", std::process::id());
    let o = teleop(&["--domain", &domain], &[("XDG_RUNTIME_DIR", &dir)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let root = dir.join("walkgen");
    let meta = std::fs::metadata(&root).unwrap();
    assert_eq!(meta.mode() & 0o777, 0o700, "{}", root.display());
    assert!(root.join("nodes").exists() || root.join("services").exists());
    let files = shm_files(&domain);
    assert!(!files.is_empty(), "no /dev/shm file of {domain}");
    for f in &files {
        let mode = std::fs::metadata(f).unwrap().mode() & 0o777;
        assert_eq!(mode & 0o022, 0, "{} has mode {mode:o}", f.display());
    }
    remove_shm(&domain);
}

/// A root path and a domain file of uid 65534 (`nobody`) are refused. Giving a file to
/// another user needs root: the test is ignored by default, `.ci/run` runs it by name, and it
/// fails (never skips) when it is not run as root.
#[test]
#[ignore = "needs root (chown to nobody); .ci/run runs it by name"]
fn ipc_root_foreign_owner_is_refused() {
    assert_eq!(
        walkgen::ipc::root::effective_uid(),
        0,
        "this test must run as root: it gives a root path and a /dev/shm file to uid 65534 \
         (nobody) with chown; run `sudo -E cargo test --release --test processes -- --ignored \
         ipc_root_foreign_owner_is_refused`"
    );
    let dir = scratch("ipc-root-foreign");
    let root = dir.join("theirs");
    std::fs::create_dir(&root).unwrap();
    std::os::unix::fs::chown(&root, Some(65534), Some(65534)).unwrap();
    let domain = format!("wgr{}f_", std::process::id());
    let o = teleop(
        &[
            "--domain",
            &domain,
            "--ipc-root",
            &root.display().to_string(),
        ],
        &[],
    );
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(
        e.contains(&root.display().to_string()) && e.contains("belongs to uid 65534"),
        "{e}"
    );
    remove_shm(&domain);

    let planted = std::path::PathBuf::from(format!("/dev/shm/{domain}planted.global_mgmt"));
    std::fs::write(&planted, b"x").unwrap();
    std::os::unix::fs::chown(&planted, Some(65534), Some(65534)).unwrap();
    let mine = dir.join("mine");
    let o = teleop(
        &[
            "--domain",
            &domain,
            "--ipc-root",
            &mine.display().to_string(),
        ],
        &[],
    );
    let _ = std::fs::remove_file(&planted);
    remove_shm(&domain);
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(
        e.contains(&planted.display().to_string())
            && e.contains("belongs to uid 65534")
            && e.contains("another `ipc.domain`"),
        "{e}"
    );
    std::os::unix::fs::chown(&root, Some(0), Some(0)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
