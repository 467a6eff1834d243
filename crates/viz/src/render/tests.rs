//! Tests of the rollout picture: a synthetic scene renders, its pixels show what the legend
//! promises, and bad input is rejected.

use glam::{Vec2, Vec3};
use tiny_skia::Pixmap;

use super::canvas::{self, Rgb};
use super::top_view::{ARROW, BLANKET_EDGE, SECOND_ARROW, TopView};
use super::{
    IMAGE_HEIGHT_PX, IMAGE_WIDTH_PX, Layout, PointState, RenderError, RolloutPicture,
    render_rollout_png,
};

/// Owned data behind a synthetic [`RolloutPicture`].
struct SyntheticScene {
    triangles: Vec<[u32; 3]>,
    blanket_before: Vec<[f32; 3]>,
    blanket_after: Vec<[f32; 3]>,
    body_capsules: Vec<([f32; 3], [f32; 3], f32)>,
    points: Vec<[f32; 3]>,
    states_before: Vec<PointState>,
    states_after: Vec<PointState>,
}

/// Blanket grid columns (across x) and rows (along y), as in the design (40 x 53).
const GRID_COLUMNS: usize = 40;
/// See [`GRID_COLUMNS`].
const GRID_ROWS: usize = 53;

impl SyntheticScene {
    /// A person on their back under a flat 40 x 53 blanket at z 0.7 m (before); after, the
    /// blanket has been pulled 0.5 m toward the head, folded back on itself at its foot
    /// end and turned by 20 degrees, uncovering the lower legs and part of a thigh. Point
    /// states follow from whether a point lies under the blanket's top-view footprint.
    fn new() -> SyntheticScene {
        SyntheticScene::build(false)
    }

    /// The same scene with the blanket draped instead of flat: lying on the body and the
    /// mattress, hanging over the sides and the foot end (a crude stand-in for the solver,
    /// used to look at folds and flaps).
    fn draped() -> SyntheticScene {
        SyntheticScene::build(true)
    }

