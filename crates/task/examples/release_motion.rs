//! What happens after the release, on the nominal pose (lower-legs, seed 1): how far the grasped vertices move in
//! the bed plane during the settle (the springback of a stretched sheet), how far all vertices move, and the edge
//! strain at the release and at the end, over the triangle edges with their flat rest lengths, and the target and
//! non-target points uncovered at the release and at the end: the same measures as bench/peers/common.py
//! `release_motion` and the harnesses' `covered_at_release_points`, for the comparison with PyBullet and MuJoCo
//! (docs/PHYSICS.md, "Agreement with other engines").
//!
//! ```text
//! cargo run --release -p task --example release_motion -- 0,0.476,0,-0.514 [GX,GY,RX,RY ...]
//! ```

use cloth::{ClothState, Vec3};
use human::PointClass;
use task::{Action, Phase, PoseMode, Scene, SceneSpec, TaskConfig, rollout_observed};

/// Mean, 95th percentile and max of (l - l0) / l0 over the unique triangle edges.
fn strain(edges: &[(usize, usize, f32)], p: &[Vec3]) -> (f32, f32, f32) {
    let mut s: Vec<f32> = edges
        .iter()
        .map(|&(a, b, l0)| (p[a] - p[b]).length() / l0 - 1.0)
        .collect();
    s.sort_by(f32::total_cmp);
    let mean = s.iter().sum::<f32>() / s.len() as f32;
    (
        mean,
        s[((s.len() - 1) as f32 * 0.95) as usize],
        s[s.len() - 1],
    )
}

fn main() {
    let config = TaskConfig::default();
    let spec = SceneSpec {
        pose: PoseMode::Nominal,
        ..SceneSpec::new(human::Target::LowerLegs)
    };
    let scene = Scene::build(&config, spec, 1).expect("scene builds");
    let flat = ClothState::placed(
        &scene.mesh,
        Vec3::from(scene.blanket_pose.centre_m),
        scene.blanket_pose.yaw_rad,
    );
    let mut pairs: Vec<(usize, usize)> = scene
        .mesh
        .triangles()
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b) as usize, a.max(b) as usize))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let edges: Vec<(usize, usize, f32)> = pairs
        .into_iter()
        .map(|(a, b)| (a, b, (flat.positions[a] - flat.positions[b]).length()))
        .collect();
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        args.push("0,0.476,0,-0.514".into());
    }
    println!(
        "| action | reward (lower-legs) | anchor motion after release (m) | mean motion (m) | strain at release mean / p95 / max | final | target / non-target uncovered at release | at the end |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    // Target and non-target points covered after the drop that a blanket state leaves bare (the scoring's pruning).
    let uncovered = |vertices: &[Vec3]| {
        let covered = task::coverage::covered_points(
            &scene.points.positions,
            vertices,
            scene.config.reward.cover_radius_m,
        );
        let bare = |class: PointClass| {
            (0..covered.len())
                .filter(|&i| scene.classes[i] == class && scene.covered[i] && !covered[i])
                .count()
        };
        (bare(PointClass::Target), bare(PointClass::NonTarget))
    };
    for a in &args {
        let action: Action = a.parse().expect("an action gx,gy,rx,ry in [-1, 1]");
        let mut at_release: Option<Vec<Vec3>> = None;
        let r = rollout_observed(&scene, &action, |v| {
            if v.phase == Phase::Hold {
                at_release = Some(v.cloth.positions.clone());
            }
        });
        let before = at_release.expect("the rollout holds before it releases");
        let after = &r.cloth.positions;
        let moved = |i: usize| {
            let d = after[i] - before[i];
            (d.x * d.x + d.y * d.y).sqrt()
        };
        let anchor =
            r.anchors.iter().map(|&i| moved(i as usize)).sum::<f32>() / r.anchors.len() as f32;
        let mean = (0..after.len()).map(moved).sum::<f32>() / after.len() as f32;
        let (m0, p0, x0) = strain(&edges, &before);
        let (m1, p1, x1) = strain(&edges, after);
        let (target_at_release, nontarget_at_release) = uncovered(&before);
        let (target_at_end, nontarget_at_end) = uncovered(after);
        println!(
            "| {a} | {:.1} | {anchor:.3} | {mean:.4} | {:.1} / {:.1} / {:.0} % | {:.1} / {:.1} / {:.0} % | {} / {} | {} / {} |",
            r.reward.total,
            100.0 * m0,
            100.0 * p0,
            100.0 * x0,
            100.0 * m1,
            100.0 * p1,
            100.0 * x1,
            target_at_release,
            nontarget_at_release,
            target_at_end,
            nontarget_at_end,
        );
    }
}
