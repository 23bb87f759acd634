//! `walkgen view`: a live picture of the walk in a browser. A separate process on the iceoryx2
//! topics (it cannot slow the daemon): it reads `reference`, `status` and `com_state`, serves
//! one page ([`PAGE`], no external resource, so it works offline) over HTTP, and pushes a JSON
//! frame ([`Frame`]) over a WebSocket (`/ws`) to every connected page at [`FRAME_RATE_HZ`].
//! Read-only: nothing a page sends is published. It binds to localhost unless told otherwise.
//!
//! The geometry is computed here, with the project's own support polygon
//! ([`SupportPolygon`]), so the page only draws: the feet, the previewed footsteps, the support
//! polygon, the CoM and CoP (the page keeps their recent paths), the speed against the command
//! and the status.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;
use tungstenite::{Message, WebSocket};

use crate::config::WalkgenConfig;
use crate::daemon::signals;
use crate::geometry::{ConvexPolygon, Pose2};
use crate::ipc::Ipc;
use crate::msg::{self, ComState, DaemonStatus, WalkingReference};
use crate::robot::{Foot, Robot};
use crate::support::SupportPolygon;

/// The page, served at `/`.
pub const PAGE: &str = include_str!("page.html");

/// Frames pushed per second (the issue asks for 10 to 50 Hz).
pub const FRAME_RATE_HZ: f64 = 25.0;

/// The default `--listen` address: localhost only.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8090";

/// A write to a page that takes longer drops that page (a stalled browser never stalls the
/// others).
const WRITE_TIMEOUT: Duration = Duration::from_millis(200);

/// Why `walkgen view` could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The robot file of the configuration.
    #[error("the robot file: {0}")]
    Robot(String),
    /// The listening address.
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// iceoryx2.
    #[error(transparent)]
    Ipc(#[from] crate::ipc::IpcError),
    /// The signal handlers.
    #[error("cannot install the signal handlers: {0}")]
    Signals(std::io::Error),
    /// The HTTP thread.
    #[error("cannot start the HTTP thread: {0}")]
    Thread(std::io::Error),
}

/// A point `[x, y]`, metres, world frame.
type Point = [f64; 2];

/// One frame pushed to the pages.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Frame {
    /// Frames sent since start.
    pub seq: u64,
    /// A reference has been received.
    pub connected: bool,
    /// The daemon's tick of the newest reference.
    pub tick: u64,
    /// The reference's CoM, m.
    pub com_m: Point,
    /// The reference's CoM velocity, m/s.
    pub com_velocity_m_s: Point,
    /// The reference's CoP, m.
    pub cop_m: Point,
    /// The robot's measured CoM (`com_state`), when one arrived.
    pub measured_com_m: Option<Point>,
    /// The soles of the left and right foot, world frame.
    pub feet: [Vec<Point>; 2],
    /// The previewed footsteps' soles.
    pub footsteps: Vec<Vec<Point>>,
    /// The support polygon of the reference's support.
    pub support_polygon: Vec<Point>,
    /// `"LEFT"`, `"RIGHT"` or `"BOTH"`.
    pub support: &'static str,
    /// The command in use (vx, vy, wz), from the status.
    pub command: [f64; 3],
    /// The status, once one arrived.
    pub status: Option<StatusView>,
}

/// The status fields the page shows.
#[derive(Debug, Clone, Serialize)]
pub struct StatusView {
    /// The daemon's mode.
    pub mode: &'static str,
    /// Ticks run.
    pub ticks: u64,
    /// Overruns.
    pub overruns: u64,
    /// QP failures.
    pub qp_failures: u64,
    /// Rejected commands and states.
    pub rejected: u64,
    /// Fault stops.
    pub fault_stops: u64,
    /// Solve time p50, p99, max, µs (last window).
    pub solve_us: [f64; 3],
    /// Tick time p50, p99, max, µs.
    pub tick_us: [f64; 3],
    /// Tick lateness p50, p99, max, µs.
    pub late_us: [f64; 3],
}

impl StatusView {
    fn of(s: &DaemonStatus) -> Self {
        let w = |w: &msg::WindowStats| [w.p50_us, w.p99_us, w.max_us];
        Self {
            mode: msg::mode::name(s.mode),
            ticks: s.ticks,
            overruns: s.overruns,
            qp_failures: s.qp_failures,
            rejected: s.commands_rejected + s.states_rejected,
            fault_stops: s.fault_stops,
            solve_us: w(&s.solve_time),
            tick_us: w(&s.tick_time),
            late_us: w(&s.tick_lateness),
        }
    }
}

