//! One panel drawn with plotters: the mesh (grid, ticks and tick labels, axis labels) from plotters' chart
//! builder, the data, reference lines, notes and the legend in pixel space, clipped to the plot area.

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::axes::{Axis, Scale};
use super::model::{BACKGROUND, FRAME, GRID, INK, Mark, Panel, Series};
use crate::font::{FAMILY, fit_text, text_width_px};

/// Left margin of the plot area inside a panel (tick labels and the y label), pixels.
const MARGIN_LEFT_PX: u32 = 84;
/// Right margin of the plot area, pixels.
const MARGIN_RIGHT_PX: u32 = 18;
/// Top margin of the plot area (the panel title), pixels.
const MARGIN_TOP_PX: u32 = 40;
/// Bottom margin of the plot area (tick labels and the x label), pixels.
const MARGIN_BOTTOM_PX: u32 = 52;
/// Em size of a panel title, pixels.
const TITLE_PX: f32 = 17.0;
/// Em size of axis labels, tick labels, notes and legend entries, pixels.
const LABEL_PX: f32 = 13.0;

/// The drawing area of one panel (pixel coordinates relative to its top-left corner).
pub(crate) type PanelArea<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A plotters error as text.
pub(crate) type DrawResult = Result<(), String>;

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn text_style(size_px: f32, color: [u8; 3]) -> TextStyle<'static> {
    (FAMILY, f64::from(size_px)).into_font().color(&rgb(color))
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Draws `text` with its top-left corner at (`x`, `y`) (panel pixels).
fn label(area: &PanelArea, text: &str, x: i32, y: i32, size_px: f32, color: [u8; 3]) -> DrawResult {
    if text.is_empty() {
        return Ok(());
    }
    area.draw(&Text::new(
        text.to_string(),
        (x, y),
        text_style(size_px, color),
    ))
    .map_err(err)
}

/// The finite values of a panel along one coordinate (0: x, 1: y), as used for fitting a range.
fn finite_values(panel: &Panel, coordinate: usize, log: bool) -> Vec<f64> {
    let mut values = Vec::new();
    for s in &panel.series {
        for p in &s.points {
            let v = p[coordinate];
            if v.is_finite() && (!log || v > 0.0) {
                values.push(v);
            }
            // Bars reach down to zero on a linear axis, and span their width along x.
            if let Mark::Bars { width } = s.mark {
                if coordinate == 1 && !log && p[0].is_finite() && p[1].is_finite() {
                    values.push(0.0);
                }
                if coordinate == 0 && v.is_finite() {
                    values.push(v - width / 2.0);
                    values.push(v + width / 2.0);
                }
            }
        }
    }
    for r in &panel.ref_lines {
        if r.vertical == (coordinate == 0) && r.value.is_finite() && (!log || r.value > 0.0) {
            values.push(r.value);
        }
    }
    values
}

fn data_range(values: &[f64]) -> Option<[f64; 2]> {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo.is_finite() && hi.is_finite()).then_some([lo, hi])
}

