//! Where the recording goes: an `.rrd` file, a viewer spawned here, a running viewer, a web
//! viewer served from this process, any mix of them, or nowhere.

use super::background::spawning_background_threads;
use super::grpc::ViewerSink;
use super::{CoalescingSink, Delivery};
use rerun::sink::{FileSink, LogSink};
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::net::{IpAddr, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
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
    /// `--serve-web`: serve Rerun's web viewer and the live stream from this process.
    pub serve_web: Option<WebServe>,
}

/// Where `--serve-web` listens: the web viewer's page over HTTP and the stream over gRPC, on
/// one address.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WebServe {
    /// `--web-bind`: the address both servers bind (127.0.0.1 unless told otherwise).
    pub bind: IpAddr,
    /// `--web-port`: the web viewer's HTTP port.
    pub web_port: u16,
    /// `--grpc-port`: the stream's gRPC port, which the page connects to.
    pub grpc_port: u16,
}

impl Default for WebServe {
    fn default() -> Self {
        Self {
            bind: IpAddr::from([127, 0, 0, 1]),
            web_port: 9090,
            grpc_port: rerun::DEFAULT_SERVER_PORT,
        }
    }
}

/// The web viewer being served (until dropped), and the address to open.
pub struct WebViewer {
    /// `http://…/?url=rerun%2Bhttp://…/proxy`: the page, told where the stream is.
    url: String,
    _server: re_web_viewer_server::WebViewerServer,
}

impl WebViewer {
    /// The address to open in a browser.
    pub fn url(&self) -> &str {
        &self.url
    }
}

/// A source error of another crate, kept whole.
pub type Source = Box<dyn std::error::Error + Send + Sync>;

