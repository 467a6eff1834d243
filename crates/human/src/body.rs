//! The settled body: a kinematic settle of the posed capsule skeleton onto the mattress.
//!
//! docs/REFERENCE.md section 2.5 allows a kinematic settle instead of the reference's rigid-body drop
//! (docs/REFERENCE.md 2.5 steps 5-7). The reasoning: in the reference every joint motor is off while
//! the body falls under gravity, so angles that lift a segment (flexion, rolling the torso,
//! twisting a bent limb) collapse until the segment lies on the mattress, while angles about the
//! vertical (abduction, side bending) feel no gravity torque and are kept by friction.
//!
//! # What the settle does
//!
//! 1. **Bed-plane layout.** Only the [`LayoutEffect::InPlane`] joints move the body in x-y; each
//!    turns its whole subtree about the vertical through the joint by *minus* its angle (body y
//!    is bed -z, see [`crate::pose`]):
//!    - `waist_y` (1), `chest_y` (4), `upper_chest_y` (7): side bending of the torso; each turns
//!      everything headward of its joint (torso capsules above it, shoulders, arms, neck, head);
//!    - `right_pecs_y` (10), `left_pecs_y` (20): turn the shoulder capsule and the whole arm
//!      about the collar;
//!    - `right_shoulder_x` (12), `left_shoulder_x` (22): shoulder abduction, turns the arm about
//!      the shoulder joint;
//!    - `right_wrist_y` (18), `left_wrist_y` (28): turn the hand sphere about the wrist;
//!    - `head_y` (31): side tilt of the head about the head joint;
//!    - `right_hip_y` (34), `left_hip_y` (41): hip abduction, turns the leg about the hip joint.
//!
//!    `head_z` (32, [`LayoutEffect::HeadTurn`]) turns the head about its own axis: only the
//!    phase of the head's point rings changes. Every other angle is
//!    [`LayoutEffect::Flattened`]: knees and elbows are straightened, flexion and rolling are
//!    laid flat, and twists about a segment's own axis have no effect (elbow and knee flexion,
//!    which they would redirect, are flattened). The pelvis keeps its position and heading.
//! 2. **Clamping** (the only places where the settled angles differ from the sampled ones):
//!    - each leg's hip angle is moved (to the nearest feasible value on a 0.25 deg grid, within
//!      its limits) so that the leg fits on the mattress and its knee (thigh-radius sphere),
//!      shin and foot stay on their own side of the mid-sagittal plane `x = pelvis x`: the two
//!      legs then never intersect below the knees. The thighs may overlap each other near the
//!      hip joints, where real thighs touch (the hip joints are 0.13 m apart, the thighs 0.166 m
//!      thick);
//!    - the torso group (`waist_y`, `chest_y`, `upper_chest_y`, both `pecs_y`, `head_y`) is scaled
//!      toward 0 by the largest factor in {1, 15/16, ..., 0} for which the torso, shoulders, neck
//!      and head lie on the mattress and both arms can be placed;
//!    - each arm's shoulder abduction is moved to the nearest feasible value (0.25 deg grid,
//!      within its limits and at most 90 deg) so that the upper arm, forearm and hand lie on the
//!      mattress and do not penetrate the hips, waist, chest or any leg capsule, and the forearm
//!      and hand do not penetrate the upper chest. The upper arm may overlap the upper chest
//!      and its own shoulder capsule near the shoulder joint, as a real arm meets the trunk.
//! 3. **Heights.** Every torso, hips and shoulder capsule rests on the mattress (axis at
//!    `top + radius`). Limbs are chains whose joints sit at `top + radius` of the segment below
//!    them: the thigh and upper arm lie flat; the shin and forearm, thinner than their parent,
//!    tilt down toward the ankle and wrist (about 3.5 and 4.3 deg) so that their distal ends rest
//!    on the mattress; the hand sphere rests on the mattress; each foot stands on its heel
//!    pointing straight up from the ankle's x-y; the head capsule rests on the back of the head
//!    with its axis horizontal; the neck bridges from its joint to the head joint at the head
//!    axis height and does not touch the mattress (it arches, as a supine neck does).
//!
//! # Guarantees (checked by the tests over many seeds)
//!
//! * No capsule reaches below the mattress top; every limb capsule, the hands, feet, torso,
//!   hips, shoulders and head touch it (lowest point exactly `top` up to rounding).
//! * Every capsule lies inside the mattress rectangle (`|x| + r <= 0.44`, `|y| + r <= 1.05`).
//! * No arm capsule penetrates the hips, waist, chest or legs; no forearm or hand penetrates the
//!   upper chest; no shin or foot penetrates any capsule of the other leg.
//! * Same inputs give bit-identical bodies; the settled angles respect the joint limits.

