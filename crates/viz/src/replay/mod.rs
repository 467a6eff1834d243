//! 3-D replays of a rollout for Foxglove: an MCAP file of the official Foxglove message types (protobuf, through
//! the `foxglove` SDK) at 30 frames per simulated second, zstd-compressed, and optionally the same messages
//! streamed live to the Foxglove app over the SDK's WebSocket server ([`LiveView`]).
//!
//! [`record_rollout`] runs one rollout (exactly [`task::rollout`], observed step by step) and returns it together with
//! the finished MCAP bytes. The file opens in Foxglove as is (3D panel, display frame `bed`):
//!
//! | topic | schema | per frame | content |
//! | --- | --- | --- | --- |
//! | `/tf` | `foxglove.FrameTransform` | 1 | `bed` -> `gripper`: the gripper sphere's centre |
//! | `/scene` | `foxglove.SceneUpdate` | 1 | mattress (cube), one entity per body capsule (cylinder + two end spheres, as Foxglove has no capsule primitive), the blanket (triangle mesh, semi-transparent), the gripper sphere (frame `gripper`), a text label (phase, time, live counts; on the last frame the reward and F1) |
//! | `/body_points` | `foxglove.SceneUpdate` | 0 or 1 | the 1775 body points as small spheres coloured by class and covered state |
//!
//! Timing: frame 0 is the settled blanket after the drop (which happens in `Scene::build` and is not replayed), at
//! t = 0, with the gripper shown open above the vertex it is about to grasp. Control step k ends at
//! t = (k + 1) dt (dt = 10 ms by default); it is recorded when that time crosses the next 1/30 s boundary, i.e. when
//! floor(30 t_(k+1)) > floor(30 t_k) ([`is_frame_step`]), which gives 30 frames per simulated second. The last step
//! is always recorded, so the final frame shows the scored blanket.
//!
//! Every `/scene` message is complete (static things are re-sent; they are small), and every `/body_points`
//! message holds all points; body points are re-sent only on frames where some point's covered state changed.
//! Because each message is self-contained, Foxglove's seek (which shows the latest message of every topic) is
//! always right. Coverage is recomputed at every frame with [`task::coverage::covered_points`] (the same test as the
//! reward). Frames are sent while the rollout runs, one frame late (a frame is sent once the next one exists, so
//! that the last frame, which carries the score, is known to be the last).
//!
//! Size: the messages are protobuf (8-byte doubles) in zstd chunks of [`CHUNK_SIZE_BYTES`]; moving positions are
//! rounded to a 2^-13 m grid ([`messages::POSITION_GRID_M`]) so that they compress. A full-size 3 s rollout
//! (40 x 53 blanket) is about 2 MB instead of 31-34 MB of uncompressed JSON.

mod live;
pub mod messages;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::sync::Arc;

use anyhow::{Context as _, Result};
use foxglove::{Context, McapCompression, McapWriteOptions, McapWriter};
use glam::Vec3;
use task::{Action, Rollout, Scene, StepView, coverage, reward};

pub use live::LiveView;
pub use messages::{
    BED_FRAME, BODY_POINTS_TOPIC, GRIPPER_FRAME, POINT_DIAMETER_M, POSITION_GRID_M, SCENE_TOPIC,
    TF_TOPIC, capsule_cylinder, point_state,
};
use messages::{Channels, FinalScore, Snapshot, Stage, outcome_text};

/// Frames per simulated second.
pub const FRAMES_PER_S: u64 = 30;
/// Name of the MCAP metadata record that describes the rollout.
pub const METADATA_NAME: &str = "bedding.rollout";
/// Uncompressed size of one MCAP chunk, bytes: large enough that zstd sees several frames (the triangle indices
/// and the static entities repeat every frame).
pub const CHUNK_SIZE_BYTES: u64 = 4 << 20;
/// zstd level of the chunks. Level 19 made the demo replay 1.06 MB but `sim --mcap` took 4.8 s; level 9 gives
/// 1.30 MB in 0.6 s (0.28 s without a replay), well under the 3 MB budget (ARCHITECTURE.md, replays).
const ZSTD_LEVEL: u32 = 9;

const NS_PER_S: u64 = 1_000_000_000;

/// A finished replay.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// The complete MCAP file.
    pub mcap: Vec<u8>,
    /// Number of frames (each has one `/tf` and one `/scene` message).
    pub frames: usize,
    /// Number of `/body_points` messages (the first frame and every frame whose coverage changed).
    pub body_point_updates: usize,
    /// Simulated time of the last frame, seconds after the settled state.
    pub duration_s: f64,
}