    fn build(drape: bool) -> SyntheticScene {
        let (width_m, length_m, centre_y_m, height_m) = (1.257, 1.7145, 0.2, 0.7);
        let mut sheet = Vec::new();
        for row in 0..GRID_ROWS {
            for column in 0..GRID_COLUMNS {
                let x = -0.5 * width_m + width_m * column as f32 / (GRID_COLUMNS - 1) as f32;
                let y =
                    centre_y_m - 0.5 * length_m + length_m * row as f32 / (GRID_ROWS - 1) as f32;
                sheet.push([x, y, height_m]);
            }
        }
        let mut triangles = Vec::new();
        for row in 0..GRID_ROWS - 1 {
            for column in 0..GRID_COLUMNS - 1 {
                let corner = (row * GRID_COLUMNS + column) as u32;
                let below = corner + GRID_COLUMNS as u32;
                triangles.push([corner, corner + 1, below]);
                triangles.push([corner + 1, below + 1, below]);
            }
        }
        let fold_y_m = 0.45;
        let (sin, cos) = 20.0_f32.to_radians().sin_cos();
        let blanket_after = sheet
            .iter()
            .map(|&[x, y, z]| {
                let pulled_y = y - 0.5;
                let (y, z) = if pulled_y > fold_y_m {
                    // Folded back: a second layer 3 cm above the first.
                    (2.0 * fold_y_m - pulled_y, z + 0.03)
                } else {
                    (pulled_y, z)
                };
                [cos * x - sin * y, sin * x + cos * y, z]
            })
            .collect::<Vec<_>>();

        let mut body_capsules = vec![
            ([0.0, -0.80, 0.68], [0.0, -0.80, 0.68], 0.095),
            ([0.0, -0.70, 0.65], [0.0, -0.63, 0.65], 0.05),
            ([0.0, -0.56, 0.68], [0.0, -0.22, 0.68], 0.13),
            ([0.0, -0.16, 0.66], [0.0, 0.04, 0.66], 0.12),
        ];
        for side in [1.0_f32, -1.0] {
            body_capsules.extend([
                (
                    [0.20 * side, -0.52, 0.64],
                    [0.24 * side, -0.27, 0.63],
                    0.045,
                ),
                ([0.24 * side, -0.27, 0.63], [0.26 * side, -0.03, 0.63], 0.04),
                ([0.26 * side, 0.01, 0.63], [0.26 * side, 0.01, 0.63], 0.045),
                ([0.10 * side, 0.08, 0.66], [0.11 * side, 0.42, 0.65], 0.08),
                ([0.11 * side, 0.42, 0.65], [0.12 * side, 0.84, 0.64], 0.055),
                ([0.12 * side, 0.88, 0.66], [0.13 * side, 0.97, 0.70], 0.04),
            ]);
        }
        // Capsule indices of the head and of the target (shins and feet of both legs).
        let head_capsules = [0];
        let target_capsules = [8, 9, 14, 15];

        let mut points = Vec::new();
        let mut capsule_of_point = Vec::new();
        for (capsule_index, &(a, b, radius_m)) in body_capsules.iter().enumerate() {
            let (a, b) = (Vec3::from(a), Vec3::from(b));
            let steps = ((b - a).length() / 0.035).ceil().max(1.0) as usize;
            for step in 0..=steps {
                let along = a + (b - a) * (step as f32 / steps as f32);
                for offset in [-0.5, 0.0, 0.5] {
                    points.push([along.x + offset * radius_m, along.y, along.z + radius_m]);
                    capsule_of_point.push(capsule_index);
                }
            }
        }
        let state = |capsule_index: usize, covered: bool| {
            let target = target_capsules.contains(&capsule_index);
            match (head_capsules.contains(&capsule_index), target, covered) {
                (true, _, true) => PointState::HeadCovered,
                (true, _, false) => PointState::Head,
                (false, true, true) => PointState::TargetCovered,
                (false, true, false) => PointState::TargetUncovered,
                (false, false, true) => PointState::NonTargetCovered,
                (false, false, false) => PointState::NonTargetUncovered,
            }
        };
        let states = |blanket: &[[f32; 3]]| -> Vec<PointState> {
            points
                .iter()
                .zip(&capsule_of_point)
                .map(|(point, &capsule_index)| {
                    let covered =
                        under_footprint(&triangles, blanket, Vec2::new(point[0], point[1]));
                    state(capsule_index, covered)
                })
                .collect()
        };
        let (blanket_before, blanket_after) = if drape {
            let drape_all = |blanket: &[[f32; 3]]| {
                blanket
                    .iter()
                    .map(|&p| drape_vertex(p, p[2] - height_m, &body_capsules))
                    .collect::<Vec<_>>()
            };
            (drape_all(&sheet), drape_all(&blanket_after))
        } else {
            (sheet, blanket_after)
        };
        let states_before = states(&blanket_before);
        let states_after = states(&blanket_after);
        SyntheticScene {
            triangles,
            blanket_before,
            blanket_after,
            body_capsules,
            points,
            states_before,
            states_after,
        }
    }

    /// The picture of this scene.
    fn picture(&self) -> RolloutPicture<'_> {
        RolloutPicture {
            bed_half_extent_m: [0.44, 1.05],
            mattress_top_z_m: 0.58,
            triangles: &self.triangles,
            blanket_before: &self.blanket_before,
            blanket_after: &self.blanket_after,
            body_capsules: &self.body_capsules,
            points: &self.points,
            states_before: &self.states_before,
            states_after: &self.states_after,
            grasp_m: [0.05, 0.62],
            release_m: [-0.15, -0.35],
            via_m: None,
            second_pull_m: None,
            title: "target: lower-legs   seed 3".to_owned(),
            caption: "reward 87.3 (target +92.1, non-target -4.8, head 0.0)   F1 0.93".to_owned(),
        }
    }
}

