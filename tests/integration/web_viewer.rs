//! `feedlab view … --web` in a real browser: the command serves the recording in the
//! pinned Rerun 0.36.3 web viewer and prints its URL; headless Chromium (Debian's, driven
//! by playwright-core, both installed by `scripts/setup-browser.sh` when missing, like the
//! Slurm test's packages) loads the page, its WebAssembly viewer and the recording from
//! the gRPC server; its screenshot must differ from the same viewer's welcome page (no
//! recording), taken in the same run, in a tenth of its pixels or more. Ctrl-C (SIGINT) then stops
//! the server and the command exits 0, leaving both ports closed.
//!
//! `FEEDLAB_WEB_SCREENSHOT=FILE.png` keeps the screenshot (how `docs/src/pictures/` got it).

use crate::common::{self, root, stderr};
use std::io::{BufRead, BufReader};
use std::net::{Ipv4Addr, SocketAddrV4, TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How long the page gets to load the viewer and the recording before the screenshot
/// (`FEEDLAB_WEB_SETTLE_SECS` sets it: the software rasteriser renders slowly).
fn settle_secs() -> String {
    std::env::var("FEEDLAB_WEB_SETTLE_SECS").unwrap_or_else(|_| "25".into())
}

fn free_port() -> u16 {
    TcpListener::bind(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 0)).expect("a free port").local_addr().expect("its address").port()
}

fn listening(port: u16) -> bool {
    TcpStream::connect(SocketAddrV4::new(Ipv4Addr::LOCALHOST, port)).is_ok()
}

/// What the browser saw: the JSON line of `scripts/browser/screenshot.cjs`.
fn browse(url: &str, shot: &Path, grpc_port: u16) -> serde_json::Value {
    let output = Command::new("node")
        .arg(root().join("scripts/browser/screenshot.cjs"))
        .args([url, &shot.display().to_string(), &settle_secs(), &grpc_port.to_string()])
        .env("NODE_PATH", root().join(".deps/browser/node_modules"))
        .output()
        .expect("node runs");
    assert!(output.status.success(), "the browser run failed: {}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    serde_json::from_str(stdout.lines().last().unwrap_or_default()).expect("the browser run prints its JSON line")
}

/// A screenshot's RGB pixels, with its width and height.
fn pixels(png_path: &Path) -> (Vec<[u8; 3]>, u32, u32) {
    let decoder = png::Decoder::new(BufReader::new(std::fs::File::open(png_path).expect("screenshot opens")));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buffer = vec![0; reader.output_buffer_size().expect("an image size")];
    let info = reader.next_frame(&mut buffer).expect("a frame");
    let channels = info.color_type.samples();
    let rgb = buffer[..info.buffer_size()].chunks(channels).map(|p| [p[0], p[1], p[2]]).collect();
    (rgb, info.width, info.height)
}

/// The share of pixels that differ (by more than 30 in a channel) between two screenshots
/// of the same size: the viewer showing a recording against its welcome page.
fn differing_share(a: &Path, b: &Path) -> f64 {
    let ((a, wa, ha), (b, wb, hb)) = (pixels(a), pixels(b));
    assert_eq!((wa, ha), (wb, hb), "both screenshots have the viewport's size");
    let differ = a.iter().zip(&b).filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 30)).count();
    differ as f64 / a.len() as f64
}

/// A child process killed when the test ends early (a failed assertion), so no server
/// outlives the test.
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        // SIGINT first: feedlab's handler then stops the Rerun server it started.
        let _ = Command::new("kill").args(["-INT", &self.0.id().to_string()]).status();
        let started = Instant::now();
        while self.0.try_wait().ok().flatten().is_none() {
            if started.elapsed() > Duration::from_secs(5) {
                let _ = self.0.kill();
                let _ = self.0.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// Waits for `feedlab`'s stdout line `serving the recording at URL …` and returns URL.
fn served_url(child: &mut Child) -> String {
    let stdout = child.stdout.take().expect("stdout piped");
    let (sender, receiver) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Some(rest) = line.strip_prefix("serving the recording at ") {
                let _ = sender.send(rest.split_whitespace().next().unwrap_or_default().to_string());
            }
        }
    });
    receiver.recv_timeout(Duration::from_secs(300)).expect("feedlab view --web prints the URL it serves")
}

