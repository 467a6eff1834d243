//! Criterion benchmark: one substep and one 10 ms step (6 substeps) of the default 40 x 53 sheet lying on a
//! mattress box with a few capsules, for the fast [`Solver`] and the original scalar [`ReferenceSolver`] (same
//! run, so the ratio is measured on the same machine load).

use std::hint::black_box;

use cloth::reference::ReferenceSolver;
use cloth::{
    BoxCollider, Capsule, ClothMesh, ClothParams, ClothState, CollisionWorld, GridSpec, Solver,
    Vec3,
};
use criterion::{Criterion, criterion_group, criterion_main};

fn settled_scene() -> (ClothMesh, ClothState, CollisionWorld, ClothParams) {
    let params = ClothParams::default();
    let mesh = ClothMesh::grid(&GridSpec::default(), &params).expect("default grid");
    let mattress = BoxCollider {
        min: Vec3::new(-0.44, -1.05, 0.43),
        max: Vec3::new(0.44, 1.05, 0.58),
    };
    // A crude supine body: torso, two legs, two arms lying on the mattress.
    let capsules = vec![
        Capsule::new(Vec3::new(0.0, -0.55, 0.70), Vec3::new(0.0, 0.0, 0.70), 0.12),
        Capsule::new(
            Vec3::new(0.10, 0.05, 0.66),
            Vec3::new(0.12, 0.85, 0.64),
            0.07,
        ),
        Capsule::new(
            Vec3::new(-0.10, 0.05, 0.66),
            Vec3::new(-0.12, 0.85, 0.64),
            0.07,
        ),
        Capsule::new(
            Vec3::new(0.22, -0.50, 0.63),
            Vec3::new(0.28, 0.05, 0.625),
            0.045,
        ),
        Capsule::new(
            Vec3::new(-0.22, -0.50, 0.63),
            Vec3::new(-0.28, 0.05, 0.625),
            0.045,
        ),
    ];
    let world = CollisionWorld::new(capsules, vec![mattress], Some(0.0));
    let mut state = ClothState::placed(&mesh, Vec3::new(0.0, 0.2, 1.0), 0.0);
    let mut solver = Solver::new(&mesh);
    for _ in 0..100 {
        solver
            .step(&mesh, &mut state, &world, &params, None, 0.01, 6)
            .expect("drop does not diverge");
    }
    (mesh, state, world, params)
}

fn bench_step(c: &mut Criterion) {
    let (mesh, state, world, params) = settled_scene();
    let mut solver = Solver::new(&mesh);
    let mut s = state.clone();
    c.bench_function("one substep (1.67 ms) of the 40x53 sheet", |b| {
        b.iter(|| {
            solver
                .step(
                    &mesh,
                    &mut s,
                    &world,
                    &params,
                    None,
                    black_box(0.01 / 6.0),
                    1,
                )
                .expect("no divergence")
        })
    });
    let mut s = state.clone();
    c.bench_function("one 10 ms step (6 substeps) of the 40x53 sheet", |b| {
        b.iter(|| {
            solver
                .step(&mesh, &mut s, &world, &params, None, black_box(0.01), 6)
                .expect("no divergence")
        })
    });
    let mut reference = ReferenceSolver::new(&mesh);
    let mut s = state.clone();
    c.bench_function("reference: one substep (1.67 ms) of the 40x53 sheet", |b| {
        b.iter(|| {
            reference
                .step(
                    &mesh,
                    &mut s,
                    &world,
                    &params,
                    None,
                    black_box(0.01 / 6.0),
                    1,
                )
                .expect("no divergence")
        })
    });
    let mut s = state.clone();
    c.bench_function(
        "reference: one 10 ms step (6 substeps) of the 40x53 sheet",
        |b| {
            b.iter(|| {
                reference
                    .step(&mesh, &mut s, &world, &params, None, black_box(0.01), 6)
                    .expect("no divergence")
            })
        },
    );
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
