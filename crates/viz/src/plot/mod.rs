//! Scientific plots as PNG: the figures written by `bedding plot FILE` and by `bedding reproduce`.
//!
//! A [`Figure`] is a grid of [`Panel`]s, each a pair of linear (or base-10 logarithmic) axes holding [`Series`]
//! of lines, dots or bars, with reference lines and a legend. [`render_png`] rasterises it with tiny-skia and
//! the 8x8 bitmap font of `font8x8`; no system library is involved, and the same figure gives the same bytes.
//!
//! Layout: every panel is [`PANEL_WIDTH_PX`] x [`PANEL_HEIGHT_PX`]; a figure of `n` panels in `c` columns is
//! `c * PANEL_WIDTH_PX` wide and `TITLE_HEIGHT_PX + ceil(n / c) * PANEL_HEIGHT_PX` high ([`figure_size_px`]).
//!
//! The figures of the program's own files are built in [`figures`]: a collection (JSON Lines), a training log
//! (CSV) and an evaluation (`bedding eval --json`).

mod axes;
pub mod figures;
mod text;

#[cfg(test)]
mod tests;

use std::fmt;

use tiny_skia::{Color, FillRule, Mask, PathBuilder, Pixmap, Rect, Transform};

use axes::{Axis, Scale};
use text::{draw_text, draw_text_fitted, draw_text_vertical, text_width_px};

/// Width of one panel, pixels.
pub const PANEL_WIDTH_PX: u32 = 640;
/// Height of one panel, pixels.
pub const PANEL_HEIGHT_PX: u32 = 420;
/// Height of the figure's title band, pixels.
pub const TITLE_HEIGHT_PX: u32 = 44;
/// Most panels in one figure (a larger figure is refused: it would not be readable).
pub const MAX_PANELS: usize = 24;

/// Left margin of the plot area inside a panel (tick labels and the y label), pixels.
const MARGIN_LEFT_PX: f32 = 84.0;
/// Right margin of the plot area, pixels.
const MARGIN_RIGHT_PX: f32 = 18.0;
/// Top margin of the plot area (the panel title), pixels.
const MARGIN_TOP_PX: f32 = 40.0;
/// Bottom margin of the plot area (tick labels and the x label), pixels.
const MARGIN_BOTTOM_PX: f32 = 52.0;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// A polyline through the points in order (broken at non-finite points).
    Line {
        /// Stroke width, pixels.
        width_px: f32,
    },
    /// A dot at each point.
    Dots {
        /// Dot radius, pixels.
        radius_px: f32,
        /// Dot opacity in (0, 1] (low values show density in overplotted clouds).
        opacity: f32,
    },
    /// A bar from y = 0 (or the bottom of a log axis) to each point's y, centred on its x.
    Bars {
        /// Bar width in data units of x.
        width: f64,
    },
}

/// One data series of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text (an empty label keeps the series out of the legend).
    pub label: String,
    /// sRGB colour.
    pub color: [u8; 3],
    /// How it is drawn.
    pub mark: Mark,
    /// The points (x, y) in data units; non-finite points are skipped (and break lines).
    pub points: Vec<[f64; 2]>,
}

/// A horizontal or vertical reference line (a threshold, a mean), drawn dashed.
#[derive(Clone, Debug, PartialEq)]
pub struct RefLine {
    /// `true` for a vertical line at x = `value`, `false` for a horizontal line at y = `value`.
    pub vertical: bool,
    /// Position in data units.
    pub value: f64,
    /// Label drawn beside the line.
    pub label: String,
    /// sRGB colour.
    pub color: [u8; 3],
}

/// One pair of axes with its data.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panel {
    /// Title above the plot area.
    pub title: String,
    /// Label of the x axis (with its unit).
    pub x_label: String,
    /// Label of the y axis (with its unit).
    pub y_label: String,
    /// Base-10 logarithmic y axis (non-positive values are then skipped).
    pub y_log: bool,
    /// The x range shown; `None` fits the data (with the reference lines).
    pub x_range: Option<[f64; 2]>,
    /// The y range shown; `None` fits the data (with the reference lines).
    pub y_range: Option<[f64; 2]>,
    /// Tick labels to use on the x axis instead of numbers: (x, text); `None` keeps numeric ticks.
    pub x_categories: Option<Vec<(f64, String)>>,
    /// The data.
    pub series: Vec<Series>,
    /// Reference lines.
    pub ref_lines: Vec<RefLine>,
    /// Short lines of text drawn in the top-left corner of the plot area (counts, means).
    pub notes: Vec<String>,
    /// Draw the legend in one row beside the title, above the plot area, instead of inside its top-right corner
    /// (for bar charts, whose bars the corner would hide).
    pub legend_above: bool,
}

