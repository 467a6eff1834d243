//! The opt-in action spaces against the pull they generalise (docs/ACTIONS.md): a via point that adds no path
//! leaves the pull's bits unchanged, and the second of two pulls is a pull on the blanket the first left.

use human::Target;
use task::{Action, ActionSpace, GraspRule, Rollout, Scene, SceneSpec, TaskConfig, rollout};

fn scene(config: &TaskConfig) -> Scene {
    Scene::build(config, SceneSpec::new(Target::LowerLegs), 1).expect("scene builds")
}

/// Every position and velocity bit, the reward and the step counts agree.
fn assert_same_bits(a: &Rollout, b: &Rollout) {
    assert_eq!(a.cloth.positions, b.cloth.positions);
    assert_eq!(a.cloth.velocities, b.cloth.velocities);
    assert_eq!(a.reward, b.reward);
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.outcome, b.outcome);
}

const PULL: [f32; 4] = [0.0, 0.476, 0.0, -0.514];

#[test]
fn via_point_at_the_release_point_equals_the_pull() {
    // The first segment is the pull's whole move and the second has no length, so not one step differs.
    let s = scene(&TaskConfig::default());
    let pull = rollout(&s, &Action::new(PULL).unwrap());
    let [gx, gy, rx, ry] = PULL;
    let via = Action::in_space(ActionSpace::ViaPoint, &[gx, gy, rx, ry, rx, ry]).unwrap();
    let r = rollout(&s, &via);
    assert_same_bits(&r, &pull);
    assert_eq!(r.pulls[0].via_m, Some(pull.release_m));
}

#[test]
fn via_point_through_its_grasp_point_equals_the_pull_under_the_pinch() {
    // A pinch starts at the commanded grasp point, so a via point there adds a segment of no length. (Under the
    // reference rule the pull starts at the nearest vertex, up to 2.8 cm away, and the detour is not empty.)
    let mut config = TaskConfig::default();
    config.rollout.grasp = GraspRule::Pinch;
    let s = scene(&config);
    let pull = rollout(&s, &Action::new(PULL).unwrap());
    assert_eq!(pull.grasped_vertex_m, pull.grasp_m);
    let [gx, gy, rx, ry] = PULL;
    let via = Action::in_space(ActionSpace::ViaPoint, &[gx, gy, gx, gy, rx, ry]).unwrap();
    assert_same_bits(&rollout(&s, &via), &pull);
}

#[test]
fn a_via_point_beyond_the_release_point_lengthens_the_move_and_the_path() {
    let s = scene(&TaskConfig::default());
    let pull = rollout(&s, &Action::new(PULL).unwrap());
    let [gx, gy, rx, ry] = PULL;
    // 22 cm to the side and 0.5 m past the release point, then back: the move runs at 5 mm per step along each
    // segment's dominant axis (y here), so it takes about (1.55 + 0.51) / 1.04 times the pull's steps.
    let via = Action::in_space(ActionSpace::ViaPoint, &[gx, gy, 0.5, -1.0, rx, ry]).unwrap();
    let r = rollout(&s, &via);
    assert!(
        r.steps.r#move > pull.steps.r#move * 3 / 2,
        "{} vs {}",
        r.steps.r#move,
        pull.steps.r#move
    );
    assert_eq!(r.steps.lift, pull.steps.lift);
    // The triangle inequality: through a point off the segment the path is longer than the segment.
    let from = r.grasped_vertex_m;
    assert!(r.pulls[0].path_length_m(from) > pull.pulls[0].path_length_m(from));
}

#[test]
fn two_pulls_second_pull_starts_from_the_first_pulls_blanket() {
    let s = scene(&TaskConfig::default());
    let second = [0.3, -0.2, -0.6, 0.7];
    let mut unit = PULL.to_vec();
    unit.extend(second);
    let two = rollout(&s, &Action::in_space(ActionSpace::TwoPulls, &unit).unwrap());
    let first = rollout(&s, &Action::new(PULL).unwrap());
    let after_first = Scene {
        cloth: first.cloth.clone(),
        ..s.clone()
    };
    let then = rollout(&after_first, &Action::new(second).unwrap());
    assert_eq!(two.pulls.len(), 2);
    assert_eq!(two.cloth.positions, then.cloth.positions);
    assert_eq!(two.cloth.velocities, then.cloth.velocities);
    assert_eq!(two.pulls[1].anchors, then.anchors);
    assert_eq!(two.pulls[0].anchors, first.anchors);
    assert_eq!(two.steps.total(), first.steps.total() + then.steps.total());
    // Scored on the final state: the counts are the second pull's (against the same settled scene).
    assert_eq!(two.counts, then.counts);
    assert_eq!(two.metrics, then.metrics);
}

#[test]
fn two_pulls_are_penalised_for_their_summed_length() {
    let s = scene(&TaskConfig::default());
    // Each pull is 1.05 m (the full y half-length); together they pass the 1.5 m limit, neither alone does.
    let unit = [0.0, 0.5, 0.0, -0.5, 0.2, 0.5, 0.2, -0.5];
    let two = rollout(&s, &Action::in_space(ActionSpace::TwoPulls, &unit).unwrap());
    let lengths: Vec<f32> = two
        .pulls
        .iter()
        .map(|p| p.path_length_m(p.grasped_vertex_m))
        .collect();
    assert!(lengths.iter().all(|&l| l < s.config.reward.max_pull_m));
    assert!(lengths.iter().sum::<f32>() >= s.config.reward.max_pull_m);
    assert_eq!(two.reward.distance, -s.config.reward.distance_penalty);
}
