//! 3-D replays of a rollout for Foxglove: an MCAP file of Foxglove JSON-schema messages at 30 frames per simulated
//! second.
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
//! reward). Vertex and point positions are rounded to 0.1 mm in the JSON to keep the file small; the MCAP is
//! written uncompressed (the crate's compressors are C builds).

pub mod foxglove;

use std::collections::BTreeMap;
use std::io::Cursor;

use anyhow::{Context, Result};
use glam::{Quat, Vec3};
use human::PointClass;
use serde::Serialize;
use task::{Action, Outcome, Phase, Rollout, Scene, StepView, coverage, reward};

use crate::render::PointState;
use foxglove::{
    Color, CubePrimitive, CylinderPrimitive, FRAME_TRANSFORM_JSON_SCHEMA, FRAME_TRANSFORM_SCHEMA,
    FrameTransform, KeyValuePair, Pose, Quaternion, SCENE_UPDATE_JSON_SCHEMA, SCENE_UPDATE_SCHEMA,
    SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Time, TriangleListPrimitive, Vector3,
};

/// Frames per simulated second.
pub const FRAMES_PER_S: u64 = 30;
/// Topic of the gripper transform.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the mattress, body, blanket, gripper and label.
pub const SCENE_TOPIC: &str = "/scene";
/// Topic of the body points.
pub const BODY_POINTS_TOPIC: &str = "/body_points";
/// The fixed frame: the bed frame of DESIGN.md (z up, floor z = 0, head toward -y).
pub const BED_FRAME: &str = "bed";
/// The frame that moves with the gripper sphere's centre.
pub const GRIPPER_FRAME: &str = "gripper";
/// MCAP schema encoding of the vendored schemas.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Diameter of a drawn body point, metres (about half the 2.8 cm cover radius, so neighbours stay apart).
pub const POINT_DIAMETER_M: f32 = 0.012;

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

/// What a frame shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    /// The blanket after the drop, before the grasp.
    Settled,
    /// A control step of the rollout.
    Step(Phase, u32),
}

/// The state of one recorded frame.
#[derive(Clone, Debug)]
struct Snapshot {
    time_ns: u64,
    stage: Stage,
    positions: Vec<Vec3>,
    gripper_centre: Vec3,
    gripper_radius_m: f32,
    grasping: bool,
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
        self.stage = Stage::Step(view.phase, view.step);
        self.positions.clear();
        self.positions.extend_from_slice(&view.cloth.positions);
        self.gripper_centre = view.gripper.centre;
        self.gripper_radius_m = view.gripper.radius_m;
        self.grasping = !view.gripper.attached.is_empty();
    }

    /// The settled scene, with the gripper open on the vertex nearest to the grasp point (where the rollout puts it).
    fn settled(scene: &Scene, action: &Action) -> Snapshot {
        let grasp = action.grasp_m(&scene.config.bed);
        let nearest = task::nearest_vertices(&scene.cloth.positions, grasp, 1);
        let centre = nearest.first().map_or(
            Vec3::new(grasp[0], grasp[1], scene.config.bed.top_z_m),
            |&(i, _)| scene.cloth.positions[i as usize],
        );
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
    let dt_ns = control_step_ns(scene.config.physics.control_step_s);
    anyhow::ensure!(
        dt_ns > 0,
        "physics.control_step_s is below one nanosecond: cannot time the replay"
    );
    let mut frames = vec![Snapshot::settled(scene, action)];
    // The latest step that was not recorded, so the final state is always the last frame.
    let mut pending: Option<Snapshot> = None;
    let rollout = task::rollout_observed(scene, action, |view| {
        if is_frame_step(view.step, dt_ns) {
            frames.push(Snapshot::of(view, dt_ns));
            pending = None;
        } else if let Some(p) = pending.as_mut() {
            p.overwrite(view, dt_ns);
        } else {
            pending = Some(Snapshot::of(view, dt_ns));
        }
    });
    frames.extend(pending);
    frames.retain(Snapshot::is_finite);
    let (mcap, body_point_updates) =
        write_mcap(scene, &rollout, &frames).context("writing the MCAP replay")?;
    let duration_s = frames
        .last()
        .map_or(0.0, |f| f.time_ns as f64 / NS_PER_S as f64);
    Ok((
        rollout,
        Replay {
            mcap,
            frames: frames.len(),
            body_point_updates,
            duration_s,
        },
    ))
}