use glam::{Vec2, Vec3};
use parry3d::shape::Capsule;

use crate::error::ConfigError;
use crate::geometry::{Cap, at_z, mirror_x, rotate_xy};
use crate::part::Part;
use crate::points::{BodyPoints, PointFrame};
use crate::pose::{JOINTS, LayoutEffect, Pose, PoseConfig, joint_index as ji};
use crate::shape::{BodyShape, Dimensions};

/// A named joint centre of the settled body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Joint {
    /// Right knee (the right shin link origin; observation slots 0-2).
    RightKnee,
    /// Left knee (observation slots 3-5).
    LeftKnee,
    /// Right elbow (the right forearm link origin; observation slots 6-8).
    RightElbow,
    /// Left elbow (observation slots 9-11).
    LeftElbow,
    /// Right ankle.
    RightAnkle,
    /// Left ankle.
    LeftAnkle,
    /// Right wrist.
    RightWrist,
    /// Left wrist.
    LeftWrist,
    /// Right hip joint.
    RightHip,
    /// Left hip joint.
    LeftHip,
    /// Right shoulder joint.
    RightShoulder,
    /// Left shoulder joint.
    LeftShoulder,
    /// Neck joint (base of the neck).
    Neck,
    /// Head joint (the head axis starts here and runs toward the crown).
    Head,
    /// Pelvis (the base), at the hips capsule's height.
    Pelvis,
}

impl Joint {
    /// Every joint, in declaration order (`Joint::ALL[j as usize] == j`).
    pub const ALL: [Joint; 15] = [
        Joint::RightKnee,
        Joint::LeftKnee,
        Joint::RightElbow,
        Joint::LeftElbow,
        Joint::RightAnkle,
        Joint::LeftAnkle,
        Joint::RightWrist,
        Joint::LeftWrist,
        Joint::RightHip,
        Joint::LeftHip,
        Joint::RightShoulder,
        Joint::LeftShoulder,
        Joint::Neck,
        Joint::Head,
        Joint::Pelvis,
    ];
}

/// A settled body: its collision capsules and joint centres, in the bed frame.
#[derive(Clone, Debug)]
pub struct Body {
    shape: BodyShape,
    dimensions: Dimensions,
    pose: Pose,
    settled_pose: Pose,
    torso_bend_scale: f32,
    mattress_top_z_m: f32,
    capsules: Vec<(Part, Capsule)>,
    joints: [Vec3; 15],
    point_frames: Vec<PointFrame>,
}

/// Right = 0 (+x), left = 1 (-x).
const SIDES: [usize; 2] = [0, 1];

/// Grid step of the clamping searches, radians (0.25 deg).
const SEARCH_STEP_RAD: f32 = 0.25 * std::f32::consts::PI / 180.0;

/// Number of torso bend factors tried: 1, 15/16, ..., 0.
const TORSO_STEPS: usize = 16;

impl Body {
    /// Poses and settles a body (see the module docs).
    ///
    /// # Panics
    /// If `shape`, `pose` or `cfg` fail validation; use [`Body::try_settle`] to get the error.
    pub fn settle(shape: &BodyShape, pose: &Pose, cfg: &PoseConfig) -> Body {
        match Body::try_settle(shape, pose, cfg) {
            Ok(body) => body,
            Err(e) => panic!("invalid body settle input: {e}"),
        }
    }

