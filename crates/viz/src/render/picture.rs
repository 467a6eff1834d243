//! The data of a rollout picture and its errors: what a caller hands to [`super::render_rollout_png`], shared
//! by the views that draw it.

use std::fmt;

/// Width of the rendered picture, pixels.
pub const IMAGE_WIDTH_PX: u32 = 1400;
/// Height of the rendered picture, pixels.
pub const IMAGE_HEIGHT_PX: u32 = 1000;
/// Opacity of the blanket layer over the bed and the body (0 = invisible, 1 = opaque).
pub const BLANKET_OPACITY: f32 = 0.62;
/// Largest absolute coordinate accepted, metres: a bed scene spans a few metres, and far
/// larger values mean corrupted data (and would stress the rasteriser's fixed-point maths).
pub const MAX_COORDINATE_M: f32 = 100.0;

/// State of one body point after the rollout, for colouring.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PointState {
    /// A point of the target body part that is uncovered (success).
    TargetUncovered,
    /// A point of the target body part that is still under the blanket.
    TargetCovered,
    /// A point outside the target that got uncovered (an error the reward penalises).
    NonTargetUncovered,
    /// A point outside the target that stays covered (neutral, as it should be).
    NonTargetCovered,
    /// A point of the head, uncovered as the reward asks (or with its coverage not given).
    Head,
    /// A point of the head under the blanket (the reward penalises it heavily).
    HeadCovered,
}

impl PointState {
    /// Every state, in legend order.
    pub const ALL: [PointState; 6] = [
        PointState::TargetUncovered,
        PointState::TargetCovered,
        PointState::NonTargetUncovered,
        PointState::NonTargetCovered,
        PointState::Head,
        PointState::HeadCovered,
    ];

    /// Short legend label, lower case.
    pub fn label(self) -> &'static str {
        match self {
            PointState::TargetUncovered => "target uncovered",
            PointState::TargetCovered => "target covered",
            PointState::NonTargetUncovered => "non-target uncovered",
            PointState::NonTargetCovered => "non-target covered",
            PointState::Head => "head",
            PointState::HeadCovered => "head covered",
        }
    }

    /// Fill colour of the dot (and its legend swatch) as 8-bit sRGB.
    ///
    /// Chosen to stay apart under the common colour-vision deficiencies: Okabe-Ito bluish
    /// green and orange, the IBM design magenta, a neutral slate, and for the head (drawn as
    /// rings, so shape tells it apart too) Okabe-Ito yellow and vermillion.
    pub fn colour_rgb8(self) -> [u8; 3] {
        match self {
            PointState::TargetUncovered => [0x00, 0x9E, 0x73],
            PointState::TargetCovered => [0xE6, 0x9F, 0x00],
            PointState::NonTargetUncovered => [0xDC, 0x26, 0x7F],
            PointState::NonTargetCovered => [0x7D, 0x8C, 0xA3],
            PointState::Head => [0xF0, 0xE4, 0x42],
            PointState::HeadCovered => [0xD5, 0x5E, 0x00],
        }
    }
}

/// Everything the rollout picture shows, as plain data in the bed frame (metres).
#[derive(Clone, Debug)]
pub struct RolloutPicture<'a> {
    /// Mattress half extents (x, y), metres: the mattress is x in [-hx, hx], y in [-hy, hy]
    /// (the workspace bed is (0.44, 1.05)).
    pub bed_half_extent_m: [f32; 2],
    /// Height of the mattress top above the floor, metres (the workspace bed: 0.58).
    pub mattress_top_z_m: f32,
    /// Blanket mesh triangles, as indices into `blanket_before` and `blanket_after`.
    pub triangles: &'a [[u32; 3]],
    /// Blanket vertex positions after the drop (before the action), metres.
    pub blanket_before: &'a [[f32; 3]],
    /// Blanket vertex positions after the rollout, metres (same length as `blanket_before`).
    pub blanket_after: &'a [[f32; 3]],
    /// Body collision capsules as (end a, end b, radius), metres.
    pub body_capsules: &'a [([f32; 3], [f32; 3], f32)],
    /// Body points used for coverage, metres.
    pub points: &'a [[f32; 3]],
    /// State of each point after the drop, before the action (same length as `points`).
    pub states_before: &'a [PointState],
    /// State of each point after the rollout (same length as `points`).
    pub states_after: &'a [PointState],
    /// Grasp point actually used (x, y), metres.
    pub grasp_m: [f32; 2],
    /// Release point (x, y), metres.
    pub release_m: [f32; 2],
    /// The via point the first pull's move passed through (x, y), metres: a `via-point` action
    /// (docs/ACTIONS.md); the arrow then bends there.
    pub via_m: Option<[f32; 2]>,
    /// The second pull of a `two-pulls` action: its grasp point actually used and its release point (x, y),
    /// metres, drawn as a second arrow.
    pub second_pull_m: Option<[[f32; 2]; 2]>,
    /// One-line title, e.g. "target: lower-legs   seed 3".
    pub title: String,
    /// Caption under the picture, e.g. the reward breakdown and F1 score; wrapped if long.
    pub caption: String,
}

/// Why a rollout picture could not be rendered.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum RenderError {
    /// Two inputs that must have the same length do not.
    LengthMismatch {
        /// Name of the input whose length is wrong.
        field: &'static str,
        /// Length it must have.
        expected: usize,
        /// Length it has.
        found: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    IndexOutOfRange {
        /// Position of the triangle in `triangles`.
        triangle: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of blanket vertices.
        vertex_count: usize,
    },
    /// A number is NaN, infinite, or beyond [`MAX_COORDINATE_M`].
    NonFinite {
        /// Name of the input holding the number.
        field: &'static str,
        /// Position of the element in that input (0 for scalar inputs).
        element: usize,
    },
    /// A number is finite but impossible (a non-positive bed size, a negative radius).
    Invalid {
        /// Name of the input holding the number.
        field: &'static str,
        /// What is wrong, lower case.
        reason: &'static str,
    },
    /// The rasteriser or the PNG encoder failed.
    Encode(String),
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::LengthMismatch {
                field,
                expected,
                found,
            } => write!(f, "{field} has {found} elements, expected {expected}"),
            RenderError::IndexOutOfRange {
                triangle,
                index,
                vertex_count,
            } => write!(
                f,
                "triangle {triangle} refers to vertex {index}, but the blanket has {vertex_count} vertices"
            ),
            RenderError::NonFinite { field, element } => write!(
                f,
                "{field}[{element}] is not finite or is beyond {MAX_COORDINATE_M} m"
            ),
            RenderError::Invalid { field, reason } => write!(f, "{field} {reason}"),
            RenderError::Encode(message) => write!(f, "could not encode the picture: {message}"),
        }
    }
}

impl std::error::Error for RenderError {}