/// A titled grid of panels.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title across the top.
    pub title: String,
    /// Panels per row (at least 1).
    pub columns: u32,
    /// Width of each panel, pixels ([`PANEL_WIDTH_PX`] unless a wide chart needs more; at least 320).
    pub panel_width_px: u32,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

/// Why a figure cannot be drawn.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlotError {
    /// The figure has no panels, zero columns or more than [`MAX_PANELS`] panels.
    Layout(String),
    /// The PNG encoder failed.
    Encode(String),
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::Layout(m) => write!(f, "cannot lay out the figure: {m}"),
            PlotError::Encode(m) => write!(f, "cannot encode the PNG: {m}"),
        }
    }
}

impl std::error::Error for PlotError {}

/// The size (width, height) in pixels of a figure of `panels` panels of `panel_width_px` in `columns` columns.
pub fn figure_size_px(panels: usize, columns: u32, panel_width_px: u32) -> (u32, u32) {
    let columns = columns.max(1).min(panels.max(1) as u32);
    let rows = panels.div_ceil(columns as usize).max(1) as u32;
    (
        columns * panel_width_px,
        TITLE_HEIGHT_PX + rows * PANEL_HEIGHT_PX,
    )
}

/// Narrowest panel accepted, pixels (the margins and a legend need room).
pub const MIN_PANEL_WIDTH_PX: u32 = 320;
/// Widest panel accepted, pixels.
pub const MAX_PANEL_WIDTH_PX: u32 = 4000;

impl Figure {
    /// The image size (width, height), pixels.
    pub fn size_px(&self) -> (u32, u32) {
        figure_size_px(self.panels.len(), self.columns, self.panel_width_px)
    }
}

const BACKGROUND: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [30, 30, 30];
const GRID: [u8; 3] = [228, 228, 228];
const FRAME: [u8; 3] = [120, 120, 120];

fn color(rgb: [u8; 3], alpha: f32) -> Color {
    Color::from_rgba8(
        rgb[0],
        rgb[1],
        rgb[2],
        (alpha.clamp(0.0, 1.0) * 255.0).round() as u8,
    )
}

/// Draws `figure` and encodes it as PNG. Same figure, same bytes.
pub fn render_png(figure: &Figure) -> Result<Vec<u8>, PlotError> {
    if figure.panels.is_empty() {
        return Err(PlotError::Layout("no panels".into()));
    }
    if figure.columns == 0 {
        return Err(PlotError::Layout("zero columns".into()));
    }
    if figure.panels.len() > MAX_PANELS {
        return Err(PlotError::Layout(format!(
            "{} panels, at most {MAX_PANELS}",
            figure.panels.len()
        )));
    }
    if !(MIN_PANEL_WIDTH_PX..=MAX_PANEL_WIDTH_PX).contains(&figure.panel_width_px) {
        return Err(PlotError::Layout(format!(
            "panel width {} px, must be in [{MIN_PANEL_WIDTH_PX}, {MAX_PANEL_WIDTH_PX}]",
            figure.panel_width_px
        )));
    }
    let (width, height) = figure.size_px();
    let panel_width = figure.panel_width_px;
    let columns = width / panel_width;
    let mut pixmap =
        Pixmap::new(width, height).ok_or_else(|| PlotError::Layout("empty image".into()))?;
    pixmap.fill(color(BACKGROUND, 1.0));
    draw_text_fitted(
        &mut pixmap,
        &figure.title,
        16.0,
        14.0,
        2,
        width as f32 - 32.0,
        INK,
    );
    for (i, panel) in figure.panels.iter().enumerate() {
        let column = i as u32 % columns;
        let row = i as u32 / columns;
        let left = (column * panel_width) as f32;
        let top = (TITLE_HEIGHT_PX + row * PANEL_HEIGHT_PX) as f32;
        draw_panel(&mut pixmap, panel, left, top, panel_width as f32);
    }
    pixmap
        .encode_png()
        .map_err(|e| PlotError::Encode(e.to_string()))
}

/// The finite values of a series along one coordinate, as used for fitting a range.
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