/// Drapes a flat-sheet vertex: lifted onto the body or the mattress (plus `layer_m` for a
/// folded layer), or hanging straight down past the mattress sides and foot end.
fn drape_vertex(
    [x, y, _]: [f32; 3],
    layer_m: f32,
    capsules: &[([f32; 3], [f32; 3], f32)],
) -> [f32; 3] {
    let (half_x, half_y, top_z) = (0.44, 1.05, 0.58);
    let overhang_x = (x.abs() - half_x).max(0.0);
    let overhang_y = (y - half_y).max(0.0);
    if overhang_x > 0.0 || overhang_y > 0.0 {
        let hang_x = x.clamp(-half_x - 0.012, half_x + 0.012);
        let hang_y = y.min(half_y + 0.012);
        let z = (top_z + layer_m - overhang_x.hypot(overhang_y)).max(0.005);
        return [hang_x, hang_y, z];
    }
    let mut surface_z = top_z;
    for &(a, b, radius_m) in capsules {
        let (a, b) = (Vec3::from(a), Vec3::from(b));
        let axis = (b - a).truncate();
        let t = if axis.length_squared() > 0.0 {
            ((Vec2::new(x, y) - a.truncate()).dot(axis) / axis.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let centre = a + (b - a) * t;
        let distance = (Vec2::new(x, y) - centre.truncate()).length();
        // Widened by 4 cm so the cloth tents down to the mattress instead of dropping.
        let reach = radius_m + 0.04;
        if distance < reach {
            let cap = (reach * reach - distance * distance).sqrt() - 0.04;
            surface_z = surface_z.max(centre.z + cap);
        }
    }
    [x, y, surface_z + 0.012 + layer_m]
}

/// Whether `point` lies inside the top-view projection of any triangle.
fn under_footprint(triangles: &[[u32; 3]], blanket: &[[f32; 3]], point: Vec2) -> bool {
    triangles.iter().any(|triangle| {
        let [a, b, c] = triangle.map(|i| Vec2::new(blanket[i as usize][0], blanket[i as usize][1]));
        let sides = [(a, b), (b, c), (c, a)].map(|(p, q)| (q - p).perp_dot(point - p));
        sides.iter().all(|&s| s >= 0.0) || sides.iter().all(|&s| s <= 0.0)
    })
}

/// Bed-frame (x, y) in metres to canvas pixels of a top view.
fn canvas_px(view: &TopView, x_m: f32, y_m: f32) -> (f32, f32) {
    let (u, v) = view.to_panel_px(x_m, y_m);
    (u + view.panel_left_px, v + view.panel_top_px)
}

/// Renders the picture and decodes the PNG again.
fn render_and_decode(picture: &RolloutPicture) -> Pixmap {
    let png = render_rollout_png(picture).expect("the picture renders");
    Pixmap::decode_png(&png).expect("the output is a valid PNG")
}

/// The (r, g, b) of a canvas pixel.
fn rgb_at(pixmap: &Pixmap, x: f32, y: f32) -> [i32; 3] {
    let pixel = pixmap
        .pixel(x as u32, y as u32)
        .expect("the pixel is inside the picture");
    [
        pixel.red() as i32,
        pixel.green() as i32,
        pixel.blue() as i32,
    ]
}

/// Largest channel difference between two colours.
fn channel_distance(a: [i32; 3], b: Rgb) -> i32 {
    [
        (a[0] - b.0 as i32),
        (a[1] - b.1 as i32),
        (a[2] - b.2 as i32),
    ]
    .iter()
    .map(|d| d.abs())
    .max()
    .unwrap_or(0)
}

/// Number of pixels inside a top-view panel whose colour is within 2 per channel of `colour`.
fn count_in_panel(pixmap: &Pixmap, view: &TopView, colour: Rgb) -> usize {
    let mut count = 0;
    for y in view.panel_top_px as u32..(view.panel_top_px + view.panel_height_px) as u32 {
        for x in view.panel_left_px as u32..(view.panel_left_px + view.panel_width_px) as u32 {
            if channel_distance(rgb_at(pixmap, x as f32, y as f32), colour) <= 2 {
                count += 1;
            }
        }
    }
    count
}

/// Mean colour of the square of side `side_m` centred at bed point (x, y) in a top view.
fn mean_colour(pixmap: &Pixmap, view: &TopView, centre_m: [f32; 2], side_m: f32) -> [f32; 3] {
    let (left, top) = canvas_px(view, centre_m[0] + 0.5 * side_m, centre_m[1] - 0.5 * side_m);
    let (right, bottom) = canvas_px(view, centre_m[0] - 0.5 * side_m, centre_m[1] + 0.5 * side_m);
    let mut sum = [0.0; 3];
    let mut count = 0.0;
    for y in top as u32..bottom as u32 {
        for x in left as u32..right as u32 {
            let rgb = rgb_at(pixmap, x as f32, y as f32);
            for channel in 0..3 {
                sum[channel] += rgb[channel] as f32;
            }
            count += 1.0;
        }
    }
    sum.map(|s| s / count)
}

#[test]
fn synthetic_scene_renders_to_a_png_of_the_documented_size() {
    let scene = SyntheticScene::new();
    let pixmap = render_and_decode(&scene.picture());
    assert_eq!(
        (pixmap.width(), pixmap.height()),
        (IMAGE_WIDTH_PX, IMAGE_HEIGHT_PX)
    );
    // Write the picture where a person can look at it (the temporary directory only).
    let path = std::env::temp_dir().join("bedding_render_synthetic.png");
    let png = render_rollout_png(&scene.picture()).expect("the picture renders");
    std::fs::write(&path, png).expect("the temporary directory is writable");
}

#[test]
fn draped_blanket_flaps_show_below_the_mattress_top_in_the_side_view() {
    let scene = SyntheticScene::draped();
    let picture = scene.picture();
    let pixmap = render_and_decode(&picture);
    let side = &Layout::new(&picture).side;
    // Beside the mattress, 8 cm below its top, under the hanging flap: bluish, not the
    // white of the mattress.
    let (u, v) = side.to_panel_px(0.0, 0.50);
    let rgb = rgb_at(&pixmap, side.panel_left_px + u, side.panel_top_px + v);
    assert!(rgb[2] > rgb[0] + 30, "{rgb:?}");
    let path = std::env::temp_dir().join("bedding_render_draped.png");
    let png = render_rollout_png(&picture).expect("the picture renders");
    std::fs::write(&path, png).expect("the temporary directory is writable");
}

#[test]
fn synthetic_scene_has_every_state_before_or_after() {
    // Guards the fixture: the colour test below is only meaningful if all states occur.
    let scene = SyntheticScene::new();
    for state in PointState::ALL {
        let present = scene.states_before.contains(&state) || scene.states_after.contains(&state);
        assert!(present, "{state:?} missing");
    }
    for state in [
        PointState::TargetUncovered,
        PointState::TargetCovered,
        PointState::NonTargetUncovered,
        PointState::NonTargetCovered,
    ] {
        assert!(
            scene.states_after.contains(&state),
            "{state:?} missing after"
        );
    }
    assert!(!scene.states_before.contains(&PointState::TargetUncovered));
}

#[test]
fn every_state_colour_appears_where_points_have_that_state() {
    let scene = SyntheticScene::new();
    let picture = scene.picture();
    let pixmap = render_and_decode(&picture);
    let layout = Layout::new(&picture);
    for (view, states) in [
        (&layout.before, &scene.states_before),
        (&layout.after, &scene.states_after),
    ] {
        for state in PointState::ALL {
            let point_count = states.iter().filter(|s| **s == state).count();
            let pixel_count = count_in_panel(&pixmap, view, Rgb::from_array(state.colour_rgb8()));
            if point_count > 0 {
                // Every dot has at least a few pixels of pure fill colour at its centre.
                assert!(
                    pixel_count >= 4 * point_count.min(10),
                    "{state:?}: {pixel_count} pixels for {point_count} points"
                );
            } else if state == PointState::TargetUncovered {
                // Nothing else in the panels is bluish green.
                assert_eq!(pixel_count, 0, "{state:?} drawn although no point has it");
            }
        }
    }
}

#[test]
fn arrow_colour_runs_along_the_segment_from_grasp_to_release() {
    let scene = SyntheticScene::new();
    let picture = scene.picture();
    let pixmap = render_and_decode(&picture);
    let layout = Layout::new(&picture);
    let grasp = canvas_px(&layout.after, picture.grasp_m[0], picture.grasp_m[1]);
    let release = canvas_px(&layout.after, picture.release_m[0], picture.release_m[1]);
    for step in 1..=16 {
        let t = 0.1 + 0.8 * step as f32 / 16.0;
        let x = grasp.0 + (release.0 - grasp.0) * t;
        let y = grasp.1 + (release.1 - grasp.1) * t;
        let distance = channel_distance(rgb_at(&pixmap, x, y), ARROW);
        assert!(
            distance <= 8,
            "arrow missing at t = {t}: distance {distance}"
        );
    }
    // And not beside it: 12 px off the segment, perpendicular, at its middle.
    let (dx, dy) = (release.0 - grasp.0, release.1 - grasp.1);
    let length = dx.hypot(dy);
    let (mid_x, mid_y) = (0.5 * (grasp.0 + release.0), 0.5 * (grasp.1 + release.1));
    let beside = rgb_at(
        &pixmap,
        mid_x - 12.0 * dy / length,
        mid_y + 12.0 * dx / length,
    );
    assert!(channel_distance(beside, ARROW) > 60);
}

/// Whether the arrow colour `colour` covers the middle 80% of the segment `from`-`to` (canvas pixels).
fn arrow_along(pixmap: &Pixmap, from: (f32, f32), to: (f32, f32), colour: Rgb) -> bool {
    (1..=16).all(|step| {
        let t = 0.1 + 0.8 * step as f32 / 16.0;
        let (x, y) = (from.0 + (to.0 - from.0) * t, from.1 + (to.1 - from.1) * t);
        channel_distance(rgb_at(pixmap, x, y), colour) <= 8
    })
}

#[test]
fn a_via_point_bends_the_arrow_and_a_second_pull_has_its_own() {
    let scene = SyntheticScene::new();
    let mut picture = scene.picture();
    let via_m = [0.3, 0.1];
    picture.via_m = Some(via_m);
    picture.second_pull_m = Some([[-0.3, 0.4], [-0.25, -0.6]]);
    let pixmap = render_and_decode(&picture);
    let layout = Layout::new(&picture);
    let px = |p: [f32; 2]| canvas_px(&layout.after, p[0], p[1]);
    let (grasp, via, release) = (px(picture.grasp_m), px(via_m), px(picture.release_m));
    assert!(arrow_along(&pixmap, grasp, via, ARROW));
    assert!(arrow_along(&pixmap, via, release, ARROW));
    // The straight pull's arrow is gone: its midpoint is off both segments.
    let mid = (0.5 * (grasp.0 + release.0), 0.5 * (grasp.1 + release.1));
    assert!(channel_distance(rgb_at(&pixmap, mid.0, mid.1), ARROW) > 60);
    assert!(arrow_along(
        &pixmap,
        px([-0.3, 0.4]),
        px([-0.25, -0.6]),
        SECOND_ARROW
    ));
}

#[test]
fn blanket_region_differs_from_bare_mattress_in_the_after_panel() {
    let scene = SyntheticScene::new();
    let picture = scene.picture();
    let pixmap = render_and_decode(&picture);
    let layout = Layout::new(&picture);
    // Beside the right upper arm (still under the blanket) and near the feet end on the same
    // side (the blanket was pulled away from it); neither patch holds a capsule or a point.
    let covered = [0.36, -0.3];
    let bare = [0.36, 0.85];
    let blanket_vertices_2d = |blanket: &[[f32; 3]], p: [f32; 2]| {
        under_footprint(&scene.triangles, blanket, Vec2::from(p))
    };
    assert!(blanket_vertices_2d(&scene.blanket_after, covered));
    assert!(!blanket_vertices_2d(&scene.blanket_after, bare));
    assert!(blanket_vertices_2d(&scene.blanket_before, bare));
    let difference = |a: [f32; 3], b: [f32; 3]| (0..3).map(|c| (a[c] - b[c]).abs()).sum::<f32>();
    let after_covered = mean_colour(&pixmap, &layout.after, covered, 0.06);
    let after_bare = mean_colour(&pixmap, &layout.after, bare, 0.06);
    let before_bare = mean_colour(&pixmap, &layout.before, bare, 0.06);
    assert!(
        difference(after_covered, after_bare) > 60.0,
        "{after_covered:?} vs {after_bare:?}"
    );
    // The same spot was under the blanket before the action.
    assert!(
        difference(before_bare, after_bare) > 60.0,
        "{before_bare:?} vs {after_bare:?}"
    );
    // Bare mattress is near white.
    assert!(after_bare.iter().all(|&c| c > 240.0), "{after_bare:?}");
}

#[test]
fn side_view_profile_follows_the_blanket_after() {
    let scene = SyntheticScene::new();
    let picture = scene.picture();
    let pixmap = render_and_decode(&picture);
    let side = &Layout::new(&picture).side;
    let closest_in_column = |y_m: f32| {
        let (u, _) = side.to_panel_px(y_m, 0.0);
        (0..side.panel_height_px as u32)
            .map(|v| {
                let rgb = rgb_at(
                    &pixmap,
                    side.panel_left_px + u,
                    side.panel_top_px + v as f32,
                );
                channel_distance(rgb, BLANKET_EDGE)
            })
            .min()
            .unwrap_or(i32::MAX)
    };
    // The turned, folded blanket spans y up to about 0.6 m after the rollout.
    assert!(closest_in_column(-0.4) <= 30);
    assert!(closest_in_column(0.95) > 60);
}

#[test]
fn rendering_is_deterministic() {
    let scene = SyntheticScene::new();
    let first = render_rollout_png(&scene.picture()).expect("renders");
    let second = render_rollout_png(&scene.picture()).expect("renders");
    assert_eq!(first, second);
}

#[test]
fn empty_scene_renders() {
    let picture = RolloutPicture {
        bed_half_extent_m: [0.44, 1.05],
        mattress_top_z_m: 0.58,
        triangles: &[],
        blanket_before: &[],
        blanket_after: &[],
        body_capsules: &[],
        points: &[],
        states_before: &[],
        states_after: &[],
        grasp_m: [0.0, 0.0],
        release_m: [0.0, 0.0],
        via_m: None,
        second_pull_m: None,
        title: String::new(),
        caption: String::new(),
    };
    let pixmap = render_and_decode(&picture);
    assert_eq!(pixmap.width(), IMAGE_WIDTH_PX);
}

#[test]
fn mismatched_lengths_are_rejected() {
    let scene = SyntheticScene::new();
    let mut picture = scene.picture();
    picture.blanket_after = &scene.blanket_after[1..];
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::LengthMismatch {
            field: "blanket_after",
            ..
        })
    ));
    let mut picture = scene.picture();
    picture.states_after = &scene.states_after[..3];
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::LengthMismatch { field: "states_after", expected, found: 3 })
            if expected == scene.points.len()
    ));
    let mut picture = scene.picture();
    picture.states_before = &[];
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::LengthMismatch {
            field: "states_before",
            ..
        })
    ));
}

