//! Drawing primitives of the plots: paints, rectangles, discs, strokes and 8x8 bitmap text (horizontal and
//! rotated a quarter turn for y labels).

use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Mask, Paint, Path, PathBuilder, Pixmap, Rect, Stroke,
    StrokeDash, Transform,
};

pub(crate) use crate::font::text_width_px;
use crate::font::{GLYPH_PX, fit_text, glyph};

/// An anti-aliased solid paint.
pub(crate) fn paint(color: Color) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color(color);
    paint.anti_alias = true;
    paint
}

/// Fills an axis-aligned rectangle (nothing for an empty one).
pub(crate) fn fill_rect(pixmap: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, paint: &Paint) {
    if let Some(rect) = Rect::from_xywh(x, y, w, h) {
        pixmap.fill_rect(rect, paint, Transform::identity(), None);
    }
}

/// Strokes the 1-pixel outline of an axis-aligned rectangle.
pub(crate) fn stroke_rect(pixmap: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, paint: &Paint) {
    if let Some(rect) = Rect::from_xywh(x, y, w, h) {
        let stroke = Stroke {
            width: 1.0,
            ..Stroke::default()
        };
        pixmap.stroke_path(
            &PathBuilder::from_rect(rect),
            paint,
            &stroke,
            Transform::identity(),
            None,
        );
    }
}

/// Fills a disc, optionally clipped by `mask`.
pub(crate) fn fill_circle(
    pixmap: &mut Pixmap,
    cx: f32,
    cy: f32,
    radius_px: f32,
    paint: &Paint,
    mask: Option<&Mask>,
) {
    if let Some(path) = PathBuilder::from_circle(cx, cy, radius_px) {
        pixmap.fill_path(&path, paint, FillRule::Winding, Transform::identity(), mask);
    }
}

/// Strokes `path` with round caps and joins, optionally dashed (dash and gap lengths, pixels).
pub(crate) fn stroke_path(
    pixmap: &mut Pixmap,
    path: &Path,
    width_px: f32,
    dash_px: Option<[f32; 2]>,
    paint: &Paint,
    mask: Option<&Mask>,
) {
    let stroke = Stroke {
        width: width_px,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        dash: dash_px.and_then(|[on, off]| StrokeDash::new(vec![on, off], 0.0)),
        ..Stroke::default()
    };
    pixmap.stroke_path(path, paint, &stroke, Transform::identity(), mask);
}

/// Paints the set bits of `text`'s glyphs through `place`, which maps (column of the text in font pixels, row
/// in font pixels) to the top-left corner of that font pixel in the image.
fn draw_glyphs(
    pixmap: &mut Pixmap,
    text: &str,
    scale: u32,
    rgb: [u8; 3],
    place: impl Fn(f32, f32) -> (f32, f32),
) {
    let cell_px = scale as f32;
    let mut ink = paint(Color::from_rgba8(rgb[0], rgb[1], rgb[2], 255));
    // Glyphs are snapped to whole pixels and drawn without anti-aliasing, so they stay crisp.
    ink.anti_alias = false;
    for (column, character) in text.chars().enumerate() {
        for (row, bits) in glyph(character).into_iter().enumerate() {
            for bit in 0..8 {
                if bits & (1 << bit) != 0 {
                    let (x, y) = place(column as f32 * GLYPH_PX + bit as f32, row as f32);
                    if let Some(rect) = Rect::from_xywh(x.round(), y.round(), cell_px, cell_px) {
                        pixmap.fill_rect(rect, &ink, Transform::identity(), None);
                    }
                }
            }
        }
    }
}

/// Draws `text` with its top-left corner at (`x`, `y`), each font pixel a `scale` x `scale` square.
pub(crate) fn draw_text(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, scale: u32, rgb: [u8; 3]) {
    let s = scale as f32;
    draw_glyphs(pixmap, text, scale, rgb, |u, v| (x + u * s, y + v * s));
}

/// Draws `text` at `scale`, dropping to scale 1 and finally truncating with "..." so that it fits in
/// `max_width_px`.
pub(crate) fn draw_text_fitted(
    pixmap: &mut Pixmap,
    text: &str,
    x: f32,
    y: f32,
    scale: u32,
    max_width_px: f32,
    rgb: [u8; 3],
) {
    let (scale, shown) = fit_text(text, scale, 1, max_width_px);
    draw_text(pixmap, &shown, x, y, scale, rgb);
}

/// Draws `text` at scale 1 rotated a quarter turn counter-clockwise (reading bottom to top), its baseline side
/// at `x` and centred vertically on `centre_y`; truncated with "..." to `max_length_px`.
pub(crate) fn draw_text_vertical(
    pixmap: &mut Pixmap,
    text: &str,
    x: f32,
    centre_y: f32,
    max_length_px: f32,
    rgb: [u8; 3],
) {
    let max_chars = (max_length_px / GLYPH_PX).floor() as usize;
    let shown: String = if text.chars().count() <= max_chars {
        text.to_string()
    } else {
        let kept: String = text.chars().take(max_chars.saturating_sub(3)).collect();
        format!("{kept}...")
    };
    let length = text_width_px(&shown, 1);
    let bottom = centre_y + length / 2.0;
    // Rotation by +90 degrees on screen: text column u runs up the image, glyph row v runs right.
    draw_glyphs(pixmap, &shown, 1, rgb, |u, v| (x + v, bottom - u - 1.0));
}