/// Builds frames from the newest messages.
pub struct FrameBuilder {
    soles: [ConvexPolygon; 2],
    support: SupportPolygon,
    frame: Frame,
}

fn points(p: &ConvexPolygon) -> Vec<Point> {
    p.vertices().iter().map(|v| [v.x, v.y]).collect()
}

impl FrameBuilder {
    /// Frames for `robot` (its soles).
    pub fn new(robot: &Robot) -> Self {
        Self {
            soles: [Foot::Left, Foot::Right].map(|f| robot.sole.polygon(f, 0.0)),
            support: SupportPolygon::of_soles(robot, 0.0),
            frame: Frame::default(),
        }
    }

    fn sole(&self, foot: Foot, pose: &Pose2) -> Vec<Point> {
        points(&self.soles[foot.index()].to_world(pose))
    }

    /// Takes the newest reference in.
    pub fn on_reference(&mut self, r: &WalkingReference) {
        let pose = |f: &msg::FootReference| Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad);
        let feet = [pose(&r.left_foot), pose(&r.right_foot)];
        let stance = match r.support {
            msg::foot::LEFT => Some(Foot::Left),
            msg::foot::RIGHT => Some(Foot::Right),
            _ => None,
        };
        let footsteps = r.footsteps[..(r.footstep_count as usize).min(r.footsteps.len())]
            .iter()
            .map(|s| {
                let foot = if s.foot == msg::foot::RIGHT {
                    Foot::Right
                } else {
                    Foot::Left
                };
                self.sole(
                    foot,
                    &Pose2::new(s.position_m[0], s.position_m[1], s.yaw_rad),
                )
            })
            .collect();
        let f = &mut self.frame;
        f.connected = true;
        f.tick = r.tick;
        f.com_m = [r.com_position_m[0], r.com_position_m[1]];
        f.com_velocity_m_s = [r.com_velocity_m_s[0], r.com_velocity_m_s[1]];
        f.cop_m = r.cop_m;
        f.support = match stance {
            Some(Foot::Left) => "LEFT",
            Some(Foot::Right) => "RIGHT",
            None => "BOTH",
        };
        f.support_polygon = points(self.support.set(stance, &feet));
        self.frame.feet = [
            self.sole(Foot::Left, &feet[0]),
            self.sole(Foot::Right, &feet[1]),
        ];
        self.frame.footsteps = footsteps;
    }

    /// Takes the newest status in.
    pub fn on_status(&mut self, s: &DaemonStatus) {
        self.frame.command = s.command;
        self.frame.status = Some(StatusView::of(s));
    }

    /// Takes the newest measured state in.
    pub fn on_state(&mut self, s: &ComState) {
        self.frame.measured_com_m = Some([s.position_m[0], s.position_m[1]]);
    }

    /// The next frame to send.
    pub fn next_frame(&mut self) -> &Frame {
        self.frame.seq += 1;
        &self.frame
    }
}

type Pages = Arc<Mutex<Vec<WebSocket<TcpStream>>>>;