#[test]
fn triangle_index_out_of_range_is_rejected() {
    let scene = SyntheticScene::new();
    let mut triangles = scene.triangles.clone();
    let vertex_count = scene.blanket_before.len() as u32;
    triangles[7] = [0, vertex_count, 1];
    let mut picture = scene.picture();
    picture.triangles = &triangles;
    let error = render_rollout_png(&picture).expect_err("index out of range");
    assert_eq!(
        error,
        RenderError::IndexOutOfRange {
            triangle: 7,
            index: vertex_count,
            vertex_count: vertex_count as usize,
        }
    );
    assert!(error.to_string().contains("triangle 7"));
}

#[test]
fn non_finite_numbers_are_rejected() {
    let scene = SyntheticScene::new();
    let mut points = scene.points.clone();
    points[5][2] = f32::NAN;
    let mut picture = scene.picture();
    picture.points = &points;
    assert_eq!(
        render_rollout_png(&picture),
        Err(RenderError::NonFinite {
            field: "points",
            element: 5
        })
    );
    let mut blanket = scene.blanket_after.clone();
    blanket[11][0] = f32::INFINITY;
    let mut picture = scene.picture();
    picture.blanket_after = &blanket;
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::NonFinite {
            field: "blanket_after",
            element: 11
        })
    ));
    let mut picture = scene.picture();
    picture.grasp_m = [0.1, f32::NAN];
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::NonFinite {
            field: "grasp_m",
            ..
        })
    ));
    let mut picture = scene.picture();
    picture.mattress_top_z_m = 1.0e6;
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::NonFinite {
            field: "mattress_top_z_m",
            ..
        })
    ));
}