/// Writes every frame; returns the file and the number of `/body_points` messages.
fn write_mcap(scene: &Scene, rollout: &Rollout, frames: &[Snapshot]) -> Result<(Vec<u8>, usize)> {
    let options = mcap::WriteOptions::new().compression(None).profile("");
    let mut w = mcap::Writer::with_options(Cursor::new(Vec::new()), options)?;
    let scene_schema = w.add_schema(
        SCENE_UPDATE_SCHEMA,
        SCHEMA_ENCODING,
        SCENE_UPDATE_JSON_SCHEMA.as_bytes(),
    )?;
    let tf_schema = w.add_schema(
        FRAME_TRANSFORM_SCHEMA,
        SCHEMA_ENCODING,
        FRAME_TRANSFORM_JSON_SCHEMA.as_bytes(),
    )?;
    let no_metadata = BTreeMap::new();
    let tf_channel = w.add_channel(tf_schema, TF_TOPIC, MESSAGE_ENCODING, &no_metadata)?;
    let scene_channel = w.add_channel(scene_schema, SCENE_TOPIC, MESSAGE_ENCODING, &no_metadata)?;
    let points_channel = w.add_channel(
        scene_schema,
        BODY_POINTS_TOPIC,
        MESSAGE_ENCODING,
        &no_metadata,
    )?;
    w.write_metadata(&mcap::records::Metadata {
        name: "bedding.rollout".into(),
        metadata: rollout_metadata(scene, rollout),
    })?;

    let mut sequence: BTreeMap<u16, u32> = BTreeMap::new();
    let mut write = |w: &mut mcap::Writer<Cursor<Vec<u8>>>,
                     channel_id: u16,
                     time_ns: u64,
                     msg: &dyn ErasedJson|
     -> Result<()> {
        let seq = sequence.entry(channel_id).or_insert(0);
        *seq += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: *seq,
            log_time: time_ns,
            publish_time: time_ns,
        };
        w.write_to_known_channel(&header, &msg.to_json()?)?;
        Ok(())
    };

    let cfg = &scene.config;
    let mut shown: Option<Vec<bool>> = None;
    let mut point_updates = 0;
    for (i, frame) in frames.iter().enumerate() {
        let time = Time::from_ns(frame.time_ns);
        let covered = coverage::covered_points(
            &scene.points.positions,
            &frame.positions,
            cfg.reward.cover_radius_m,
        );
        let counts = reward::count(&scene.classes, &scene.covered, &covered, cfg.reward.prune);
        let last = i + 1 == frames.len();
        // The transform first, so the gripper entity of the same instant finds it.
        write(
            &mut w,
            tf_channel,
            frame.time_ns,
            &gripper_transform(frame, time),
        )?;
        write(
            &mut w,
            scene_channel,
            frame.time_ns,
            &scene_update(scene, rollout, frame, &counts, last, time),
        )?;
        if shown.as_ref() != Some(&covered) {
            write(
                &mut w,
                points_channel,
                frame.time_ns,
                &body_points_update(scene, &covered, time),
            )?;
            point_updates += 1;
            shown = Some(covered);
        }
    }
    w.finish()?;
    Ok((w.into_inner().into_inner(), point_updates))
}

/// Serialises a message to JSON bytes (lets one closure write messages of different types).
trait ErasedJson {
    fn to_json(&self) -> Result<Vec<u8>>;
}

impl<T: Serialize> ErasedJson for T {
    fn to_json(&self) -> Result<Vec<u8>> {
        Ok(serde_json::to_vec(self)?)
    }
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

fn outcome_text(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Completed => "completed".into(),
        Outcome::Diverged {
            step,
            phase,
            reason,
        } => format!("diverged at step {step} ({}): {reason}", phase_name(*phase)),
    }
}

fn phase_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Lift => "lift",
        Phase::Move => "move",
        Phase::Hold => "hold",
        Phase::Settle => "settle",
    }
}

/// The phase as the label shows it (the grasp happens at the start of the lift, the release before the settle).
fn stage_text(stage: Stage) -> String {
    match stage {
        Stage::Settled => "drop (settled)".into(),
        Stage::Step(Phase::Lift, step) => format!("grasp + lift   step {step}"),
        Stage::Step(Phase::Settle, step) => format!("release + settle   step {step}"),
        Stage::Step(phase, step) => format!("{}   step {step}", phase_name(phase)),
    }
}

fn gripper_transform(frame: &Snapshot, time: Time) -> FrameTransform {
    FrameTransform {
        timestamp: time,
        parent_frame_id: BED_FRAME.into(),
        child_frame_id: GRIPPER_FRAME.into(),
        translation: Vector3::rounded(frame.gripper_centre),
        rotation: Quaternion::IDENTITY,
    }
}

fn key_value(key: &str, value: impl ToString) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value: value.to_string(),
    }
}

