//! The figures of the program's own outputs: a collection file (JSON Lines), a training log (CSV, columns read
//! from its header), an evaluation (`bedding eval --json`), and grouped bars for comparison tables.

use anyhow::{Context, Result, bail};
use bedding::dataset::{COLLECT_FORMAT, Header, RolloutRecord};
use bedding::evaluate::{Episode, EvalSummary};

use super::{Figure, Mark, Panel, RefLine, Series};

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

/// What kind of file `bedding plot` was given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A collection file (`bedding collect`, JSON Lines with a `bedding-collect` header).
    Collect,
    /// A training log CSV (`bedding train`'s `.train.csv`, or a PPO log).
    TrainingLog,
    /// An evaluation report (`bedding eval --json`).
    Eval,
}

/// Recognises a file from its content: a JSON first line with `"format": "bedding-collect"` is a collection, a
/// JSON object with `episode_results` an evaluation, and a first line of comma-separated names a training log.
pub fn detect(text: &str) -> Result<FileKind> {
    let first = text.lines().next().unwrap_or("").trim();
    if first.starts_with('{') {
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(first) {
            if v.get("format").and_then(|f| f.as_str()) == Some(COLLECT_FORMAT) {
                return Ok(FileKind::Collect);
            }
            if v.get("episode_results").is_some() {
                return Ok(FileKind::Eval);
            }
        }
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(text)
            && v.get("episode_results").is_some()
        {
            return Ok(FileKind::Eval);
        }
        bail!(
            "a JSON file that is neither a collection (no \"format\": \"{COLLECT_FORMAT}\" header) nor an evaluation (no episode_results; write one with bedding eval --json)"
        );
    }
    let names_not_numbers = first.split(',').all(|c| c.trim().parse::<f64>().is_err());
    if !first.is_empty() && first.split(',').count() >= 2 && names_not_numbers {
        return Ok(FileKind::TrainingLog);
    }
    bail!(
        "not a collection (JSON Lines), a training log (CSV with a header) or an evaluation (JSON)"
    )
}

/// The figure of a file of the given kind; `name` (the file name) goes into the title.
pub fn figure_for(kind: FileKind, name: &str, text: &str) -> Result<Figure> {
    match kind {
        FileKind::Collect => {
            let (header, records) = parse_collect(text)?;
            Ok(collect_figure(name, &header, &records))
        }
        FileKind::TrainingLog => training_figure(name, text),
        FileKind::Eval => {
            let value: serde_json::Value = serde_json::from_str(text).context("not valid JSON")?;
            eval_figure(name, &value)
        }
    }
}

/// Parses a collection file: the header line and every record. A torn last line (a collection still running or
/// interrupted) is ignored; a bad line anywhere else is an error naming its line number.
pub fn parse_collect(text: &str) -> Result<(Header, Vec<RolloutRecord>)> {
    let mut lines = text.lines();
    let header: Header = serde_json::from_str(lines.next().unwrap_or(""))
        .context("line 1: not a collection header")?;
    let body: Vec<&str> = lines.collect();
    let torn_tail = !text.ends_with('\n');
    let mut records = Vec::with_capacity(body.len());
    for (i, line) in body.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<RolloutRecord>(line) {
            Ok(r) => records.push(r),
            Err(_) if torn_tail && i + 1 == body.len() => {}
            Err(e) => bail!("line {}: not a rollout record: {e}", i + 2),
        }
    }
    Ok((header, records))
}

/// Per pose, in pose order: (pose, best reward, rollouts used).
pub fn best_per_pose(records: &[RolloutRecord]) -> Vec<(u64, f32, u32)> {
    let mut rows: Vec<(u64, f32, u32)> = Vec::new();
    let mut sorted: Vec<&RolloutRecord> = records.iter().collect();
    sorted.sort_by_key(|r| (r.pose, r.evaluation));
    for r in sorted {
        match rows.last_mut() {
            Some(last) if last.0 == r.pose => {
                last.1 = last.1.max(r.reward.total);
                last.2 += 1;
            }
            _ => rows.push((r.pose, r.reward.total, 1)),
        }
    }
    rows
}

/// The reward threshold of a collection (the header's `collect.reward_threshold`, else the default 95).
pub fn reward_threshold(header: &Header) -> f64 {
    header
        .config
        .get("collect")
        .and_then(|c| c.get("reward_threshold"))
        .and_then(|t| t.as_f64())
        .unwrap_or(bedding::collect::CollectConfig::default().reward_threshold as f64)
}

/// Three panels: the reward of every rollout by pose with the best per pose; the running fraction of poses whose
/// best reached the threshold; the rollouts CMA-ES used per pose.
pub fn collect_figure(name: &str, header: &Header, records: &[RolloutRecord]) -> Figure {
    let threshold = reward_threshold(header);
    let best = best_per_pose(records);
    let every: Vec<[f64; 2]> = records
        .iter()
        .map(|r| [r.pose as f64, r.reward.total as f64])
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
            header.target,
            header.seed,
            records.len(),
            best.len()
        ),
        columns: 3,
        panel_width_px: super::PANEL_WIDTH_PX,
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
pub fn training_figure(name: &str, csv: &str) -> Result<Figure> {
    let table = parse_csv(csv)?;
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
    if panels.len() > super::MAX_PANELS {
        bail!(
            "{} columns to plot, at most {}",
            panels.len(),
            super::MAX_PANELS
        );
    }
    Ok(Figure {
        title: format!("training log {name}: {} rows", table.rows.len()),
        columns: if panels.len() == 1 { 1 } else { 2 },
        panel_width_px: super::PANEL_WIDTH_PX,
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

/// Two histograms of an evaluation (`bedding eval --json`): F1 over [0, 1] and reward, each with its mean.
pub fn eval_figure(name: &str, value: &serde_json::Value) -> Result<Figure> {
    let summary: EvalSummary = serde_json::from_value(value.clone())
        .context("not a bedding eval --json report (summary fields missing)")?;
    let episodes: Vec<Episode> = serde_json::from_value(
        value
            .get("episode_results")
            .cloned()
            .context("no episode_results")?,
    )
    .context("episode_results: not a list of episodes")?;
    Ok(eval_figure_of(name, &summary, &episodes))
}

/// [`eval_figure`] from parsed parts.
pub fn eval_figure_of(name: &str, summary: &EvalSummary, episodes: &[Episode]) -> Figure {
    let f1: Vec<f64> = episodes.iter().map(|e| e.metrics.f1 as f64).collect();
    let rewards: Vec<f64> = episodes.iter().map(|e| e.reward.total as f64).collect();
    let lo = rewards.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        let step = super::axes::nice_step(((hi - lo) / 20.0).max(1.0));
        (
            (lo / step).floor() * step,
            ((hi / step).floor() + 1.0) * step,
        )
    } else {
        (0.0, 100.0)
    };
    let reward_bins = (((hi - lo) / super::axes::nice_step(((hi - lo) / 20.0).max(1.0))).round()
        as usize)
        .clamp(1, 60);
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
        panel_width_px: super::PANEL_WIDTH_PX,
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
                    points: histogram(&f1, 0.0, 1.0, 20),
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
                    points: histogram(&rewards, lo, hi, reward_bins),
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
