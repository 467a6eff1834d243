//! The figures of the program's own outputs, from typed data: a collection ([`Collection`]), a training log
//! ([`Table`], parsed from its CSV text by [`parse_csv`]), an evaluation ([`Evaluation`]), and grouped bars for
//! comparison tables. Reading the files is the caller's business.

use anyhow::{Context, Result, bail};

use super::axes::nice_step;
use super::model::{Figure, MAX_PANELS, Mark, PANEL_WIDTH_PX, Panel, RefLine, Series};

/// Colours for series, in order (the "Tableau 10" palette, distinguishable in colour-blind vision).
pub const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
];

/// One rollout of a collection, as the collection figure needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollectPoint {
    /// Pose index.
    pub pose: u64,
    /// Evaluation index of the rollout within its pose's search (orders the rollouts of a pose).
    pub evaluation: u32,
    /// Total reward of the rollout.
    pub reward: f32,
}

/// A collection, as the collection figure needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Collection {
    /// The target body part, as named in titles.
    pub target: String,
    /// Master seed of the collection plan.
    pub seed: u64,
    /// The reward at which a pose's search stops (`collect.reward_threshold`).
    pub reward_threshold: f64,
    /// Every rollout, in any order.
    pub rollouts: Vec<CollectPoint>,
}

/// Per pose, in pose order: (pose, best reward, rollouts used).
pub fn best_per_pose(records: &[CollectPoint]) -> Vec<(u64, f32, u32)> {
    let mut rows: Vec<(u64, f32, u32)> = Vec::new();
    let mut sorted: Vec<&CollectPoint> = records.iter().collect();
    sorted.sort_by_key(|r| (r.pose, r.evaluation));
    for r in sorted {
        match rows.last_mut() {
            Some(last) if last.0 == r.pose => {
                last.1 = last.1.max(r.reward);
                last.2 += 1;
            }
            _ => rows.push((r.pose, r.reward, 1)),
        }
    }
    rows
}

/// Three panels: the reward of every rollout by pose with the best per pose; the running fraction of poses whose
/// best reached the threshold; the rollouts CMA-ES used per pose.
pub fn collect_figure(name: &str, collection: &Collection) -> Figure {
    let threshold = collection.reward_threshold;
    let records = &collection.rollouts;
    let best = best_per_pose(records);
    let every: Vec<[f64; 2]> = records
        .iter()
        .map(|r| [r.pose as f64, f64::from(r.reward)])
        .collect();
    let best_points: Vec<[f64; 2]> = best.iter().map(|b| [b.0 as f64, b.1 as f64]).collect();
    let mut reached = 0usize;
    let running: Vec<[f64; 2]> = best
        .iter()
        .enumerate()
        .map(|(i, b)| {
            reached += (b.1 as f64 >= threshold) as usize;
            [b.0 as f64, reached as f64 / (i + 1) as f64]
        })
        .collect();
    let fraction = running.last().map_or(0.0, |p| p[1]);
    let rollouts: Vec<[f64; 2]> = best.iter().map(|b| [b.0 as f64, b.2 as f64]).collect();
    let dot_radius = if records.len() > 3000 { 1.2 } else { 2.0 };
    // Whole poses from -0.5 to n - 0.5, the same on the three panels so they line up.
    let pose_range = Some([-0.5, best.last().map_or(0.0, |b| b.0 as f64) + 0.5]);
    let mean_rollouts = if best.is_empty() {
        0.0
    } else {
        records.len() as f64 / best.len() as f64
    };
    Figure {
        title: format!(
            "collection {name}: target {}, seed {}, {} rollouts on {} poses",
            collection.target,
            collection.seed,
            records.len(),
            best.len()
        ),
        columns: 3,
        panel_width_px: PANEL_WIDTH_PX,
        panels: vec![
            Panel {
                title: "reward of every rollout by pose".into(),
                x_label: "pose index".into(),
                x_range: pose_range,
                y_label: "reward".into(),
                series: vec![
                    Series {
                        label: "every rollout".into(),
                        color: PALETTE[0],
                        mark: Mark::Dots {
                            radius_px: dot_radius,
                            opacity: 0.35,
                        },
                        points: every,
                    },
                    Series {
                        label: "best of the pose".into(),
                        color: PALETTE[1],
                        mark: Mark::Dots {
                            radius_px: 2.5,
                            opacity: 1.0,
                        },
                        points: best_points,
                    },
                ],
                ref_lines: vec![RefLine {
                    vertical: false,
                    value: threshold,
                    label: format!("stop at {threshold}"),
                    color: PALETTE[3],
                }],
                ..Panel::default()
            },
            Panel {
                title: format!("poses reaching {threshold} so far"),
                x_label: "pose index".into(),
                x_range: pose_range,
                y_label: "fraction of poses so far".into(),
                y_range: Some([0.0, 1.0]),
                series: vec![Series {
                    label: String::new(),
                    color: PALETTE[2],
                    mark: Mark::Line { width_px: 2.0 },
                    points: running,
                }],
                notes: vec![format!("final {:.1} %", 100.0 * fraction)],
                ..Panel::default()
            },
            Panel {
                title: "rollouts used per pose".into(),
                x_label: "pose index".into(),
                x_range: pose_range,
                y_label: "rollouts".into(),
                series: vec![Series {
                    label: String::new(),
                    color: PALETTE[4],
                    mark: Mark::Bars { width: 0.8 },
                    points: rollouts,
                }],
                notes: vec![format!("mean {mean_rollouts:.1} per pose")],
                ..Panel::default()
            },
        ],
    }
}