/// Pose and size of the cylinder of a capsule from `a` to `b`: centred on the segment's midpoint, its local +z
/// (Foxglove's cylinder axis) rotated onto b - a, size (2r, 2r, |b - a|). None for a degenerate (sphere) capsule.
pub fn capsule_cylinder(a: Vec3, b: Vec3, radius_m: f32) -> Option<(Pose, Vector3)> {
    let axis = b - a;
    let length_m = axis.length();
    if length_m <= 1e-6 {
        return None;
    }
    // The shortest rotation taking +z onto the unit axis (glam handles the antiparallel case).
    let q = Quat::from_rotation_arc(Vec3::Z, axis / length_m);
    let pose = Pose {
        position: Vector3::rounded((a + b) * 0.5),
        orientation: Quaternion::from_glam(q),
    };
    Some((
        pose,
        Vector3 {
            x: 2.0 * radius_m,
            y: 2.0 * radius_m,
            z: length_m,
        },
    ))
}

fn sphere(centre: Vec3, diameter_m: f32, color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: Pose::at(centre),
        size: Vector3 {
            x: diameter_m,
            y: diameter_m,
            z: diameter_m,
        },
        color,
    }
}

const MATTRESS_RGB: [u8; 3] = [0xD8, 0xD8, 0xD0];
const BODY_RGB: [u8; 3] = [0xE0, 0xAC, 0x69];
const BLANKET_RGB: [u8; 3] = [0x4A, 0x7F, 0xC1];
/// Blanket opacity: see-through enough to show the body and its points underneath.
const BLANKET_ALPHA: f32 = 0.55;
const GRIPPER_CLOSED_RGB: [u8; 3] = [0xC0, 0x20, 0x20];
const GRIPPER_OPEN_RGB: [u8; 3] = [0x90, 0x90, 0x90];

fn scene_update(
    scene: &Scene,
    r: &Rollout,
    frame: &Snapshot,
    counts: &task::Counts,
    last: bool,
    time: Time,
) -> SceneUpdate {
    let bed = &scene.config.bed;
    let mut entities = Vec::new();

    let mut mattress = SceneEntity::empty(time, BED_FRAME, "mattress");
    mattress.cubes.push(CubePrimitive {
        pose: Pose::at(Vec3::new(0.0, 0.0, bed.top_z_m - 0.5 * bed.thickness_m)),
        size: Vector3 {
            x: 2.0 * bed.half_width_m,
            y: 2.0 * bed.half_length_m,
            z: bed.thickness_m,
        },
        color: Color::from_rgb8(MATTRESS_RGB, 1.0),
    });
    entities.push(mattress);

    let body_color = Color::from_rgb8(BODY_RGB, 1.0);
    for (part, capsule) in scene.body.capsules() {
        let (a, b, radius_m) = (capsule.segment.a, capsule.segment.b, capsule.radius);
        let mut e = SceneEntity::empty(time, BED_FRAME, &format!("body/{}", part.name()));
        e.metadata = vec![
            key_value("part", part.name()),
            key_value("radius_m", radius_m),
        ];
        if let Some((pose, size)) = capsule_cylinder(a, b, radius_m) {
            e.cylinders.push(CylinderPrimitive {
                pose,
                size,
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: body_color,
            });
            e.spheres.push(sphere(a, 2.0 * radius_m, body_color));
            e.spheres.push(sphere(b, 2.0 * radius_m, body_color));
        } else {
            e.spheres.push(sphere(a, 2.0 * radius_m, body_color));
        }
        entities.push(e);
    }

    let mut blanket = SceneEntity::empty(time, BED_FRAME, "blanket");
    blanket.metadata = vec![
        key_value("vertices", frame.positions.len()),
        key_value("triangles", scene.mesh.triangles().len()),
    ];
    blanket.triangles.push(TriangleListPrimitive {
        pose: Pose::IDENTITY,
        points: frame
            .positions
            .iter()
            .map(|&p| Vector3::rounded(p))
            .collect(),
        color: Color::from_rgb8(BLANKET_RGB, BLANKET_ALPHA),
        colors: Vec::new(),
        indices: scene.mesh.triangles().iter().flatten().copied().collect(),
    });
    entities.push(blanket);

    let mut gripper = SceneEntity::empty(time, GRIPPER_FRAME, "gripper");
    gripper.frame_locked = true;
    gripper.metadata = vec![key_value("grasping", frame.grasping)];
    let (rgb, alpha) = if frame.grasping {
        (GRIPPER_CLOSED_RGB, 1.0)
    } else {
        (GRIPPER_OPEN_RGB, 0.5)
    };
    gripper.spheres.push(sphere(
        Vec3::ZERO,
        2.0 * frame.gripper_radius_m,
        Color::from_rgb8(rgb, alpha),
    ));
    entities.push(gripper);

    let mut label = SceneEntity::empty(time, BED_FRAME, "label");
    let t_s = frame.time_ns as f64 / NS_PER_S as f64;
    let mut text = format!(
        "target {}   seed {}   action {}\n{}   t = {t_s:.2} s\ntarget uncovered {}/{}   non-target uncovered {}/{}   head covered {}/{}",
        scene.spec.target,
        scene.seed,
        r.action,
        stage_text(frame.stage),
        counts.target_uncovered,
        counts.target_total,
        counts.nontarget_uncovered,
        counts.nontarget_total,
        counts.head_covered,
        counts.head_total,
    );
    if last {
        match &r.outcome {
            Outcome::Completed => {
                text += &format!(
                    "\nfinal reward {:.1} (target {:+.1}, non-target {:+.1}, head {:+.1}, distance {:+.1})   F1 {:.3}",
                    r.reward.total,
                    r.reward.uncover_target,
                    r.reward.uncover_nontarget,
                    r.reward.cover_head,
                    r.reward.distance,
                    r.metrics.f1
                );
            }
            Outcome::Diverged { .. } => {
                text += &format!(
                    "\n{}   reward {:.1}   F1 {:.3}",
                    outcome_text(&r.outcome),
                    r.reward.total,
                    r.metrics.f1
                );
            }
        }
    }
    label.metadata = vec![
        key_value("stage", stage_text(frame.stage)),
        key_value("time_s", format!("{t_s:.2}")),
        key_value("final", last),
    ];
    label.texts.push(TextPrimitive {
        // Above the head end of the bed, facing the camera.
        pose: Pose::at(Vec3::new(0.0, -bed.half_length_m - 0.15, bed.top_z_m + 0.6)),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Color::from_rgb8([0xFF, 0xFF, 0xFF], 1.0),
        text,
    });
    entities.push(label);

    SceneUpdate {
        deletions: [],
        entities,
    }
}

