//! Body points on settled bodies: counts per part and per target against the reference tables, the
//! counts kept by varied shapes, and where the points lie on their capsules (module `human::points`
//! documents the rule).

use glam::Vec3;
use human::points::{POINT_SPACING_M, default_grid, point_tube_size, three_cm_grid};
use human::{Body, BodyShape, Joint, Part, PointClass, Pose, PoseConfig, Target};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// docs/REFERENCE.md 3.2: points per part of the default body.
const REFERENCE_COUNTS: [(Part, usize); 16] = [
    (Part::RightHand, 20),
    (Part::RightForearm, 42),
    (Part::RightUpperArm, 80),
    (Part::RightFoot, 70),
    (Part::RightShin, 144),
    (Part::RightThigh, 204),
    (Part::LeftHand, 20),
    (Part::LeftForearm, 42),
    (Part::LeftUpperArm, 80),
    (Part::LeftFoot, 70),
    (Part::LeftShin, 144),
    (Part::LeftThigh, 204),
    (Part::Waist, 216),
    (Part::Chest, 154),
    (Part::UpperChest, 200),
    (Part::Head, 85),
];

fn body(shape: &BodyShape, seed: u64) -> Body {
    let cfg = PoseConfig::default();
    let pose = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(seed));
    Body::settle(shape, &pose, &cfg)
}

#[test]
fn default_counts_match_the_reference_per_part() {
    let points = body(&BodyShape::default(), 0).points();
    for (part, n) in REFERENCE_COUNTS {
        assert_eq!(points.count(part), n, "{part}");
    }
    assert_eq!(points.len(), 1775);
    assert_eq!(points.parts.len(), points.positions.len());
    for part in [
        Part::Hips,
        Part::RightShoulder,
        Part::LeftShoulder,
        Part::Neck,
    ] {
        assert_eq!(points.count(part), 0);
    }
    // Grouped by part in POINT_PARTS order.
    let mut order: Vec<Part> = points.parts.clone();
    order.dedup();
    assert_eq!(order, Part::POINT_PARTS);
}

#[test]
fn target_counts_match_the_reference_table() {
    // docs/REFERENCE.md 4: target points for codes 0..=15; the head always has 85.
    let expected = [
        20, 62, 142, 70, 214, 418, 20, 62, 142, 70, 214, 418, 428, 854, 836, 1690,
    ];
    let points = body(&BodyShape::default(), 1).points();
    for (target, n) in Target::ALL.iter().zip(expected) {
        assert_eq!(
            points.count_class(*target, PointClass::Target),
            n,
            "{target}"
        );
        assert_eq!(
            points.count_class(*target, PointClass::Head),
            85,
            "{target}"
        );
        assert_eq!(
            points.count_class(*target, PointClass::NonTarget),
            1690 - n,
            "{target}"
        );
        assert_eq!(points.classify(*target).len(), 1775);
    }
}

#[test]
fn varied_shapes_keep_every_default_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let reference = body(&BodyShape::default(), 2).points();
    for seed in 0..20 {
        let shape = BodyShape::sample(&mut rng);
        let points = body(&shape, seed).points();
        assert_eq!(points.len(), 1775);
        for part in Part::POINT_PARTS {
            assert_eq!(points.count(part), reference.count(part), "{part}");
        }
    }
    // The 3 cm rule would change the counts for these shapes.
    let big = BodyShape {
        height_m: 1.85,
        girth_scale: 1.3,
    }
    .dimensions();
    let (l, r) = point_tube_size(Part::RightThigh, &big).unwrap();
    assert_ne!(three_cm_grid(l, r), default_grid(Part::RightThigh).unwrap());
}

/// Distance from `p` to the infinite line through the capsule axis, and the axial parameter.
fn axis_distance(c: &parry3d::shape::Capsule, p: Vec3) -> (f32, f32) {
    let axis = c.segment.b - c.segment.a;
    let t = (p - c.segment.a).dot(axis) / axis.length_squared();
    ((p - (c.segment.a + axis * t)).length(), t)
}

#[test]
fn limb_points_lie_on_their_capsule_surface() {
    use Part::*;
    for shape in [
        BodyShape::default(),
        BodyShape {
            height_m: 1.8,
            girth_scale: 1.15,
        },
    ] {
        let b = body(&shape, 3);
        let points = b.points();
        for (p, part) in points.positions.iter().zip(&points.parts) {
            let c = b.capsule(*part);
            match part {
                RightForearm | RightUpperArm | RightFoot | RightShin | RightThigh | LeftForearm
                | LeftUpperArm | LeftFoot | LeftShin | LeftThigh => {
                    let (dist, t) = axis_distance(c, *p);
                    assert!(
                        (dist - c.radius).abs() < 1e-4,
                        "{part}: {dist} vs {}",
                        c.radius
                    );
                    assert!((0.0..=1.0).contains(&t), "{part} ring outside the segment");
                }
                RightHand | LeftHand => {
                    let dist = (*p - c.segment.a).length();
                    assert!((dist - c.radius).abs() < 1e-4, "{part}");
                }
                Waist | Chest | UpperChest => {
                    let (dist, _) = axis_distance(c, *p);
                    assert!((dist - c.radius).abs() < 1e-4, "{part}");
                }
                _ => {}
            }
        }
    }
}

#[test]
fn default_rings_use_3cm_arcs_and_start_pointing_up() {
    let b = body(&BodyShape::default(), 4);
    let points = b.points();
    let first = points
        .parts
        .iter()
        .position(|p| *p == Part::RightThigh)
        .unwrap();
    let (p0, p1) = (points.positions[first], points.positions[first + 1]);
    let r = b.capsule(Part::RightThigh).radius;
    // Chord of a 3 cm arc: 2 r sin(0.03 / 2r).
    let chord = 2.0 * r * (POINT_SPACING_M / (2.0 * r)).sin();
    assert!(((p1 - p0).length() - chord).abs() < 1e-5);
    // Angle 0 is the top of the ring.
    let c = b.capsule(Part::RightThigh);
    let (_, t) = axis_distance(c, p0);
    let centre = c.segment.a + (c.segment.b - c.segment.a) * t;
    assert!((p0 - centre).normalize().z > 0.99);
    // Rings are at k L / (n + 1): the first ring is L / 13 from the hip.
    let along = (centre - c.segment.a).length();
    assert!((along - 0.375 / 13.0).abs() < 1e-4);
}

#[test]
fn head_points_run_from_the_head_joint_toward_the_crown() {
    let b = body(&BodyShape::default(), 5);
    let points = b.points();
    let head_joint = b.joint(Joint::Head);
    let crown_dir = (b.capsule(Part::Head).segment.b - b.capsule(Part::Head).segment.a).normalize();
    for (p, part) in points.positions.iter().zip(&points.parts) {
        if *part == Part::Head {
            let along = (*p - head_joint).dot(crown_dir);
            assert!(along > 0.0 && along < 0.152, "{along}");
            let radial = ((*p - head_joint) - crown_dir * along).length();
            assert!((radial - 0.152 / 1.8).abs() < 1e-4);
        }
    }
}
