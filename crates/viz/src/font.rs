//! The one font of every picture (rollout pictures and plots): DejaVu Sans, embedded from `assets/` (Bitstream
//! Vera licence, `assets/LICENSE-DejaVu.txt`), rasterised with `ab_glyph`. Text width, the fit-or-truncate rule
//! of a label in a fixed width, and glyph coverage for the tiny-skia pictures; the plots hand the same bytes to
//! plotters ([`register_with_plotters`]).

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};

/// The embedded TrueType file (DejaVu Sans 2.37).
pub(crate) const FONT_TTF: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name the plots ask plotters for.
pub(crate) const FAMILY: &str = "sans-serif";

/// The parsed font (parsed once).
fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_TTF).expect("the embedded font parses"))
}

/// Registers the embedded font with plotters as [`FAMILY`] (once; later calls do nothing).
pub(crate) fn register_with_plotters() {
    static REGISTERED: OnceLock<()> = OnceLock::new();
    REGISTERED.get_or_init(|| {
        // The bytes are the ones `font()` parses, so registration cannot fail.
        let _ =
            plotters::style::register_font(FAMILY, plotters::style::FontStyle::Normal, FONT_TTF);
    });
}

/// Height of a capital letter at an em size of `size_px`, pixels (DejaVu Sans: 0.729 em).
pub(crate) fn cap_height_px(size_px: f32) -> f32 {
    let f = font();
    let units = f.units_per_em().unwrap_or(2048.0);
    let cap = f
        .outline(f.glyph_id('H'))
        .map_or(0.729 * units, |o| (o.bounds.max.y - o.bounds.min.y).abs());
    size_px * cap / units
}

/// Width of `text` at an em size of `size_px` (advances and kerning), pixels.
pub(crate) fn text_width_px(text: &str, size_px: f32) -> f32 {
    let f = font().as_scaled(PxScale::from(size_px));
    let mut width = 0.0;
    let mut previous = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = previous {
            width += f.kern(p, id);
        }
        width += f.h_advance(id);
        previous = Some(id);
    }
    width
}

/// The size and the text to draw so that `text` fits in `max_width_px`: the largest size from `size_px` down to
/// `min_size_px` (in steps of 1 px) at which it fits, else `min_size_px` with the text truncated and ended with
/// "...".
pub(crate) fn fit_text(
    text: &str,
    size_px: f32,
    min_size_px: f32,
    max_width_px: f32,
) -> (f32, String) {
    let min_size_px = min_size_px.max(1.0);
    let mut size = size_px.max(min_size_px);
    while size > min_size_px && text_width_px(text, size) > max_width_px {
        size = (size - 1.0).max(min_size_px);
    }
    if text_width_px(text, size) <= max_width_px {
        return (size, text.to_string());
    }
    let chars: Vec<char> = text.chars().collect();
    let mut kept = chars.len();
    loop {
        let shown: String = chars[..kept].iter().collect::<String>() + "...";
        if kept == 0 || text_width_px(&shown, size) <= max_width_px {
            return (size, shown);
        }
        kept -= 1;
    }
}

/// Calls `put(x, y, coverage)` for every pixel that `text` at an em size of `size_px` covers, with the text's
/// top-left corner (the top of its capitals) at (`x`, `y`) and coverage in (0, 1].
pub(crate) fn rasterize(
    text: &str,
    x: f32,
    y: f32,
    size_px: f32,
    mut put: impl FnMut(i32, i32, f32),
) {
    let scale = PxScale::from(size_px);
    let f = font().as_scaled(scale);
    let baseline = y + cap_height_px(size_px);
    let mut caret = x;
    let mut previous = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = previous {
            caret += f.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, point(caret, baseline));
        if let Some(outline) = font().outline_glyph(glyph) {
            let bounds = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                if coverage > 0.0 {
                    put(
                        bounds.min.x as i32 + gx as i32,
                        bounds.min.y as i32 + gy as i32,
                        coverage.min(1.0),
                    );
                }
            });
        }
        caret += f.h_advance(id);
        previous = Some(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_text_shrinks_the_size_before_truncating() {
        let wide = text_width_px("abcd", 20.0);
        assert_eq!(
            fit_text("abcd", 20.0, 8.0, wide + 1.0),
            (20.0, "abcd".to_string())
        );
        let (size, shown) = fit_text("abcd", 20.0, 8.0, 0.6 * wide);
        assert!(
            (8.0..20.0).contains(&size) && shown == "abcd",
            "{size} {shown}"
        );
        let (size, shown) = fit_text(
            "abcdefghijklmnop",
            20.0,
            10.0,
            text_width_px("abcdef", 10.0),
        );
        assert_eq!(size, 10.0);
        assert!(shown.ends_with("...") && shown.len() < 16, "{shown}");
        assert!(text_width_px(&shown, size) <= text_width_px("abcdef", 10.0));
    }

    #[test]
    fn text_grows_with_its_size_and_length() {
        assert!(text_width_px("ab", 10.0) > text_width_px("a", 10.0));
        assert!((text_width_px("ab", 20.0) - 2.0 * text_width_px("ab", 10.0)).abs() < 0.5);
        assert!(
            (cap_height_px(10.0) - 7.29).abs() < 0.1,
            "{}",
            cap_height_px(10.0)
        );
    }

    #[test]
    fn glyphs_cover_pixels_inside_their_box_and_unknown_characters_still_draw() {
        let mut pixels = Vec::new();
        rasterize("H", 10.0, 20.0, 20.0, |x, y, c| pixels.push((x, y, c)));
        assert!(!pixels.is_empty());
        let cap = cap_height_px(20.0);
        for &(x, y, _) in &pixels {
            assert!(
                (9..=10 + 20).contains(&x) && (19..=(20.0 + cap) as i32 + 1).contains(&y),
                "{x} {y}"
            );
        }
        let mut unknown = 0;
        rasterize("\u{1F600}", 0.0, 0.0, 20.0, |_, _, _| unknown += 1);
        assert!(unknown > 0, "a missing glyph draws the font's box");
    }
}
