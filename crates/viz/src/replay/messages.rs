//! The channels of a replay and the Foxglove messages of one frame, built from the scene and a recorded state: the official
//! `foxglove.SceneUpdate` and `foxglove.FrameTransform` types of the `foxglove` SDK (protobuf encoding).
//!
//! Lengths are metres, colours are 0-1 RGBA, times are whole nanoseconds after the settled state. Positions
//! that change every frame (blanket vertices, the gripper) are rounded to a grid of 2^-13 m (0.12 mm, far below
//! what a viewer resolves): such a double has at most 13 significant bits after the binary point of a metre,
//! so the trailing bytes of its protobuf encoding are zeros and the zstd chunks shrink by about half.

use std::sync::Arc;

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, KeyValuePair, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp,
    TriangleListPrimitive, Vector3,
};
use foxglove::{Channel, Context};
use glam::{Quat, Vec3};
use human::PointClass;
use task::{Outcome, Phase, Rollout, Scene};

use crate::render::PointState;

/// Topic of the gripper transform.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the mattress, body, blanket, gripper and label.
pub const SCENE_TOPIC: &str = "/scene";
/// Topic of the body points.
pub const BODY_POINTS_TOPIC: &str = "/body_points";
/// The fixed frame: the bed frame (z up, floor z = 0, head toward -y).
pub const BED_FRAME: &str = "bed";
/// The frame that moves with the gripper sphere's centre.
pub const GRIPPER_FRAME: &str = "gripper";
/// Diameter of a drawn body point, metres (about half the 2.8 cm cover radius, so neighbours stay apart).
pub const POINT_DIAMETER_M: f32 = 0.012;
/// Grid that moving positions are rounded to, metres (2^-13 m = 0.122 mm).
pub const POSITION_GRID_M: f64 = 1.0 / 8192.0;

const NS_PER_S: u64 = 1_000_000_000;

const MATTRESS_RGB: [u8; 3] = [0xD8, 0xD8, 0xD0];
const BODY_RGB: [u8; 3] = [0xE0, 0xAC, 0x69];
const BLANKET_RGB: [u8; 3] = [0x4A, 0x7F, 0xC1];
/// Blanket opacity: see-through enough to show the body and its points underneath.
const BLANKET_ALPHA: f64 = 0.55;
const GRIPPER_CLOSED_RGB: [u8; 3] = [0xC0, 0x20, 0x20];
const GRIPPER_OPEN_RGB: [u8; 3] = [0x90, 0x90, 0x90];

/// What a frame shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stage {
    /// The blanket after the drop, before the grasp.
    Settled,
    /// A control step of the rollout: its phase, the index of its pull (0-based; 1 for the second of
    /// `two-pulls`) and the step.
    Step(Phase, u32, u32),
}

/// The moving state of one recorded frame.
#[derive(Clone, Debug)]
pub(crate) struct Snapshot {
    /// Time after the settled state, nanoseconds.
    pub time_ns: u64,
    /// What the frame shows.
    pub stage: Stage,
    /// Blanket vertex positions, metres.
    pub positions: Vec<Vec3>,
    /// Centre of the gripper sphere, metres.
    pub gripper_centre: Vec3,
    /// Radius of the gripper sphere, metres.
    pub gripper_radius_m: f32,
    /// Whether the gripper holds the blanket.
    pub grasping: bool,
}

/// The three channels of a replay, on one SDK context.
pub(crate) struct Channels {
    /// `/tf`.
    pub tf: Channel<FrameTransform>,
    /// `/scene`.
    pub scene: Channel<SceneUpdate>,
    /// `/body_points`.
    pub points: Channel<SceneUpdate>,
}

impl Channels {
    /// The channels on `context` (the existing ones if they were created before, as a live view does).
    pub(crate) fn on(context: &Arc<Context>) -> Channels {
        Channels {
            tf: context.channel_builder(TF_TOPIC).build(),
            scene: context.channel_builder(SCENE_TOPIC).build(),
            points: context.channel_builder(BODY_POINTS_TOPIC).build(),
        }
    }
}

/// The score lines of the last frame's label.
pub(crate) struct FinalScore<'a> {
    /// The finished rollout.
    pub rollout: &'a Rollout,
}

/// `t` nanoseconds as a Foxglove timestamp.
pub fn timestamp(time_ns: u64) -> Timestamp {
    Timestamp::new((time_ns / NS_PER_S) as u32, (time_ns % NS_PER_S) as u32)
}

/// `c` rounded to the [`POSITION_GRID_M`] grid.
fn on_grid(c: f32) -> f64 {
    (f64::from(c) / POSITION_GRID_M).round() * POSITION_GRID_M
}

/// A moving position, rounded to the grid.
fn vector_on_grid(v: Vec3) -> Vector3 {
    Vector3 {
        x: on_grid(v.x),
        y: on_grid(v.y),
        z: on_grid(v.z),
    }
}