/// Telemetry could not be set up or written.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// The SDK refused a log call or the stream could not be created.
    #[error("rerun")]
    Recording(#[from] rerun::RecordingStreamError),
    /// The `.rrd` file could not be created.
    #[error("{file}: cannot create the recording")]
    File {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: Source,
    },
    /// `--spawn` without a display: the viewer would die silently.
    #[error(
        "--spawn needs a display (DISPLAY or WAYLAND_DISPLAY is unset); use --save FILE.rrd and open it later with `rerun FILE.rrd`"
    )]
    NoDisplay,
    /// The viewer could not be started.
    #[error("cannot start the rerun viewer (is `rerun` on PATH? `make viewer` installs it)")]
    Spawn(#[source] Source),
    /// Nothing listens at the `--connect` address.
    #[error("--connect {url}: no Rerun viewer answers at {address}; start one with `rerun` first")]
    Unreachable {
        /// The URL given.
        url: String,
        /// The address tried.
        address: String,
    },
    /// The URL is not a Rerun gRPC proxy URL.
    #[error("--connect {url}: not a Rerun URL; expected e.g. rerun+http://127.0.0.1:9876/proxy")]
    Url {
        /// The URL given.
        url: String,
        /// Why.
        #[source]
        source: Source,
    },
    /// The URL names no `host:port`.
    #[error(
        "--connect {url}: no host:port in the URL; expected e.g. rerun+http://127.0.0.1:9876/proxy"
    )]
    NoAddress {
        /// The URL given.
        url: String,
    },
    /// Sending or flushing towards a sink failed.
    #[error("rerun: flush failed")]
    Flush(#[source] Source),
    /// A batch of columns could not be serialised.
    #[error("rerun: cannot serialise a column batch")]
    Columns(#[source] Source),
    /// The SDK sent the blueprint without its activation command.
    #[error("rerun: the SDK sent the blueprint without its activation")]
    NoBlueprintActivation,
    /// A camera frame could not be encoded as JPEG.
    #[error("encoding a camera frame as JPEG")]
    Jpeg(#[source] jpeg_encoder::EncodingError),
    /// A `--serve-web` port cannot be bound.
    #[error("--serve-web: cannot listen on {address} ({flag})")]
    Listen {
        /// The flag that names the port.
        flag: &'static str,
        /// The address.
        address: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The web viewer could not be served.
    #[error("--serve-web: cannot serve the web viewer")]
    WebViewer(#[source] Source),
}

/// A sink writing an `.rrd` file at `path`.
pub fn file_sink(path: &Path) -> Result<FileSink, TelemetryError> {
    FileSink::new(path.to_path_buf()).map_err(|e| TelemetryError::File {
        file: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// A sink writing an `.rrd` file at `path` beside a live viewer: the stream's small chunks
/// coalesced per entity first ([`CoalescingSink`]).
pub fn coalesced_file_sink(path: &Path) -> Result<CoalescingSink<FileSink>, TelemetryError> {
    Ok(CoalescingSink::new(file_sink(path)?))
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
    let address = address_of(url).ok_or_else(|| TelemetryError::NoAddress {
        url: url.to_owned(),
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

fn grpc_sink(url: &str) -> Result<ViewerSink, TelemetryError> {
    let uri = url
        .parse::<rerun::external::re_uri::ProxyUri>()
        .map_err(|e| TelemetryError::Url {
            url: url.to_owned(),
            source: Box::new(e),
        })?;
    Ok(ViewerSink::new(uri))
}

/// Fail unless `address` can be listened on now (the servers bind on their own threads and
/// only log a failure there).
fn check_free(flag: &'static str, address: SocketAddr) -> Result<(), TelemetryError> {
    TcpListener::bind(address)
        .map(drop)
        .map_err(|source| TelemetryError::Listen {
            flag,
            address,
            source,
        })
}

impl WebServe {
    /// The gRPC server sink that buffers the stream for every page that connects (late ones
    /// get the whole recording), and the web viewer's page pointed at it.
    pub fn open(&self) -> Result<(Box<dyn LogSink>, WebViewer), TelemetryError> {
        let grpc = SocketAddr::new(self.bind, self.grpc_port);
        check_free("--grpc-port", grpc)?;
        check_free("--web-port", SocketAddr::new(self.bind, self.web_port))?;
        let sink = rerun::grpc_server::GrpcServerSink::new(
            &self.bind.to_string(),
            self.grpc_port,
            rerun::ServerOptions::default(),
        )
        .map_err(|e| TelemetryError::WebViewer(Box::new(e)))?;
        let stream = format!("rerun+http://{grpc}/proxy");
        let server = rerun::web_viewer::WebViewerConfig {
            bind_ip: self.bind.to_string(),
            web_port: re_web_viewer_server::WebViewerServerPort(self.web_port),
            connect_to: vec![stream.clone()],
            open_browser: false,
            ..Default::default()
        }
        .host_web_viewer()
        .map_err(|e| TelemetryError::WebViewer(Box::new(e)))?;
        let encoded: String = stream
            .bytes()
            .map(|b| match b {
                b'+' => "%2B".to_owned(),
                _ => char::from(b).to_string(),
            })
            .collect();
        let url = format!("{}/?url={encoded}", server.server_url());
        Ok((
            Box::new(sink),
            WebViewer {
                url,
                _server: server,
            },
        ))
    }
}

impl Sinks {
    /// Whether any sink is asked for.
    pub fn any(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some() || self.serve_web.is_some()
    }

    /// [`Delivery::Live`] when a viewer is among the sinks, [`Delivery::Batched`] otherwise.
    pub fn delivery(&self) -> Delivery {
        if self.spawn || self.connect.is_some() || self.serve_web.is_some() {
            Delivery::Live
        } else {
            Delivery::Batched
        }
    }

    /// Open a recording stream on every requested sink; the web viewer too, when one is served
    /// (it serves until dropped).
    pub(super) fn open(
        &self,
        name: &str,
    ) -> Result<(RecordingStream, Option<WebViewer>), TelemetryError> {
        if !self.any() {
            return Ok((RecordingStream::disabled(), None));
        }
        // The viewer is a process of its own, spawned before the background threads are.
        let spawned = self.spawn_viewer()?;
        spawning_background_threads(|| {
            let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
            if let Some(path) = &self.save {
                sinks.push(match self.delivery() {
                    Delivery::Live => Box::new(coalesced_file_sink(path)?),
                    Delivery::Batched => Box::new(file_sink(path)?),
                });
            }
            if let Some(url) = &spawned {
                sinks.push(Box::new(grpc_sink(url)?));
            }
            if let Some(url) = &self.connect {
                check_reachable(url)?;
                sinks.push(Box::new(grpc_sink(url)?));
            }
            let web = match &self.serve_web {
                Some(serve) => {
                    let (sink, web) = serve.open()?;
                    sinks.push(sink);
                    Some(web)
                }
                None => None,
            };
            Ok((open_with(name, sinks, self.delivery())?, web))
        })
    }

    /// Spawn the viewer `--spawn` asks for; the URL it listens at.
    fn spawn_viewer(&self) -> Result<Option<String>, TelemetryError> {
        if !self.spawn {
            return Ok(None);
        }
        if !has_display() {
            return Err(TelemetryError::NoDisplay);
        }
        let options = rerun::SpawnOptions::default();
        rerun::spawn(&options).map_err(|e| TelemetryError::Spawn(Box::new(e)))?;
        Ok(Some(format!(
            "rerun+http://{}/proxy",
            options.connect_addr()
        )))
    }
}

/// A recording stream on the given sinks, its threads batch threads
/// ([`spawning_background_threads`]); a live one batches for [`super::LIVE_PERIOD`] at most
/// whatever the sinks would prefer (a file beside a viewer asks for 200 ms).
pub(super) fn open_with(
    name: &str,
    sinks: Vec<Box<dyn LogSink>>,
    delivery: Delivery,
) -> Result<RecordingStream, TelemetryError> {
    spawning_background_threads(|| {
        let builder = RecordingStreamBuilder::new("dmp-ibvs").recording_name(name);
        let builder = match delivery {
            Delivery::Live => builder.batcher_config(super::live_batcher()),
            Delivery::Batched => builder,
        };
        Ok(builder.set_sinks(sinks)?)
    })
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
            Err(TelemetryError::NoAddress { .. })
        ));
    }
}
