//! The settled body (module `human::body` documents the settle): the nominal layout against the reference, mirror
//! symmetry, which angles move the layout, the clamps at the bed's edge and between the legs, and refused inputs.

use glam::Vec2;
use human::pose::joint_index as ji;
use human::{Body, BodyShape, Joint, Part, Pose, PoseConfig, limb_yaw_rad};

fn nominal_body() -> Body {
    let cfg = PoseConfig::default();
    Body::settle(&BodyShape::default(), &Pose::nominal(&cfg), &cfg)
}

fn assert_xy_near(body: &Body, j: Joint, x: f32, y: f32, tol: f32) {
    let p = body.joint(j);
    let err = Vec2::new(p.x - x, p.y - y).length();
    assert!(
        err <= tol,
        "{j:?} at ({}, {}), expected ({x}, {y}), error {err}",
        p.x,
        p.y
    );
}

#[test]
fn nominal_pose_reproduces_the_reference_layout() {
    // docs/REFERENCE.md 2.5, end: the nominal settled layout (good to a few cm).
    let b = nominal_body();
    assert_xy_near(&b, Joint::Pelvis, 0.0, -0.2, 1e-6);
    for (sign, knee, ankle, shoulder, elbow, wrist) in [
        (
            1.0,
            Joint::RightKnee,
            Joint::RightAnkle,
            Joint::RightShoulder,
            Joint::RightElbow,
            Joint::RightWrist,
        ),
        (
            -1.0,
            Joint::LeftKnee,
            Joint::LeftAnkle,
            Joint::LeftShoulder,
            Joint::LeftElbow,
            Joint::LeftWrist,
        ),
    ] {
        assert_xy_near(&b, knee, sign * 0.125, 0.24, 0.02);
        assert_xy_near(&b, ankle, sign * 0.19, 0.61, 0.02);
        assert_xy_near(&b, shoulder, sign * 0.17, -0.58, 0.02);
        assert_xy_near(&b, elbow, sign * 0.26, -0.34, 0.02);
        assert_xy_near(&b, wrist, sign * 0.33, -0.13, 0.02);
    }
    // Feet point straight up to z about 0.85.
    for foot in [Part::RightFoot, Part::LeftFoot] {
        let c = b.capsule(foot);
        assert_eq!(c.segment.a.x, c.segment.b.x);
        assert_eq!(c.segment.a.y, c.segment.b.y);
        assert!(
            (c.segment.b.z - 0.85).abs() < 0.02,
            "foot tip at {}",
            c.segment.b.z
        );
    }
    // Head centre near y -0.8, crown near y -0.95.
    let head = b.capsule(Part::Head);
    let centre = (head.segment.a + head.segment.b) / 2.0;
    assert!((centre.y + 0.8).abs() < 0.025, "head centre y {}", centre.y);
    let crown = head.segment.b.y - head.radius;
    assert!((crown + 0.95).abs() < 0.03, "crown y {crown}");
    assert!(crown < b.joint(Joint::Head).y);
    // Torso capsule centres about 0.13 m above the mattress.
    for part in [Part::Waist, Part::Chest, Part::UpperChest, Part::Hips] {
        let c = b.capsule(part);
        let h = c.segment.a.z - 0.58;
        assert!(
            (h - 0.13).abs() < 0.03,
            "{part} axis {h} m above the mattress"
        );
        assert_eq!(c.segment.a.z, c.segment.b.z);
        assert!(
            c.segment.a.x < 0.0 && c.segment.b.x > 0.0,
            "{part} is lateral"
        );
    }
}

#[test]
fn nominal_yaws_match_the_reference() {
    // docs/REFERENCE.md 8: right shin +2.967, left shin -2.967, right forearm +2.793, left -2.793.
    let b = nominal_body();
    let yaw = |a: Joint, c: Joint| limb_yaw_rad(b.joint(a), b.joint(c));
    assert!((yaw(Joint::RightKnee, Joint::RightAnkle) - 2.967).abs() < 0.03);
    assert!((yaw(Joint::LeftKnee, Joint::LeftAnkle) + 2.967).abs() < 0.03);
    assert!((yaw(Joint::RightElbow, Joint::RightWrist) - 2.793).abs() < 0.03);
    assert!((yaw(Joint::LeftElbow, Joint::LeftWrist) + 2.793).abs() < 0.03);
}

#[test]
fn nominal_body_is_mirror_symmetric() {
    let b = nominal_body();
    let pairs = [
        (Part::RightHand, Part::LeftHand),
        (Part::RightForearm, Part::LeftForearm),
        (Part::RightUpperArm, Part::LeftUpperArm),
        (Part::RightFoot, Part::LeftFoot),
        (Part::RightShin, Part::LeftShin),
        (Part::RightThigh, Part::LeftThigh),
        (Part::RightShoulder, Part::LeftShoulder),
    ];
    for (r, l) in pairs {
        let (cr, cl) = (b.capsule(r), b.capsule(l));
        for (pr, pl) in [(cr.segment.a, cl.segment.a), (cr.segment.b, cl.segment.b)] {
            assert!(
                (pr.x + pl.x).abs() < 1e-6 && (pr.y - pl.y).abs() < 1e-6,
                "{r} vs {l}"
            );
            assert!(pr.x > 0.0, "{r} is on the right (+x)");
        }
    }
}

