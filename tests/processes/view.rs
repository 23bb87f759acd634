//! `walkgen view` in a real headless browser: Debian's Chromium, driven over the DevTools
//! protocol from this test (a WebSocket, with the tungstenite the view itself uses). A live
//! daemon, fake robot and teleop walk forward; the page loads from the view (one file, no
//! external resource), connects to its WebSocket, and its CoM value follows the CoM the daemon
//! publishes. A screenshot goes to the test output folder. Ignored by default (it needs
//! `chromium`); `.ci/run` installs Chromium and runs it by name, and it fails, never skips,
//! without it.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};
use walkgen::ipc::Ipc;

use crate::live::{Live, wait_for};

/// A free local TCP port (bound and released: another process may take it in between, which
/// only fails the test).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A plain HTTP GET; returns the status line and the body (of `Content-Length` bytes: the
/// DevTools server keeps the connection open).
fn get(port: u16, path: &str) -> Result<(String, String), String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(|e| e.to_string())?;
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    // One write: a request split over several segments is still one request.
    let request =
        format!("GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n");
    s.write_all(request.as_bytes()).map_err(|e| e.to_string())?;
    let mut data = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        let n = s.read(&mut buf).map_err(|e| e.to_string())?;
        data.extend_from_slice(&buf[..n]);
        let text = String::from_utf8_lossy(&data).into_owned();
        if let Some((head, body)) = text.split_once("\r\n\r\n") {
            let length = head.lines().find_map(|l| {
                let (k, v) = l.split_once(':')?;
                k.eq_ignore_ascii_case("content-length")
                    .then(|| v.trim().parse::<usize>().ok())?
            });
            if n == 0 || length.is_some_and(|len| body.len() >= len) {
                let status = head.lines().next().unwrap_or("").to_string();
                return Ok((status, body.to_string()));
            }
        } else if n == 0 {
            return Err("no HTTP header end".into());
        }
    }
}

/// Retries `f` every 100 ms until it returns `Some`, for up to `timeout`.
fn until<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if let Some(v) = f() {
            return Some(v);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    None
}

/// Headless Chromium, killed on drop.
struct Browser(Child);

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

type Cdp = WebSocket<MaybeTlsStream<TcpStream>>;

/// One DevTools call: sends `method` with `params` and returns its `result` (events that
/// arrive in between are skipped).
fn call(ws: &mut Cdp, id: u64, method: &str, params: Value) -> Value {
    let request = json!({"id": id, "method": method, "params": params});
    ws.send(Message::text(request.to_string())).unwrap();
    loop {
        let msg = ws.read().unwrap();
        let Ok(text) = msg.to_text() else { continue };
        let v: Value = serde_json::from_str(text).unwrap();
        if v["id"] == id {
            assert!(v["error"].is_null(), "{method}: {v}");
            return v["result"].clone();
        }
    }
}

