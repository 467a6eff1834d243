//! Looks inside one rollout that diverged: where the grasped vertices and the fastest vertex are at each of the
//! last control steps, how deep each vertex sits inside the static colliders, and at which substep count the
//! rollout completes.
//!
//! ```text
//! cargo run --release -p task --example divergence_probe -- SEED TARGET VARY_BLANKET VARY_BODY GX,GY,RX,RY
//! ```
//!
//! SEED is an evaluation episode's `pose_seed`, VARY_BLANKET and VARY_BODY are `true` or `false`, TARGET a name.

use task::{Action, Phase, Scene, SceneSpec, TaskConfig, rollout_observed};

fn usage() -> ! {
    eprintln!("usage: divergence_probe SEED TARGET VARY_BLANKET VARY_BODY GX,GY,RX,RY");
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 6 {
        usage()
    }
    let seed: u64 = args[1].parse().unwrap_or_else(|_| usage());
    let target: human::Target = args[2].parse().unwrap_or_else(|_| usage());
    let vary_blanket: bool = args[3].parse().unwrap_or_else(|_| usage());
    let vary_body: bool = args[4].parse().unwrap_or_else(|_| usage());
    let numbers: Vec<f32> = args[5]
        .split(',')
        .map(|s| s.parse().unwrap_or_else(|_| usage()))
        .collect();
    let action = Action::new(numbers.try_into().unwrap_or_else(|_| usage())).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let spec = SceneSpec {
        vary_blanket,
        vary_body,
        ..SceneSpec::new(target)
    };
    let config = TaskConfig::default();
    let scene = Scene::build(&config, spec, seed).expect("scene builds");
    let mut views = Vec::new();
    let r = rollout_observed(&scene, &action, |v| {
        let fastest = (0..v.cloth.velocities.len())
            .max_by(|&a, &b| {
                v.cloth.velocities[a]
                    .length()
                    .total_cmp(&v.cloth.velocities[b].length())
            })
            .unwrap_or(0);
        let deepest = (0..v.cloth.positions.len())
            .map(|i| (i, scene.world.penetration_depth_m(v.cloth.positions[i])))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        views.push((
            v.phase,
            v.step,
            v.gripper.centre,
            fastest,
            v.cloth.velocities[fastest].length(),
            v.cloth.positions[fastest],
            deepest,
        ));
    });
    println!(
        "grasp {:?} nearest vertex {:.4} m, anchors {:?}, steps {:?}, outcome {:?}",
        r.grasp_m, r.nearest_vertex_m, r.anchors, r.steps, r.outcome
    );
    println!(
        "mattress top {:.3} m; grasped vertices at the start:",
        config.bed.top_z_m
    );
    let first = scene.cloth.positions[r.anchors[0] as usize];
    for &a in &r.anchors {
        let p = scene.cloth.positions[a as usize];
        println!(
            "  vertex {a}: {p:.3}, offset from the gripper {:.3}",
            p - first
        );
    }
    for &(phase, step, centre, fastest, speed, at, (deep_i, depth)) in
        views.iter().rev().take(8).rev()
    {
        println!(
            "{phase:?} step {step}: gripper {centre:.3}, fastest vertex {fastest} {speed:.2} m/s at {at:.3}, deepest vertex {deep_i} {:.1} mm",
            depth * 1e3
        );
    }
    if let Some(hold_end) = views.iter().rev().find(|v| v.0 == Phase::Hold) {
        println!("end of hold: gripper {:.3}", hold_end.2);
    }
    for substeps in [4u32, 6, 8, 12, 16] {
        let mut s = scene.clone();
        s.config.physics.substeps = substeps;
        let r = task::rollout(&s, &action);
        println!(
            "{substeps} substeps: {:?}, reward {:.1}",
            r.outcome, r.reward.total
        );
    }
}