/// The control step `control_step_s` in whole nanoseconds.
pub fn control_step_ns(control_step_s: f32) -> u64 {
    (f64::from(control_step_s) * NS_PER_S as f64).round() as u64
}

/// Whether control step `step` (counted from 0 at the start of the lift; it ends at (step + 1) * dt) is recorded:
/// its end time crosses a 1/30 s boundary, floor(30 t_end) > floor(30 t_start), in integer nanoseconds.
pub fn is_frame_step(step: u32, control_step_ns: u64) -> bool {
    let start_ns = u64::from(step) * control_step_ns;
    let end_ns = start_ns + control_step_ns;
    end_ns * FRAMES_PER_S / NS_PER_S > start_ns * FRAMES_PER_S / NS_PER_S
}

impl Snapshot {
    fn of(view: &StepView, dt_ns: u64) -> Snapshot {
        let mut s = Snapshot {
            time_ns: 0,
            stage: Stage::Settled,
            positions: Vec::with_capacity(view.cloth.positions.len()),
            gripper_centre: Vec3::ZERO,
            gripper_radius_m: 0.0,
            grasping: false,
        };
        s.overwrite(view, dt_ns);
        s
    }

    /// Copies `view` into this snapshot, reusing its buffer.
    fn overwrite(&mut self, view: &StepView, dt_ns: u64) {
        self.time_ns = (u64::from(view.step) + 1) * dt_ns;
        self.stage = Stage::Step(view.phase, view.pull, view.step);
        self.positions.clear();
        self.positions.extend_from_slice(&view.cloth.positions);
        self.gripper_centre = view.gripper.centre;
        self.gripper_radius_m = view.gripper.radius_m;
        self.grasping = !view.gripper.attached.is_empty();
    }

    /// The settled scene, with the gripper open where the rollout's grasp rule puts it (on the nearest vertex, or
    /// on the top-layer contact of a pinch).
    fn settled(scene: &Scene, action: &Action) -> Snapshot {
        let grasp_m = action.grasp_m(&scene.config.bed);
        let centre = task::grasp::grasp(
            &scene.mesh,
            &scene.cloth.positions,
            grasp_m,
            &scene.config.rollout.grasp_spec(),
        )
        .gripper_start;
        Snapshot {
            time_ns: 0,
            stage: Stage::Settled,
            positions: scene.cloth.positions.clone(),
            gripper_centre: centre,
            gripper_radius_m: scene.config.rollout.gripper_radius_m,
            grasping: false,
        }
    }

    fn is_finite(&self) -> bool {
        self.gripper_centre.is_finite() && self.positions.iter().all(|p| p.is_finite())
    }
}

/// Runs one rollout of `scene` under `action` (the same result as [`task::rollout`]) and records it as an MCAP
/// replay (see the module docs for the layout).
///
/// A diverged rollout is still recorded: frames with non-finite positions are left out and the last frame's label
/// says where it diverged.
pub fn record_rollout(scene: &Scene, action: &Action) -> Result<(Rollout, Replay)> {
    record(&Context::new(), scene, action)
}

/// [`record_rollout`], also streaming every frame to the Foxglove app connected to `live` as it is recorded.
pub fn record_rollout_live(
    scene: &Scene,
    action: &Action,
    live: &LiveView,
) -> Result<(Rollout, Replay)> {
    record(live.context(), scene, action)
}

/// Sends frames as they are recorded: the coverage shown last (to decide whether points are re-sent) and counts.
struct FrameWriter<'a> {
    scene: &'a Scene,
    channels: Channels,
    label_head: String,
    shown: Option<Vec<bool>>,
    frames: usize,
    point_updates: usize,
    last_time_ns: u64,
}

impl FrameWriter<'_> {
    /// Logs one frame's messages; `score` is given on the last frame only.
    fn send(&mut self, frame: &Snapshot, score: Option<FinalScore<'_>>) {
        let scene = self.scene;
        let cfg = &scene.config;
        let covered = coverage::covered_points(
            &scene.points.positions,
            &frame.positions,
            cfg.reward.cover_radius_m,
        );
        let counts = reward::count(&scene.classes, &scene.covered, &covered, cfg.reward.prune);
        let t = frame.time_ns;
        // The transform first, so the gripper entity of the same instant finds it.
        self.channels
            .tf
            .log_with_time(&messages::gripper_transform(frame), t);
        self.channels.scene.log_with_time(
            &messages::scene_update(scene, frame, &counts, &self.label_head, score),
            t,
        );
        if self.shown.as_ref() != Some(&covered) {
            self.channels
                .points
                .log_with_time(&messages::body_points_update(scene, &covered, t), t);
            self.point_updates += 1;
            self.shown = Some(covered);
        }
        self.frames += 1;
        self.last_time_ns = t;
    }
}

