//! Tests of the plot renderer and the figures: sizes, determinism, refusal of bad layouts, the figures of typed
//! data, and CSV parsing.

use super::figures::{
    BarGroup, CollectPoint, Collection, Evaluation, PALETTE, best_per_pose, collect_figure,
    eval_figure, grouped_bars, histogram, parse_csv, training_figure,
};
use super::*;
use tiny_skia::Pixmap;

fn decode_size(png: &[u8]) -> (u32, u32) {
    let p = Pixmap::decode_png(png).expect("a valid PNG");
    (p.width(), p.height())
}

fn line_panel(points: Vec<[f64; 2]>) -> Panel {
    Panel {
        title: "t".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        series: vec![Series {
            label: "s".into(),
            color: [0, 0, 255],
            mark: Mark::Line { width_px: 2.0 },
            points,
        }],
        ..Panel::default()
    }
}

#[test]
fn a_figure_has_the_size_of_its_panel_grid() {
    let figure = Figure {
        title: "three panels in two columns".into(),
        columns: 2,
        panel_width_px: PANEL_WIDTH_PX,
        panels: vec![line_panel(vec![[0.0, 1.0], [1.0, 2.0]]); 3],
    };
    let png = render_png(&figure).unwrap();
    assert_eq!(decode_size(&png), figure.size_px());
    assert_eq!(
        figure.size_px(),
        (2 * PANEL_WIDTH_PX, TITLE_HEIGHT_PX + 2 * PANEL_HEIGHT_PX)
    );
    let wide = Figure {
        panel_width_px: 1000,
        columns: 1,
        ..figure
    };
    assert_eq!(
        decode_size(&render_png(&wide).unwrap()),
        (1000, TITLE_HEIGHT_PX + 3 * PANEL_HEIGHT_PX)
    );
}

#[test]
fn rendering_is_deterministic_and_draws_the_data() {
    let figure = Figure {
        title: "one line".into(),
        columns: 1,
        panel_width_px: PANEL_WIDTH_PX,
        panels: vec![line_panel(vec![[0.0, 0.0], [1.0, 1.0]])],
    };
    let a = render_png(&figure).unwrap();
    assert_eq!(a, render_png(&figure).unwrap());
    let p = Pixmap::decode_png(&a).unwrap();
    let blue = p
        .pixels()
        .iter()
        .filter(|c| c.blue() > 200 && c.red() < 60 && c.green() < 60)
        .count();
    assert!(blue > 200, "the blue line covers {blue} pixels");
}

#[test]
fn non_finite_and_non_positive_log_points_are_skipped_not_fatal() {
    let mut panel = line_panel(vec![
        [0.0, f64::NAN],
        [1.0, 0.0],
        [2.0, 1e-3],
        [3.0, f64::INFINITY],
    ]);
    panel.y_log = true;
    let figure = Figure {
        title: String::new(),
        columns: 1,
        panel_width_px: PANEL_WIDTH_PX,
        panels: vec![panel, line_panel(vec![])],
    };
    assert!(render_png(&figure).is_ok());
}

#[test]
fn empty_and_oversized_layouts_are_refused() {
    let empty = Figure {
        title: String::new(),
        columns: 1,
        panel_width_px: PANEL_WIDTH_PX,
        panels: vec![],
    };
    assert!(matches!(render_png(&empty), Err(PlotError::Layout(_))));
    let zero = Figure {
        columns: 0,
        panels: vec![line_panel(vec![])],
        ..empty.clone()
    };
    assert!(matches!(render_png(&zero), Err(PlotError::Layout(_))));
    let huge = Figure {
        columns: 4,
        panels: vec![line_panel(vec![]); MAX_PANELS + 1],
        ..empty.clone()
    };
    assert!(matches!(render_png(&huge), Err(PlotError::Layout(_))));
    let narrow = Figure {
        panel_width_px: MIN_PANEL_WIDTH_PX - 1,
        panels: vec![line_panel(vec![])],
        ..empty
    };
    assert!(matches!(render_png(&narrow), Err(PlotError::Layout(_))));
}

#[test]
fn histograms_count_every_finite_value_once() {
    let h = histogram(&[0.0, 0.1, 0.55, 1.0, 2.0, -1.0, f64::NAN], 0.0, 1.0, 2);
    assert_eq!(h, vec![[0.25, 3.0], [0.75, 3.0]]);
}