/// A CSV table: column names and rows of optional numbers (an empty cell is `None`).
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names from the header line.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<Option<f64>>>,
}

/// Parses a CSV log with a header line; every other cell is a number or empty.
pub fn parse_csv(text: &str) -> Result<Table> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let columns: Vec<String> = lines
        .next()
        .context("empty CSV: no header line")?
        .split(',')
        .map(|c| c.trim().to_string())
        .collect();
    if columns.len() < 2 {
        bail!(
            "CSV header has {} column; need an x column and at least one more",
            columns.len()
        );
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != columns.len() {
            bail!(
                "CSV line {}: {} cells, the header has {}",
                i + 2,
                cells.len(),
                columns.len()
            );
        }
        let row = cells
            .iter()
            .zip(&columns)
            .map(|(c, name)| {
                let c = c.trim();
                if c.is_empty() {
                    Ok(None)
                } else {
                    c.parse::<f64>().map(Some).with_context(|| {
                        format!("CSV line {}: column {name}: {c:?} is not a number", i + 2)
                    })
                }
            })
            .collect::<Result<Vec<_>>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        bail!("CSV has a header but no rows");
    }
    Ok(Table { columns, rows })
}

/// True for a loss-like column (plotted together on a log axis).
fn is_loss(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n.contains("mse") || n.contains("loss")
}

/// A readable form of a column name: `mean_reward` -> `mean reward`.
fn readable(name: &str) -> String {
    name.replace('_', " ")
}