#[test]
fn in_plane_angles_move_the_layout_and_flexion_does_not() {
    let cfg = PoseConfig::default();
    let nominal = Pose::nominal(&cfg);
    let base = Body::settle(&BodyShape::default(), &nominal, &cfg);
    // Knee flexion and hip flexion are flattened: the layout is unchanged.
    let mut flexed = nominal.clone();
    flexed.joint_angles_rad[ji::RIGHT_KNEE] = 0.2;
    flexed.joint_angles_rad[33] = -0.2; // right_hip_x
    let b = Body::settle(&BodyShape::default(), &flexed, &cfg);
    assert_eq!(b.joint(Joint::RightAnkle), base.joint(Joint::RightAnkle));
    // More hip abduction swings the right ankle toward +x about the hip.
    let mut abducted = nominal.clone();
    abducted.joint_angles_rad[ji::RIGHT_HIP_Y] += 0.1;
    let b = Body::settle(&BodyShape::default(), &abducted, &cfg);
    let hip = b.joint(Joint::RightHip);
    assert!(b.joint(Joint::RightAnkle).x > base.joint(Joint::RightAnkle).x + 0.05);
    let leg = b.joint(Joint::RightAnkle) - hip;
    let expected = 10f32.to_radians() + 0.1;
    assert!((leg.x.atan2(leg.y) - expected).abs() < 1e-4);
    // Side-bending the waist moves the head sideways; a positive angle turns clockwise
    // seen from above, which takes the head (at -y) toward -x.
    let mut bent = nominal.clone();
    bent.joint_angles_rad[ji::WAIST_Y] = 0.1;
    let b = Body::settle(&BodyShape::default(), &bent, &cfg);
    assert!(
        b.joint(Joint::Head).x < -0.04,
        "head at {}",
        b.joint(Joint::Head)
    );
    assert_eq!(b.joint(Joint::RightKnee), base.joint(Joint::RightKnee));
    // Head turn changes only the head's points, not its capsule.
    let mut turned = nominal.clone();
    turned.joint_angles_rad[ji::HEAD_Z] = 0.5;
    let b = Body::settle(&BodyShape::default(), &turned, &cfg);
    assert_eq!(
        b.capsule(Part::Head).segment.a,
        base.capsule(Part::Head).segment.a
    );
    let (pb, pt) = (base.points(), b.points());
    let head_moved = pb
        .positions
        .iter()
        .zip(&pt.positions)
        .zip(&pb.parts)
        .filter(|((a, c), _)| a != c)
        .all(|(_, part)| *part == Part::Head);
    assert!(head_moved && pb.positions != pt.positions);
}

#[test]
fn arms_reaching_off_the_bed_are_clamped_to_its_edge() {
    let cfg = PoseConfig::default();
    let mut pose = Pose::nominal(&cfg);
    pose.joint_angles_rad[ji::RIGHT_SHOULDER_X] = 1.2;
    let b = Body::settle(&BodyShape::default(), &pose, &cfg);
    let settled = b.settled_pose().angle_rad(ji::RIGHT_SHOULDER_X);
    assert!(settled < 1.2 && settled > 20f32.to_radians());
    let hand = b.capsule(Part::RightHand);
    // Clamped onto the edge: within one search step of touching x = 0.44.
    assert!(hand.segment.a.x + hand.radius <= 0.44);
    assert!(hand.segment.a.x + hand.radius > 0.43);
}

#[test]
fn adducted_legs_are_clamped_apart() {
    let cfg = PoseConfig::default();
    let mut pose = Pose::nominal(&cfg);
    pose.joint_angles_rad[ji::RIGHT_HIP_Y] = -0.2;
    pose.joint_angles_rad[ji::LEFT_HIP_Y] = 0.2;
    let b = Body::settle(&BodyShape::default(), &pose, &cfg);
    let (r, l) = (b.joint(Joint::RightKnee), b.joint(Joint::LeftKnee));
    assert!(r.x - l.x >= 2.0 * b.dimensions().thigh_radius_m - 1e-5);
    assert!(b.settled_pose().angle_rad(ji::RIGHT_HIP_Y) > 0.0);
}

#[test]
fn invalid_inputs_are_reported() {
    let cfg = PoseConfig::default();
    let pose = Pose::nominal(&cfg);
    let tall = BodyShape {
        height_m: 1.9,
        girth_scale: 1.0,
    };
    let err = Body::try_settle(&tall, &pose, &cfg).unwrap_err();
    assert_eq!(err.field, "height_m");
    let mut bad = pose.clone();
    bad.joint_angles_rad[0] = f32::NAN;
    assert!(Body::try_settle(&BodyShape::default(), &bad, &cfg).is_err());
}

#[test]
fn top_is_the_foot_tip() {
    let b = nominal_body();
    let foot = b.capsule(Part::RightFoot);
    assert_eq!(b.top_z_m(), foot.segment.b.z + foot.radius);
}