#[test]
fn view_web_serves_the_recording_to_a_headless_browser() {
    let _cores = common::exclusive();
    let setup = Command::new(root().join("scripts/setup-browser.sh")).output().expect("setup-browser.sh runs");
    assert!(setup.status.success(), "setup-browser.sh failed: {}", stderr(&setup));
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = common::write_scenario(tmp.path(), "s.toml", &common::small_scenario(1, 1));
    let data = tmp.path().join("data");
    common::generate(&scenario, &data, &[]);

    let http_port = free_port();
    let mut view = Command::new(env!("CARGO_BIN_EXE_feedlab"));
    view.args(["view", &data.display().to_string(), "--execution", "0", "--web", "--web-port", &http_port.to_string()]);
    view.current_dir(root()).stdout(Stdio::piped()).stderr(Stdio::piped());
    common::sandboxed(&mut view, tmp.path());
    let mut child = KillOnDrop(view.spawn().expect("feedlab view --web starts"));
    let url = served_url(&mut child.0);
    assert!(url.starts_with(&format!("http://127.0.0.1:{http_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A")), "{url}");
    let grpc_port: u16 =
        url.split("%3A").nth(2).and_then(|p| p.split("%2F").next()).and_then(|p| p.parse().ok()).expect("gRPC port in the URL");

    let shot = tmp.path().join("recording.png");
    let seen = browse(&url, &shot, grpc_port);
    assert_eq!(seen["status"], 200, "the page loads: {seen}");
    assert!(seen["wasm"].as_u64() >= Some(1), "the viewer's WebAssembly loads: {seen}");
    assert!(seen["grpc"].as_u64() >= Some(1), "the viewer reads from the recording's gRPC server: {seen}");

    // The same viewer with no recording, for comparison: its welcome page.
    let (empty_http, empty_grpc) = (free_port(), free_port());
    let mut bare = Command::new(common::rerun_cli());
    bare.args(["--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", &empty_http.to_string(), "--port", &empty_grpc.to_string()]);
    bare.stdout(Stdio::null()).stderr(Stdio::null());
    common::sandboxed(&mut bare, tmp.path());
    let bare = KillOnDrop(bare.spawn().expect("a bare Rerun server starts"));
    let started = Instant::now();
    while !listening(empty_http) && started.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(100));
    }
    let empty_shot = tmp.path().join("empty.png");
    let empty_url = format!("http://127.0.0.1:{empty_http}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{empty_grpc}%2Fproxy");
    browse(&empty_url, &empty_shot, empty_grpc);
    drop(bare);

    if let Some(keep) = std::env::var_os("FEEDLAB_WEB_SCREENSHOT") {
        std::fs::copy(&shot, keep).expect("screenshot kept");
    }
    // The welcome page is mostly white; a recording's layout (3D view, panels, plots with
    // their grids) changes a sixth of the pixels (measured: 17% at 1600 x 900).
    let differ = differing_share(&shot, &empty_shot);
    assert!(differ > 0.10, "the page shows the recording, not the viewer's welcome page: only {:.1}% of the pixels differ", 100.0 * differ);

    // Ctrl-C stops the server and the command, cleanly.
    let interrupt = Command::new("kill").args(["-INT", &child.0.id().to_string()]).status().expect("kill runs");
    assert!(interrupt.success());
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.0.try_wait().expect("feedlab's status") {
            break status;
        }
        assert!(started.elapsed() < Duration::from_secs(20), "feedlab view --web did not stop on SIGINT");
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.0.stderr.take().expect("stderr piped"), &mut err).expect("stderr reads");
    assert!(status.success(), "feedlab view --web exits 0 on Ctrl-C: {status}, {err}");
    assert!(err.contains("web viewer: http://127.0.0.1:") && err.contains("stopped the web viewer"), "{err}");
    assert!(!listening(http_port) && !listening(grpc_port), "the server's ports are closed after Ctrl-C");
}
