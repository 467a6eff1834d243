//! Rollout pictures: the PNG written by `bedding sim --png FILE`.
//!
//! [`render_rollout_png`] turns one rollout, given as plain data ([`RolloutPicture`]), into a
//! [`IMAGE_WIDTH_PX`] x [`IMAGE_HEIGHT_PX`] PNG that reads like the before/after figures of
//! the paper: a person lying in a bed under a blanket, and which body parts got uncovered.
//!
//! ```text
//! +--------------------------------------------------------------------------+
//! | title                                                                    |
//! | BEFORE: after the drop   AFTER: after the rollout   legend with counts   |
//! | [top view]               [top view]                 orientation, scale   |
//! | SIDE VIEW from the person's right side (before dashed, after solid)     |
//! | caption                                                                  |
//! +--------------------------------------------------------------------------+
//! ```
//!
//! Conventions, in the bed frame (x toward the person's right, y toward the feet, z up):
//! - The top views look straight down on the bed: head at the top (y = -1.05 m is near the
//!   top edge), and the person's right (+x) on the viewer's left, as when standing over a
//!   person lying on their back. Each panel is labelled "HEAD", "FEET", "R" and "L".
//! - The side view looks from the person's right side (from +x toward -x): head on the
//!   left, feet on the right, z up.
//!
//! The blanket is a shaded triangle mesh, painted back to front (the painter's algorithm:
//! ascending mean height in the top views, ascending mean x in the side view) into an opaque
//! layer that is then composited at [`BLANKET_OPACITY`], so the body beneath stays visible and
//! the body points drawn on top are never hidden. The colour of a triangle is
//!
//! ```text
//! c = lerp(c_low, c_high, t) * (k_a + k_d * max(n . l, 0))          (Lambert's cosine law)
//! t = clamp((z_mean - (z_top - 0.12 m)) / 0.35 m, 0, 1)              (height tint)
//! ```
//!
//! with `n` the unit triangle normal turned to face the viewer, `l` a fixed unit light
//! direction and `k_a = 0.55`, `k_d = 0.45`.
//!
//! Body capsules are drawn as their exact orthographic projections: a capsule is the
//! Minkowski sum of a segment and a ball, so its shadow on a plane is the projected segment
//! swept by a disc of the same radius (a stroked line with round caps, width `2 r`).
//!
//! Invariants: this module knows nothing of the cloth, human or task crates' types; it takes
//! plain slices and returns PNG bytes, and it never panics on bad input (it returns
//! [`RenderError`]). Same input, same bytes.

mod canvas;
mod legend;
mod picture;
mod side_view;
mod top_view;

#[cfg(test)]
mod tests;

use tiny_skia::{Color, Pixmap};

use canvas::{INK, Rgb, draw_text_fitted, text_width_px};
pub use picture::{
    BLANKET_OPACITY, IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, MAX_COORDINATE_M, PointState, RenderError,
    RolloutPicture,
};
use side_view::SideView;
use top_view::TopView;

/// Renders the before/after rollout picture and returns it as PNG bytes.
///
/// The input is validated first (consistent lengths, triangle indices in range, finite
/// numbers, positive bed size, non-negative radii); any problem is returned as an error.
pub fn render_rollout_png(picture: &RolloutPicture) -> Result<Vec<u8>, RenderError> {
    let pixmap = render_rollout_pixmap(picture)?;
    pixmap
        .encode_png()
        .map_err(|error| RenderError::Encode(error.to_string()))
}

/// Renders the before/after rollout picture as `(height, width, rgb)`: row-major, 3 bytes per pixel (the pixels of
/// [`render_rollout_png`]'s PNG, for front ends that want an array, such as the Python package's `render()`).
pub fn render_rollout_rgb(
    picture: &RolloutPicture,
) -> Result<(usize, usize, Vec<u8>), RenderError> {
    let pixmap = render_rollout_pixmap(picture)?;
    // The canvas is opaque (a filled background), so premultiplied RGBA is plain RGBA: drop the alpha.
    let rgb = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect();
    Ok((pixmap.height() as usize, pixmap.width() as usize, rgb))
}