fn record(context: &Arc<Context>, scene: &Scene, action: &Action) -> Result<(Rollout, Replay)> {
    let dt_ns = control_step_ns(scene.config.physics.control_step_s);
    anyhow::ensure!(
        dt_ns > 0,
        "physics.control_step_s is below one nanosecond: cannot time the replay"
    );
    let options = McapWriteOptions::new()
        .compression(Some(McapCompression::Zstd))
        .compression_level(ZSTD_LEVEL)
        // One thread: the same bytes on every machine, and eval's parallel episodes are not oversubscribed.
        .compression_threads(0)
        .chunk_size(Some(CHUNK_SIZE_BYTES))
        .profile("");
    let handle = McapWriter::with_options(options)
        .context(context)
        .create(Cursor::new(Vec::new()))
        .context("starting the MCAP replay")?;
    let channels = Channels::on(context);
    let mut writer = FrameWriter {
        scene,
        channels,
        label_head: format!(
            "target {}   seed {}   action {action}",
            scene.spec.target, scene.seed
        ),
        shown: None,
        frames: 0,
        point_updates: 0,
        last_time_ns: 0,
    };

    // The latest finite frame not yet sent (sent when the next one exists, or at the end as the last frame).
    let mut held = Some(Snapshot::settled(scene, action)).filter(Snapshot::is_finite);
    // The latest step that was not recorded, so the final state is always the last frame.
    let mut pending: Option<Snapshot> = None;
    let rollout = task::rollout_observed(scene, action, |view| {
        if is_frame_step(view.step, dt_ns) {
            let frame = Snapshot::of(view, dt_ns);
            pending = None;
            if frame.is_finite()
                && let Some(previous) = held.replace(frame)
            {
                writer.send(&previous, None);
            }
        } else if let Some(p) = pending.as_mut() {
            p.overwrite(view, dt_ns);
        } else {
            pending = Some(Snapshot::of(view, dt_ns));
        }
    });
    if let Some(last) = pending.filter(Snapshot::is_finite)
        && let Some(previous) = held.replace(last)
    {
        writer.send(&previous, None);
    }
    if let Some(last) = held {
        writer.send(&last, Some(FinalScore { rollout: &rollout }));
    }
    handle
        .write_metadata(METADATA_NAME, rollout_metadata(scene, &rollout))
        .context("writing the replay's metadata")?;
    let mcap = handle
        .close()
        .context("finishing the MCAP replay")?
        .into_inner();
    let replay = Replay {
        mcap,
        frames: writer.frames,
        body_point_updates: writer.point_updates,
        duration_s: writer.last_time_ns as f64 / NS_PER_S as f64,
    };
    Ok((rollout, replay))
}

/// File-level metadata: what was simulated and how it scored.
fn rollout_metadata(scene: &Scene, r: &Rollout) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("target".into(), scene.spec.target.to_string());
    m.insert("seed".into(), scene.seed.to_string());
    m.insert("action".into(), r.action.to_string());
    m.insert("reward".into(), r.reward.total.to_string());
    m.insert("f1".into(), r.metrics.f1.to_string());
    m.insert("outcome".into(), outcome_text(&r.outcome));
    m.insert("substeps".into(), scene.config.physics.substeps.to_string());
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ten_millisecond_steps_give_thirty_frames_per_second() {
        let dt = control_step_ns(0.01);
        assert_eq!(dt, 10_000_000);
        let recorded: Vec<u32> = (0..300).filter(|&k| is_frame_step(k, dt)).collect();
        assert_eq!(recorded.len(), 90, "3 s of steps");
        // Steps ending at 40, 70, 100 ms cross 1/30, 2/30, 3/30 s.
        assert_eq!(&recorded[..3], &[3, 6, 9]);
        // Frame spacing is 30 or 40 ms, never more than one step off 1/30 s.
        for w in recorded.windows(2) {
            assert!(matches!(w[1] - w[0], 3 | 4), "{w:?}");
        }
    }

    #[test]
    fn steps_longer_than_a_frame_are_all_recorded() {
        let dt = control_step_ns(0.05);
        assert!((0..100).all(|k| is_frame_step(k, dt)));
    }
}