/// Answers one connection: the page, the WebSocket upgrade (`/ws`, kept in `pages`) or 404.
fn serve(stream: TcpStream, pages: &Pages) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(2)));
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    // Peek until the request's header is in (or the buffer is full), so that tungstenite
    // reads the whole request itself on an upgrade.
    let mut head = [0u8; 2048];
    let mut n = 0;
    for _ in 0..50 {
        match stream.peek(&mut head) {
            Ok(0) | Err(_) => return,
            Ok(got) => n = got,
        }
        if n == head.len() || head[..n].windows(4).any(|w| w == b"\r\n\r\n") {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let line = String::from_utf8_lossy(&head[..n]);
    let path = line.split_whitespace().nth(1).unwrap_or("");
    if path == "/ws" {
        if let Ok(ws) = tungstenite::accept(stream) {
            pages.lock().unwrap_or_else(|e| e.into_inner()).push(ws);
        }
        return;
    }
    let mut stream = stream;
    // Consume the request (bounded) before answering.
    let mut sink = [0u8; 2048];
    let _ = stream.read(&mut sink[..n]);
    let (status, kind, body) = match path {
        "/" | "/index.html" => ("200 OK", "text/html; charset=utf-8", PAGE),
        _ => ("404 Not Found", "text/plain; charset=utf-8", "not found\n"),
    };
    let _ = write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
}

/// Runs the view until SIGINT/SIGTERM: joins the domain of `config`, listens on `listen`.
pub fn run(config: &WalkgenConfig, listen: SocketAddr) -> Result<(), ViewError> {
    let robot = Robot::load(&config.robot).map_err(|e| ViewError::Robot(e.to_string()))?;
    let listener = TcpListener::bind(listen).map_err(|source| ViewError::Listen {
        addr: listen,
        source,
    })?;
    let bound = listener.local_addr().unwrap_or(listen);
    signals::install().map_err(ViewError::Signals)?;
    let ipc = Ipc::join(&config.ipc, "walkgen-view")?;
    let references = ipc.reference_receiver()?;
    let statuses = ipc.status_receiver()?;
    let states = ipc.state_receiver()?;
    let pages: Pages = Arc::default();
    {
        let pages = pages.clone();
        std::thread::Builder::new()
            .name("view-http".into())
            .spawn(move || {
                for stream in listener.incoming().flatten() {
                    serve(stream, &pages);
                }
            })
            .map_err(ViewError::Thread)?;
    }
    tracing::info!(url = %format!("http://{bound}/"), domain = %config.ipc.domain, "walkgen view serving");
    println!("walkgen view: http://{bound}/");
    let _ = std::io::stdout().flush();
    let mut frames = FrameBuilder::new(&robot);
    let period = Duration::from_secs_f64(1.0 / FRAME_RATE_HZ);
    let mut next = Instant::now();
    while !signals::stop_requested() {
        if let Some(r) = references.latest()? {
            frames.on_reference(&r);
        }
        if let Some(s) = statuses.latest()? {
            frames.on_status(&s);
        }
        if let Some(s) = states.latest()? {
            frames.on_state(&s);
        }
        let text = serde_json::to_string(frames.next_frame()).unwrap_or_default();
        let mut pages = pages.lock().unwrap_or_else(|e| e.into_inner());
        pages.retain_mut(|ws| ws.send(Message::text(text.clone())).is_ok());
        drop(pages);
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(support: u32) -> WalkingReference {
        // SAFETY: the message is plain integers and floats; all zero is a value.
        let mut r: WalkingReference = unsafe { std::mem::zeroed() };
        r.left_foot.position_m = [0.0, 0.1, 0.0];
        r.right_foot.position_m = [0.2, -0.1, 0.0];
        r.com_position_m = [0.1, 0.0, 0.8];
        r.support = support;
        r.footstep_count = 1;
        r.footsteps[0].position_m = [0.4, 0.1];
        r.footsteps[0].foot = msg::foot::LEFT;
        r
    }

    fn inside(polygon: &[Point], p: Point) -> bool {
        let n = polygon.len();
        (0..n).all(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % n]);
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-12
        })
    }

    #[test]
    fn frames_carry_the_soles_and_the_support_polygon_of_the_reference() {
        let robot =
            Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml"))
                .unwrap();
        let mut b = FrameBuilder::new(&robot);
        b.on_reference(&reference(msg::foot::BOTH));
        let f = b.next_frame().clone();
        assert_eq!((f.seq, f.support), (1, "BOTH"));
        assert_eq!(f.com_m, [0.1, 0.0]);
        // Double support: the hull holds every corner of both soles.
        for sole in &f.feet {
            assert_eq!(sole.len(), 4);
            assert!(sole.iter().all(|p| inside(&f.support_polygon, *p)), "{f:?}");
        }
        assert_eq!(f.footsteps.len(), 1);
        // Single support on the right: the right sole only.
        b.on_reference(&reference(msg::foot::RIGHT));
        let f = b.next_frame().clone();
        assert_eq!(f.support, "RIGHT");
        assert!(f.feet[1].iter().all(|p| inside(&f.support_polygon, *p)));
        assert!(!f.feet[0].iter().any(|p| inside(&f.support_polygon, *p)));
    }

    #[test]
    fn the_default_address_is_localhost() {
        let addr: SocketAddr = DEFAULT_LISTEN.parse().unwrap();
        assert!(addr.ip().is_loopback());
    }
}