    /// Like [`Body::settle`], but returns the validation error of an invalid input.
    pub fn try_settle(
        shape: &BodyShape,
        pose: &Pose,
        cfg: &PoseConfig,
    ) -> Result<Body, ConfigError> {
        shape.validate()?;
        pose.validate()?;
        cfg.validate()?;
        Ok(settle(shape, pose, cfg))
    }

    /// Every collision shape, one per [`Part`] in [`Part::ALL`] order: the 16 point parts, then
    /// hips, right shoulder, left shoulder, neck. Hands are zero-length capsules (spheres).
    pub fn capsules(&self) -> &[(Part, Capsule)] {
        &self.capsules
    }

    /// The collision capsule of `part`.
    pub fn capsule(&self, part: Part) -> &Capsule {
        &self.capsules[part.index()].1
    }

    /// Centre of joint `j`, bed frame, metres.
    pub fn joint(&self, j: Joint) -> Vec3 {
        self.joints[j as usize]
    }

    /// The body points (docs/REFERENCE.md section 3), computed from the settled part frames.
    pub fn points(&self) -> BodyPoints {
        crate::points::generate(&self.point_frames, &self.shape)
    }

    /// Highest point of any capsule surface, metres.
    pub fn top_z_m(&self) -> f32 {
        self.capsules
            .iter()
            .map(|(_, c)| c.segment.a.z.max(c.segment.b.z) + c.radius)
            .fold(f32::NEG_INFINITY, f32::max)
    }

    /// The mattress top the body was settled on, metres.
    pub fn mattress_top_z_m(&self) -> f32 {
        self.mattress_top_z_m
    }

    /// The shape the body was built with.
    pub fn shape(&self) -> &BodyShape {
        &self.shape
    }

    /// The dimensions the body was built with.
    pub fn dimensions(&self) -> &Dimensions {
        &self.dimensions
    }

    /// The pose the body was asked to take (as sampled).
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// The angles that produce the settled layout: flattened angles are 0, the in-plane angles
    /// are the sampled ones except where the settle clamped them; `head_z` is kept.
    pub fn settled_pose(&self) -> &Pose {
        &self.settled_pose
    }

    /// The factor (1 = unchanged, 0 = straight) the torso side-bend group was scaled by.
    pub fn torso_bend_scale(&self) -> f32 {
        self.torso_bend_scale
    }
}

/// In-plane angles of one settle attempt, radians.
#[derive(Clone, Copy, Debug)]
struct InPlaneAngles {
    waist_y: f32,
    chest_y: f32,
    upper_chest_y: f32,
    pecs_y: [f32; 2],
    head_y: f32,
    shoulder_x: [f32; 2],
    wrist_y: [f32; 2],
}

/// Bed-plane layout of the torso (everything above the pelvis except the arms).
struct TorsoLayout {
    waist_centre: Vec2,
    waist_lateral: Vec2,
    chest_centre: Vec2,
    chest_lateral: Vec2,
    upper_chest_centre: Vec2,
    upper_chest_lateral: Vec2,
    collar: [Vec2; 2],
    shoulder: [Vec2; 2],
    /// Bed heading rotation of each collar (shoulder capsule) frame, radians.
    collar_heading_rad: [f32; 2],
    neck: Vec2,
    head: Vec2,
    head_direction: Vec2,
}

/// One arm in 3-D.
struct ArmLayout {
    upper_arm: Cap,
    forearm: Cap,
    hand: Cap,
    hand_direction: Vec3,
}

/// One leg in 3-D.
struct LegLayout {
    thigh: Cap,
    shin: Cap,
    foot: Cap,
    direction: Vec3,
}

struct Ctx<'a> {
    d: &'a Dimensions,
    pelvis: Vec2,
    top: f32,
    half: Vec2,
}