fn draw_panel(pixmap: &mut Pixmap, panel: &Panel, left: f32, top: f32, panel_width: f32) {
    let plot_left = left + MARGIN_LEFT_PX;
    let plot_top = top + MARGIN_TOP_PX;
    let plot_width = panel_width - MARGIN_LEFT_PX - MARGIN_RIGHT_PX;
    let plot_height = PANEL_HEIGHT_PX as f32 - MARGIN_TOP_PX - MARGIN_BOTTOM_PX;
    draw_text_fitted(
        pixmap,
        &panel.title,
        plot_left,
        top + 12.0,
        2,
        plot_width,
        INK,
    );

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
    let to_px = |x: f64, y: f64| -> (f32, f32) {
        (
            plot_left + x_axis.fraction(x) as f32 * plot_width,
            plot_top + (1.0 - y_axis.fraction(y)) as f32 * plot_height,
        )
    };

    // Grid and ticks.
    let grid = text::paint(color(GRID, 1.0));
    let ink = text::paint(color(INK, 1.0));
    let x_ticks: Vec<(f64, String)> = match &panel.x_categories {
        Some(c) => c.clone(),
        None => x_axis.ticks(),
    };
    for (value, label) in &x_ticks {
        let (px, _) = to_px(*value, y_axis.lo);
        if px < plot_left - 0.5 || px > plot_left + plot_width + 0.5 {
            continue;
        }
        // Categories get a tick but no grid line (it would cut through their bars).
        if panel.x_categories.is_none() {
            text::fill_rect(pixmap, px - 0.5, plot_top, 1.0, plot_height, &grid);
        }
        text::fill_rect(pixmap, px - 0.5, plot_top + plot_height, 1.0, 5.0, &ink);
        let w = text_width_px(label, 1);
        draw_text(
            pixmap,
            label,
            px - w / 2.0,
            plot_top + plot_height + 9.0,
            1,
            INK,
        );
    }
    for (value, label) in y_axis.ticks() {
        let (_, py) = to_px(x_axis.lo, value);
        if py < plot_top - 0.5 || py > plot_top + plot_height + 0.5 {
            continue;
        }
        text::fill_rect(pixmap, plot_left, py - 0.5, plot_width, 1.0, &grid);
        text::fill_rect(pixmap, plot_left - 5.0, py - 0.5, 5.0, 1.0, &ink);
        let w = text_width_px(&label, 1);
        draw_text(pixmap, &label, plot_left - 9.0 - w, py - 4.0, 1, INK);
    }
    // Axis labels.
    let xw = text_width_px(&panel.x_label, 1).min(plot_width);
    draw_text_fitted(
        pixmap,
        &panel.x_label,
        plot_left + (plot_width - xw) / 2.0,
        plot_top + plot_height + 28.0,
        1,
        plot_width,
        INK,
    );
    draw_text_vertical(
        pixmap,
        &panel.y_label,
        left + 10.0,
        plot_top + plot_height / 2.0,
        plot_height,
        INK,
    );

    // The data, clipped to the plot area.
    let mut mask = Mask::new(pixmap.width(), pixmap.height());
    if let (Some(mask), Some(rect)) = (
        mask.as_mut(),
        Rect::from_xywh(plot_left, plot_top, plot_width, plot_height),
    ) {
        mask.fill_path(
            &PathBuilder::from_rect(rect),
            FillRule::Winding,
            false,
            Transform::identity(),
        );
    }
    let mask = mask.as_ref();
    let bottom_y = if panel.y_log {
        y_axis.lo
    } else {
        0.0_f64.clamp(y_axis.lo, y_axis.hi)
    };
    for series in &panel.series {
        let paint = text::paint(color(series.color, 1.0));
        let visible =
            |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite() && (!panel.y_log || p[1] > 0.0);
        match series.mark {
            Mark::Line { width_px } => {
                let mut pb = PathBuilder::new();
                let mut pen_down = false;
                for p in &series.points {
                    if !visible(p) {
                        pen_down = false;
                        continue;
                    }
                    let (px, py) = to_px(p[0], p[1]);
                    if pen_down {
                        pb.line_to(px, py);
                    } else {
                        pb.move_to(px, py);
                        pen_down = true;
                    }
                }
                // A series of one point is drawn as a dot.
                let singles: Vec<&[f64; 2]> = series.points.iter().filter(|p| visible(p)).collect();
                if singles.len() == 1 {
                    let (px, py) = to_px(singles[0][0], singles[0][1]);
                    text::fill_circle(pixmap, px, py, width_px.max(2.0), &paint, mask);
                }
                if let Some(path) = pb.finish() {
                    text::stroke_path(pixmap, &path, width_px, None, &paint, mask);
                }
            }
            Mark::Dots { radius_px, opacity } => {
                let paint = text::paint(color(series.color, opacity));
                for p in series.points.iter().filter(|p| visible(p)) {
                    let (px, py) = to_px(p[0], p[1]);
                    text::fill_circle(pixmap, px, py, radius_px, &paint, mask);
                }
            }
            Mark::Bars { width } => {
                for p in series.points.iter().filter(|p| visible(p)) {
                    let (x0, y0) = to_px(p[0] - width / 2.0, p[1]);
                    let (x1, y1) = to_px(p[0] + width / 2.0, bottom_y);
                    let (bx, by) = (x0.min(x1), y0.min(y1));
                    let (bw, bh) = ((x1 - x0).abs().max(1.0), (y1 - y0).abs());
                    if let Some(rect) = Rect::from_xywh(bx, by, bw, bh) {
                        pixmap.fill_rect(rect, &paint, Transform::identity(), mask);
                    }
                }
            }
        }
    }
    for r in &panel.ref_lines {
        if !r.value.is_finite() {
            continue;
        }
        let paint = text::paint(color(r.color, 1.0));
        let mut pb = PathBuilder::new();
        let label_at = if r.vertical {
            let (px, _) = to_px(r.value, y_axis.lo);
            pb.move_to(px, plot_top);
            pb.line_to(px, plot_top + plot_height);
            (px + 4.0, plot_top + 6.0)
        } else {
            let (_, py) = to_px(x_axis.lo, r.value);
            pb.move_to(plot_left, py);
            pb.line_to(plot_left + plot_width, py);
            (plot_left + 6.0, py - 11.0)
        };
        if let Some(path) = pb.finish() {
            text::stroke_path(pixmap, &path, 1.5, Some([6.0, 4.0]), &paint, mask);
        }
        draw_text(pixmap, &r.label, label_at.0, label_at.1, 1, r.color);
    }
    // Frame.
    text::stroke_rect(
        pixmap,
        plot_left,
        plot_top,
        plot_width,
        plot_height,
        &text::paint(color(FRAME, 1.0)),
    );
    // Notes, top left; legend, top right.
    for (i, note) in panel.notes.iter().enumerate() {
        let y = plot_top + 8.0 + 12.0 * i as f32;
        let w = text_width_px(note, 1);
        text::fill_rect(
            pixmap,
            plot_left + 5.0,
            y - 2.0,
            w + 6.0,
            12.0,
            &text::paint(color(BACKGROUND, 0.8)),
        );
        draw_text(pixmap, note, plot_left + 8.0, y, 1, INK);
    }
    let entries: Vec<&Series> = panel
        .series
        .iter()
        .filter(|s| !s.label.is_empty())
        .collect();
    if panel.legend_above && !entries.is_empty() {
        // One row, right-aligned, on the title line.
        let widths: Vec<f32> = entries
            .iter()
            .map(|s| text_width_px(&s.label, 1) + 34.0)
            .collect();
        let mut x = plot_left + plot_width - widths.iter().sum::<f32>();
        let y = top + 16.0;
        for (s, w) in entries.iter().zip(widths) {
            let paint = text::paint(color(s.color, 1.0));
            legend_key(pixmap, s.mark, x + 2.0, y, &paint);
            draw_text(pixmap, &s.label, x + 22.0, y, 1, INK);
            x += w;
        }
    } else if !entries.is_empty() {
        let text_w = entries
            .iter()
            .map(|s| text_width_px(&s.label, 1))
            .fold(0.0, f32::max);
        let box_w = text_w + 34.0;
        let box_h = 8.0 + 14.0 * entries.len() as f32;
        let bx = plot_left + plot_width - box_w - 6.0;
        let by = plot_top + 6.0;
        text::fill_rect(
            pixmap,
            bx,
            by,
            box_w,
            box_h,
            &text::paint(color(BACKGROUND, 0.85)),
        );
        text::stroke_rect(pixmap, bx, by, box_w, box_h, &text::paint(color(GRID, 1.0)));
        for (i, s) in entries.iter().enumerate() {
            let y = by + 6.0 + 14.0 * i as f32;
            let paint = text::paint(color(s.color, 1.0));
            legend_key(pixmap, s.mark, bx + 6.0, y, &paint);
            draw_text(pixmap, &s.label, bx + 28.0, y, 1, INK);
        }
    }
}

/// The 16 x 8 pixel legend key of a mark with its top-left corner at (`x`, `y`).
fn legend_key(pixmap: &mut Pixmap, mark: Mark, x: f32, y: f32, paint: &tiny_skia::Paint) {
    match mark {
        Mark::Line { .. } => text::fill_rect(pixmap, x, y + 3.0, 16.0, 2.0, paint),
        Mark::Dots { .. } => text::fill_circle(pixmap, x + 8.0, y + 4.0, 3.0, paint, None),
        Mark::Bars { .. } => text::fill_rect(pixmap, x + 2.0, y, 12.0, 8.0, paint),
    }
}
