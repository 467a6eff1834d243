//! Tests of the [`CollisionWorld`](super::CollisionWorld) as a whole: the broad phase against testing every
//! capsule, the penetration depth, and the SIMD passes against the per-vertex projections, bit for bit.

use parry3d::shape::Capsule;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::scalar::{resolve_capsule, resolve_sphere};
use super::simd::BLOCK;
use super::test_support::{mattress, random_vec};
use super::*;

#[test]
fn broad_phase_finds_the_same_contacts_as_testing_every_capsule() {
    // Tilted, overlapping capsules of body-like sizes, and points both anywhere and in the 4 cm shell around a
    // random capsule's reach (where the cells' z bounds and the bounding-box reject decide, and where a push
    // into a neighbouring capsule starts a chain), under-bulges included; at the solver's margin and at the
    // largest margin the broad phase takes.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let capsules: Vec<Capsule> = (0..15)
        .map(|_| {
            let a = Vec3::new(
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.9..0.9),
                rng.random_range(0.62..0.72),
            );
            let b = a + Vec3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.08..0.08),
            );
            Capsule::new(a, b, rng.random_range(0.03..0.1))
        })
        .collect();
    let world = CollisionWorld::new(capsules.clone(), vec![], None);
    let mut contacts = 0;
    for k in 0..40_000 {
        let p0 = if k % 2 == 0 {
            Vec3::new(
                rng.random_range(-0.7..0.7),
                rng.random_range(-1.3..1.3),
                rng.random_range(0.5..0.9),
            )
        } else {
            let c = &capsules[rng.random_range(0..capsules.len())];
            let axis = c.segment.a + (c.segment.b - c.segment.a) * rng.random_range(0.0..1.0);
            let dir = random_vec(&mut rng, 1.0).try_normalize().unwrap_or(Vec3::Z);
            axis + dir * (c.radius + rng.random_range(-0.02..0.02))
        };
        for margin in [0.006, BROAD_PHASE_SLACK_M] {
            let mut with_grid = p0;
            contacts += world.resolve_static(&mut with_grid, p0, margin, 0.5);
            let mut brute = p0;
            for c in &world.capsule_data {
                resolve_capsule(c, &mut brute, p0, margin, 0.5);
            }
            assert_eq!(
                with_grid.to_array().map(f32::to_bits),
                brute.to_array().map(f32::to_bits),
                "at {p0}, margin {margin}"
            );
        }
    }
    assert!(contacts > 10_000, "only {contacts} contacts");
}

#[test]
fn penetration_depth_measures_the_true_surfaces() {
    let cap = Capsule::new(Vec3::new(0.0, -0.2, 0.7), Vec3::new(0.0, 0.2, 0.7), 0.05);
    let world = CollisionWorld::new(vec![cap], vec![mattress()], Some(0.0));
    assert!((world.penetration_depth_m(Vec3::new(0.0, 0.0, 0.72)) - 0.03).abs() < 1e-6);
    assert!((world.penetration_depth_m(Vec3::new(0.0, 0.5, 0.57)) - 0.01).abs() < 1e-6);
    assert!((world.penetration_depth_m(Vec3::new(2.0, 0.0, -0.004)) - 0.004).abs() < 1e-6);
    assert_eq!(
        world.penetration_depth_m(Vec3::new(0.0, 0.0, 0.5801 + 0.0)),
        0.0
    );
    assert_eq!(world.penetration_depth_m(Vec3::new(0.0, 0.0, 0.76)), 0.0);
}

#[test]
fn simd_collision_passes_are_bit_identical_to_the_per_vertex_projections() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let capsules: Vec<Capsule> = (0..12)
        .map(|_| {
            let a = Vec3::new(
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.9..0.9),
                0.66,
            );
            let b = a + Vec3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.3..0.3),
                0.02,
            );
            Capsule::new(a, b, rng.random_range(0.03..0.1))
        })
        .collect();
    let incline = Plane::new(Vec3::new(0.3, 0.0, 1.0), Vec3::new(0.0, 0.0, 0.2));
    let world =
        CollisionWorld::new(capsules, vec![mattress()], Some(0.0)).with_planes(vec![incline]);
    let sphere = SphereMotion {
        centre_prev: Vec3::new(0.1, 0.2, 0.62),
        centre: Vec3::new(0.11, 0.19, 0.64),
        radius_m: 0.05,
    };
    // 1001 vertices (not a multiple of the block size): near the mattress top, its sides, the capsules, the
    // floor, the incline and the sphere; some start inside; every 7th is kinematic.
    let n = 1001;
    let (mut x, mut prev) = (Coords::default(), Coords::default());
    x.resize(n);
    prev.resize(n);
    let mut w = vec![20.0f32; n];
    for i in 0..n {
        let p = match i % 4 {
            0 => Vec3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-1.1..1.1),
                rng.random_range(0.55..0.62),
            ),
            1 => Vec3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.6..0.8),
            ),
            2 => Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.2..1.2),
                rng.random_range(-0.01..0.5),
            ),
            _ => sphere.centre + random_vec(&mut rng, 0.07),
        };
        let q = p + random_vec(&mut rng, 0.02);
        x.set(i, q);
        prev.set(i, p);
        if i % 7 == 0 {
            w[i] = 0.0;
        }
    }
    let (margin, mu) = (0.006, 0.5);
    let contacts = resolve_all_checked(&world, &mut x, &prev, &w, margin, mu, Some(sphere));
    assert!(
        contacts > 300,
        "only {contacts} contacts: the test does not exercise the passes"
    );
}