impl Ctx<'_> {
    fn torso_layout(&self, a: &InPlaneAngles) -> TorsoLayout {
        let d = self.d;
        // Bed heading of each link: minus the sum of the body-y angles above the pelvis.
        let psi_waist = -a.waist_y;
        let psi_chest = psi_waist - a.chest_y;
        let psi_upper = psi_chest - a.upper_chest_y;
        let waist_joint = self.pelvis + d.pelvis_to_waist_m;
        let chest_joint = waist_joint + rotate_xy(d.waist_to_chest_m, psi_waist);
        let upper_joint = chest_joint + rotate_xy(d.chest_to_upper_chest_m, psi_chest);
        let mut collar = [Vec2::ZERO; 2];
        let mut shoulder = [Vec2::ZERO; 2];
        let mut collar_heading_rad = [0.0; 2];
        for side in SIDES {
            let mirror = |v: Vec2| if side == 0 { v } else { mirror_x(v) };
            collar[side] = upper_joint + rotate_xy(mirror(d.upper_chest_to_collar_m), psi_upper);
            collar_heading_rad[side] = psi_upper - a.pecs_y[side];
            shoulder[side] =
                collar[side] + rotate_xy(mirror(d.collar_to_shoulder_m), collar_heading_rad[side]);
        }
        let neck = upper_joint + rotate_xy(d.upper_chest_to_neck_m, psi_upper);
        let head = neck + rotate_xy(d.neck_to_head_m, psi_upper);
        TorsoLayout {
            waist_centre: waist_joint + rotate_xy(d.waist_joint_to_centre_m, psi_waist),
            waist_lateral: rotate_xy(Vec2::X, psi_waist),
            chest_centre: chest_joint + rotate_xy(d.chest_joint_to_centre_m, psi_chest),
            chest_lateral: rotate_xy(Vec2::X, psi_chest),
            upper_chest_centre: upper_joint + rotate_xy(d.upper_chest_joint_to_centre_m, psi_upper),
            upper_chest_lateral: rotate_xy(Vec2::X, psi_upper),
            collar,
            shoulder,
            collar_heading_rad,
            neck,
            head,
            head_direction: rotate_xy(-Vec2::Y, psi_upper - a.head_y),
        }
    }

    /// A lateral torso capsule resting on the mattress; cylinder = length - 2 r, floored at 0.
    fn lateral_capsule(&self, centre: Vec2, lateral: Vec2, length: f32, r: f32) -> Cap {
        let half = 0.5 * (length - 2.0 * r).max(0.0);
        let z = self.top + r;
        Cap::new(
            at_z(centre - lateral * half, z),
            at_z(centre + lateral * half, z),
            r,
        )
    }

    fn torso_capsules(&self, t: &TorsoLayout) -> TorsoCaps {
        let d = self.d;
        let hips_centre = self.pelvis + d.pelvis_to_hips_centre_m;
        let hips = self.lateral_capsule(
            hips_centre,
            Vec2::X,
            2.0 * (d.pelvis_to_hip_m.x + d.hips_radius_m),
            d.hips_radius_m,
        );
        let waist = self.lateral_capsule(
            t.waist_centre,
            t.waist_lateral,
            d.waist_length_m,
            d.waist_radius_m,
        );
        let chest = self.lateral_capsule(
            t.chest_centre,
            t.chest_lateral,
            d.chest_length_m,
            d.chest_radius_m,
        );
        let upper_chest = self.lateral_capsule(
            t.upper_chest_centre,
            t.upper_chest_lateral,
            d.upper_chest_length_m,
            d.upper_chest_radius_m,
        );
        let zs = self.top + d.shoulder_radius_m;
        let shoulders = SIDES.map(|s| {
            Cap::new(
                at_z(t.collar[s], zs),
                at_z(t.shoulder[s], zs),
                d.shoulder_radius_m,
            )
        });
        let zh = self.top + d.head_collider_radius_m;
        let neck = Cap::new(at_z(t.neck, zh), at_z(t.head, zh), d.neck_radius_m);
        let head = Cap::new(
            at_z(t.head + t.head_direction * d.head_collider_span_m[0], zh),
            at_z(t.head + t.head_direction * d.head_collider_span_m[1], zh),
            d.head_collider_radius_m,
        );
        TorsoCaps {
            hips,
            waist,
            chest,
            upper_chest,
            shoulders,
            neck,
            head,
        }
    }

    fn arm(&self, t: &TorsoLayout, side: usize, shoulder_x: f32, wrist_y: f32) -> ArmLayout {
        let d = self.d;
        let psi_arm = t.collar_heading_rad[side] - shoulder_x;
        let dir = rotate_xy(Vec2::Y, psi_arm);
        let shoulder = t.shoulder[side];
        let elbow = shoulder + dir * d.upper_arm_length_m;
        let wrist = elbow + dir * d.elbow_to_wrist_m;
        let hand_dir = rotate_xy(Vec2::Y, psi_arm - wrist_y);
        let hand_centre = wrist + hand_dir * d.hand_radius_m;
        let (r_ua, r_fa) = (d.upper_arm_radius_m, d.forearm_radius_m);
        // Each joint sits at top + radius of the segment below it (module docs, item 3).
        let z_shoulder = self.top + r_ua;
        let z_elbow = self.top + r_ua.max(r_fa);
        let z_wrist = self.top + r_fa;
        let hand_c = at_z(hand_centre, self.top + d.hand_radius_m);
        ArmLayout {
            upper_arm: Cap::new(at_z(shoulder, z_shoulder), at_z(elbow, z_elbow), r_ua),
            forearm: Cap::new(at_z(elbow, z_elbow), at_z(wrist, z_wrist), r_fa),
            hand: Cap::new(hand_c, hand_c, d.hand_radius_m),
            hand_direction: hand_dir.extend(0.0),
        }
    }

    fn leg(&self, side: usize, hip_y: f32) -> LegLayout {
        let d = self.d;
        let offset = if side == 0 {
            d.pelvis_to_hip_m
        } else {
            mirror_x(d.pelvis_to_hip_m)
        };
        let hip = self.pelvis + offset;
        let dir = rotate_xy(Vec2::Y, -hip_y);
        let knee = hip + dir * d.thigh_length_m;
        let ankle = knee + dir * d.shin_length_m;
        let (r_th, r_sh, r_f) = (d.thigh_radius_m, d.shin_radius_m, d.foot_radius_m);
        let z_hip = self.top + r_th;
        let z_knee = self.top + r_th.max(r_sh);
        let z_ankle = self.top + r_sh;
        let heel = at_z(ankle, self.top + r_f);
        LegLayout {
            thigh: Cap::new(at_z(hip, z_hip), at_z(knee, z_knee), r_th),
            shin: Cap::new(at_z(knee, z_knee), at_z(ankle, z_ankle), r_sh),
            foot: Cap::new(heel, heel + Vec3::Z * d.foot_length_m, r_f),
            direction: dir.extend(0.0),
        }
    }

    /// Leg clamp condition: on the mattress, and knee, shin and foot on their own side.
    fn leg_ok(&self, side: usize, leg: &LegLayout) -> bool {
        if !(leg.thigh.inside_xy(self.half)
            && leg.shin.inside_xy(self.half)
            && leg.foot.inside_xy(self.half))
        {
            return false;
        }
        let knee = Cap::new(leg.thigh.b, leg.thigh.b, leg.thigh.r);
        let px = self.pelvis.x;
        [knee, leg.shin, leg.foot].iter().all(|c| {
            if side == 0 {
                c.a.x.min(c.b.x) - c.r >= px
            } else {
                c.a.x.max(c.b.x) + c.r <= px
            }
        })
    }

    /// Arm clamp condition: on the mattress and clear of the trunk and legs.
    fn arm_ok(&self, arm: &ArmLayout, torso: &TorsoCaps, legs: &[LegLayout; 2]) -> bool {
        let segments = [arm.upper_arm, arm.forearm, arm.hand];
        if !segments.iter().all(|c| c.inside_xy(self.half)) {
            return false;
        }
        let mut obstacles = vec![torso.hips, torso.waist, torso.chest];
        for leg in legs {
            obstacles.extend([leg.thigh, leg.shin, leg.foot]);
        }
        let clear = |c: &Cap, obs: &[Cap]| obs.iter().all(|o| c.gap(o) >= 0.0);
        clear(&arm.upper_arm, &obstacles)
            && clear(&arm.forearm, &obstacles)
            && clear(&arm.hand, &obstacles)
            && arm.forearm.gap(&torso.upper_chest) >= 0.0
            && arm.hand.gap(&torso.upper_chest) >= 0.0
    }
}

