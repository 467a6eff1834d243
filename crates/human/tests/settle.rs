//! Properties of the kinematic settle over many random poses and shapes, checked with parry3d
//! as an independent collision oracle.

use human::{Body, BodyShape, JOINTS, LayoutEffect, Part, Pose, PoseConfig};
use parry3d::math::Pose as Iso;
use parry3d::shape::Capsule;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const TOP: f32 = 0.58;

/// The joints whose angles the settle scales by the torso factor.
const TORSO_GROUP: [&str; 6] = [
    "waist_y",
    "chest_y",
    "upper_chest_y",
    "right_pecs_y",
    "left_pecs_y",
    "head_y",
];

/// 100 default-shape bodies and 50 random-shape bodies, each from its own seed.
fn bodies() -> Vec<Body> {
    let cfg = PoseConfig::default();
    let mut out = Vec::new();
    for seed in 0..150u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let shape = if seed < 100 {
            BodyShape::default()
        } else {
            BodyShape::sample(&mut rng)
        };
        let pose = Pose::sample(&cfg, &mut rng);
        out.push(Body::settle(&shape, &pose, &cfg));
    }
    out
}

/// Penetration depth between two capsules (0 when apart), from parry's contact query.
fn penetration(a: &Capsule, b: &Capsule) -> f32 {
    let id = Iso::IDENTITY;
    match parry3d::query::contact(&id, a, &id, b, 0.0).unwrap() {
        Some(c) => (-c.dist).max(0.0),
        None => 0.0,
    }
}

fn min_z(c: &Capsule) -> f32 {
    c.segment.a.z.min(c.segment.b.z) - c.radius
}

#[test]
fn capsules_rest_on_the_mattress_and_never_sink_into_it() {
    for body in bodies() {
        for (part, c) in body.capsules() {
            let low = min_z(c);
            assert!(low >= TOP - 1e-5, "{part} sinks to {low}");
            if *part != Part::Neck {
                // Every part except the arching neck touches the mattress within 1 mm.
                assert!(low <= TOP + 1e-3, "{part} floats at {low}");
            } else {
                assert!(low < TOP + 0.06, "neck floats at {low}");
            }
        }
    }
}

#[test]
fn capsules_and_points_stay_on_the_mattress_rectangle() {
    for body in bodies() {
        for (part, c) in body.capsules() {
            let x = c.segment.a.x.abs().max(c.segment.b.x.abs()) + c.radius;
            let y = c.segment.a.y.abs().max(c.segment.b.y.abs()) + c.radius;
            assert!(x <= 0.44 + 1e-5, "{part} reaches x {x}");
            assert!(y <= 1.05 + 1e-5, "{part} reaches y {y}");
        }
        let points = body.points();
        for (p, part) in points.positions.iter().zip(&points.parts) {
            assert!(p.z >= TOP - 1e-4, "{part} point below the mattress: {p}");
            assert!(
                p.x.abs() <= 0.44 && p.y.abs() <= 1.05,
                "{part} point off the bed: {p}"
            );
        }
    }
}

#[test]
fn limbs_do_not_penetrate_the_trunk_or_the_other_leg() {
    use Part::*;
    let arms = [
        [RightUpperArm, RightForearm, RightHand],
        [LeftUpperArm, LeftForearm, LeftHand],
    ];
    let legs = [
        [RightThigh, RightShin, RightFoot],
        [LeftThigh, LeftShin, LeftFoot],
    ];
    let mut worst = 0.0f32;
    for body in bodies() {
        for arm in arms {
            for seg in arm {
                let mut obstacles = vec![Hips, Waist, Chest];
                obstacles.extend(legs.iter().flatten());
                if seg != RightUpperArm && seg != LeftUpperArm {
                    obstacles.push(UpperChest);
                }
                for obs in obstacles {
                    let depth = penetration(body.capsule(seg), body.capsule(obs));
                    worst = worst.max(depth);
                    assert!(depth <= 1e-3, "{seg} penetrates {obs} by {depth}");
                }
            }
        }
        // Shins and feet are clear of every capsule of the other leg.
        for (side, other) in [(0, 1), (1, 0)] {
            for seg in [legs[side][1], legs[side][2]] {
                for obs in legs[other] {
                    let depth = penetration(body.capsule(seg), body.capsule(obs));
                    assert!(depth <= 1e-3, "{seg} penetrates {obs} by {depth}");
                }
            }
        }
    }
    assert!(worst <= 1e-3);
}