#[test]
fn impossible_sizes_are_rejected() {
    let scene = SyntheticScene::new();
    let mut capsules = scene.body_capsules.clone();
    capsules[2].2 = -0.01;
    let mut picture = scene.picture();
    picture.body_capsules = &capsules;
    assert!(matches!(
        render_rollout_png(&picture),
        Err(RenderError::Invalid {
            field: "body_capsules",
            ..
        })
    ));
    let mut picture = scene.picture();
    picture.bed_half_extent_m = [0.0, 1.05];
    let error = render_rollout_png(&picture).expect_err("zero bed width");
    assert_eq!(error.to_string(), "bed_half_extent_m must be positive");
}

#[test]
fn long_captions_wrap_between_fields_then_at_spaces() {
    let caption = "reward -488.3 (target +100.0, head -200.0)   F1 0.34";
    let width = |text: &str| canvas::text_width_px(text, 1);
    // Everything fits: one line, the wide field separator kept.
    assert_eq!(
        canvas::wrap_words(caption, 1, width(caption) + 1.0),
        [caption]
    );
    // Too narrow for both fields: the break falls between them, not inside "F1 0.34".
    let first_field = "reward -488.3 (target +100.0, head -200.0)";
    assert_eq!(
        canvas::wrap_words(caption, 1, width(first_field) + 1.0),
        [first_field, "F1 0.34"]
    );
    // Too narrow for a field: it wraps at single spaces, each line within the width.
    let narrow = width("(target +100.0, head") + 1.0;
    let lines = canvas::wrap_words(caption, 1, narrow);
    assert_eq!(
        lines,
        ["reward -488.3", "(target +100.0, head", "-200.0)   F1 0.34"]
    );
    for line in &lines {
        assert!(width(line) <= narrow);
    }
    assert!(canvas::wrap_words("   ", 2, 100.0).is_empty());
}

#[test]
fn border_edges_of_a_square_are_its_four_sides() {
    let border = super::top_view::border_edges(&[[0, 1, 2], [0, 2, 3]]);
    assert_eq!(border, [(0, 1), (0, 3), (1, 2), (2, 3)]);
}

#[test]
fn extreme_but_valid_input_renders() {
    // Vertices and a capsule far outside the views, a hugely long title and caption, and
    // non-ASCII text: all clipped, truncated or replaced, never a panic.
    let scene = SyntheticScene::new();
    let mut blanket = scene.blanket_after.clone();
    blanket[0] = [90.0, -90.0, 90.0];
    blanket[1] = [-90.0, 90.0, -90.0];
    let mut capsules = scene.body_capsules.clone();
    capsules.push(([-80.0, 0.0, 0.6], [80.0, 0.0, 0.6], 50.0));
    let mut picture = scene.picture();
    picture.blanket_after = &blanket;
    picture.body_capsules = &capsules;
    picture.title = "target: whole-body \u{2192} ".repeat(20);
    picture.caption = "reward 1.0 ".repeat(60);
    let pixmap = render_and_decode(&picture);
    assert_eq!(pixmap.height(), IMAGE_HEIGHT_PX);
}