struct TorsoCaps {
    hips: Cap,
    waist: Cap,
    chest: Cap,
    upper_chest: Cap,
    shoulders: [Cap; 2],
    neck: Cap,
    head: Cap,
}

impl TorsoCaps {
    fn all(&self) -> [Cap; 8] {
        [
            self.hips,
            self.waist,
            self.chest,
            self.upper_chest,
            self.shoulders[0],
            self.shoulders[1],
            self.neck,
            self.head,
        ]
    }
}

/// The grid value nearest `start` (clamped to `lo..=hi`) that satisfies `ok`, searching
/// outward in steps of [`SEARCH_STEP_RAD`], the larger angle first on ties.
fn nearest_feasible(start: f32, lo: f32, hi: f32, ok: impl Fn(f32) -> bool) -> Option<f32> {
    let start = start.clamp(lo, hi);
    if ok(start) {
        return Some(start);
    }
    let mut k = 1u32;
    loop {
        let up = start + k as f32 * SEARCH_STEP_RAD;
        let down = start - k as f32 * SEARCH_STEP_RAD;
        if up > hi && down < lo {
            return None;
        }
        if up <= hi && ok(up) {
            return Some(up);
        }
        if down >= lo && ok(down) {
            return Some(down);
        }
        k += 1;
    }
}

