//! A live view: the Foxglove SDK's WebSocket server (plain `ws://`, no TLS), to which the Foxglove app connects
//! while a rollout runs; every frame a recording logs goes to the connected app as well as to the MCAP file.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use foxglove::{Context, WebSocketServer, WebSocketServerHandle};

use super::messages::Channels;

/// A running WebSocket server and the SDK context that recordings made with
/// [`record_rollout_live`](super::record_rollout_live) log to. Dropping it stops the server.
pub struct LiveView {
    context: Arc<Context>,
    /// Created with the server, so that a client sees the topics (and subscribes) before the first frame.
    _channels: Channels,
    server: Option<WebSocketServerHandle>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("port", &self.port())
            .finish_non_exhaustive()
    }
}

/// How often [`LiveView::wait_for_client`] looks at the client count.
const POLL_INTERVAL: Duration = Duration::from_millis(20);

impl LiveView {
    /// Starts a server listening on `host`:`port` (port 0 picks a free one); an error if it cannot bind.
    pub fn start(host: &str, port: u16) -> Result<LiveView> {
        let context = Context::new();
        let channels = Channels::on(&context);
        let server = WebSocketServer::new()
            .name("bedding")
            .context(&context)
            .bind(host, port)
            .start_blocking()
            .with_context(|| format!("cannot start the live view on {host}:{port}"))?;
        Ok(LiveView {
            context,
            _channels: channels,
            server: Some(server),
        })
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.server.as_ref().map_or(0, WebSocketServerHandle::port)
    }

    /// The number of connected clients.
    pub fn client_count(&self) -> usize {
        self.server
            .as_ref()
            .map_or(0, WebSocketServerHandle::client_count)
    }

    /// The Foxglove app address that opens this server as its data source.
    pub fn app_url(&self) -> String {
        self.server
            .as_ref()
            .map(|s| s.app_url().to_string())
            .unwrap_or_default()
    }

    /// Waits until at least one client is connected or `timeout` has passed; whether one is.
    pub fn wait_for_client(&self, timeout: Duration) -> bool {
        let start = Instant::now();
        while self.client_count() == 0 {
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(POLL_INTERVAL);
        }
        true
    }

    /// The SDK context recordings log to.
    pub(crate) fn context(&self) -> &Arc<Context> {
        &self.context
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        if let Some(server) = self.server.take() {
            // The shutdown handle finishes in the SDK's runtime; nothing to wait for here.
            drop(server.stop());
        }
    }
}