fn vector(v: Vec3) -> Vector3 {
    Vector3 {
        x: f64::from(v.x),
        y: f64::from(v.y),
        z: f64::from(v.z),
    }
}

fn size(x: f32, y: f32, z: f32) -> Vector3 {
    vector(Vec3::new(x, y, z))
}

const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

/// A pose at `position` without rotation.
fn pose_at(position: Vec3) -> Option<Pose> {
    Some(Pose {
        position: Some(vector(position)),
        orientation: Some(IDENTITY),
    })
}

/// An sRGB colour with opacity `a`.
pub fn color(rgb: [u8; 3], a: f64) -> Color {
    Color {
        r: f64::from(rgb[0]) / 255.0,
        g: f64::from(rgb[1]) / 255.0,
        b: f64::from(rgb[2]) / 255.0,
        a,
    }
}

/// An entity with every list empty and an unlimited lifetime.
fn entity(time_ns: u64, frame_id: &str, id: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(time_ns)),
        frame_id: frame_id.into(),
        id: id.into(),
        lifetime: Some(Duration::new(0, 0)),
        ..SceneEntity::default()
    }
}

fn key_value(key: &str, value: impl ToString) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value: value.to_string(),
    }
}

/// The phase's name.
pub(crate) fn phase_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Lift => "lift",
        Phase::Move => "move",
        Phase::Hold => "hold",
        Phase::Settle => "settle",
    }
}

/// How the rollout ended, in words.
pub(crate) fn outcome_text(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Completed => outcome.kind().as_str().into(),
        Outcome::Diverged {
            step,
            phase,
            reason,
        } => format!("diverged at step {step} ({}): {reason}", phase_name(*phase)),
    }
}

/// The phase as the label shows it (the grasp happens at the start of the lift, the release before the settle),
/// after `pull N: ` from the second pull of a `two-pulls` action on.
fn stage_text(stage: Stage) -> String {
    let (phase, pull, step) = match stage {
        Stage::Settled => return "drop (settled)".into(),
        Stage::Step(phase, pull, step) => (phase, pull, step),
    };
    let pull = if pull > 0 {
        format!("pull {}: ", pull + 1)
    } else {
        String::new()
    };
    match phase {
        Phase::Lift => format!("{pull}grasp + lift   step {step}"),
        Phase::Settle => format!("{pull}release + settle   step {step}"),
        phase => format!("{pull}{}   step {step}", phase_name(phase)),
    }
}

/// The `/tf` message: `bed` -> `gripper` at the gripper sphere's centre.
pub(crate) fn gripper_transform(frame: &Snapshot) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(frame.time_ns)),
        parent_frame_id: BED_FRAME.into(),
        child_frame_id: GRIPPER_FRAME.into(),
        translation: Some(vector_on_grid(frame.gripper_centre)),
        rotation: Some(IDENTITY),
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
        position: Some(vector((a + b) * 0.5)),
        orientation: Some(Quaternion {
            x: f64::from(q.x),
            y: f64::from(q.y),
            z: f64::from(q.z),
            w: f64::from(q.w),
        }),
    };
    Some((pose, size(2.0 * radius_m, 2.0 * radius_m, length_m)))
}

fn sphere(centre: Vec3, diameter_m: f32, color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: pose_at(centre),
        size: Some(size(diameter_m, diameter_m, diameter_m)),
        color: Some(color),
    }
}

