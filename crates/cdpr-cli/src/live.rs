//! The live view (`--live [ADDR]`): the run log's channels over the Foxglove WebSocket protocol.
//!
//! The `foxglove` crate's server publishes them while the run goes on.
//! The log writer thread (`mcap_log`) hands every message it writes to [`Live::publish`] as well, so
//! the file and the live view carry the same channels, schemas and bytes. Publishing never blocks:
//! the server queues up to [`BACKLOG`] messages per client and drops the oldest for a client that
//! reads too slowly or has gone; the control loop is further decoupled by the writer's own bounded
//! queue (a full queue drops the cycle and counts it in `log.dropped`).

use std::sync::Arc;

use anyhow::Context as _;
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};

/// Default address of `--live` without a value: Foxglove's default port, this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// Messages queued per client before the oldest are dropped (about 1 s of a 1 kHz run's channels).
pub const BACKLOG: usize = 8192;

/// A running live view.
pub struct Live {
    /// The channels' context: the server and the channels hold it weakly, so the view owns it.
    _context: Arc<Context>,
    channels: Vec<Arc<RawChannel>>,
    server: Option<WebSocketServerHandle>,
    /// The address served, `host:port` (the port the system gave for port 0).
    pub addr: String,
}

impl Live {
    /// [`Live::start`] with the log's channels ([`crate::channels::CHANNELS`]), telling the user on
    /// stderr where to connect: what `run`, `run --firmware` and `simulate` serve.
    pub fn start_for_log(addr: &str) -> anyhow::Result<Live> {
        let live = Live::start(addr, &crate::channels::CHANNELS)?;
        eprintln!("cdpr-cli: live view on ws://{} (Foxglove: Open connection, Foxglove WebSocket)", live.addr);
        Ok(live)
    }

    /// Starts the server on `addr` (`HOST:PORT`, or `PORT` for 127.0.0.1) with one channel per entry
    /// of `channels` (topic, schema name, JSON Schema), all JSON-encoded.
    pub fn start(addr: &str, channels: &[(&str, &str, &str)]) -> anyhow::Result<Live> {
        let (host, port) = parse_addr(addr)?;
        // A context of our own: the channels go to this server only, not to a global sink.
        let ctx = Context::new();
        let channels = channels
            .iter()
            .map(|(topic, schema, body)| {
                ChannelBuilder::new(*topic)
                    .context(&ctx)
                    .message_encoding("json")
                    .schema(Schema::new(*schema, "jsonschema", body.as_bytes().to_vec()))
                    .build_raw()
                    .with_context(|| format!("live channel {topic}"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let server = WebSocketServer::new()
            .name("cdpr-cli")
            .bind(host.clone(), port)
            .context(&ctx)
            .message_backlog_size(BACKLOG)
            .start_blocking()
            .with_context(|| format!("cannot serve the live view on {addr}"))?;
        let addr = format!("{host}:{}", server.port());
        Ok(Live { _context: ctx, channels, server: Some(server), addr })
    }

    /// Sends one message of channel `index` (the order given to [`Live::start`]) stamped `ns` (Unix
    /// epoch, ns) to every subscribed client; never blocks.
    pub fn publish(&self, index: usize, ns: u64, data: &[u8]) {
        if let Some(c) = self.channels.get(index) {
            c.log_with_meta(data, PartialMetadata { log_time: Some(ns) });
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            // The shutdown handle waits for the clients' tasks; the run is over, nothing waits on it.
            drop(s.stop());
        }
    }
}

/// `HOST:PORT`, `:PORT` or `PORT` (host 127.0.0.1).
fn parse_addr(addr: &str) -> anyhow::Result<(String, u16)> {
    let (host, port) = match addr.rsplit_once(':') {
        Some((h, p)) => (if h.is_empty() { "127.0.0.1" } else { h }, p),
        None => ("127.0.0.1", addr),
    };
    let port = port.parse::<u16>().map_err(|e| {
        crate::exit::coded(crate::exit::USAGE, format!("--live {addr}: expected HOST:PORT or PORT ({e})"))
    })?;
    Ok((host.trim_matches(['[', ']']).to_string(), port))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_take_a_host_or_default_to_this_machine() {
        assert_eq!(parse_addr("0.0.0.0:9000").unwrap(), ("0.0.0.0".to_string(), 9000));
        assert_eq!(parse_addr("8765").unwrap(), ("127.0.0.1".to_string(), 8765));
        assert_eq!(parse_addr(":0").unwrap(), ("127.0.0.1".to_string(), 0));
        assert!(parse_addr("localhost:http").is_err());
    }
}
