//! The pictures and plots of a reproduction run, drawn through `viz`: the data `viz` takes from a collection
//! file and an evaluation report, the before/after picture of a typical rollout, and the summary bars of every
//! target.

use std::path::Path;

use anyhow::{Context, Result};
use human::Target;
use task::{Action, Outcome, Rollout, Scene, SceneSpec, rollout};
use viz::plot::figures::{BarGroup, CollectPoint, Collection, Evaluation, PALETTE, grouped_bars};
use viz::plot::{Figure, render_png};
use viz::render::{PointState, RolloutPicture, render_rollout_png, render_rollout_rgb};
use viz::replay::point_state;

use crate::config::Config;
use crate::dataset::{Header, RolloutRecord};
use crate::evaluate::{Episode, EvalReport, EvalSummary};
use crate::pipeline::budget::Budget;
use crate::pipeline::paper::{paper_ppo_row, paper_row};
use crate::pipeline::results::{EvalStats, TargetResult, ppo_of};

/// Draws `figure` into the PNG file `path`.
pub fn write_figure(path: &Path, figure: &Figure) -> Result<()> {
    let png = render_png(figure).with_context(|| format!("drawing {}", path.display()))?;
    crate::io::write_file(path, &png)
}

/// The reward threshold of a collection: its header's configuration's `collect.reward_threshold` (the default
/// when the stored configuration does not parse).
pub fn reward_threshold(header: &Header) -> f64 {
    let config: Config = serde_json::from_value(header.config.clone()).unwrap_or_default();
    f64::from(config.collect.reward_threshold)
}

/// A collection as the collection figure needs it.
pub fn collection(header: &Header, records: &[RolloutRecord]) -> Collection {
    Collection {
        target: header.target.to_string(),
        seed: header.seed,
        reward_threshold: reward_threshold(header),
        rollouts: records
            .iter()
            .map(|r| CollectPoint {
                pose: r.pose,
                evaluation: r.evaluation,
                reward: r.reward.total,
            })
            .collect(),
    }
}

/// An evaluation as the evaluation figure needs it.
pub fn evaluation(summary: &EvalSummary, episodes: &[Episode]) -> Evaluation {
    Evaluation {
        policy: summary.policy.clone(),
        target: summary.target.to_string(),
        episodes: summary.episodes,
        seed: summary.seed,
        vary_blanket: summary.vary_blanket,
        vary_body: summary.vary_body,
        mean_f1: summary.mean_f1,
        mean_reward: summary.mean_reward,
        std_reward: summary.std_reward,
        diverged: summary.diverged,
        clipped: summary.clipped,
        f1: episodes.iter().map(|e| f64::from(e.metrics.f1)).collect(),
        rewards: episodes.iter().map(|e| f64::from(e.reward.total)).collect(),
    }
}

