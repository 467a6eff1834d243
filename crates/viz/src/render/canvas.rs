//! Drawing primitives over tiny-skia: colours, dots, strokes, arrows and text in the embedded font
//! (`crate::font`).

use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, PixmapPaint,
    PremultipliedColorU8, Rect, Stroke, StrokeDash, Transform,
};

use crate::font;

/// A line segment between two pixel positions.
pub(crate) type PxSegment = ((f32, f32), (f32, f32));

/// An 8-bit sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rgb(pub u8, pub u8, pub u8);
/// Colour of all text (near black).
pub(crate) const INK: Rgb = Rgb(0x22, 0x24, 0x28);

impl Rgb {
    /// The colour of a [`super::PointState`](super::picture::PointState) legend entry.
    pub fn from_array([r, g, b]: [u8; 3]) -> Rgb {
        Rgb(r, g, b)
    }

    /// This colour with an opacity in [0, 1].
    pub fn with_alpha(self, alpha: f32) -> Color {
        let alpha_u8 = (alpha.clamp(0.0, 1.0) * 255.0).round() as u8;
        Color::from_rgba8(self.0, self.1, self.2, alpha_u8)
    }

    /// This colour, opaque.
    pub fn opaque(self) -> Color {
        self.with_alpha(1.0)
    }

    /// Linear blend: `self` at `t = 0`, `other` at `t = 1`.
    pub fn lerp(self, other: Rgb, t: f32) -> Rgb {
        let t = t.clamp(0.0, 1.0);
        let channel = |a: u8, b: u8| (a as f32 + (b as f32 - a as f32) * t).round() as u8;
        Rgb(
            channel(self.0, other.0),
            channel(self.1, other.1),
            channel(self.2, other.2),
        )
    }

    /// Every channel multiplied by `factor` (clamped to [0, 1]).
    pub fn scaled(self, factor: f32) -> Rgb {
        let factor = factor.clamp(0.0, 1.0);
        let channel = |a: u8| (a as f32 * factor).round() as u8;
        Rgb(channel(self.0), channel(self.1), channel(self.2))
    }
}

/// A solid paint.
pub(crate) fn paint(color: Color, anti_alias: bool) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color(color);
    paint.anti_alias = anti_alias;
    paint
}

/// A stroke with round caps and joins, optionally dashed (dash and gap lengths in pixels).
pub(crate) fn round_stroke(width_px: f32, dash_px: Option<[f32; 2]>) -> Stroke {
    Stroke {
        width: width_px,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        dash: dash_px.and_then(|[on, off]| StrokeDash::new(vec![on, off], 0.0)),
        ..Stroke::default()
    }
}

/// Fills an axis-aligned rectangle; does nothing for an empty one.
pub(crate) fn fill_rect(pixmap: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, color: Color) {
    if let Some(rect) = Rect::from_xywh(x, y, w, h) {
        pixmap.fill_rect(rect, &paint(color, true), Transform::identity(), None);
    }
}

/// Strokes the outline of an axis-aligned rectangle.
pub(crate) fn stroke_rect(
    pixmap: &mut Pixmap,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    width_px: f32,
    color: Color,
) {
    if let Some(rect) = Rect::from_xywh(x, y, w, h) {
        let path = PathBuilder::from_rect(rect);
        let stroke = Stroke {
            width: width_px,
            ..Stroke::default()
        };
        pixmap.stroke_path(
            &path,
            &paint(color, true),
            &stroke,
            Transform::identity(),
            None,
        );
    }
}

/// Draws `panel` onto `canvas` with its top-left corner at `top_left_px` (whole pixels) and frames it with a
/// 1 px line half a pixel outside its `size_px`.
pub(crate) fn place_framed(
    canvas: &mut Pixmap,
    panel: &Pixmap,
    top_left_px: (f32, f32),
    size_px: (f32, f32),
    frame: Color,
) {
    let (left, top) = top_left_px;
    canvas.draw_pixmap(
        left as i32,
        top as i32,
        panel.as_ref(),
        &PixmapPaint::default(),
        Transform::identity(),
        None,
    );
    stroke_rect(
        canvas,
        left - 0.5,
        top - 0.5,
        size_px.0 + 1.0,
        size_px.1 + 1.0,
        1.0,
        frame,
    );
}

