//! The fast coloured SIMD solver against the original scalar solver ([`cloth::reference::ReferenceSolver`]): same
//! physics, different Gauss-Seidel order, so the states agree to within the reordering effect.

use cloth::reference::ReferenceSolver;
use cloth::{
    BoxCollider, Capsule, ClothMesh, ClothParams, ClothState, CollisionWorld, GridSpec, Gripper,
    Solver, Vec3,
};

fn max_diff_m(a: &ClothState, b: &ClothState) -> f32 {
    a.positions
        .iter()
        .zip(&b.positions)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f32::max)
}

fn bed_scene() -> (ClothMesh, CollisionWorld, ClothParams) {
    let params = ClothParams::default();
    let mesh = ClothMesh::grid(&GridSpec::default(), &params).unwrap();
    let mattress = BoxCollider {
        min: Vec3::new(-0.44, -1.05, 0.43),
        max: Vec3::new(0.44, 1.05, 0.58),
    };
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
    ];
    (
        mesh,
        CollisionWorld::new(capsules, vec![mattress], Some(0.0)),
        params,
    )
}

fn mean_z_m(s: &ClothState) -> f32 {
    s.positions.iter().map(|p| p.z).sum::<f32>() / s.positions.len() as f32
}

#[test]
fn with_only_stretch_active_the_fast_solver_follows_the_reference_to_the_chaos_floor() {
    // Shear and bending switched off (alpha = 1e6 m/N). The stretch colours are the reference's own order, so the
    // two solvers differ only by f32 rounding (per-family rest lengths), which a 1 um perturbation of the
    // reference itself amplifies to ~2e-5 m over this drop (measured); a wrong stencil would be centimetres off.
    let (mesh, world, mut params) = bed_scene();
    params.shear_compliance_m_per_n = 1e6;
    params.bend_compliance_m_per_n = 1e6;
    let start = ClothState::placed(&mesh, Vec3::new(0.0, 0.2, 0.9), 0.0);
    let (mut fast, mut reference) = (start.clone(), start);
    let (mut fs, mut rs) = (Solver::new(&mesh), ReferenceSolver::new(&mesh));
    for _ in 0..40 {
        fs.step(&mesh, &mut fast, &world, &params, None, 0.01, 6)
            .unwrap();
        rs.step(&mesh, &mut reference, &world, &params, None, 0.01, 6)
            .unwrap();
    }
    let diff = max_diff_m(&fast, &reference);
    eprintln!("stretch only: fast vs reference {diff:e} m after a 0.4 s drop");
    assert!(diff < 1e-4, "{diff} m apart");
}

#[test]
fn drop_grasp_and_lift_on_the_bed_agree_with_the_reference_as_a_whole() {
    let (mesh, world, params) = bed_scene();
    let start = ClothState::placed(&mesh, Vec3::new(0.0, 0.2, 0.9), 0.0);
    let (mut fast, mut reference) = (start.clone(), start);
    let (mut fs, mut rs) = (Solver::new(&mesh), ReferenceSolver::new(&mesh));
    for _ in 0..40 {
        fs.step(&mesh, &mut fast, &world, &params, None, 0.01, 6)
            .unwrap();
        rs.step(&mesh, &mut reference, &world, &params, None, 0.01, 6)
            .unwrap();
    }
    let after_drop = max_diff_m(&fast, &reference);
    // Grasp the same 4 vertices in both and lift by 10 cm.
    let anchors = Gripper::nearest_vertices_xy(&reference, Vec3::new(0.3, 0.4, 0.0), 4);
    let mut gf = Gripper::new(reference.positions[anchors[0] as usize], 0.025);
    gf.attach(&reference, &anchors);
    let mut gr = gf.clone();
    gf.attach(&fast, &anchors);
    for _ in 0..20 {
        let tf = gf.centre + Vec3::new(0.0, 0.0, 0.005);
        let tr = gr.centre + Vec3::new(0.0, 0.0, 0.005);
        fs.step(
            &mesh,
            &mut fast,
            &world,
            &params,
            Some((&mut gf, tf)),
            0.01,
            6,
        )
        .unwrap();
        rs.step(
            &mesh,
            &mut reference,
            &world,
            &params,
            Some((&mut gr, tr)),
            0.01,
            6,
        )
        .unwrap();
    }
    let after_lift = max_diff_m(&fast, &reference);
    let (zf, zr) = (mean_z_m(&fast), mean_z_m(&reference));
    let (sf, sr) = (
        mesh.max_edge_strain(&fast),
        mesh.max_edge_strain(&reference),
    );
    let lift_f = fast.positions[anchors[0] as usize].z - zf;
    let lift_r = reference.positions[anchors[0] as usize].z - zr;
    eprintln!(
        "fast vs reference: {after_drop:e} m after a 0.4 s drop, {after_lift:e} m after a 0.2 s lift; \
         mean z {zf} / {zr} m, max strain {sf} / {sr}, anchor above mean {lift_f} / {lift_r} m"
    );
    // With shear and bending on, one Gauss-Seidel pass is far from converged for the stiff bending family
    // (alpha / h^2 ~ 36 1/kg against w ~ 3300 1/kg), so the colour order moves individual vertices by centimetres
    // where the sheet buckles over the body (measured ~3-4 cm). The sheet as a whole must be the same.
    assert!((zf - zr).abs() < 2e-3, "mean height {zf} vs {zr} m");
    assert!((sf - sr).abs() < 0.25 * sr, "max strain {sf} vs {sr}");
    assert!(
        (lift_f - lift_r).abs() < 5e-3,
        "anchor lift {lift_f} vs {lift_r} m"
    );
    assert!(after_lift < 0.1, "{after_lift} m apart after the lift");
}
