//! `--live [ADDR]` of `sim` and `eval`: the Foxglove app watches rollouts over the SDK's WebSocket server while the
//! command runs.
//!
//! `sim` streams its one rollout. `eval` streams its episodes as they finish: a streaming thread re-simulates a
//! finished episode (same scene seed, same action, so the same rollout bits) and sends its frames; episodes that
//! finish while it is busy are skipped in favour of the newest, so watching never slows the evaluation by more than
//! the episode on screen. Nothing streamed changes a result.

use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context, Result};
use bedding::evaluate::Episode;
use task::{Action, Scene, SceneSpec, TaskConfig};
use viz::replay::{LiveView, record_rollout_live};

/// The live-view flags.
#[derive(Debug, clap::Args)]
pub struct LiveFlags {
    /// Stream rollouts live to the Foxglove app over a WebSocket server on ADDR (HOST:PORT, default
    /// 127.0.0.1:8765): open the printed address in the app; simulation starts once it connects (or after
    /// --live-wait seconds).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
    /// With --live: how long to wait for the Foxglove app to connect before simulating anyway, seconds.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub live_wait: f64,
}

/// Time the app needs after connecting to subscribe to the advertised topics.
const LIVE_SUBSCRIBE_PAUSE: Duration = Duration::from_millis(500);

impl LiveFlags {
    /// Starts the live view when `--live` is given and waits up to `--live-wait` for a client; progress goes to
    /// stderr.
    pub fn start(&self) -> Result<Option<LiveView>> {
        let Some(addr) = &self.live else {
            return Ok(None);
        };
        let (host, port) = addr
            .rsplit_once(':')
            .and_then(|(h, p)| Some((h, p.parse::<u16>().ok()?)))
            .with_context(|| format!("--live: expected HOST:PORT, got {addr:?}"))?;
        let wait_s = self.live_wait;
        if !(wait_s.is_finite() && wait_s >= 0.0) {
            anyhow::bail!("--live-wait must be a non-negative number of seconds, got {wait_s}");
        }
        let live = LiveView::start(host, port)?;
        eprintln!(
            "live view on ws://{host}:{}: open {} (Foxglove, data source \"Foxglove WebSocket\"); waiting up to {wait_s} s",
            live.port(),
            live.app_url()
        );
        if live.wait_for_client(Duration::from_secs_f64(wait_s)) {
            std::thread::sleep(LIVE_SUBSCRIBE_PAUSE);
        } else {
            eprintln!("live view: no client connected; simulating anyway");
        }
        Ok(Some(live))
    }
}

/// Streams finished evaluation episodes to a live view from a thread of its own.
pub struct EpisodeStream {
    sender: mpsc::Sender<Episode>,
    thread: JoinHandle<Result<u32>>,
}

impl EpisodeStream {
    /// Starts the streaming thread for episodes of `spec` scenes under `task`.
    pub fn start(live: LiveView, task: TaskConfig, spec: SceneSpec) -> EpisodeStream {
        let (sender, receiver) = mpsc::channel::<Episode>();
        let thread = std::thread::spawn(move || -> Result<u32> {
            let mut streamed = 0;
            while let Ok(mut episode) = receiver.recv() {
                // The newest finished episode; the ones in between are not shown.
                while let Ok(newer) = receiver.try_recv() {
                    episode = newer;
                }
                let scene = Scene::build(&task, spec, episode.pose_seed)?;
                let action = Action::try_from(episode.action.clone())?;
                record_rollout_live(&scene, &action, &live)?;
                streamed += 1;
            }
            Ok(streamed)
        });
        EpisodeStream { sender, thread }
    }

    /// Offers a finished episode (called from the evaluation's worker threads).
    pub fn offer(&self, episode: &Episode) {
        // A send fails only when the thread has stopped on an error, which `finish` reports.
        let _ = self.sender.send(episode.clone());
    }

    /// Waits for the episode on screen and returns how many episodes were streamed.
    pub fn finish(self) -> Result<u32> {
        drop(self.sender);
        self.thread
            .join()
            .map_err(|_| anyhow::anyhow!("the live view's streaming thread panicked"))?
    }
}