#[test]
#[ignore = "needs Debian's chromium; .ci/run installs it and runs this test by name"]
fn view_in_a_headless_browser_follows_the_com_of_a_walk() {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
        })
        .expect(
            "this test needs a headless Chromium (Debian: `apt-get install chromium`; .ci/run \
             installs it)",
        );
    let mut live = Live::new("view");
    let robot = live.start(&["fake-robot"], "robot");
    std::thread::sleep(Duration::from_millis(300));
    let daemon = live.start(&["daemon"], "daemon");
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let view = live.start(&["view", "--listen", &listen], "view");

    // The page: served by the view, with nothing fetched from elsewhere.
    let (status, page) = until(Duration::from_secs(20), || get(port, "/").ok())
        .unwrap_or_else(|| panic!("the view never answered on {listen}: {}", live.log("view")));
    assert!(status.contains("200"), "{status}");
    assert!(page.contains("<canvas id=\"top\""), "{page}");
    for external in ["src=\"http", "href=\"http", "@import", "cdn"] {
        assert!(!page.contains(external), "the page loads {external}…");
    }
    assert!(get(port, "/nothing").unwrap().0.contains("404"));

    let profile = live.dir.join("chromium-profile");
    let debug_port = free_port();
    let url = format!("http://{listen}/");
    let _browser = Browser(
        Command::new(chromium)
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--window-size=1200,800",
                &format!("--remote-debugging-port={debug_port}"),
                &format!("--user-data-dir={}", profile.display()),
                &url,
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(live.dir.join("chromium.log")).unwrap())
            .spawn()
            .unwrap(),
    );
    let target = until(Duration::from_secs(30), || {
        let (_, body) = get(debug_port, "/json/list").ok()?;
        let list: Value = serde_json::from_str(&body).ok()?;
        list.as_array()?
            .iter()
            .find(|t| t["type"] == "page" && t["url"] == url.as_str())
            .and_then(|t| t["webSocketDebuggerUrl"].as_str().map(String::from))
    })
    .unwrap_or_else(|| {
        panic!(
            "Chromium showed no page of {url}: {}",
            std::fs::read_to_string(live.dir.join("chromium.log")).unwrap_or_default()
        )
    });
    let (mut cdp, _) = tungstenite::connect(target.as_str()).unwrap();
    let mut id = 0;
    let mut eval = |cdp: &mut Cdp, expression: &str| {
        id += 1;
        let r = call(
            cdp,
            id,
            "Runtime.evaluate",
            json!({"expression": expression, "returnByValue": true}),
        );
        r["result"]["value"].clone()
    };
    // Connected, and the first frames with a reference arrived.
    let linked = until(Duration::from_secs(20), || {
        let v = eval(
            &mut cdp,
            "document.getElementById('link').textContent + '|' + document.getElementById('com-x').textContent",
        );
        let s = v.as_str()?.to_string();
        (s.starts_with("live|") && s[5..].parse::<f64>().is_ok()).then_some(s)
    });
    assert!(
        linked.is_some(),
        "the page never showed a CoM: {}",
        live.log("view")
    );

    // Walk forward; the page's CoM follows the daemon's.
    let ipc = Ipc::join(&live.settings, "view-test").unwrap();
    let references = ipc.reference_receiver().unwrap();
    let teleop = live.start(&["teleop", "--vx", "0.25", "--duration-s", "5"], "teleop");
    let mut samples = Vec::new();
    let start = Instant::now();
    let mut daemon_x = None;
    while start.elapsed() < Duration::from_secs(6) {
        std::thread::sleep(Duration::from_millis(400));
        if let Some(r) = references.latest().unwrap() {
            daemon_x = Some(r.com_position_m[0]);
        }
        let page_x: f64 = eval(&mut cdp, "document.getElementById('com-x').textContent")
            .as_str()
            .and_then(|s| s.parse().ok())
            .expect("the page's CoM x is a number");
        samples.push((daemon_x.expect("no reference from the daemon"), page_x));
    }
    let shot = {
        id += 1;
        call(
            &mut cdp,
            id,
            "Page.captureScreenshot",
            json!({"format": "png"}),
        )
    };
    let png = walkgen::record::entry::base64_decode(shot["data"].as_str().unwrap())
        .expect("the screenshot is base64");
    assert!(png.starts_with(b"\x89PNG"), "not a PNG");
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view");
    std::fs::create_dir_all(&out).unwrap();
    let shot_path = out.join("walkgen-view.png");
    std::fs::write(&shot_path, &png).unwrap();
    eprintln!("screenshot: {}", shot_path.display());

    assert!(wait_for(&mut live.children[teleop], Duration::from_secs(30)).success());
    let (first, last) = (samples[0], samples[samples.len() - 1]);
    assert!(
        last.1 - first.1 > 0.4,
        "the page's CoM did not move forward: {samples:?}"
    );
    for (daemon_x, page_x) in &samples {
        // 25 frames per second and a 0.4 s sampling: within a few centimetres.
        assert!(
            (daemon_x - page_x).abs() < 0.08,
            "page {page_x} vs daemon {daemon_x}: {samples:?}"
        );
    }
    assert!(
        live.terminate(view, Duration::from_secs(5)).success(),
        "{}",
        live.log("view")
    );
    live.terminate(daemon, Duration::from_secs(20));
    live.terminate(robot, Duration::from_secs(10));
}
