//! The data model of a figure: a titled grid of panels, each with series, reference lines, notes and a legend;
//! sizes and limits of the layout; the colours of the frame.

use std::fmt;

/// Width of one panel, pixels.
pub const PANEL_WIDTH_PX: u32 = 640;
/// Height of one panel, pixels.
pub const PANEL_HEIGHT_PX: u32 = 420;
/// Height of the figure's title band, pixels.
pub const TITLE_HEIGHT_PX: u32 = 44;
/// Most panels in one figure (a larger figure is refused: it would not be readable).
pub const MAX_PANELS: usize = 24;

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
    /// Drawing failed (a plotters error).
    Draw(String),
    /// The PNG encoder failed.
    Encode(String),
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::Layout(m) => write!(f, "cannot lay out the figure: {m}"),
            PlotError::Draw(m) => write!(f, "cannot draw the figure: {m}"),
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

pub(crate) const BACKGROUND: [u8; 3] = [255, 255, 255];
pub(crate) const INK: [u8; 3] = [30, 30, 30];
pub(crate) const GRID: [u8; 3] = [228, 228, 228];
pub(crate) const FRAME: [u8; 3] = [120, 120, 120];
