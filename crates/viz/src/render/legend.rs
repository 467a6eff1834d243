//! The legend column: point states with their counts before and after, the drawing styles,
//! the orientation convention and a scale bar.

use tiny_skia::Pixmap;

use super::canvas::{self, INK, Rgb};
use super::picture::{BLANKET_OPACITY, IMAGE_WIDTH_PX, PointState, RolloutPicture};
use super::top_view::{
    ARROW, BLANKET_EDGE, BLANKET_HIGH, BLANKET_LOW, BODY, BODY_EDGE, EARLIER_BLANKET_EDGE,
    MATTRESS, draw_point_marker,
};

/// Secondary text (explanations under the legend).
const NOTE: Rgb = Rgb(0x55, 0x58, 0x5E);
/// Height of one legend row, pixels.
const ROW_PX: f32 = 30.0;

/// Draws the legend with its top-left corner at (`left_px`, `top_px`); `top_view_scale_px_per_m`
/// sizes the scale bar.
pub(crate) fn draw(
    pixmap: &mut Pixmap,
    picture: &RolloutPicture,
    left_px: f32,
    top_px: f32,
    top_view_scale_px_per_m: f32,
) {
    let right_px = IMAGE_WIDTH_PX as f32 - 16.0;
    let after_column_right_px = right_px;
    let before_column_right_px = right_px - 94.0;
    let label_left_px = left_px + 26.0;
    let style_label_left_px = left_px + 44.0;
    let mut y = top_px;

    canvas::draw_text(pixmap, "BODY POINTS", left_px, y, 2, INK);
    for (text, column_right_px) in [
        ("before", before_column_right_px),
        ("after", after_column_right_px),
    ] {
        let x = column_right_px - canvas::text_width_px(text, 2);
        canvas::draw_text(pixmap, text, x, y, 2, NOTE);
    }
    y += ROW_PX + 2.0;
    let outline = Rgb(0x2A, 0x2A, 0x2A).with_alpha(0.85);
    for state in PointState::ALL {
        let centre_y = y + 8.0;
        let fill = Rgb::from_array(state.colour_rgb8());
        // The swatch is the marker itself, enlarged, so it matches the panels at a glance.
        canvas::fill_circle(pixmap, left_px + 8.0, centre_y, 8.0, outline);
        canvas::fill_circle(pixmap, left_px + 8.0, centre_y, 6.5, fill.opaque());
        if matches!(state, PointState::Head | PointState::HeadCovered) {
            canvas::fill_circle(
                pixmap,
                left_px + 8.0,
                centre_y,
                2.8,
                Rgb(0xFF, 0xFF, 0xFF).opaque(),
            );
        }
        canvas::draw_text(pixmap, state.label(), label_left_px, y, 2, INK);
        for (states, column_right_px) in [
            (picture.states_before, before_column_right_px),
            (picture.states_after, after_column_right_px),
        ] {
            let count = states.iter().filter(|s| **s == state).count().to_string();
            let x = column_right_px - canvas::text_width_px(&count, 2);
            canvas::draw_text(pixmap, &count, x, y, 2, INK);
        }
        y += ROW_PX;
    }
    // The small in-panel markers, for reference.
    let mut marker_x = label_left_px;
    canvas::draw_text(pixmap, "in the views:", label_left_px, y + 2.0, 1, NOTE);
    marker_x += canvas::text_width_px("in the views: ", 1) + 6.0;
    for state in PointState::ALL {
        let fill = Rgb::from_array(state.colour_rgb8()).opaque();
        draw_point_marker(pixmap, marker_x, y + 6.0, state, fill, outline);
        marker_x += 18.0;
    }
    y += ROW_PX;

    canvas::draw_text(pixmap, "DRAWING", left_px, y, 2, INK);
    y += ROW_PX;
    // Blanket swatch: the height tint from low to high, composited like the panels.
    for step in 0..6 {
        let t = step as f32 / 5.0;
        let colour = MATTRESS.lerp(BLANKET_LOW.lerp(BLANKET_HIGH, t), BLANKET_OPACITY);
        canvas::fill_rect(
            pixmap,
            left_px + step as f32 * 4.0,
            y - 2.0,
            4.0,
            20.0,
            colour.opaque(),
        );
    }
    canvas::stroke_rect(
        pixmap,
        left_px,
        y - 2.0,
        24.0,
        20.0,
        1.3,
        BLANKET_EDGE.with_alpha(0.8),
    );
    canvas::draw_text(
        pixmap,
        "blanket (dark = low)",
        style_label_left_px,
        y,
        2,
        INK,
    );
    y += ROW_PX;
    canvas::fill_stadium(
        pixmap,
        (left_px + 5.0, y + 8.0),
        (left_px + 19.0, y + 8.0),
        7.5,
        BODY_EDGE.opaque(),
    );
    canvas::fill_stadium(
        pixmap,
        (left_px + 5.0, y + 8.0),
        (left_px + 19.0, y + 8.0),
        6.0,
        BODY.opaque(),
    );
    canvas::draw_text(pixmap, "body capsules", style_label_left_px, y, 2, INK);
    y += ROW_PX;
    canvas::draw_arrow(
        pixmap,
        (left_px + 2.0, y + 8.0),
        (left_px + 30.0, y + 8.0),
        ARROW,
    );
    canvas::draw_text(pixmap, "grasp -> release", style_label_left_px, y, 2, INK);
    y += ROW_PX;
    for (dash, colour, text) in [
        (Some([7.0, 5.0]), EARLIER_BLANKET_EDGE, "blanket before"),
        (None, BLANKET_EDGE, "blanket after"),
    ] {
        canvas::stroke_segments(
            pixmap,
            &[((left_px, y + 8.0), (left_px + 30.0, y + 8.0))],
            &canvas::round_stroke(2.0, dash),
            colour.opaque(),
        );
        canvas::draw_text(pixmap, text, style_label_left_px, y, 2, INK);
        y += ROW_PX;
    }

    y += 6.0;
    canvas::draw_text(pixmap, "ORIENTATION", left_px, y, 2, INK);
    y += ROW_PX;
    for line in [
        "Top views: seen from above,",
        "head at the top, the person's",
        "right side (R, +x) on the",
        "viewer's left.",
        "Side view: seen from the",
        "person's right, head left.",
    ] {
        canvas::draw_text(pixmap, line, left_px, y, 2, NOTE);
        y += 22.0;
    }
    y += 14.0;
    // Scale bar: 0.5 m at the top views' scale.
    let bar_px = 0.5 * top_view_scale_px_per_m;
    canvas::stroke_segments(
        pixmap,
        &[
            ((left_px, y + 8.0), (left_px + bar_px, y + 8.0)),
            ((left_px, y + 2.0), (left_px, y + 14.0)),
            ((left_px + bar_px, y + 2.0), (left_px + bar_px, y + 14.0)),
        ],
        &canvas::round_stroke(2.0, None),
        INK.opaque(),
    );
    canvas::draw_text(
        pixmap,
        "0.5 m (top views)",
        left_px + bar_px + 12.0,
        y,
        2,
        NOTE,
    );
}
