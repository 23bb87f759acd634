//! Real processes for the end-to-end tests: a private iceoryx2 domain and scratch folder per
//! test, the `walkgen` binaries started on it, signals, bounded waits. Everything is stopped
//! and removed on drop, even on failure.
//!
//! The tests of this binary that start processes share the machine ([`shared`]), except the
//! fault-injection suite, which times its faults against a real-time daemon and has the
//! machine to itself ([`alone`]), as it had when it was a test binary of its own.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::time::{Duration, Instant};

use walkgen::ipc::{IpcSettings, remove_domain};
use walkgen::msg;

/// Held shared by the tests of this binary, exclusively by the one that must run alone.
static MACHINE: RwLock<()> = RwLock::new(());

/// A test's hold on the machine, released on drop.
pub struct Machine {
    _shared: Option<RwLockReadGuard<'static, ()>>,
    _alone: Option<RwLockWriteGuard<'static, ()>>,
}

/// The machine shared with the other tests (waits while a test runs [`alone`]).
pub fn shared() -> Machine {
    Machine {
        _shared: Some(MACHINE.read().unwrap_or_else(PoisonError::into_inner)),
        _alone: None,
    }
}

/// The machine to this test alone (waits for the tests holding it [`shared`]).
pub fn alone() -> Machine {
    Machine {
        _shared: None,
        _alone: Some(MACHINE.write().unwrap_or_else(PoisonError::into_inner)),
    }
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// An empty scratch folder `name` under the target's temporary directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The version of the Python package `package` after `python3` ran `imports` (a statement
/// importing what the test needs), or why it could not.
pub fn python_package(imports: &str, package: &str) -> Result<String, String> {
    let script =
        format!("{imports}; import importlib.metadata as m; print(m.version('{package}'))");
    let out = Command::new("python3")
        .args(["-c", &script])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run python3: {e}"))?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).trim().to_owned())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).trim().to_owned())
    }
}

/// A domain, a scratch folder and the processes of one test; everything is stopped and removed
/// on drop.
pub struct Live {
    pub settings: IpcSettings,
    pub dir: PathBuf,
    pub children: Vec<Child>,
    /// The configuration file the processes get (default: `config/walkgen.toml`).
    pub config: PathBuf,
    /// Released after the processes are stopped (fields drop after [`Drop::drop`]).
    _machine: Machine,
}

impl Live {
    /// A live test that shares the machine.
    pub fn new(name: &str) -> Self {
        Self::holding(name, shared())
    }

    /// A live test that has the machine to itself.
    pub fn alone(name: &str) -> Self {
        Self::holding(name, alone())
    }

    fn holding(name: &str, machine: Machine) -> Self {
        let domain = format!("wge{}{name}_", std::process::id());
        let dir = std::env::temp_dir().join(format!("{domain}dir"));
        std::fs::create_dir_all(&dir).unwrap();
        Live {
            settings: IpcSettings {
                domain,
                service_prefix: "walkgen".into(),
                root_path: Some(dir.join("iox")),
            },
            dir,
            children: Vec::new(),
            config: repo().join("config/walkgen.toml"),
            _machine: machine,
        }
    }

    pub fn common(&self) -> Vec<String> {
        vec![
            "--config".into(),
            self.config.display().to_string(),
            "--domain".into(),
            self.settings.domain.clone(),
            "--ipc-root".into(),
            self.settings
                .root_path
                .as_ref()
                .unwrap()
                .display()
                .to_string(),
        ]
    }

    /// Starts `walkgen ARGS --config .. --domain ..`, stderr to `<dir>/<log>.log`; returns
    /// its index.
    pub fn start(&mut self, args: &[&str], log: &str) -> usize {
        let file = std::fs::File::create(self.dir.join(format!("{log}.log"))).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_walkgen"))
            .args(args)
            .args(self.common())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(file)
            .spawn()
            .unwrap();
        self.children.push(child);
        self.children.len() - 1
    }

    /// Writes `text` (TOML, `robot` set to the shipped HRP-2) as the configuration file of
    /// the processes started from now on.
    pub fn use_config(&mut self, text: &str) {
        let robot = repo().join("robots/hrp2.toml");
        let path = self.dir.join("walkgen.toml");
        std::fs::write(
            &path,
            format!("robot = {:?}\n{text}", robot.display().to_string()),
        )
        .unwrap();
        self.config = path;
    }

    pub fn log(&self, log: &str) -> String {
        std::fs::read_to_string(self.dir.join(format!("{log}.log"))).unwrap_or_default()
    }

    /// SIGTERM, then up to `timeout` for the exit (SIGKILL after it).
    pub fn terminate(&mut self, i: usize, timeout: Duration) -> ExitStatus {
        signal(&self.children[i], libc::SIGTERM);
        wait_for(&mut self.children[i], timeout)
    }

    /// SIGKILL and reap (a zombie would keep its iceoryx2 node alive).
    pub fn kill(&mut self, i: usize) {
        let _ = self.children[i].kill();
        let _ = self.children[i].wait();
    }

    pub fn report(&self, name: &str) -> serde_json::Value {
        let path = self.dir.join(name);
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        serde_json::from_str(&text).unwrap()
    }

    pub fn path(&self, name: &str) -> String {
        self.dir.join(name).display().to_string()
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        for child in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
        remove_domain(&self.settings);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

pub fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on a child that has not been reaped.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

pub fn wait_for(child: &mut Child, timeout: Duration) -> ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            return child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits (bounded) until `done` holds for a received reference; returns the last one seen.
pub fn watch_references(
    rx: &walkgen::ipc::Receiver<msg::WalkingReference>,
    timeout: Duration,
    mut done: impl FnMut(&msg::WalkingReference) -> bool,
) -> Option<msg::WalkingReference> {
    let start = Instant::now();
    let mut last = None;
    while start.elapsed() < timeout {
        rx.wait(Duration::from_millis(50));
        let mut hit = false;
        rx.drain(|r| {
            hit |= done(r);
            last = Some(*r);
        })
        .unwrap();
        if hit {
            break;
        }
    }
    last
}