#[test]
fn box_pass_matches_the_scalar_projection_for_edge_and_corner_entries() {
    // Block 0: every vertex enters through one face (the entry parameters are never compared); block 1: one
    // vertex enters over an edge and one over a corner (they are); block 2: no vertex is inside.
    let world = CollisionWorld::new(vec![], vec![mattress()], None);
    let b = mattress();
    let n = 3 * BLOCK;
    let (mut x, mut prev) = (Coords::default(), Coords::default());
    x.resize(n);
    prev.resize(n);
    let w = vec![20.0f32; n];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for i in 0..n {
        let inside = Vec3::new(
            rng.random_range(b.min.x + 0.01..b.max.x - 0.01),
            rng.random_range(b.min.y + 0.01..b.max.y - 0.01),
            b.max.z - rng.random_range(0.0..0.004),
        );
        let (p, q) = match (i / BLOCK, i % BLOCK) {
            (1, 3) => {
                // Over the top-right edge: from above and beside the mattress.
                let p = Vec3::new(b.max.x - 0.002, inside.y, b.max.z - 0.001);
                (p, p + Vec3::new(0.02, 0.0, 0.015))
            }
            (1, 7) => {
                // Over the top corner.
                let p = Vec3::new(b.max.x - 0.001, b.max.y - 0.002, b.max.z - 0.003);
                (p, p + Vec3::new(0.01, 0.02, 0.01))
            }
            (2, _) => (inside + Vec3::Z, inside + Vec3::new(0.0, 0.0, 1.01)),
            _ => (
                inside,
                inside + Vec3::new(0.0, 0.0, rng.random_range(0.007..0.02)),
            ),
        };
        x.set(i, p);
        prev.set(i, q);
    }
    let (margin, mu) = (0.006, 0.5);
    let contacts = resolve_all_checked(&world, &mut x, &prev, &w, margin, mu, None);
    assert_eq!(contacts as usize, 2 * BLOCK);
    // The corner vertex left through the face it crossed last, y (entry parameters x 0.3, y 0.6, z 0.1); without
    // the parameters the first axis, x, would have been taken.
    assert!(x.get(BLOCK + 7).y > b.max.y);
    assert!(x.get(BLOCK + 7).x < b.max.x + margin);
}

/// Runs [`CollisionWorld::resolve_all`] on `x` and asserts that every vertex and the contact count equal the
/// scalar path ([`CollisionWorld::resolve_static`], then the sphere) bit for bit; returns the contacts.
fn resolve_all_checked(
    world: &CollisionWorld,
    x: &mut Coords,
    prev: &Coords,
    w: &[f32],
    margin: f32,
    mu: f32,
    sphere: Option<SphereMotion>,
) -> u32 {
    let n = w.len();
    let mut expected = x.clone();
    let mut expected_contacts = 0;
    for i in (0..n).filter(|&i| w[i] > 0.0) {
        let mut p = expected.get(i);
        expected_contacts += world.resolve_static(&mut p, prev.get(i), margin, mu);
        if let Some(s) = sphere {
            expected_contacts += resolve_sphere(
                s.centre_prev,
                s.centre,
                s.radius_m,
                &mut p,
                prev.get(i),
                margin,
                mu,
            ) as u32;
        }
        expected.set(i, p);
    }
    let mut spare = Coords::default();
    spare.resize(n);
    let contacts = world.resolve_all(
        x,
        &mut spare,
        &mut CapsuleScratch::default(),
        prev,
        w,
        margin,
        mu,
        sphere,
    );
    assert_eq!(contacts, expected_contacts);
    for i in 0..n {
        assert_eq!(
            x.get(i).to_array().map(f32::to_bits),
            expected.get(i).to_array().map(f32::to_bits),
            "vertex {i}"
        );
    }
    contacts
}
