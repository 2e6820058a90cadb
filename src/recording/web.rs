//! `--web`: serve a recording in Rerun's web viewer, for machines with no display. The
//! pinned Rerun 0.36.3 tool (`.deps/rerun/rerun`, from `make setup`) hosts the viewer it
//! ships over HTTP and a gRPC server the command streams to; the server buffers the
//! recording for viewers that connect later. After the command's work the server keeps
//! serving until Ctrl-C (or SIGTERM), which stops it and exits cleanly.
//!
//! The server is one child process, owned here: `main` serves after the command's work
//! ([`serve_until_stopped`]) and stops it when the command fails; the signal handler
//! stops it through [`stop`].

use anyhow::{Context, Result, bail};
use std::io::Write;
use std::net::{Ipv4Addr, SocketAddrV4, TcpListener, TcpStream};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The Rerun version our recordings are written with; the viewer must match it.
const RERUN_VERSION: &str = "0.36.3";
/// How long the server may take to listen.
const START_TIMEOUT_SECS: u64 = 30;

/// The one running web-viewer server of this process, if any.
static SERVER: Mutex<Option<Server>> = Mutex::new(None);

/// The server's slot; a panic elsewhere while it was held leaves it usable.
fn server() -> MutexGuard<'static, Option<Server>> {
    SERVER.lock().unwrap_or_else(|e| e.into_inner())
}

struct Server {
    child: Child,
    page_url: String,
    /// Set once the command's work is done and only serving is left.
    serving_only: bool,
}

/// The `rerun` tool: `FEEDLAB_RERUN`, else the project's `.deps/rerun/rerun`, else `rerun`
/// on `PATH`.
fn rerun_tool() -> PathBuf {
    if let Some(path) = std::env::var_os("FEEDLAB_RERUN") {
        return PathBuf::from(path);
    }
    let local = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.deps/rerun/rerun"));
    if local.is_file() { local } else { PathBuf::from("rerun") }
}

/// A free TCP port on the loopback interface (the OS's pick; free when this returns).
fn free_port() -> Result<u16> {
    let listener = TcpListener::bind(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 0)).context("finding a free port for Rerun's gRPC server")?;
    Ok(listener.local_addr().context("reading the free port")?.port())
}

fn check_version(tool: &Path) -> Result<()> {
    let output = Command::new(tool)
        .arg("--version")
        .output()
        .with_context(|| format!("running {} (run `make setup`, or set FEEDLAB_RERUN to a Rerun {RERUN_VERSION} tool)", tool.display()))?;
    let text = String::from_utf8_lossy(&output.stdout);
    if !text.split_whitespace().any(|w| w == RERUN_VERSION) {
        bail!(
            "{} is not Rerun {RERUN_VERSION} (it says {:?}); recordings only open in the viewer of their version",
            tool.display(),
            text.trim()
        );
    }
    Ok(())
}

/// Starts the server: the web viewer on `http_port` and gRPC on a free port, both on
/// 127.0.0.1; returns the gRPC address to stream to once both listen. The server is
/// then this process's, until [`serve_until_stopped`] or [`stop`].
pub fn start(http_port: u16) -> Result<String> {
    let tool = rerun_tool();
    check_version(&tool)?;
    let grpc_port = free_port()?;
    let child = Command::new(&tool)
        .args(["--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", &http_port.to_string(), "--port", &grpc_port.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        // Its own process group: a terminal's Ctrl-C reaches only feedlab, whose handler
        // stops the server (so the server never seems to have died by itself).
        .process_group(0)
        .spawn()
        .with_context(|| format!("starting {} --serve-web", tool.display()))?;
    let grpc_url = format!("rerun+http://127.0.0.1:{grpc_port}/proxy");
    let page_url = format!("http://127.0.0.1:{http_port}/?url={}", grpc_url.replace(':', "%3A").replace('/', "%2F").replace('+', "%2B"));
    *server() = Some(Server { child, page_url: page_url.clone(), serving_only: false });
    let started = Instant::now();
    for port in [grpc_port, http_port] {
        while TcpStream::connect(SocketAddrV4::new(Ipv4Addr::LOCALHOST, port)).is_err() {
            if let Some(status) = exited() {
                bail!("Rerun's web viewer exited before it listened ({status}); is port {http_port} taken? (--web-port)");
            }
            if started.elapsed() > Duration::from_secs(START_TIMEOUT_SECS) {
                stop();
                bail!("Rerun's web viewer did not listen on ports {http_port} and {grpc_port} within {START_TIMEOUT_SECS} s");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    eprintln!("web viewer: {page_url}");
    eprintln!(
        "  (on a remote machine, tunnel both ports first: ssh -L {http_port}:127.0.0.1:{http_port} -L {grpc_port}:127.0.0.1:{grpc_port} HOST)"
    );
    Ok(grpc_url)
}

/// Once the command's work is done: serves until Ctrl-C or SIGTERM (the signal handler
/// calls [`stop`] and exits 0), or until the server ends by itself, which is an error.
/// Returns at once when no web viewer was started.
pub fn serve_until_stopped() -> Result<()> {
    let page_url = {
        let mut guard = server();
        let Some(running) = guard.as_mut() else { return Ok(()) };
        running.serving_only = true;
        running.page_url.clone()
    };
    // Not `println!`: a closed standard output must not panic a server that runs for hours.
    let _ = writeln!(std::io::stdout(), "serving the recording at {page_url} (Ctrl-C stops)");
    let _ = std::io::stdout().flush();
    loop {
        if server().is_none() {
            // Stopped by the signal handler, which exits the process itself.
            return Ok(());
        }
        if let Some(status) = exited() {
            bail!("Rerun's web viewer stopped by itself ({status})");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The server's exit status once it has ended (and forgets it).
fn exited() -> Option<std::process::ExitStatus> {
    let mut guard = server();
    let status = guard.as_mut().and_then(|s| s.child.try_wait().ok().flatten());
    if status.is_some() {
        *guard = None;
    }
    status
}

/// Stops the server if one runs. Returns whether the command was only serving (its work
/// was done), so that stopping is the normal end of the command.
pub fn stop() -> bool {
    let Some(mut running) = server().take() else { return false };
    // It may have exited by itself already; killing an exited child is harmless.
    let _ = running.child.kill();
    let _ = running.child.wait();
    running.serving_only
}
