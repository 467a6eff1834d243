//! Bit-level fingerprint of the simulator: builds a few scenes (random pose, varied blanket, varied body) and runs
//! a few rollouts from each, then prints an FNV-1a hash of every settled blanket and every final blanket state (and,
//! on stderr, which SIMD width the solver dispatched to). Run it before and after a change that is meant to be a
//! pure optimisation: the lines must be identical. Under `valgrind --tool=none` the solver runs its AVX2 copies
//! (valgrind does not emulate AVX-512), which checks a second width on the same machine.
//!
//! ```text
//! cargo run --release -p task --example fingerprint > before.txt
//! # change the solver
//! cargo run --release -p task --example fingerprint > after.txt && diff before.txt after.txt
//! ```

use cloth::ClothState;
use human::Target;
use task::{Action, PoseMode, Scene, SceneSpec, TaskConfig, rollout};

/// FNV-1a over the bits of every position and velocity.
fn hash(cloth: &ClothState) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let words = cloth
        .positions
        .iter()
        .chain(&cloth.velocities)
        .flat_map(|v| v.to_array());
    for x in words {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

fn main() {
    eprintln!("SIMD: {}", cloth::simd_target());
    let config = TaskConfig::default();
    let specs = [
        (Target::LowerLegs, PoseMode::Nominal, false, false, 1),
        (Target::RightLowerLeg, PoseMode::Random, false, false, 21),
        (Target::LowerBody, PoseMode::Random, true, false, 22),
        (Target::UpperBody, PoseMode::Random, false, true, 23),
    ];
    let actions = [
        [0.0, 0.476, 0.0, -0.514],
        [0.3, -0.2, -0.6, 0.7],
        [-0.8, 0.9, 0.9, -0.9],
    ];
    for (target, pose, vary_blanket, vary_body, seed) in specs {
        let spec = SceneSpec {
            target,
            pose,
            vary_blanket,
            vary_body,
        };
        let scene = Scene::build(&config, spec, seed).expect("scene builds");
        println!(
            "scene {target:?} seed {seed}: {} steps, {:016x}",
            scene.drop_steps,
            hash(&scene.cloth)
        );
        for a in actions {
            let r = rollout(&scene, &Action::new(a).expect("in range"));
            println!(
                "  action {a:?}: {:?} reward {} state {:016x}",
                r.outcome,
                r.reward.total,
                hash(&r.cloth)
            );
        }
    }
}