/// The `/scene` message: mattress, body capsules, blanket, gripper and the label (with the score when `last`).
pub(crate) fn scene_update(
    scene: &Scene,
    frame: &Snapshot,
    counts: &task::Counts,
    label_head: &str,
    score: Option<FinalScore<'_>>,
) -> SceneUpdate {
    let bed = &scene.config.bed;
    let t = frame.time_ns;
    let mut entities = Vec::new();

    let mut mattress = entity(t, BED_FRAME, "mattress");
    mattress.cubes.push(CubePrimitive {
        pose: pose_at(Vec3::new(0.0, 0.0, bed.top_z_m - 0.5 * bed.thickness_m)),
        size: Some(size(
            2.0 * bed.half_width_m,
            2.0 * bed.half_length_m,
            bed.thickness_m,
        )),
        color: Some(color(MATTRESS_RGB, 1.0)),
    });
    entities.push(mattress);

    let body_color = color(BODY_RGB, 1.0);
    for (part, capsule) in scene.body.capsules() {
        let (a, b, radius_m) = (capsule.segment.a, capsule.segment.b, capsule.radius);
        let mut e = entity(t, BED_FRAME, &format!("body/{}", part.name()));
        e.metadata = vec![
            key_value("part", part.name()),
            key_value("radius_m", radius_m),
        ];
        if let Some((pose, size)) = capsule_cylinder(a, b, radius_m) {
            e.cylinders.push(CylinderPrimitive {
                pose: Some(pose),
                size: Some(size),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(body_color),
            });
            e.spheres.push(sphere(a, 2.0 * radius_m, body_color));
            e.spheres.push(sphere(b, 2.0 * radius_m, body_color));
        } else {
            e.spheres.push(sphere(a, 2.0 * radius_m, body_color));
        }
        entities.push(e);
    }

    let mut blanket = entity(t, BED_FRAME, "blanket");
    blanket.metadata = vec![
        key_value("vertices", frame.positions.len()),
        key_value("triangles", scene.mesh.triangles().len()),
    ];
    blanket.triangles.push(TriangleListPrimitive {
        pose: pose_at(Vec3::ZERO),
        points: frame
            .positions
            .iter()
            .map(|&p| Point3 {
                x: on_grid(p.x),
                y: on_grid(p.y),
                z: on_grid(p.z),
            })
            .collect(),
        color: Some(color(BLANKET_RGB, BLANKET_ALPHA)),
        colors: Vec::new(),
        indices: scene.mesh.triangles().iter().flatten().copied().collect(),
    });
    entities.push(blanket);

    let mut gripper = entity(t, GRIPPER_FRAME, "gripper");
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
        color(rgb, alpha),
    ));
    entities.push(gripper);

    let mut label = entity(t, BED_FRAME, "label");
    let t_s = t as f64 / NS_PER_S as f64;
    let mut text = format!(
        "{label_head}\n{}   t = {t_s:.2} s\ntarget uncovered {}/{}   non-target uncovered {}/{}   head covered {}/{}",
        stage_text(frame.stage),
        counts.target_uncovered,
        counts.target_total,
        counts.nontarget_uncovered,
        counts.nontarget_total,
        counts.head_covered,
        counts.head_total,
    );
    if let Some(FinalScore { rollout: r }) = &score {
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
        key_value("final", score.is_some()),
    ];
    label.texts.push(TextPrimitive {
        // Above the head end of the bed, facing the camera.
        pose: pose_at(Vec3::new(0.0, -bed.half_length_m - 0.15, bed.top_z_m + 0.6)),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(color([0xFF, 0xFF, 0xFF], 1.0)),
        text,
    });
    entities.push(label);

    SceneUpdate {
        deletions: Vec::new(),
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

/// The `/body_points` message: every body point as a small sphere coloured by class and covered state.
pub(crate) fn body_points_update(scene: &Scene, covered: &[bool], time_ns: u64) -> SceneUpdate {
    let mut e = entity(time_ns, BED_FRAME, "body_points");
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
            sphere(p, POINT_DIAMETER_M, color(state.colour_rgb8(), 1.0))
        })
        .collect();
    e.metadata = PointState::ALL
        .iter()
        .zip(per_state)
        .map(|(s, n)| key_value(s.label(), n))
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_second_pulls_frames_say_so_and_the_first_pulls_read_as_before() {
        assert_eq!(
            stage_text(Stage::Step(Phase::Lift, 0, 3)),
            "grasp + lift   step 3"
        );
        assert_eq!(
            stage_text(Stage::Step(Phase::Settle, 1, 700)),
            "pull 2: release + settle   step 700"
        );
    }

    #[test]
    fn capsule_cylinder_points_its_axis_along_the_segment() {
        let (a, b) = (Vec3::new(0.1, -0.2, 0.6), Vec3::new(0.1, 0.2, 0.7));
        let (pose, size) = capsule_cylinder(a, b, 0.05).unwrap();
        let o = pose.orientation.unwrap();
        let q = Quat::from_xyzw(o.x as f32, o.y as f32, o.z as f32, o.w as f32);
        let axis = q * Vec3::Z;
        assert!((axis - (b - a).normalize()).length() < 1e-5, "{axis}");
        assert!((size.z - f64::from((b - a).length())).abs() < 1e-6);
        assert!((size.x - 0.1).abs() < 1e-6 && (size.y - 0.1).abs() < 1e-6);
        let p = pose.position.unwrap();
        assert!(p.y.abs() < 1e-6 && (p.z - 0.65).abs() < 1e-4);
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

    #[test]
    fn moving_positions_are_rounded_to_the_grid_within_half_a_step() {
        for c in [0.0_f32, 0.123_456, -1.05, 0.7001] {
            let g = on_grid(c);
            assert!(
                (g - f64::from(c)).abs() <= POSITION_GRID_M / 2.0 + 1e-9,
                "{c} {g}"
            );
            // A multiple of 2^-13: exact in binary, so scaling back gives an integer.
            assert_eq!((g * 8192.0).fract(), 0.0);
        }
    }

    #[test]
    fn timestamps_split_whole_seconds_from_nanoseconds() {
        let t = timestamp(1_500_000_001);
        assert_eq!((t.sec(), t.nsec()), (1, 500_000_001));
    }
}