fn settle(shape: &BodyShape, pose: &Pose, cfg: &PoseConfig) -> Body {
    let d = shape.dimensions();
    let ctx = Ctx {
        d: &d,
        pelvis: Vec2::from(cfg.pelvis_xy_m),
        top: cfg.mattress_top_z_m,
        half: Vec2::from(cfg.mattress_half_extents_xy_m),
    };
    let q = &pose.joint_angles_rad;
    let limits = |i: usize| (JOINTS[i].lower_rad(), JOINTS[i].upper_rad());

    // Legs depend on the pelvis only.
    let hip_idx = [ji::RIGHT_HIP_Y, ji::LEFT_HIP_Y];
    let hip_y = SIDES.map(|side| {
        let (lo, hi) = limits(hip_idx[side]);
        nearest_feasible(q[hip_idx[side]], lo, hi, |a| {
            ctx.leg_ok(side, &ctx.leg(side, a))
        })
        .unwrap_or_else(|| Pose::nominal(cfg).joint_angles_rad[hip_idx[side]])
    });
    let legs = SIDES.map(|side| ctx.leg(side, hip_y[side]));

    let shoulder_idx = [ji::RIGHT_SHOULDER_X, ji::LEFT_SHOULDER_X];
    let wrist_idx = [ji::RIGHT_WRIST_Y, ji::LEFT_WRIST_Y];
    let quarter_turn = std::f32::consts::FRAC_PI_2;
    let mut chosen = None;
    for k in 0..=TORSO_STEPS {
        let t = 1.0 - k as f32 / TORSO_STEPS as f32;
        let angles = InPlaneAngles {
            waist_y: t * q[ji::WAIST_Y],
            chest_y: t * q[ji::CHEST_Y],
            upper_chest_y: t * q[ji::UPPER_CHEST_Y],
            pecs_y: [t * q[ji::RIGHT_PECS_Y], t * q[ji::LEFT_PECS_Y]],
            head_y: t * q[ji::HEAD_Y],
            shoulder_x: [q[ji::RIGHT_SHOULDER_X], q[ji::LEFT_SHOULDER_X]],
            wrist_y: [q[ji::RIGHT_WRIST_Y], q[ji::LEFT_WRIST_Y]],
        };
        let torso = ctx.torso_layout(&angles);
        let caps = ctx.torso_capsules(&torso);
        let last = k == TORSO_STEPS;
        if !last && !caps.all().iter().all(|c| c.inside_xy(ctx.half)) {
            continue;
        }
        let shoulder_x = SIDES.map(|side| {
            let (lo, hi) = limits(shoulder_idx[side]);
            // Never more than 90 deg of abduction: arms above the shoulder line would need an
            // arm-head check this settle does not make.
            let (lo, hi) = (lo.max(-quarter_turn), hi.min(quarter_turn));
            let wrist = q[wrist_idx[side]];
            nearest_feasible(q[shoulder_idx[side]], lo, hi, |a| {
                ctx.arm_ok(&ctx.arm(&torso, side, a, wrist), &caps, &legs)
            })
        });
        if let [Some(r), Some(l)] = shoulder_x {
            chosen = Some((t, angles, torso, caps, [r, l]));
            break;
        }
        if last {
            // Unreachable for validated shapes and poses (the straight torso leaves room for the
            // nominal arms); fall back to the nominal abduction rather than fail.
            let nominal = Pose::nominal(cfg);
            let fallback =
                SIDES.map(|s| shoulder_x[s].unwrap_or(nominal.joint_angles_rad[shoulder_idx[s]]));
            chosen = Some((t, angles, torso, caps, fallback));
        }
    }
    let (t, mut angles, torso, caps, shoulder_x) =
        chosen.expect("the torso loop always ends with a choice at its last step");
    angles.shoulder_x = shoulder_x;
    let arms = SIDES.map(|side| ctx.arm(&torso, side, shoulder_x[side], angles.wrist_y[side]));

    // Settled pose: flattened angles 0, in-plane angles as used, head turn kept.
    let mut settled = pose.clone();
    for (i, a) in settled.joint_angles_rad.iter_mut().enumerate() {
        if JOINTS[i].effect == LayoutEffect::Flattened {
            *a = 0.0;
        }
    }
    let s = &mut settled.joint_angles_rad;
    s[ji::WAIST_Y] = angles.waist_y;
    s[ji::CHEST_Y] = angles.chest_y;
    s[ji::UPPER_CHEST_Y] = angles.upper_chest_y;
    s[ji::RIGHT_PECS_Y] = angles.pecs_y[0];
    s[ji::LEFT_PECS_Y] = angles.pecs_y[1];
    s[ji::HEAD_Y] = angles.head_y;
    s[ji::RIGHT_SHOULDER_X] = shoulder_x[0];
    s[ji::LEFT_SHOULDER_X] = shoulder_x[1];
    s[ji::RIGHT_HIP_Y] = hip_y[0];
    s[ji::LEFT_HIP_Y] = hip_y[1];
    debug_assert!(settled.within_limits(1e-6));

    let [ra, la] = &arms;
    let [rl, ll] = &legs;
    let by_part: [Cap; 20] = [
        ra.hand,
        ra.forearm,
        ra.upper_arm,
        rl.foot,
        rl.shin,
        rl.thigh,
        la.hand,
        la.forearm,
        la.upper_arm,
        ll.foot,
        ll.shin,
        ll.thigh,
        caps.waist,
        caps.chest,
        caps.upper_chest,
        caps.head,
        caps.hips,
        caps.shoulders[0],
        caps.shoulders[1],
        caps.neck,
    ];
    let capsules = Part::ALL
        .iter()
        .zip(by_part.iter())
        .map(|(p, c)| (*p, Capsule::new(c.a, c.b, c.r)))
        .collect();

    let z_head = ctx.top + d.head_collider_radius_m;
    let head_joint = at_z(torso.head, z_head);
    let mut joints = [Vec3::ZERO; 15];
    joints[Joint::RightKnee as usize] = rl.thigh.b;
    joints[Joint::LeftKnee as usize] = ll.thigh.b;
    joints[Joint::RightElbow as usize] = ra.upper_arm.b;
    joints[Joint::LeftElbow as usize] = la.upper_arm.b;
    joints[Joint::RightAnkle as usize] = rl.shin.b;
    joints[Joint::LeftAnkle as usize] = ll.shin.b;
    joints[Joint::RightWrist as usize] = ra.forearm.b;
    joints[Joint::LeftWrist as usize] = la.forearm.b;
    joints[Joint::RightHip as usize] = rl.thigh.a;
    joints[Joint::LeftHip as usize] = ll.thigh.a;
    joints[Joint::RightShoulder as usize] = ra.upper_arm.a;
    joints[Joint::LeftShoulder as usize] = la.upper_arm.a;
    joints[Joint::Neck as usize] = at_z(torso.neck, z_head);
    joints[Joint::Head as usize] = head_joint;
    joints[Joint::Pelvis as usize] = at_z(ctx.pelvis, caps.hips.a.z);

    // Point frames, in Part::POINT_PARTS order (docs/REFERENCE.md 3.1, adapted; see points.rs).
    let limb = |c: &Cap, length: f32| PointFrame::limb_tube(c.a, c.b, length, c.r);
    let torso_tube = |c: &Cap, centre: Vec2, lateral: Vec2, length: f32| {
        let axis = lateral.extend(0.0);
        PointFrame::Tube {
            start: at_z(centre, c.a.z) - axis * (0.4 * length),
            axis,
            zero_direction: Vec3::Z,
            length_m: 0.8 * length,
            radius_m: c.r,
        }
    };
    let hand = |a: &ArmLayout| PointFrame::Sphere {
        centre: a.hand.a,
        radius_m: a.hand.r,
        axis: a.hand_direction,
    };
    let foot = |l: &LegLayout| PointFrame::Tube {
        start: l.foot.a,
        axis: Vec3::Z,
        zero_direction: -l.direction,
        length_m: d.foot_length_m,
        radius_m: l.foot.r,
    };
    let head_axis = torso.head_direction.extend(0.0);
    // docs/REFERENCE.md 3.1: the head's ring angle 0 is its link's local +y, i.e. straight down when
    // supine; head_z turns it about the head axis.
    let (sin_turn, cos_turn) = q[ji::HEAD_Z].sin_cos();
    let head_zero = -Vec3::Z * cos_turn + head_axis.cross(-Vec3::Z) * sin_turn;
    let point_frames = vec![
        hand(ra),
        limb(&ra.forearm, d.forearm_length_m),
        limb(&ra.upper_arm, d.upper_arm_length_m),
        foot(rl),
        limb(&rl.shin, d.shin_length_m),
        limb(&rl.thigh, d.thigh_length_m),
        hand(la),
        limb(&la.forearm, d.forearm_length_m),
        limb(&la.upper_arm, d.upper_arm_length_m),
        foot(ll),
        limb(&ll.shin, d.shin_length_m),
        limb(&ll.thigh, d.thigh_length_m),
        torso_tube(
            &caps.waist,
            torso.waist_centre,
            torso.waist_lateral,
            d.waist_length_m,
        ),
        torso_tube(
            &caps.chest,
            torso.chest_centre,
            torso.chest_lateral,
            d.chest_length_m,
        ),
        torso_tube(
            &caps.upper_chest,
            torso.upper_chest_centre,
            torso.upper_chest_lateral,
            d.upper_chest_length_m,
        ),
        PointFrame::Tube {
            start: head_joint,
            axis: head_axis,
            zero_direction: head_zero,
            length_m: d.head_length_m,
            radius_m: d.head_point_radius_m,
        },
    ];

    Body {
        shape: shape.clone(),
        dimensions: d.clone(),
        pose: pose.clone(),
        settled_pose: settled,
        torso_bend_scale: t,
        mattress_top_z_m: ctx.top,
        capsules,
        joints,
        point_frames,
    }
}