/// A training log: the first column is x; loss-like columns (`*mse*`, `*loss*`) share one panel with a log y
/// axis, and every other column gets its own panel (mean reward, F1, policy std, ... of a PPO log).
pub fn training_figure(name: &str, table: &Table) -> Result<Figure> {
    let x_name = &table.columns[0];
    let column = |j: usize| -> Vec<[f64; 2]> {
        table
            .rows
            .iter()
            .filter_map(|r| Some([r[0]?, r[j].unwrap_or(f64::NAN)]))
            .collect()
    };
    let mut panels = Vec::new();
    let losses: Vec<usize> = (1..table.columns.len())
        .filter(|&j| is_loss(&table.columns[j]))
        .collect();
    if !losses.is_empty() {
        let series: Vec<Series> = losses
            .iter()
            .enumerate()
            .map(|(k, &j)| Series {
                label: readable(&table.columns[j]),
                color: PALETTE[k % PALETTE.len()],
                mark: Mark::Line { width_px: 2.0 },
                points: column(j),
            })
            .collect();
        let all_positive = series
            .iter()
            .flat_map(|s| &s.points)
            .all(|p| !p[1].is_finite() || p[1] > 0.0);
        let notes = series
            .iter()
            .filter_map(|s| {
                let last = s.points.iter().rev().find(|p| p[1].is_finite())?;
                Some(format!("final {} {:.3e}", s.label, last[1]))
            })
            .collect();
        panels.push(Panel {
            title: "loss".into(),
            x_label: readable(x_name),
            y_label: if all_positive {
                "loss (log scale)".into()
            } else {
                "loss".into()
            },
            y_log: all_positive,
            series,
            notes,
            ..Panel::default()
        });
    }
    for j in (1..table.columns.len()).filter(|j| !losses.contains(j)) {
        let name_j = readable(&table.columns[j]);
        let points = column(j);
        let last = points.iter().rev().find(|p| p[1].is_finite()).map(|p| p[1]);
        let lower = table.columns[j].to_ascii_lowercase();
        panels.push(Panel {
            title: name_j.clone(),
            x_label: readable(x_name),
            y_label: name_j,
            y_range: (lower.contains("f1") || lower.contains("fraction")).then_some([0.0, 1.0]),
            series: vec![Series {
                label: String::new(),
                color: PALETTE[(panels.len() + 1) % PALETTE.len()],
                mark: Mark::Line { width_px: 2.0 },
                points,
            }],
            notes: last
                .map(|l| vec![format!("final {l:.4}")])
                .unwrap_or_default(),
            ..Panel::default()
        });
    }
    if panels.len() > MAX_PANELS {
        bail!("{} columns to plot, at most {}", panels.len(), MAX_PANELS);
    }
    Ok(Figure {
        title: format!("training log {name}: {} rows", table.rows.len()),
        columns: if panels.len() == 1 { 1 } else { 2 },
        panel_width_px: PANEL_WIDTH_PX,
        panels,
    })
}

/// Equal-width histogram counts of `values` over `[lo, hi]` in `bins` bins, as bar points (bin centre, count);
/// values outside the range go to the end bins, non-finite ones are skipped.
pub fn histogram(values: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<[f64; 2]> {
    let bins = bins.max(1);
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for &v in values.iter().filter(|v| v.is_finite()) {
        let k = if width > 0.0 {
            (((v - lo) / width).floor().max(0.0) as usize).min(bins - 1)
        } else {
            0
        };
        counts[k] += 1;
    }
    counts
        .iter()
        .enumerate()
        .map(|(k, &c)| [lo + (k as f64 + 0.5) * width, c as f64])
        .collect()
}

/// The conditions of an evaluation in words.
pub fn conditions_text(vary_blanket: bool, vary_body: bool) -> &'static str {
    match (vary_blanket, vary_body) {
        (false, false) => "original conditions",
        (true, false) => "varied blanket",
        (false, true) => "varied body",
        (true, true) => "varied blanket and body",
    }
}

/// An evaluation, as the evaluation figure needs it (the summary of `bedding eval` and every episode's score).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The policy's name.
    pub policy: String,
    /// The target body part, as named in titles.
    pub target: String,
    /// Number of episodes.
    pub episodes: u32,
    /// Master seed.
    pub seed: u64,
    /// The blanket drop pose was randomised.
    pub vary_blanket: bool,
    /// The body shape was randomised.
    pub vary_body: bool,
    /// Mean F1 over the episodes.
    pub mean_f1: f64,
    /// Mean reward over the episodes.
    pub mean_reward: f64,
    /// Standard deviation of the reward.
    pub std_reward: f64,
    /// Episodes whose rollout diverged.
    pub diverged: u32,
    /// Episodes whose action was clipped to the bed.
    pub clipped: u32,
    /// F1 of every episode.
    pub f1: Vec<f64>,
    /// Reward of every episode.
    pub rewards: Vec<f64>,
}

