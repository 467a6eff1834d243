//! Scientific plots as PNG: the figures written by `bedding plot FILE` and by `bedding reproduce`.
//!
//! A [`Figure`] is a grid of [`Panel`]s, each a pair of linear (or base-10 logarithmic) axes holding [`Series`]
//! of lines, dots or bars, with reference lines and a legend. [`render_png`] draws it with plotters (bitmap
//! backend, the grid, ticks, tick labels and axis labels of its chart builder) in the embedded DejaVu Sans font
//! (`crate::font`) and encodes it with tiny-skia's PNG encoder; no system library is involved, and the same
//! figure gives the same bytes.
//!
//! Layout: every panel is [`PANEL_WIDTH_PX`] x [`PANEL_HEIGHT_PX`]; a figure of `n` panels in `c` columns is
//! `c * PANEL_WIDTH_PX` wide and `TITLE_HEIGHT_PX + ceil(n / c) * PANEL_HEIGHT_PX` high ([`figure_size_px`]).
//!
//! The figures of the program's own outputs are built in [`figures`] from typed data: a collection, a training
//! log and an evaluation.

mod axes;
pub mod figures;
mod model;
mod panel;

#[cfg(test)]
mod tests;

use plotters::prelude::*;

use crate::font::{self, FAMILY, fit_text};
use model::{BACKGROUND, INK};
pub use model::{
    Figure, MAX_PANEL_WIDTH_PX, MAX_PANELS, MIN_PANEL_WIDTH_PX, Mark, PANEL_HEIGHT_PX,
    PANEL_WIDTH_PX, Panel, PlotError, RefLine, Series, TITLE_HEIGHT_PX, figure_size_px,
};

/// Em size of the figure title, pixels.
const FIGURE_TITLE_PX: f32 = 20.0;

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
    font::register_with_plotters();
    let (width, height) = figure.size_px();
    let columns = width / figure.panel_width_px;
    let rows = height.saturating_sub(TITLE_HEIGHT_PX) / PANEL_HEIGHT_PX;
    let mut rgb = vec![0u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        let draw_err = |e: String| PlotError::Draw(e);
        root.fill(&RGBColor(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2]))
            .map_err(|e| draw_err(format!("{e:?}")))?;
        let (size, title) = fit_text(&figure.title, FIGURE_TITLE_PX, 12.0, width as f32 - 32.0);
        if !title.is_empty() {
            let style = (FAMILY, f64::from(size))
                .into_font()
                .color(&RGBColor(INK[0], INK[1], INK[2]));
            root.draw(&Text::new(title, (16, 12), style))
                .map_err(|e| draw_err(format!("{e:?}")))?;
        }
        let (_, body) = root.split_vertically(TITLE_HEIGHT_PX);
        let cells = body.split_evenly((rows as usize, columns as usize));
        for (panel, cell) in figure.panels.iter().zip(&cells) {
            panel::draw_panel(cell, panel).map_err(draw_err)?;
        }
        root.present().map_err(|e| draw_err(format!("{e:?}")))?;
    }
    encode_png(width, height, &rgb)
}

/// PNG bytes of an opaque RGB image (tiny-skia's encoder, the one the rollout pictures use).
fn encode_png(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, PlotError> {
    let mut pixmap = tiny_skia::Pixmap::new(width, height)
        .ok_or_else(|| PlotError::Layout("empty image".into()))?;
    for (pixel, c) in pixmap.pixels_mut().iter_mut().zip(rgb.chunks_exact(3)) {
        *pixel = tiny_skia::ColorU8::from_rgba(c[0], c[1], c[2], 255).premultiply();
    }
    pixmap
        .encode_png()
        .map_err(|e| PlotError::Encode(e.to_string()))
}
