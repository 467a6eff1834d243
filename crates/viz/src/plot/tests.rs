//! Tests of the plot renderer: sizes, determinism, refusal of bad layouts, and the file-kind detection.

use super::figures::{FileKind, detect, histogram, parse_csv, training_figure};
use super::*;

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
    let f = training_figure("log.csv", csv).unwrap();
    assert_eq!(f.panels.len(), 1);
    assert!(f.panels[0].y_log);
    assert_eq!(f.panels[0].series.len(), 2);
    let ppo =
        "rollouts,mean_reward,mean_f1,policy_std,value_loss\n32,-10,0.1,0.5,3\n64,5,0.2,0.4,2\n";
    let f = training_figure("ppo.csv", ppo).unwrap();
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

#[test]
fn files_are_recognised_from_their_content() {
    assert_eq!(
        detect("epoch,train_mse\n1,2\n").unwrap(),
        FileKind::TrainingLog
    );
    assert_eq!(
        detect("{\"format\":\"bedding-collect\",\"x\":1}\n").unwrap(),
        FileKind::Collect
    );
    assert_eq!(
        detect("{\n \"episode_results\": []\n}").unwrap(),
        FileKind::Eval
    );
    assert!(detect("{\"other\":1}").is_err());
    assert!(detect("1,2,3\n").is_err());
    assert!(detect("").is_err());
}
