//! Where the recording goes: an `.rrd` file, a viewer spawned here, a running viewer, any mix of
//! them, or nowhere.

use super::blueprint;
use rerun::sink::{FileSink, GrpcSink, LogSink};
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::net::{TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The sinks asked for on the command line.
#[derive(Debug, Clone, Default)]
pub struct Sinks {
    /// `--save FILE.rrd`.
    pub save: Option<PathBuf>,
    /// `--spawn`: start the `rerun` viewer and stream to it.
    pub spawn: bool,
    /// `--connect URL`: stream to a running viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    pub connect: Option<String>,
}

/// Telemetry could not be set up or written.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// The SDK refused a log call or the stream could not be created.
    #[error("rerun: {0}")]
    Recording(#[from] rerun::RecordingStreamError),
    /// The `.rrd` file could not be created.
    #[error("{file}: cannot create the recording: {message}")]
    File {
        /// The file.
        file: PathBuf,
        /// Why.
        message: String,
    },
    /// `--spawn` without a display: the viewer would die silently.
    #[error(
        "--spawn needs a display (DISPLAY or WAYLAND_DISPLAY is unset); use --save FILE.rrd and open it later with `rerun FILE.rrd`"
    )]
    NoDisplay,
    /// The viewer could not be started.
    #[error("cannot start the rerun viewer: {0} (is `rerun` on PATH? `make viewer` installs it)")]
    Spawn(String),
    /// Nothing listens at the `--connect` address.
    #[error("--connect {url}: no Rerun viewer answers at {address}; start one with `rerun` first")]
    Unreachable {
        /// The URL given.
        url: String,
        /// The address tried.
        address: String,
    },
    /// The URL is not a Rerun gRPC proxy URL.
    #[error(
        "--connect {url}: not a Rerun URL ({message}); expected e.g. rerun+http://127.0.0.1:9876/proxy"
    )]
    Url {
        /// The URL given.
        url: String,
        /// Why.
        message: String,
    },
    /// Flushing failed.
    #[error("rerun: flush failed: {0}")]
    Flush(String),
}

/// A sink writing an `.rrd` file at `path`.
pub fn file_sink(path: &Path) -> Result<FileSink, TelemetryError> {
    FileSink::new(path.to_path_buf()).map_err(|e| TelemetryError::File {
        file: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Whether a window can open here (DISPLAY or WAYLAND_DISPLAY is set).
pub fn has_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// The `host:port` of a `rerun+http://host:port/proxy` URL.
fn address_of(url: &str) -> Option<String> {
    let rest = url.split_once("://")?.1;
    let authority = rest.split('/').next()?;
    authority.contains(':').then(|| authority.to_owned())
}

/// Fail unless something accepts TCP connections at the URL's address: `connect_grpc` to a viewer
/// that is not running returns Ok and later blocks, so this is checked first.
fn check_reachable(url: &str) -> Result<(), TelemetryError> {
    let unreachable = |address: &str| TelemetryError::Unreachable {
        url: url.to_owned(),
        address: address.to_owned(),
    };
    let address = address_of(url).ok_or_else(|| TelemetryError::Url {
        url: url.to_owned(),
        message: "no host:port".into(),
    })?;
    let resolved = address
        .to_socket_addrs()
        .map_err(|_| unreachable(&address))?
        .collect::<Vec<_>>();
    let answers = resolved
        .iter()
        .any(|a| TcpStream::connect_timeout(a, Duration::from_secs(2)).is_ok());
    if answers {
        Ok(())
    } else {
        Err(unreachable(&address))
    }
}

fn grpc_sink(url: &str) -> Result<GrpcSink, TelemetryError> {
    let uri = url
        .parse::<rerun::external::re_uri::ProxyUri>()
        .map_err(|e| TelemetryError::Url {
            url: url.to_owned(),
            message: e.to_string(),
        })?;
    Ok(GrpcSink::new(uri))
}

impl Sinks {
    /// Whether any sink is asked for.
    pub fn any(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some()
    }

    /// Open a recording stream on every requested sink, with the default blueprint.
    pub fn open(&self, name: &str) -> Result<RecordingStream, TelemetryError> {
        if !self.any() {
            return Ok(RecordingStream::disabled());
        }
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = &self.save {
            sinks.push(Box::new(file_sink(path)?));
        }
        if self.spawn {
            if !has_display() {
                return Err(TelemetryError::NoDisplay);
            }
            let options = rerun::SpawnOptions::default();
            rerun::spawn(&options).map_err(|e| TelemetryError::Spawn(e.to_string()))?;
            let url = format!("rerun+http://{}/proxy", options.connect_addr());
            sinks.push(Box::new(grpc_sink(&url)?));
        }
        if let Some(url) = &self.connect {
            check_reachable(url)?;
            sinks.push(Box::new(grpc_sink(url)?));
        }
        open_with(name, sinks)
    }
}

/// A recording stream with the default blueprint on the given sinks.
pub(super) fn open_with(
    name: &str,
    sinks: Vec<Box<dyn LogSink>>,
) -> Result<RecordingStream, TelemetryError> {
    Ok(RecordingStreamBuilder::new("dmp-ibvs")
        .recording_name(name)
        .with_default_blueprint(blueprint::default_blueprint())
        .set_sinks(sinks)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connect_to_a_closed_port_fails_with_a_clear_message() {
        // Bind then drop a listener to get a port nobody listens on.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .unwrap_or(1);
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        let error = check_reachable(&url).expect_err("nothing listens there");
        assert!(
            error.to_string().contains("no Rerun viewer answers"),
            "{error}"
        );
    }

    #[test]
    fn a_url_without_port_is_rejected() {
        assert!(matches!(
            check_reachable("rerun+http://localhost/proxy"),
            Err(TelemetryError::Url { .. })
        ));
    }
}