/// Two histograms of an evaluation: F1 over [0, 1] and reward, each with its mean.
pub fn eval_figure(name: &str, summary: &Evaluation) -> Figure {
    let f1 = &summary.f1;
    let rewards = &summary.rewards;
    let lo = rewards.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        let step = nice_step(((hi - lo) / 20.0).max(1.0));
        (
            (lo / step).floor() * step,
            ((hi / step).floor() + 1.0) * step,
        )
    } else {
        (0.0, 100.0)
    };
    let reward_bins =
        (((hi - lo) / nice_step(((hi - lo) / 20.0).max(1.0))).round() as usize).clamp(1, 60);
    let reward_width = (hi - lo) / reward_bins as f64;
    Figure {
        title: format!(
            "evaluation {name}: policy {}, target {}, {} episodes, seed {}, {}",
            summary.policy,
            summary.target,
            summary.episodes,
            summary.seed,
            conditions_text(summary.vary_blanket, summary.vary_body)
        ),
        columns: 2,
        panel_width_px: PANEL_WIDTH_PX,
        panels: vec![
            Panel {
                title: "F1 per episode".into(),
                x_label: "F1".into(),
                y_label: "episodes".into(),
                x_range: Some([0.0, 1.0]),
                series: vec![Series {
                    label: String::new(),
                    color: PALETTE[0],
                    mark: Mark::Bars { width: 0.05 * 0.9 },
                    points: histogram(f1, 0.0, 1.0, 20),
                }],
                ref_lines: vec![RefLine {
                    vertical: true,
                    value: summary.mean_f1,
                    label: format!("mean {:.3}", summary.mean_f1),
                    color: PALETTE[3],
                }],
                ..Panel::default()
            },
            Panel {
                title: "reward per episode".into(),
                x_label: "reward".into(),
                y_label: "episodes".into(),
                x_range: Some([lo, hi]),
                series: vec![Series {
                    label: String::new(),
                    color: PALETTE[1],
                    mark: Mark::Bars {
                        width: reward_width * 0.9,
                    },
                    points: histogram(rewards, lo, hi, reward_bins),
                }],
                ref_lines: vec![RefLine {
                    vertical: true,
                    value: summary.mean_reward,
                    label: format!("mean {:.1}", summary.mean_reward),
                    color: PALETTE[3],
                }],
                notes: vec![format!(
                    "{:.1} +- {:.1}, {} diverged, {} clipped",
                    summary.mean_reward, summary.std_reward, summary.diverged, summary.clipped
                )],
                ..Panel::default()
            },
        ],
    }
}

/// One group of bars of [`grouped_bars`]: a legend label, a colour and one value per category (`None`: no bar).
#[derive(Clone, Debug, PartialEq)]
pub struct BarGroup {
    /// Legend text.
    pub label: String,
    /// sRGB colour.
    pub color: [u8; 3],
    /// One value per category.
    pub values: Vec<Option<f64>>,
}

/// A single panel of grouped bars: categories along x, one bar per group in each.
pub fn grouped_bars(
    title: &str,
    panel_width_px: u32,
    panel_title: &str,
    y_label: &str,
    categories: &[String],
    groups: &[BarGroup],
    y_range: Option<[f64; 2]>,
) -> Figure {
    let n = groups.len().max(1) as f64;
    let width = 0.8 / n;
    let series = groups
        .iter()
        .enumerate()
        .map(|(g, group)| Series {
            label: group.label.clone(),
            color: group.color,
            mark: Mark::Bars { width: width * 0.9 },
            points: group
                .values
                .iter()
                .enumerate()
                .filter_map(|(c, v)| Some([c as f64 - 0.4 + width * (g as f64 + 0.5), (*v)?]))
                .collect(),
        })
        .collect();
    Figure {
        title: title.into(),
        columns: 1,
        panel_width_px,
        panels: vec![Panel {
            title: panel_title.into(),
            x_label: String::new(),
            y_label: y_label.into(),
            x_range: Some([-0.5, categories.len() as f64 - 0.5]),
            y_range,
            x_categories: Some(
                categories
                    .iter()
                    .enumerate()
                    .map(|(c, name)| (c as f64, name.clone()))
                    .collect(),
            ),
            series,
            ref_lines: vec![],
            notes: vec![],
            y_log: false,
            legend_above: true,
        }],
    }
}