/// Fills a disc.
pub(crate) fn fill_circle(pixmap: &mut Pixmap, cx: f32, cy: f32, radius_px: f32, color: Color) {
    if let Some(path) = PathBuilder::from_circle(cx, cy, radius_px) {
        pixmap.fill_path(
            &path,
            &paint(color, true),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

/// Fills a closed polygon (at least three corners).
pub(crate) fn fill_polygon(
    pixmap: &mut Pixmap,
    corners: &[(f32, f32)],
    color: Color,
    anti_alias: bool,
) {
    let Some((&(x0, y0), rest)) = corners.split_first() else {
        return;
    };
    let mut builder = PathBuilder::new();
    builder.move_to(x0, y0);
    for &(x, y) in rest {
        builder.line_to(x, y);
    }
    builder.close();
    if let Some(path) = builder.finish() {
        pixmap.fill_path(
            &path,
            &paint(color, anti_alias),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

/// Strokes a set of separate line segments with one paint.
pub(crate) fn stroke_segments(
    pixmap: &mut Pixmap,
    segments: &[PxSegment],
    stroke: &Stroke,
    color: Color,
) {
    let mut builder = PathBuilder::new();
    for &((x0, y0), (x1, y1)) in segments {
        builder.move_to(x0, y0);
        builder.line_to(x1, y1);
    }
    if let Some(path) = builder.finish() {
        pixmap.stroke_path(
            &path,
            &paint(color, true),
            stroke,
            Transform::identity(),
            None,
        );
    }
}

/// Strokes an open polyline.
pub(crate) fn stroke_polyline(
    pixmap: &mut Pixmap,
    points: &[(f32, f32)],
    stroke: &Stroke,
    color: Color,
) {
    let Some((&(x0, y0), rest)) = points.split_first() else {
        return;
    };
    if rest.is_empty() {
        return;
    }
    let mut builder = PathBuilder::new();
    builder.move_to(x0, y0);
    for &(x, y) in rest {
        builder.line_to(x, y);
    }
    if let Some(path) = builder.finish() {
        pixmap.stroke_path(
            &path,
            &paint(color, true),
            stroke,
            Transform::identity(),
            None,
        );
    }
}

/// Draws a stadium: the segment `a`-`b` swept by a disc of radius `radius_px`.
///
/// This is the exact orthographic shadow of a capsule (see the module doc of `render`).
pub(crate) fn fill_stadium(
    pixmap: &mut Pixmap,
    a: (f32, f32),
    b: (f32, f32),
    radius_px: f32,
    color: Color,
) {
    let length_px = (b.0 - a.0).hypot(b.1 - a.1);
    if length_px < 0.05 {
        // A zero-length stroke draws nothing; the shadow of a sphere is a disc.
        fill_circle(pixmap, a.0, a.1, radius_px, color);
    } else {
        stroke_segments(
            pixmap,
            &[(a, b)],
            &round_stroke(2.0 * radius_px, None),
            color,
        );
    }
}

/// Draws the grasp-to-release arrow: a ringed dot at the grasp point, a shaft and a filled
/// arrowhead whose tip is the release point, all over a white halo so it reads on any
/// background.
pub(crate) fn draw_arrow(pixmap: &mut Pixmap, from: (f32, f32), to: (f32, f32), color: Rgb) {
    let halo = Rgb(0xFF, 0xFF, 0xFF).with_alpha(0.9);
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let length_px = dx.hypot(dy);
    let head_length_px = 18.0_f32.min(0.6 * length_px);
    let head_half_width_px = 0.42 * head_length_px;
    if length_px > 1.0 {
        let (ux, uy) = (dx / length_px, dy / length_px);
        let base = (to.0 - ux * head_length_px, to.1 - uy * head_length_px);
        let head = [
            to,
            (
                base.0 - uy * head_half_width_px,
                base.1 + ux * head_half_width_px,
            ),
            (
                base.0 + uy * head_half_width_px,
                base.1 - ux * head_half_width_px,
            ),
        ];
        // The shaft stops inside the head so its round cap does not poke out of the tip.
        let shaft_end = (
            to.0 - ux * 0.7 * head_length_px,
            to.1 - uy * 0.7 * head_length_px,
        );
        stroke_segments(pixmap, &[(from, shaft_end)], &round_stroke(7.0, None), halo);
        let mut halo_stroke = round_stroke(3.5, None);
        halo_stroke.line_join = LineJoin::Miter;
        let mut outline = head.to_vec();
        outline.push(head[0]);
        stroke_polyline(pixmap, &outline, &halo_stroke, halo);
        stroke_segments(
            pixmap,
            &[(from, shaft_end)],
            &round_stroke(3.0, None),
            color.opaque(),
        );
        fill_polygon(pixmap, &head, color.opaque(), true);
    }
    fill_circle(pixmap, from.0, from.1, 8.0, halo);
    fill_circle(pixmap, from.0, from.1, 6.5, color.opaque());
    fill_circle(pixmap, from.0, from.1, 2.5, Rgb(0xFF, 0xFF, 0xFF).opaque());
}

/// Em size of text at size step `scale` (1 small, 2 normal, 3 large), pixels: 10 px per step, which puts the
/// capitals 7.3 px high per step.
pub(crate) const EM_PX_PER_SCALE: f32 = 10.0;

fn em_px(scale: u32) -> f32 {
    scale.max(1) as f32 * EM_PX_PER_SCALE
}

/// Width of `text` at size step `scale`, pixels.
pub(crate) fn text_width_px(text: &str, scale: u32) -> f32 {
    font::text_width_px(text, em_px(scale))
}

/// Draws `text` at an em size of `size_px` with its top-left corner (the top of its capitals) at (`x`, `y`),
/// blending the glyph coverage over the pixmap (anti-aliased, source-over).
fn draw_text_px(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, size_px: f32, color: Rgb) {
    let (width, height) = (pixmap.width() as i32, pixmap.height() as i32);
    let pixels = pixmap.pixels_mut();
    font::rasterize(text, x.round(), y.round(), size_px, |px, py, coverage| {
        if px < 0 || py < 0 || px >= width || py >= height {
            return;
        }
        let pixel = &mut pixels[(py * width + px) as usize];
        let over = |source: u8, destination: u8| -> u8 {
            (f32::from(source) * coverage + f32::from(destination) * (1.0 - coverage)).round() as u8
        };
        let alpha = over(255, pixel.alpha());
        // Premultiplied channels never exceed alpha; rounding could break that by one.
        let blended = PremultipliedColorU8::from_rgba(
            over(color.0, pixel.red()).min(alpha),
            over(color.1, pixel.green()).min(alpha),
            over(color.2, pixel.blue()).min(alpha),
            alpha,
        );
        if let Some(c) = blended {
            *pixel = c;
        }
    });
}

/// Draws `text` at size step `scale` with its top-left corner (the top of its capitals) at (`x`, `y`); returns
/// the width drawn, pixels.
pub(crate) fn draw_text(
    pixmap: &mut Pixmap,
    text: &str,
    x: f32,
    y: f32,
    scale: u32,
    color: Rgb,
) -> f32 {
    draw_text_px(pixmap, text, x, y, em_px(scale), color);
    text_width_px(text, scale)
}

/// Draws `text` at size step `scale`, shrinking it (never below step 2, or the given step if smaller, so that
/// picture captions stay legible) and finally truncating it with "..." so that it fits in `max_width_px`.
pub(crate) fn draw_text_fitted(
    pixmap: &mut Pixmap,
    text: &str,
    x: f32,
    y: f32,
    scale: u32,
    max_width_px: f32,
    color: Rgb,
) {
    let (size_px, shown) =
        font::fit_text(text, em_px(scale), em_px(scale.clamp(1, 2)), max_width_px);
    draw_text_px(pixmap, &shown, x, y, size_px, color);
}

/// Splits `text` into lines no wider than `max_width_px` at size step `scale`. Runs of two or more spaces
/// separate fields (captions align "reward ...   F1 ..." that way): lines break between fields where possible,
/// inside a field at single spaces otherwise, and a single over-long word gets a line of its own (it is
/// truncated when drawn).
pub(crate) fn wrap_words(text: &str, scale: u32, max_width_px: f32) -> Vec<String> {
    let fits = |line: &str| text_width_px(line, scale) <= max_width_px;
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for (separator, field) in split_fields(text) {
        let joined = if line.is_empty() {
            field.to_string()
        } else {
            format!("{line}{separator}{field}")
        };
        if line.is_empty() || fits(&joined) {
            line = joined;
        } else {
            lines.push(std::mem::take(&mut line));
            line.push_str(field);
        }
        if fits(&line) {
            continue;
        }
        // The line is too long even for one field: break it at single spaces.
        let mut wrapped = wrap_at_single_spaces(&line, &fits);
        line = wrapped.pop().unwrap_or_default();
        lines.extend(wrapped);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Splits `text` into (separator before, field) pairs, where fields are separated by runs
/// of two or more spaces; single spaces stay inside a field. Leading and trailing spaces are
/// dropped.
fn split_fields(text: &str) -> Vec<(&str, &str)> {
    let text = text.trim_matches(' ');
    let mut fields = Vec::new();
    let mut separator = "";
    let mut rest = text;
    while !rest.is_empty() {
        let field_end = rest.find("  ").unwrap_or(rest.len());
        fields.push((separator, &rest[..field_end]));
        let after_field = &rest[field_end..];
        let separator_len = after_field.len() - after_field.trim_start_matches(' ').len();
        separator = &after_field[..separator_len];
        rest = &after_field[separator_len..];
    }
    fields
}

/// Greedy word wrap of `text` at single spaces into lines that `fits` accepts (a single word that does not fit
/// gets a line of its own).
fn wrap_at_single_spaces(text: &str, fits: &dyn Fn(&str) -> bool) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|word| !word.is_empty()) {
        if line.is_empty() {
            line.push_str(word);
            continue;
        }
        let joined = format!("{line} {word}");
        if fits(&joined) {
            line = joined;
        } else {
            lines.push(std::mem::replace(&mut line, word.to_string()));
        }
    }
    lines.push(line);
    lines
}