/// A tick label: plain decimals with trailing zeros dropped between 0.001 and 100 000, `1.5e-5` style otherwise.
pub(crate) fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        let text = format!("{v:.1e}");
        return text.replace(".0e", "e");
    }
    let text = format!("{v:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

/// The plot area's pixel rectangle inside the panel: (left, top, right, bottom).
type Rect = (i32, i32, i32, i32);

/// Draws `panel` into `area` (one panel cell).
pub(crate) fn draw_panel(area: &PanelArea, panel: &Panel) -> DrawResult {
    let (panel_width, _) = area.dim_in_pixel();
    let plot_width = panel_width.saturating_sub(MARGIN_LEFT_PX + MARGIN_RIGHT_PX) as f32;
    let (size, title) = fit_text(&panel.title, TITLE_PX, LABEL_PX, plot_width);
    label(area, &title, MARGIN_LEFT_PX as i32, 12, size, INK)?;

    let x_values = finite_values(panel, 0, false);
    let y_values = finite_values(panel, 1, panel.y_log);
    let x_range = panel
        .x_range
        .or_else(|| data_range(&x_values))
        .unwrap_or([0.0, 1.0]);
    let y_range = panel
        .y_range
        .or_else(|| data_range(&y_values))
        .unwrap_or(if panel.y_log { [0.1, 1.0] } else { [0.0, 1.0] });
    let x_axis = Axis::fit(x_range, Scale::Linear, panel.x_range.is_some());
    let y_scale = if panel.y_log {
        Scale::Log10
    } else {
        Scale::Linear
    };
    let y_axis = Axis::fit(y_range, y_scale, panel.y_range.is_some());

    let mut builder = ChartBuilder::on(area);
    builder
        .margin_top(MARGIN_TOP_PX)
        .margin_right(MARGIN_RIGHT_PX)
        .x_label_area_size(MARGIN_BOTTOM_PX)
        .y_label_area_size(MARGIN_LEFT_PX);
    let x_coord = x_axis.lo..x_axis.hi;
    if panel.y_log {
        let mut chart = builder
            .build_cartesian_2d(x_coord, (y_axis.lo..y_axis.hi).log_scale())
            .map_err(err)?;
        draw_mesh(&mut chart, panel)?;
        let to_px = |x: f64, y: f64| chart.backend_coord(&(x, y));
        draw_contents(
            area,
            panel,
            &to_px,
            plot_rect(area, &to_px, &x_axis, &y_axis),
            &y_axis,
        )
    } else {
        let mut chart = builder
            .build_cartesian_2d(x_coord, y_axis.lo..y_axis.hi)
            .map_err(err)?;
        draw_mesh(&mut chart, panel)?;
        let to_px = |x: f64, y: f64| chart.backend_coord(&(x, y));
        draw_contents(
            area,
            panel,
            &to_px,
            plot_rect(area, &to_px, &x_axis, &y_axis),
            &y_axis,
        )
    }
}

/// The plot area in panel pixels, from the corners of the axes (absolute pixels) and the panel's origin.
fn plot_rect(
    area: &PanelArea,
    to_px: &dyn Fn(f64, f64) -> (i32, i32),
    x_axis: &Axis,
    y_axis: &Axis,
) -> Rect {
    let (ox, oy) = area.get_base_pixel();
    let (l, b) = to_px(x_axis.lo, y_axis.lo);
    let (r, t) = to_px(x_axis.hi, y_axis.hi);
    (l - ox, t - oy, r - ox, b - oy)
}

/// Grid, ticks, tick labels and axis labels (numeric x ticks unless the panel has categories).
fn draw_mesh<Y>(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, Y>>,
    panel: &Panel,
) -> DrawResult
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let formatter = |v: &f64| tick_label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(rgb(GRID))
        .light_line_style(TRANSPARENT)
        .axis_style(rgb(FRAME))
        .label_style(text_style(LABEL_PX - 1.0, INK))
        .axis_desc_style(text_style(LABEL_PX, INK))
        .x_desc(panel.x_label.clone())
        .y_desc(panel.y_label.clone())
        .x_labels(7)
        .y_labels(7)
        .x_label_formatter(&formatter)
        .y_label_formatter(&formatter);
    if panel.x_categories.is_some() {
        // Category names are drawn by the panel; no grid line cuts through their bars.
        mesh.disable_x_mesh().x_labels(0);
    }
    mesh.draw().map_err(err)
}