#[test]
fn csv_columns_are_read_from_the_header_and_losses_share_a_log_panel() {
    let csv = "epoch,train_mse,holdout_mse\n1,0.5,0.6\n2,0.25,\n";
    let t = parse_csv(csv).unwrap();
    assert_eq!(t.columns, ["epoch", "train_mse", "holdout_mse"]);
    assert_eq!(t.rows[1], vec![Some(2.0), Some(0.25), None]);
    let f = training_figure("log.csv", &t).unwrap();
    assert_eq!(f.panels.len(), 1);
    assert!(f.panels[0].y_log);
    assert_eq!(f.panels[0].series.len(), 2);
    let ppo =
        "rollouts,mean_reward,mean_f1,policy_std,value_loss\n32,-10,0.1,0.5,3\n64,5,0.2,0.4,2\n";
    let f = training_figure("ppo.csv", &parse_csv(ppo).unwrap()).unwrap();
    // value_loss on its own loss panel, then one panel per other column.
    assert_eq!(f.panels.len(), 4);
    assert_eq!(f.panels[2].y_range, Some([0.0, 1.0]));
}

#[test]
fn bad_csv_is_an_error_naming_the_line() {
    let e = parse_csv("epoch,mse\n1,x\n").unwrap_err().to_string();
    assert!(e.contains("line 2"), "{e}");
    assert!(parse_csv("epoch,mse\n1\n").is_err());
    assert!(parse_csv("epoch,mse\n").is_err());
}

fn collection() -> Collection {
    let mut rollouts = Vec::new();
    for pose in 0..4_u64 {
        for evaluation in 0..3_u32 {
            rollouts.push(CollectPoint {
                pose,
                evaluation,
                reward: (pose as f32) * 40.0 - 20.0 + evaluation as f32 * 5.0,
            });
        }
    }
    Collection {
        target: "lower-legs".into(),
        seed: 7,
        reward_threshold: 95.0,
        rollouts,
    }
}

#[test]
fn the_collection_figure_shows_every_rollout_the_best_per_pose_and_the_threshold() {
    let c = collection();
    let best = best_per_pose(&c.rollouts);
    assert_eq!(best.len(), 4);
    assert_eq!(best[3], (3, 110.0, 3));
    let f = collect_figure("c.jsonl", &c);
    assert!(
        f.title
            .contains("target lower-legs, seed 7, 12 rollouts on 4 poses"),
        "{}",
        f.title
    );
    assert_eq!(f.panels.len(), 3);
    assert_eq!(f.panels[0].series[0].points.len(), 12);
    assert_eq!(f.panels[0].ref_lines[0].value, 95.0);
    // Only pose 3 (best 110) reaches 95: a quarter of the poses at the end.
    assert_eq!(f.panels[1].series[0].points.last(), Some(&[3.0, 0.25]));
    assert_eq!(decode_size(&render_png(&f).unwrap()), f.size_px());
}

#[test]
fn the_evaluation_figure_has_an_f1_and_a_reward_histogram_with_their_means() {
    let e = Evaluation {
        policy: "random".into(),
        target: "lower-legs".into(),
        episodes: 3,
        seed: 1,
        vary_blanket: false,
        vary_body: true,
        mean_f1: 0.5,
        mean_reward: -10.0,
        std_reward: 4.0,
        diverged: 0,
        clipped: 1,
        f1: vec![0.2, 0.5, 0.8],
        rewards: vec![-15.0, -10.0, -5.0],
    };
    let f = eval_figure("e.json", &e);
    assert!(f.title.contains("varied body"), "{}", f.title);
    let counted: f64 = f.panels[0].series[0].points.iter().map(|p| p[1]).sum();
    assert_eq!(counted, 3.0);
    assert_eq!(f.panels[1].ref_lines[0].value, -10.0);
    assert!(render_png(&f).is_ok());
}

#[test]
fn grouped_bars_put_one_bar_per_group_in_each_category() {
    let groups = [
        BarGroup {
            label: "paper".into(),
            color: PALETTE[7],
            values: vec![Some(0.8), None],
        },
        BarGroup {
            label: "ours".into(),
            color: PALETTE[0],
            values: vec![Some(0.6), Some(0.4)],
        },
    ];
    let f = grouped_bars(
        "t",
        1600,
        "F1",
        "mean F1",
        &["a".into(), "b".into()],
        &groups,
        Some([0.0, 1.0]),
    );
    assert_eq!(f.panels[0].series[0].points.len(), 1);
    assert_eq!(f.panels[0].series[1].points.len(), 2);
    assert!(f.panels[0].legend_above);
    assert_eq!(
        decode_size(&render_png(&f).unwrap()),
        (1600, TITLE_HEIGHT_PX + PANEL_HEIGHT_PX)
    );
}

#[test]
fn tick_labels_are_short_decimals_or_exponents() {
    use super::panel::tick_label;
    assert_eq!(tick_label(0.0), "0");
    assert_eq!(tick_label(0.25), "0.25");
    assert_eq!(tick_label(-400.0), "-400");
    assert_eq!(tick_label(1e-5), "1e-5");
    assert_eq!(tick_label(2.5e6), "2.5e6");
}