/// Colour of the canvas behind the panels (off-white paper).
const PAPER: Rgb = Rgb(0xFA, 0xFA, 0xF7);
/// Left margin of the picture, pixels.
const MARGIN_PX: f32 = 20.0;
/// Top edge of the side-view strip, pixels.
const SIDE_VIEW_TOP_PX: f32 = 760.0;

/// Where everything goes on the canvas, in pixels.
pub(crate) struct Layout {
    /// The "before" top view.
    pub before: TopView,
    /// The "after" top view.
    pub after: TopView,
    /// The side view strip under the top views.
    pub side: SideView,
}

impl Layout {
    /// Lays out the picture for a given bed (the views adapt to unusually large beds).
    pub fn new(picture: &RolloutPicture) -> Layout {
        let top_views_top_px = 92.0;
        let top_view_height_px = 640.0;
        let top_view_width_px = 400.0;
        let gap_px = 30.0;
        let before = TopView::new(
            MARGIN_PX,
            top_views_top_px,
            top_view_width_px,
            top_view_height_px,
            picture.bed_half_extent_m,
        );
        let after = TopView::new(
            MARGIN_PX + top_view_width_px + gap_px,
            top_views_top_px,
            top_view_width_px,
            top_view_height_px,
            picture.bed_half_extent_m,
        );
        let side = SideView::new(
            MARGIN_PX,
            SIDE_VIEW_TOP_PX,
            2.0 * top_view_width_px + gap_px,
            184.0,
            picture,
        );
        Layout {
            before,
            after,
            side,
        }
    }
}

/// Renders the picture into a pixmap (opaque, so premultiplied and straight colours agree).
pub(crate) fn render_rollout_pixmap(picture: &RolloutPicture) -> Result<Pixmap, RenderError> {
    validate(picture)?;
    let mut pixmap = Pixmap::new(IMAGE_WIDTH_PX, IMAGE_HEIGHT_PX)
        .ok_or_else(|| RenderError::Encode("could not allocate the canvas".to_owned()))?;
    pixmap.fill(Color::from_rgba8(PAPER.0, PAPER.1, PAPER.2, 255));
    let layout = Layout::new(picture);
    let width_px = IMAGE_WIDTH_PX as f32;

    draw_text_fitted(
        &mut pixmap,
        &picture.title,
        MARGIN_PX,
        16.0,
        3,
        width_px - 2.0 * MARGIN_PX,
        INK,
    );
    for (view, heading) in [
        (&layout.before, "BEFORE: after the drop"),
        (&layout.after, "AFTER: after the rollout"),
    ] {
        let x = view.panel_left_px + 0.5 * (view.panel_width_px - text_width_px(heading, 2));
        canvas::draw_text(&mut pixmap, heading, x, 66.0, 2, INK);
    }

    let before = top_view::TopViewScene {
        blanket: picture.blanket_before,
        states: picture.states_before,
        earlier_blanket: None,
    };
    let after = top_view::TopViewScene {
        blanket: picture.blanket_after,
        states: picture.states_after,
        earlier_blanket: Some(picture.blanket_before),
    };
    layout.before.draw(&mut pixmap, picture, &before)?;
    layout.after.draw(&mut pixmap, picture, &after)?;
    canvas::draw_text(
        &mut pixmap,
        "SIDE VIEW from the person's right side: blanket before dashed, after blue",
        MARGIN_PX,
        SIDE_VIEW_TOP_PX - 22.0,
        2,
        INK,
    );
    layout.side.draw(&mut pixmap, picture)?;
    legend::draw(
        &mut pixmap,
        picture,
        layout.after.panel_left_px + layout.after.panel_width_px + 30.0,
        92.0,
        layout.after.scale_px_per_m,
    );
    draw_caption(&mut pixmap, &picture.caption);
    Ok(pixmap)
}

