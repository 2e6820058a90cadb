//! Rerun recordings: the side channel every command can write to. Nothing is logged,
//! and nothing costs, unless one of the recording flags is given.

pub mod detector;
pub mod execution;
pub mod results;
pub mod scene3d;
pub mod series;
pub mod web;

use anyhow::{Context, Result};
use rerun::RecordingStream;
use std::path::PathBuf;

/// The standard Rerun destinations, as `rerun::clap::RerunArgs` names them; none given
/// means no recording.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RecordArgs {
    /// Write a Rerun recording to this `.rrd` file (open it with the Rerun 0.36.3 viewer).
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
    /// Start a Rerun viewer and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// Stream to a running Rerun viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub connect: Option<String>,
    /// Serve the recording in Rerun's web viewer (for a machine with no display): prints
    /// the page's URL, and after the command's work serves until Ctrl-C.
    #[arg(long, conflicts_with_all = ["save", "spawn", "connect"])]
    pub web: bool,
    /// The web viewer's HTTP port (its gRPC server takes a free one).
    #[arg(long, value_name = "PORT", default_value_t = 9090, requires = "web")]
    pub web_port: u16,
}

/// The Rerun application id of feedlab's recordings.
pub const APP_ID: &str = "feedlab";

impl RecordArgs {
    /// Whether any recording was asked for.
    pub fn requested(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some() || self.web
    }

    /// Opens the recording the flags ask for, with `blueprint` as its layout; `None`
    /// when no flag was given. A file is written under a temporary name and renamed into
    /// place by [`Recording::finish`], so an interrupted run leaves no `.rrd` that looks whole.
    pub fn open(&self, blueprint: rerun::blueprint::Blueprint) -> Result<Option<Recording>> {
        let builder = rerun::RecordingStreamBuilder::new(APP_ID).with_blueprint(blueprint);
        let (stream, save) = if self.web {
            let grpc_url = web::start(self.web_port)?;
            (builder.connect_grpc_opts(grpc_url).context("connecting to the web viewer's gRPC server")?, None)
        } else if let Some(path) = &self.save {
            let tmp = path.with_extension(format!("rrd.partial-{}", std::process::id()));
            let stream = builder.save(&tmp).with_context(|| format!("opening {} for the recording", path.display()))?;
            (stream, Some((tmp, path.clone())))
        } else if self.spawn {
            (builder.spawn().context("starting a Rerun viewer (is `rerun` 0.36.3 on PATH?)")?, None)
        } else if let Some(url) = &self.connect {
            (builder.connect_grpc_opts(url.clone()).with_context(|| format!("connecting to a Rerun viewer at {url}"))?, None)
        } else {
            return Ok(None);
        };
        Ok(Some(Recording { stream, save }))
    }
}

/// An open recording.
pub struct Recording {
    /// The stream to log to.
    pub stream: RecordingStream,
    save: Option<(PathBuf, PathBuf)>,
}

impl Recording {
    /// Flushes the recording and, for a file, renames it into place. A web viewer's
    /// server keeps what was sent; `main` serves it once the command is done.
    pub fn finish(mut self) -> Result<()> {
        self.stream.flush_blocking().context("flushing the Rerun recording")?;
        if let Some((tmp, path)) = self.save.take() {
            // Closing the stream closes the file before it is renamed.
            let stream = std::mem::replace(&mut self.stream, RecordingStream::disabled());
            drop(stream);
            std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(())
    }
}

impl Drop for Recording {
    fn drop(&mut self) {
        if let Some((tmp, _)) = &self.save {
            // Not finished: an error interrupted the command. Leave nothing half-written.
            let _ = std::fs::remove_file(tmp);
        }
    }
}