#[test]
fn settled_angles_respect_limits_and_flatten_out_of_plane_joints() {
    for body in bodies() {
        let settled = body.settled_pose();
        assert!(body.pose().within_limits(0.0));
        assert!(settled.within_limits(1e-6));
        for (i, j) in JOINTS.iter().enumerate() {
            let s = settled.joint_angles_rad[i];
            let p = body.pose().joint_angles_rad[i];
            let t = body.torso_bend_scale();
            match j.effect {
                LayoutEffect::Flattened => assert_eq!(s, 0.0, "{}", j.name),
                LayoutEffect::HeadTurn => assert_eq!(s, p, "{}", j.name),
                // The torso side-bend group is scaled by the torso factor.
                LayoutEffect::InPlane if TORSO_GROUP.contains(&j.name) => {
                    assert_eq!(s, t * p, "{}", j.name)
                }
                // Wrist deviation is never clamped.
                LayoutEffect::InPlane if j.name.ends_with("wrist_y") => {
                    assert_eq!(s, p, "{}", j.name)
                }
                // Hip and shoulder abduction move to the nearest feasible value.
                LayoutEffect::InPlane => assert!(
                    [
                        "right_hip_y",
                        "left_hip_y",
                        "right_shoulder_x",
                        "left_shoulder_x"
                    ]
                    .contains(&j.name),
                    "{}",
                    j.name
                ),
            }
        }
    }
}

#[test]
fn in_plane_angles_are_kept_when_nothing_needs_clamping() {
    // A small noise keeps every limb clear of the bed edge and the trunk, so the settled
    // in-plane angles equal the sampled ones.
    let cfg = PoseConfig {
        joint_noise_rad: 0.03,
        ..PoseConfig::default()
    };
    for seed in 0..30u64 {
        let pose = Pose::sample(&cfg, &mut ChaCha8Rng::seed_from_u64(seed));
        let body = Body::settle(&BodyShape::default(), &pose, &cfg);
        assert_eq!(body.torso_bend_scale(), 1.0);
        for (i, j) in JOINTS.iter().enumerate() {
            if j.effect == LayoutEffect::InPlane {
                assert_eq!(
                    body.settled_pose().joint_angles_rad[i],
                    pose.joint_angles_rad[i],
                    "{}",
                    j.name
                );
            }
        }
    }
}

#[test]
fn same_seed_gives_bit_identical_bodies_and_points() {
    let cfg = PoseConfig::default();
    let make = |seed: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let shape = BodyShape::sample(&mut rng);
        let pose = Pose::sample(&cfg, &mut rng);
        Body::settle(&shape, &pose, &cfg)
    };
    let bits = |b: &Body| {
        let mut v: Vec<u32> = Vec::new();
        for (_, c) in b.capsules() {
            for p in [c.segment.a, c.segment.b] {
                v.extend(p.to_array().map(f32::to_bits));
            }
            v.push(c.radius.to_bits());
        }
        for p in b.points().positions {
            v.extend(p.to_array().map(f32::to_bits));
        }
        v
    };
    let (a, b, c) = (make(5), make(5), make(6));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.points(), b.points());
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn taller_body_is_longer_and_keeps_the_default_point_counts() {
    let cfg = PoseConfig::default();
    let pose = Pose::nominal(&cfg);
    let short = Body::settle(&BodyShape::default(), &pose, &cfg);
    let tall_shape = BodyShape {
        height_m: 1.85,
        girth_scale: 1.0,
    };
    let tall = Body::settle(&tall_shape, &pose, &cfg);
    let foot_y = |b: &Body| b.capsule(Part::RightFoot).segment.a.y;
    let crown_y = |b: &Body| b.capsule(Part::Head).segment.b.y - b.capsule(Part::Head).radius;
    assert!(
        foot_y(&tall) > foot_y(&short) + 0.08,
        "{} vs {}",
        foot_y(&tall),
        foot_y(&short)
    );
    assert!(crown_y(&tall) < crown_y(&short) - 0.05);
    let (ps, pt) = (short.points(), tall.points());
    assert_eq!(pt.len(), 1775);
    for part in Part::POINT_PARTS {
        assert_eq!(pt.count(part), ps.count(part), "{part}");
    }
}
