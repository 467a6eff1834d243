//! The 8x8 bitmap font shared by the rollout pictures (`render`) and the plots (`plot`): glyph lookup, text width
//! and the fit-or-truncate rule of a label in a fixed width.

use font8x8::UnicodeFonts;

/// Side of one glyph cell of the 8x8 font, before scaling, pixels.
pub(crate) const GLYPH_PX: f32 = 8.0;

/// Width of `text` drawn at integer `scale`, pixels.
pub(crate) fn text_width_px(text: &str, scale: u32) -> f32 {
    text.chars().count() as f32 * GLYPH_PX * scale as f32
}

/// The 8x8 bitmap of a character (rows top to bottom, bit 0 leftmost), `?` if unknown.
pub(crate) fn glyph(character: char) -> [u8; 8] {
    font8x8::BASIC_FONTS
        .get(character)
        .or_else(|| font8x8::LATIN_FONTS.get(character))
        .or_else(|| font8x8::BASIC_FONTS.get('?'))
        .unwrap_or([0; 8])
}

/// The scale and the text to draw so that `text` fits in `max_width_px`: the largest scale from `scale` down to
/// `min_scale` at which it fits, else `min_scale` with the text truncated and ended with "...".
pub(crate) fn fit_text(text: &str, scale: u32, min_scale: u32, max_width_px: f32) -> (u32, String) {
    let min_scale = min_scale.max(1);
    let mut scale = scale.max(min_scale);
    while scale > min_scale && text_width_px(text, scale) > max_width_px {
        scale -= 1;
    }
    let max_chars = (max_width_px / (GLYPH_PX * scale as f32)).floor() as usize;
    if text.chars().count() <= max_chars {
        (scale, text.to_string())
    } else {
        let kept: String = text.chars().take(max_chars.saturating_sub(3)).collect();
        (scale, format!("{kept}..."))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_text_shrinks_the_scale_before_truncating() {
        assert_eq!(fit_text("abcd", 3, 1, 100.0), (3, "abcd".to_string()));
        // 4 chars at scale 3 are 96 px: at 64 px it drops to scale 2 (64 px), which fits.
        assert_eq!(fit_text("abcd", 3, 1, 64.0), (2, "abcd".to_string()));
        // 10 chars at scale 1 are 80 px: 48 px keeps 6 chars, i.e. 3 and "...".
        assert_eq!(
            fit_text("abcdefghij", 2, 1, 48.0),
            (1, "abc...".to_string())
        );
        // The floor of the scale is respected.
        assert_eq!(fit_text("abcdefghij", 3, 2, 48.0), (2, "...".to_string()));
    }

    #[test]
    fn unknown_characters_draw_as_a_question_mark() {
        assert_eq!(glyph('\u{2603}'), glyph('?'));
        assert_ne!(glyph('a'), [0; 8]);
    }
}