/// Keeps a segment inside `rect` (Liang-Barsky clipping); `None` when it lies wholly outside.
fn clip_segment(a: (f64, f64), b: (f64, f64), rect: Rect) -> Option<((f64, f64), (f64, f64))> {
    let (l, t, r, bo) = (rect.0 as f64, rect.1 as f64, rect.2 as f64, rect.3 as f64);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - l),
        (dx, r - a.0),
        (-dy, a.1 - t),
        (dy, bo - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let u = q / p;
            if p < 0.0 {
                t0 = t0.max(u);
            } else {
                t1 = t1.min(u);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

fn inside(p: (i32, i32), rect: Rect) -> bool {
    (rect.0..=rect.2).contains(&p.0) && (rect.1..=rect.3).contains(&p.1)
}

/// Draws a polyline (panel pixels) clipped to `rect`, solid or dashed (dash and gap lengths, pixels).
fn polyline(
    area: &PanelArea,
    points: &[(f64, f64)],
    rect: Rect,
    style: ShapeStyle,
    dash_px: Option<[f64; 2]>,
) -> DrawResult {
    for w in points.windows(2) {
        let Some((a, b)) = clip_segment(w[0], w[1], rect) else {
            continue;
        };
        let pieces: Vec<((f64, f64), (f64, f64))> = match dash_px {
            None => vec![(a, b)],
            Some([on, off]) => {
                let length = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                let mut out = Vec::new();
                let mut s = 0.0;
                while s < length {
                    let e = (s + on).min(length);
                    let at = |d: f64| {
                        (
                            a.0 + (b.0 - a.0) * d / length,
                            a.1 + (b.1 - a.1) * d / length,
                        )
                    };
                    out.push((at(s), at(e)));
                    s += on + off;
                }
                out
            }
        };
        for (p, q) in pieces {
            let path = vec![
                (p.0.round() as i32, p.1.round() as i32),
                (q.0.round() as i32, q.1.round() as i32),
            ];
            area.draw(&PathElement::new(path, style)).map_err(err)?;
        }
    }
    Ok(())
}

/// The data, reference lines, frame, notes and legend. `to_px` maps data to absolute pixels.
fn draw_contents(
    area: &PanelArea,
    panel: &Panel,
    to_px: &dyn Fn(f64, f64) -> (i32, i32),
    rect: Rect,
    y_axis: &Axis,
) -> DrawResult {
    let (ox, oy) = area.get_base_pixel();
    let px = |x: f64, y: f64| {
        let (a, b) = to_px(x, y);
        (a - ox, b - oy)
    };
    let pxf = |x: f64, y: f64| {
        let (a, b) = px(x, y);
        (f64::from(a), f64::from(b))
    };
    if let Some(categories) = &panel.x_categories {
        for (value, name) in categories {
            let (x, _) = px(*value, y_axis.lo);
            if x < rect.0 || x > rect.2 {
                continue;
            }
            let tick = vec![(x, rect.3), (x, rect.3 + 5)];
            area.draw(&PathElement::new(tick, rgb(INK))).map_err(err)?;
            let w = text_width_px(name, LABEL_PX - 1.0) as i32;
            label(area, name, x - w / 2, rect.3 + 9, LABEL_PX - 1.0, INK)?;
        }
    }
    let bottom_y = if panel.y_log {
        y_axis.lo
    } else {
        0.0_f64.clamp(y_axis.lo, y_axis.hi)
    };
    let visible =
        |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite() && (!panel.y_log || p[1] > 0.0);
    for series in &panel.series {
        let color = rgb(series.color);
        match series.mark {
            Mark::Line { width_px } => {
                let style = color.stroke_width(width_px.round().max(1.0) as u32);
                let mut run: Vec<(f64, f64)> = Vec::new();
                for p in &series.points {
                    if visible(p) {
                        run.push(pxf(p[0], p[1]));
                    } else {
                        polyline(area, &run, rect, style, None)?;
                        run.clear();
                    }
                }
                polyline(area, &run, rect, style, None)?;
                // A series of one point is drawn as a dot.
                let shown: Vec<&[f64; 2]> = series.points.iter().filter(|p| visible(p)).collect();
                if let [only] = shown.as_slice() {
                    let c = px(only[0], only[1]);
                    if inside(c, rect) {
                        let radius = width_px.max(2.0).round() as i32;
                        area.draw(&Circle::new(c, radius, color.filled()))
                            .map_err(err)?;
                    }
                }
            }
            Mark::Dots { radius_px, opacity } => {
                let style = color.mix(f64::from(opacity.clamp(0.0, 1.0))).filled();
                let radius = radius_px.round().max(1.0) as i32;
                let dots = series
                    .points
                    .iter()
                    .filter(|p| visible(p))
                    .map(|p| px(p[0], p[1]))
                    .filter(|&c| inside(c, rect))
                    .map(|c| Circle::new(c, radius, style));
                for dot in dots {
                    area.draw(&dot).map_err(err)?;
                }
            }
            Mark::Bars { width } => {
                for p in series.points.iter().filter(|p| visible(p)) {
                    let (x0, y0) = px(p[0] - width / 2.0, p[1]);
                    let (x1, y1) = px(p[0] + width / 2.0, bottom_y);
                    let (l, r) = (
                        x0.min(x1).max(rect.0),
                        x0.max(x1).max(x0.min(x1) + 1).min(rect.2),
                    );
                    let (t, b) = (y0.min(y1).max(rect.1), y0.max(y1).min(rect.3));
                    if l < r && t < b {
                        area.draw(&Rectangle::new([(l, t), (r, b)], color.filled()))
                            .map_err(err)?;
                    }
                }
            }
        }
    }
    for r in &panel.ref_lines {
        if !r.value.is_finite() || (panel.y_log && !r.vertical && r.value <= 0.0) {
            continue;
        }
        let style = rgb(r.color).stroke_width(2);
        let (ends, at) = if r.vertical {
            let (x, _) = px(r.value, y_axis.lo);
            let x = f64::from(x);
            (
                [(x, f64::from(rect.1)), (x, f64::from(rect.3))],
                (x as i32 + 4, rect.1 + 6),
            )
        } else {
            // Any x maps to the same y.
            let (_, y) = px(0.0, r.value);
            let y = f64::from(y);
            (
                [(f64::from(rect.0), y), (f64::from(rect.2), y)],
                (rect.0 + 6, y as i32 - 16),
            )
        };
        polyline(area, &ends, rect, style, Some([6.0, 4.0]))?;
        if ends[0].1 >= f64::from(rect.1) && ends[0].1 <= f64::from(rect.3) {
            label(area, &r.label, at.0, at.1, LABEL_PX, r.color)?;
        }
    }
    // Frame.
    area.draw(&Rectangle::new(
        [(rect.0, rect.1), (rect.2, rect.3)],
        rgb(FRAME),
    ))
    .map_err(err)?;
    // Notes, top left.
    for (i, note) in panel.notes.iter().enumerate() {
        let y = rect.1 + 8 + 17 * i as i32;
        let w = text_width_px(note, LABEL_PX) as i32;
        area.draw(&Rectangle::new(
            [(rect.0 + 4, y - 2), (rect.0 + 12 + w, y + 15)],
            rgb(BACKGROUND).mix(0.8).filled(),
        ))
        .map_err(err)?;
        label(area, note, rect.0 + 8, y, LABEL_PX, INK)?;
    }
    draw_legend(area, panel, rect)
}

/// The legend: one row beside the title when `legend_above`, else a boxed list in the top-right corner.
fn draw_legend(area: &PanelArea, panel: &Panel, rect: Rect) -> DrawResult {
    let entries: Vec<&Series> = panel
        .series
        .iter()
        .filter(|s| !s.label.is_empty())
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    if panel.legend_above {
        let widths: Vec<i32> = entries
            .iter()
            .map(|s| text_width_px(&s.label, LABEL_PX) as i32 + 34)
            .collect();
        let mut x = rect.2 - widths.iter().sum::<i32>();
        let y = 16;
        for (s, w) in entries.iter().zip(widths) {
            legend_key(area, s, x + 2, y)?;
            label(area, &s.label, x + 22, y, LABEL_PX, INK)?;
            x += w;
        }
        return Ok(());
    }
    let text_w = entries
        .iter()
        .map(|s| text_width_px(&s.label, LABEL_PX) as i32)
        .max()
        .unwrap_or(0);
    let (box_w, box_h) = (text_w + 36, 8 + 18 * entries.len() as i32);
    let (bx, by) = (rect.2 - box_w - 6, rect.1 + 6);
    area.draw(&Rectangle::new(
        [(bx, by), (bx + box_w, by + box_h)],
        rgb(BACKGROUND).mix(0.85).filled(),
    ))
    .map_err(err)?;
    area.draw(&Rectangle::new(
        [(bx, by), (bx + box_w, by + box_h)],
        rgb(GRID),
    ))
    .map_err(err)?;
    for (i, s) in entries.iter().enumerate() {
        let y = by + 6 + 18 * i as i32;
        legend_key(area, s, bx + 6, y)?;
        label(area, &s.label, bx + 28, y, LABEL_PX, INK)?;
    }
    Ok(())
}

/// The 16 x 10 pixel legend key of a series with its top-left corner at (`x`, `y`).
fn legend_key(area: &PanelArea, s: &Series, x: i32, y: i32) -> DrawResult {
    let style = rgb(s.color).filled();
    let shape_result = match s.mark {
        Mark::Line { .. } => area.draw(&Rectangle::new([(x, y + 5), (x + 16, y + 7)], style)),
        Mark::Dots { .. } => area.draw(&Circle::new((x + 8, y + 6), 4, style)),
        Mark::Bars { .. } => area.draw(&Rectangle::new([(x + 2, y + 1), (x + 14, y + 11)], style)),
    };
    shape_result.map_err(err)
}