/// The before/after picture of a rollout as PNG bytes (`bedding sim --png`); with no rollout (after a reset), both
/// halves show the settled scene and the caption says so.
pub fn rollout_picture_png(scene: &Scene, rollout: Option<&Rollout>) -> Result<Vec<u8>> {
    with_rollout_picture(scene, rollout, render_rollout_png).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The same picture as [`rollout_picture_png`], as `(height, width, rgb)` row-major bytes (the Python `render()`).
pub fn rollout_picture_rgb(
    scene: &Scene,
    rollout: Option<&Rollout>,
) -> Result<(usize, usize, Vec<u8>)> {
    with_rollout_picture(scene, rollout, render_rollout_rgb).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Lays out the picture data of a scene and (optionally) its rollout, and hands it to `render`.
fn with_rollout_picture<T>(
    scene: &Scene,
    rollout: Option<&Rollout>,
    render: impl FnOnce(&RolloutPicture) -> T,
) -> T {
    let before: Vec<[f32; 3]> = scene.cloth.positions.iter().map(|p| p.to_array()).collect();
    let after: Vec<[f32; 3]> = match rollout {
        Some(r) => r.cloth.positions.iter().map(|p| p.to_array()).collect(),
        None => before.clone(),
    };
    let capsules: Vec<([f32; 3], [f32; 3], f32)> = scene
        .body
        .capsules()
        .iter()
        .map(|(_, c)| (c.segment.a.to_array(), c.segment.b.to_array(), c.radius))
        .collect();
    let points: Vec<[f32; 3]> = scene
        .points
        .positions
        .iter()
        .map(|p| p.to_array())
        .collect();
    let states = |covered: &[bool]| -> Vec<PointState> {
        scene
            .classes
            .iter()
            .zip(covered)
            .map(|(&c, &v)| point_state(c, v))
            .collect()
    };
    let states_before = states(&scene.covered);
    let states_after = states(rollout.map_or(&scene.covered, |r| &r.covered));
    let (grasp_m, release_m, title, caption) = match rollout {
        Some(r) => (
            r.grasped_vertex_m,
            r.release_m,
            format!(
                "target: {}   seed {}   action {}",
                scene.spec.target, scene.seed, r.action
            ),
            format!(
                "reward {:.1} (target {:+.1}, non-target {:+.1}, head {:+.1}, distance {:+.1})   F1 {:.2}{}",
                r.reward.total,
                r.reward.uncover_target,
                r.reward.uncover_nontarget,
                r.reward.cover_head,
                r.reward.distance,
                r.metrics.f1,
                if matches!(r.outcome, Outcome::Completed) {
                    ""
                } else {
                    "   DIVERGED"
                }
            ),
        ),
        None => (
            [0.0, 0.0],
            [0.0, 0.0],
            format!(
                "target: {}   seed {}   no action yet",
                scene.spec.target, scene.seed
            ),
            "the settled scene (reset); step() takes the action".to_string(),
        ),
    };
    let bed = &scene.config.bed;
    render(&RolloutPicture {
        bed_half_extent_m: [bed.half_width_m, bed.half_length_m],
        mattress_top_z_m: bed.top_z_m,
        triangles: scene.mesh.triangles(),
        blanket_before: &before,
        blanket_after: &after,
        body_capsules: &capsules,
        points: &points,
        states_before: &states_before,
        states_after: &states_after,
        grasp_m,
        release_m,
        via_m: rollout.and_then(|r| r.pulls[0].via_m),
        second_pull_m: rollout
            .and_then(|r| r.pulls.get(1))
            .map(|p| [p.grasped_vertex_m, p.release_m]),
        title,
        caption,
    })
}

/// The episode of median reward (the lower median), as a typical rollout.
pub fn median_episode(report: &EvalReport) -> Option<&Episode> {
    let mut order: Vec<&Episode> = report.episodes.iter().collect();
    order.sort_by(|a, b| {
        a.reward
            .total
            .total_cmp(&b.reward.total)
            .then(a.episode.cmp(&b.episode))
    });
    order.get(order.len().saturating_sub(1) / 2).copied()
}

/// Re-simulates an evaluation episode (same scene seed, same action) and renders its before/after picture.
pub fn picture_of(config: &Config, target: Target, episode: &Episode) -> Result<Vec<u8>> {
    let scene = Scene::build(&config.task(), SceneSpec::new(target), episode.pose_seed)?;
    let action = Action::try_from(episode.action.clone()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let r = rollout(&scene, &action);
    rollout_picture_png(&scene, Some(&r))
}

/// Colour of the paper's PPO bars: a lighter grey than its supervised bars (`PALETTE[7]`).
const PAPER_PPO_COLOR: [u8; 3] = [190, 190, 190];

/// F1 and reward per target as grouped bars: the paper's supervised policy, ours in three conditions, the paper's
/// PPO and ours per preset (original conditions), random and oracle.
pub fn summary_figure(results: &[TargetResult], budget: &Budget) -> Figure {
    let names: Vec<String> = results.iter().map(|r| r.target.to_string()).collect();
    let groups = |f: &dyn Fn(&EvalStats) -> f64, paper: &dyn Fn((f64, f64, f64)) -> f64| {
        let mut ppo = Vec::new();
        if !budget.ppo_presets.is_empty() {
            ppo.push(BarGroup {
                label: "paper PPO".into(),
                color: PAPER_PPO_COLOR,
                values: results
                    .iter()
                    .map(|r| paper_ppo_row(r.target).map(paper))
                    .collect(),
            });
        }
        for (i, &p) in budget.ppo_presets.iter().enumerate() {
            ppo.push(BarGroup {
                label: format!("PPO {p}"),
                color: PALETTE[5 + i % 2],
                values: results
                    .iter()
                    .map(|r| ppo_of(r, p).and_then(|x| x.original.as_ref()).map(f))
                    .collect(),
            });
        }
        let mut groups = vec![
            BarGroup {
                label: "paper supervised".into(),
                color: PALETTE[7],
                values: results
                    .iter()
                    .map(|r| paper_row(r.target).map(paper))
                    .collect(),
            },
            BarGroup {
                label: "supervised".into(),
                color: PALETTE[0],
                values: results.iter().map(|r| r.original.as_ref().map(f)).collect(),
            },
            BarGroup {
                label: "varied blanket".into(),
                color: PALETTE[1],
                values: results
                    .iter()
                    .map(|r| r.vary_blanket.as_ref().map(f))
                    .collect(),
            },
            BarGroup {
                label: "varied body".into(),
                color: PALETTE[4],
                values: results
                    .iter()
                    .map(|r| r.vary_body.as_ref().map(f))
                    .collect(),
            },
        ];
        groups.extend(ppo);
        groups.extend([
            BarGroup {
                label: "random".into(),
                color: PALETTE[3],
                values: results.iter().map(|r| Some(f(&r.random))).collect(),
            },
            BarGroup {
                label: "oracle".into(),
                color: PALETTE[2],
                values: results.iter().map(|r| Some(f(&r.oracle))).collect(),
            },
        ]);
        groups
    };
    let title = format!(
        "bedding reproduce{}: {} collection rollouts{}, {} episodes per target",
        if budget.quick {
            " --quick (smoke run)"
        } else {
            ""
        },
        budget.collect_rollouts,
        if budget.ppo_presets.is_empty() {
            String::new()
        } else {
            format!(", {} PPO rollouts per preset", budget.ppo_rollouts)
        },
        budget.episodes
    );
    // Wide enough for six targets of nine bars and a one-row legend of nine entries beside the longer panel
    // title ("mean reward per target").
    let width = (200 * results.len() as u32 + 200).clamp(1600, viz::plot::MAX_PANEL_WIDTH_PX);
    let f1 = grouped_bars(
        &title,
        width,
        "mean F1 per target",
        "mean F1",
        &names,
        &groups(&|e| e.mean_f1, &|p| p.0),
        Some([0.0, 1.0]),
    );
    let reward = grouped_bars(
        &title,
        width,
        "mean reward per target",
        "mean reward",
        &names,
        &groups(&|e| e.mean_reward, &|p| p.1),
        None,
    );
    Figure {
        title,
        columns: 1,
        panel_width_px: width,
        panels: f1.panels.into_iter().chain(reward.panels).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::CollectConfig;
    use crate::pipeline::budget::BudgetRequest;
    use crate::pipeline::results::fixtures::result;

    #[test]
    fn the_summary_figure_has_a_bar_per_measured_value() {
        let results = [
            result(Target::UpperBody, Some(0.95), 0.98),
            result(Target::LeftArm, None, 0.3),
        ];
        let budget = Budget::new(
            &BudgetRequest {
                quick: true,
                ..BudgetRequest::default()
            },
            &CollectConfig::default(),
        )
        .unwrap();
        let f = summary_figure(&results, &budget);
        assert_eq!(f.panels.len(), 2);
        let bars: usize = f.panels[0].series.iter().map(|s| s.points.len()).sum();
        // Paper supervised 2, ours 1 in each of three conditions, paper PPO 2, PPO paper 1 (left-arm has no model),
        // PPO tuned 2, random 2, oracle 2.
        assert_eq!(bars, 2 + 3 + 2 + 1 + 2 + 2 + 2);
        assert!(render_png(&f).is_ok());
        let no_ppo = Budget {
            ppo_presets: vec![],
            ..budget
        };
        let f = summary_figure(&results, &no_ppo);
        let bars: usize = f.panels[0].series.iter().map(|s| s.points.len()).sum();
        assert_eq!(bars, 2 + 3 + 2 + 2);
    }

    #[test]
    fn the_reward_threshold_comes_from_the_stored_configuration() {
        let mut config = Config::default();
        config.collect.reward_threshold = 80.0;
        let header = Header {
            format: crate::dataset::COLLECT_FORMAT.into(),
            format_version: crate::dataset::COLLECT_FORMAT_VERSION,
            bedding_version: String::new(),
            target: human::Target::LowerLegs,
            seed: 1,
            limit: crate::collect::Limit::Poses(1),
            shard: [0, 1],
            vary_blanket: false,
            vary_body: false,
            action_space: task::ActionSpace::Pull,
            warm_start: None,
            config_hash: String::new(),
            config: serde_json::to_value(&config).unwrap(),
        };
        assert_eq!(reward_threshold(&header), 80.0);
        let unreadable = Header {
            config: serde_json::json!({"collect": "nonsense"}),
            ..header
        };
        assert_eq!(reward_threshold(&unreadable), 95.0);
    }
}
