//! Rerun's gRPC client as the sink to a viewer, compressed as its link calls for.
//!
//! The SDK's own `GrpcSink` runs LZ4 over every message. A live run sends a chunk per entity
//! every [`super::LIVE_PERIOD`], and on loopback, where bandwidth costs nothing, that pass was a
//! third of the gRPC client's time (2.8 % of a watched Experiment 1). So a viewer on this
//! machine gets the chunks uncompressed, and one elsewhere gets them as `GrpcSink` sends them.

use rerun::external::re_grpc_client::write::{Client, GrpcFlushError, Options};
use rerun::external::re_log_encoding::rrd::Compression;
use rerun::external::re_uri::ProxyUri;
use rerun::log::{ChunkBatcherConfig, LogMsg};
use rerun::sink::{LogSink, SinkFlushError};
use std::net::{IpAddr, ToSocketAddrs};
use std::time::Duration;

/// A sink to the viewer at a `rerun+http://…/proxy` URL.
pub struct ViewerSink {
    client: Client,
}

impl ViewerSink {
    /// Connect (in the background, as the SDK's client does) to the viewer at `uri`.
    pub fn new(uri: ProxyUri) -> Self {
        let options = Options {
            compression: compression_to(&uri.origin.host.to_string(), uri.origin.port),
            ..Options::default()
        };
        Self {
            client: Client::new(uri, options),
        }
    }
}

/// No compression to a host whose every address is this machine's, LZ4 to any other (or one
/// that does not resolve).
fn compression_to(host: &str, port: u16) -> Compression {
    // An IPv6 host comes bracketed in a URL.
    let host = host.trim_start_matches('[').trim_end_matches(']');
    let addresses: Vec<IpAddr> = match host.parse::<IpAddr>() {
        Ok(ip) => vec![ip],
        Err(_) => (host, port)
            .to_socket_addrs()
            .map(|all| all.map(|a| a.ip()).collect())
            .unwrap_or_default(),
    };
    if !addresses.is_empty() && addresses.iter().all(IpAddr::is_loopback) {
        Compression::Off
    } else {
        Compression::LZ4
    }
}

impl LogSink for ViewerSink {
    fn send(&self, msg: LogMsg) {
        self.client.send_blocking(msg);
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        self.client
            .flush_blocking(timeout)
            .map_err(|error| match error {
                GrpcFlushError::Timeout { .. } => SinkFlushError::Timeout,
                error => SinkFlushError::failed(error.to_string()),
            })
    }

    fn default_batcher_config(&self) -> ChunkBatcherConfig {
        // What `GrpcSink` asks for; a live run sets its own (`super::live_batcher`).
        ChunkBatcherConfig::LOW_LATENCY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_viewer_on_this_machine_gets_chunks_uncompressed_and_one_elsewhere_lz4() {
        for host in ["127.0.0.1", "127.0.0.2", "localhost", "[::1]", "::1"] {
            assert_eq!(compression_to(host, 9876), Compression::Off, "{host}");
        }
        // TEST-NET-1 and -3 (RFC 5737) are never this machine; a name that cannot resolve is
        // taken as elsewhere.
        for host in [
            "192.0.2.1",
            "203.0.113.7",
            "[2001:db8::1]",
            "no-such-host.invalid",
        ] {
            assert_eq!(compression_to(host, 9876), Compression::LZ4, "{host}");
        }
    }
}
