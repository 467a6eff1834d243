//! The blanket drop covers everything but the head and neck (paper section III-A).

use bedding_tests::scene;
use human::Target;

#[test]
fn drop_covers_the_body_and_leaves_the_head_bare_over_20_poses() {
    let scenes: Vec<_> = (0..20u64)
        .map(|seed| scene(Target::EntireBody, 1000 + seed))
        .collect();
    let nonhead: Vec<f32> = scenes
        .iter()
        .map(|s| s.nonhead_covered_fraction())
        .collect();
    let head: Vec<f32> = scenes.iter().map(|s| s.head_uncovered_fraction()).collect();
    let mean_nonhead = nonhead.iter().sum::<f32>() / nonhead.len() as f32;
    let mean_head = head.iter().sum::<f32>() / head.len() as f32;
    println!("non-head covered per pose: {nonhead:?}");
    println!("head uncovered per pose: {head:?}");
    println!("mean non-head covered {mean_nonhead:.4}, mean head uncovered {mean_head:.4}");
    assert!(mean_nonhead >= 0.99, "non-head covered {mean_nonhead}");
    assert!(mean_head >= 0.80, "head uncovered {mean_head}");
    let worst = nonhead.iter().cloned().fold(1.0f32, f32::min);
    assert!(
        worst >= 0.97,
        "worst pose covers only {worst} of the non-head points"
    );
}

#[test]
fn drop_settles() {
    for seed in [5u64, 6, 7] {
        let s = scene(Target::LowerLegs, seed);
        let rms = task::rms_speed_m_s(&s.cloth);
        println!(
            "seed {seed}: drop took {} steps, RMS speed {rms:.4} m/s, max speed {:.3} m/s, KE {:.2e} J",
            s.drop_steps,
            s.cloth.max_speed_m_s(),
            s.cloth.kinetic_energy_j(&s.mesh)
        );
        assert!(
            rms < s.config.blanket.settled_rms_speed_m_s,
            "seed {seed}: still moving, RMS {rms}"
        );
    }
}