/// The colour class of a point (the same legend as the PNG pictures).
pub fn point_state(class: PointClass, covered: bool) -> PointState {
    match (class, covered) {
        (PointClass::Head, false) => PointState::Head,
        (PointClass::Head, true) => PointState::HeadCovered,
        (PointClass::Target, false) => PointState::TargetUncovered,
        (PointClass::Target, true) => PointState::TargetCovered,
        (PointClass::NonTarget, false) => PointState::NonTargetUncovered,
        (PointClass::NonTarget, true) => PointState::NonTargetCovered,
    }
}

fn body_points_update(scene: &Scene, covered: &[bool], time: Time) -> SceneUpdate {
    let mut e = SceneEntity::empty(time, BED_FRAME, "body_points");
    let mut per_state = [0usize; PointState::ALL.len()];
    e.spheres = scene
        .points
        .positions
        .iter()
        .zip(&scene.classes)
        .zip(covered)
        .map(|((&p, &class), &cov)| {
            let state = point_state(class, cov);
            per_state[PointState::ALL
                .iter()
                .position(|&s| s == state)
                .unwrap_or(0)] += 1;
            sphere(
                p,
                POINT_DIAMETER_M,
                Color::from_rgb8(state.colour_rgb8(), 1.0),
            )
        })
        .collect();
    e.metadata = PointState::ALL
        .iter()
        .zip(per_state)
        .map(|(s, n)| key_value(s.label(), n))
        .collect();
    SceneUpdate {
        deletions: [],
        entities: vec![e],
    }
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

    #[test]
    fn capsule_cylinder_points_its_axis_along_the_segment() {
        let (a, b) = (Vec3::new(0.1, -0.2, 0.6), Vec3::new(0.1, 0.2, 0.7));
        let (pose, size) = capsule_cylinder(a, b, 0.05).unwrap();
        let o = pose.orientation;
        let q = Quat::from_xyzw(o.x, o.y, o.z, o.w);
        let axis = q * Vec3::Z;
        assert!((axis - (b - a).normalize()).length() < 1e-5, "{axis}");
        assert!((size.z - (b - a).length()).abs() < 1e-6);
        assert_eq!((size.x, size.y), (0.1, 0.1));
        assert!((pose.position.y - 0.0).abs() < 1e-6 && (pose.position.z - 0.65).abs() < 1e-4);
        assert!(capsule_cylinder(a, a, 0.05).is_none());
    }

    #[test]
    fn point_states_follow_class_and_coverage() {
        assert_eq!(
            point_state(PointClass::Target, false),
            PointState::TargetUncovered
        );
        assert_eq!(
            point_state(PointClass::NonTarget, true),
            PointState::NonTargetCovered
        );
        assert_eq!(point_state(PointClass::Head, true), PointState::HeadCovered);
    }
}