/// Draws the caption at the bottom, word-wrapped onto at most two lines of 2x text.
fn draw_caption(pixmap: &mut Pixmap, caption: &str) {
    let max_width_px = IMAGE_WIDTH_PX as f32 - 2.0 * MARGIN_PX;
    let lines = canvas::wrap_words(caption, 2, max_width_px);
    let line_height_px = 22.0;
    let first_line_y_px = IMAGE_HEIGHT_PX as f32 - 12.0 - line_height_px * 2.0 + 6.0;
    for (line_index, line) in lines.iter().take(2).enumerate() {
        draw_text_fitted(
            pixmap,
            line,
            MARGIN_PX,
            first_line_y_px + line_height_px * line_index as f32,
            2,
            max_width_px,
            INK,
        );
    }
}

/// Checks lengths, indices and numbers; see [`render_rollout_png`].
fn validate(picture: &RolloutPicture) -> Result<(), RenderError> {
    let [half_x, half_y] = picture.bed_half_extent_m;
    check_finite("bed_half_extent_m", 0, &[half_x, half_y])?;
    if half_x <= 0.0 || half_y <= 0.0 {
        return Err(RenderError::Invalid {
            field: "bed_half_extent_m",
            reason: "must be positive",
        });
    }
    check_finite("mattress_top_z_m", 0, &[picture.mattress_top_z_m])?;
    if picture.mattress_top_z_m <= 0.0 {
        return Err(RenderError::Invalid {
            field: "mattress_top_z_m",
            reason: "must be above the floor (positive)",
        });
    }
    let vertex_count = picture.blanket_before.len();
    check_length("blanket_after", vertex_count, picture.blanket_after.len())?;
    let point_count = picture.points.len();
    check_length("states_before", point_count, picture.states_before.len())?;
    check_length("states_after", point_count, picture.states_after.len())?;
    for (triangle, indices) in picture.triangles.iter().enumerate() {
        for &index in indices {
            if index as usize >= vertex_count {
                return Err(RenderError::IndexOutOfRange {
                    triangle,
                    index,
                    vertex_count,
                });
            }
        }
    }
    for (field, positions) in [
        ("blanket_before", picture.blanket_before),
        ("blanket_after", picture.blanket_after),
        ("points", picture.points),
    ] {
        for (element, position) in positions.iter().enumerate() {
            check_finite(field, element, position)?;
        }
    }
    for (element, (a, b, radius_m)) in picture.body_capsules.iter().enumerate() {
        check_finite("body_capsules", element, a)?;
        check_finite("body_capsules", element, b)?;
        check_finite("body_capsules", element, &[*radius_m])?;
        if *radius_m < 0.0 {
            return Err(RenderError::Invalid {
                field: "body_capsules",
                reason: "radius must not be negative",
            });
        }
    }
    check_finite("grasp_m", 0, &picture.grasp_m)?;
    check_finite("release_m", 0, &picture.release_m)?;
    if let Some(via) = &picture.via_m {
        check_finite("via_m", 0, via)?;
    }
    if let Some([grasp, release]) = &picture.second_pull_m {
        check_finite("second_pull_m", 0, grasp)?;
        check_finite("second_pull_m", 1, release)?;
    }
    Ok(())
}

/// Fails unless `found == expected`.
fn check_length(field: &'static str, expected: usize, found: usize) -> Result<(), RenderError> {
    if found == expected {
        Ok(())
    } else {
        Err(RenderError::LengthMismatch {
            field,
            expected,
            found,
        })
    }
}

/// Fails unless every value is finite and within [`MAX_COORDINATE_M`].
fn check_finite(field: &'static str, element: usize, values: &[f32]) -> Result<(), RenderError> {
    if values
        .iter()
        .all(|value| value.is_finite() && value.abs() <= MAX_COORDINATE_M)
    {
        Ok(())
    } else {
        Err(RenderError::NonFinite { field, element })
    }
}
