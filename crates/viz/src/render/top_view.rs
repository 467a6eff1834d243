//! The top views: the bed seen from above, with the body, the shaded blanket, the body points
//! coloured by state and the grasp-to-release arrow.

use glam::Vec3;
use tiny_skia::{Pixmap, PixmapPaint, Transform};

use super::canvas::{self, Rgb};
use super::picture::{BLANKET_OPACITY, PointState, RenderError, RolloutPicture};

/// Floor around the bed.
pub(crate) const FLOOR: Rgb = Rgb(0xE3, 0xE0, 0xD8);
/// Mattress cover.
pub(crate) const MATTRESS: Rgb = Rgb(0xFF, 0xFF, 0xFF);
/// Mattress outline.
pub(crate) const MATTRESS_EDGE: Rgb = Rgb(0x9C, 0x98, 0x90);
/// Body silhouette fill (light skin tone).
pub(crate) const BODY: Rgb = Rgb(0xF1, 0xD3, 0xB6);
/// Body silhouette outline.
pub(crate) const BODY_EDGE: Rgb = Rgb(0xB9, 0x8E, 0x6A);
/// Blanket colour of low, hanging parts.
pub(crate) const BLANKET_LOW: Rgb = Rgb(0x3E, 0x74, 0xA6);
/// Blanket colour of high parts (over the body).
pub(crate) const BLANKET_HIGH: Rgb = Rgb(0xB4, 0xD3, 0xEE);
/// Blanket border line.
pub(crate) const BLANKET_EDGE: Rgb = Rgb(0x1F, 0x4E, 0x7A);
/// Border of the blanket before the action, dashed in the "after" view (and the dashed
/// profile of the side view).
pub(crate) const EARLIER_BLANKET_EDGE: Rgb = Rgb(0x5F, 0x66, 0x73);
/// The grasp-to-release arrow.
pub(crate) const ARROW: Rgb = Rgb(0x14, 0x14, 0x14);
/// The second pull's arrow (a `two-pulls` action).
pub(crate) const SECOND_ARROW: Rgb = Rgb(0xB0, 0x3A, 0x2E);
/// Orientation labels (HEAD, FEET, R, L).
const LABEL: Rgb = Rgb(0x6A, 0x66, 0x60);

/// Floor margin shown around the mattress, metres: the blanket flaps hang over the sides to
/// |x| of about 0.6 m, so 0.31 m beside a 0.44 m half-width mattress shows x in [-0.75, 0.75].
const SIDE_MARGIN_M: f32 = 0.31;
/// Floor margin shown beyond the head and foot ends, metres (y in [-1.2, 1.2] for the
/// workspace bed).
const END_MARGIN_M: f32 = 0.15;

/// Lambert shading: ambient and diffuse weights (`k_a`, `k_d` in the module doc of `render`).
const AMBIENT: f32 = 0.55;
/// See [`AMBIENT`].
const DIFFUSE: f32 = 0.45;

/// The blanket and point states of one top view.
pub(crate) struct TopViewScene<'a> {
    /// Blanket vertex positions, metres.
    pub blanket: &'a [[f32; 3]],
    /// State of each body point.
    pub states: &'a [PointState],
    /// An earlier blanket state whose border is drawn dashed, to show where it was.
    pub earlier_blanket: Option<&'a [[f32; 3]]>,
}

/// One top-view panel and its mapping from the bed frame to canvas pixels.
pub(crate) struct TopView {
    /// Left edge of the panel on the canvas, pixels.
    pub panel_left_px: f32,
    /// Top edge of the panel on the canvas, pixels.
    pub panel_top_px: f32,
    /// Panel width, pixels.
    pub panel_width_px: f32,
    /// Panel height, pixels.
    pub panel_height_px: f32,
    /// Pixels per metre (equal along both axes).
    pub scale_px_per_m: f32,
    /// Half width of the shown floor area along x, metres.
    pub view_half_x_m: f32,
    /// Half length of the shown floor area along y, metres.
    pub view_half_y_m: f32,
}

impl TopView {
    /// A panel at the given canvas rectangle showing the bed plus a floor margin, at the
    /// largest scale that fits both directions.
    pub fn new(left_px: f32, top_px: f32, width_px: f32, height_px: f32, bed: [f32; 2]) -> Self {
        let view_half_x_m = bed[0] + SIDE_MARGIN_M;
        let view_half_y_m = bed[1] + END_MARGIN_M;
        let scale_px_per_m =
            (width_px / (2.0 * view_half_x_m)).min(height_px / (2.0 * view_half_y_m));
        // The panel shrinks to the shown area so it has no dead bands.
        let panel_width_px = (2.0 * view_half_x_m * scale_px_per_m).round();
        let panel_height_px = (2.0 * view_half_y_m * scale_px_per_m).round();
        TopView {
            panel_left_px: (left_px + 0.5 * (width_px - panel_width_px)).round(),
            panel_top_px: top_px,
            panel_width_px,
            panel_height_px,
            scale_px_per_m,
            view_half_x_m,
            view_half_y_m,
        }
    }

    /// Bed-frame (x, y) in metres to panel pixels: the person's right (+x) on the left, the
    /// head (-y) at the top.
    pub fn to_panel_px(&self, x_m: f32, y_m: f32) -> (f32, f32) {
        (
            (self.view_half_x_m - x_m) * self.scale_px_per_m,
            (y_m + self.view_half_y_m) * self.scale_px_per_m,
        )
    }

    /// Draws the panel onto the canvas.
    pub fn draw(
        &self,
        canvas_pixmap: &mut Pixmap,
        picture: &RolloutPicture,
        scene: &TopViewScene,
    ) -> Result<(), RenderError> {
        // Everything is drawn into a panel-sized pixmap first, which clips it to the panel.
        let mut panel = new_pixmap(self.panel_width_px, self.panel_height_px)?;
        panel.fill(FLOOR.opaque());
        self.draw_bed(&mut panel, picture);
        self.draw_body(&mut panel, picture.body_capsules);
        if let Some(earlier) = scene.earlier_blanket {
            let border = self.border_px(picture.triangles, earlier);
            canvas::stroke_segments(
                &mut panel,
                &border,
                &canvas::round_stroke(1.5, Some([6.0, 5.0])),
                EARLIER_BLANKET_EDGE.with_alpha(0.9),
            );
        }
        self.draw_blanket(&mut panel, picture, scene.blanket)?;
        self.draw_points(&mut panel, picture.points, scene.states);
        let grasp = self.to_panel_px(picture.grasp_m[0], picture.grasp_m[1]);
        let release = self.to_panel_px(picture.release_m[0], picture.release_m[1]);
        match picture.via_m {
            // A via point bends the arrow: one arrow per straight segment of the move.
            Some(v) => {
                let via = self.to_panel_px(v[0], v[1]);
                canvas::draw_arrow(&mut panel, grasp, via, ARROW);
                canvas::draw_arrow(&mut panel, via, release, ARROW);
            }
            None => canvas::draw_arrow(&mut panel, grasp, release, ARROW),
        }
        if let Some([g, r]) = picture.second_pull_m {
            let (g, r) = (self.to_panel_px(g[0], g[1]), self.to_panel_px(r[0], r[1]));
            canvas::draw_arrow(&mut panel, g, r, SECOND_ARROW);
        }
        self.draw_orientation_labels(&mut panel, picture.bed_half_extent_m);
        canvas::place_framed(
            canvas_pixmap,
            &panel,
            (self.panel_left_px, self.panel_top_px),
            (self.panel_width_px, self.panel_height_px),
            MATTRESS_EDGE.opaque(),
        );
        Ok(())
    }

    /// The mattress rectangle.
    fn draw_bed(&self, panel: &mut Pixmap, picture: &RolloutPicture) {
        let [half_x, half_y] = picture.bed_half_extent_m;
        let (left, top) = self.to_panel_px(half_x, -half_y);
        let (right, bottom) = self.to_panel_px(-half_x, half_y);
        canvas::fill_rect(
            panel,
            left,
            top,
            right - left,
            bottom - top,
            MATTRESS.opaque(),
        );
        canvas::stroke_rect(
            panel,
            left,
            top,
            right - left,
            bottom - top,
            1.5,
            MATTRESS_EDGE.opaque(),
        );
    }

    /// The body as one silhouette: every capsule shadow in the outline colour, slightly
    /// wider, then every shadow in the fill colour, so the outline follows the union.
    fn draw_body(&self, panel: &mut Pixmap, capsules: &[([f32; 3], [f32; 3], f32)]) {
        for (outline_px, colour) in [(1.5, BODY_EDGE), (0.0, BODY)] {
            for &(a, b, radius_m) in capsules {
                canvas::fill_stadium(
                    panel,
                    self.to_panel_px(a[0], a[1]),
                    self.to_panel_px(b[0], b[1]),
                    radius_m * self.scale_px_per_m + outline_px,
                    colour.opaque(),
                );
            }
        }
    }

    /// The blanket: shaded triangles back to front (ascending mean z) into an opaque layer,
    /// composited at [`BLANKET_OPACITY`], then the mesh border on top.
    fn draw_blanket(
        &self,
        panel: &mut Pixmap,
        picture: &RolloutPicture,
        blanket: &[[f32; 3]],
    ) -> Result<(), RenderError> {
        let mut layer = new_pixmap(self.panel_width_px, self.panel_height_px)?;
        // Light from above, from the head end and the viewer's upper left (+x, -y).
        let light = Vec3::new(0.35, -0.45, 0.82).normalize();
        let top_z_m = picture.mattress_top_z_m;
        let order = back_to_front(picture.triangles, blanket, |mean| mean.z);
        for triangle_index in order {
            let [a, b, c] =
                picture.triangles[triangle_index].map(|i| Vec3::from(blanket[i as usize]));
            let mean_z_m = (a.z + b.z + c.z) / 3.0;
            // Height tint t (module doc of `render`).
            let height_t = (mean_z_m - (top_z_m - 0.12)) / 0.35;
            let lambert = lambert_factor(a, b, c, light, Vec3::Z);
            let colour = BLANKET_LOW.lerp(BLANKET_HIGH, height_t).scaled(lambert);
            let corners = [a, b, c].map(|p| self.to_panel_px(p.x, p.y));
            // Without anti-aliasing, triangles sharing an edge tile the plane exactly, so the
            // opaque layer has no seams; the border is drawn anti-aliased afterwards.
            canvas::fill_polygon(&mut layer, &corners, colour.opaque(), false);
        }
        panel.draw_pixmap(
            0,
            0,
            layer.as_ref(),
            &PixmapPaint {
                opacity: BLANKET_OPACITY,
                ..PixmapPaint::default()
            },
            Transform::identity(),
            None,
        );
        canvas::stroke_segments(
            panel,
            &self.border_px(picture.triangles, blanket),
            &canvas::round_stroke(1.3, None),
            BLANKET_EDGE.with_alpha(0.8),
        );
        Ok(())
    }

    /// The blanket border as panel-pixel segments.
    fn border_px(&self, triangles: &[[u32; 3]], blanket: &[[f32; 3]]) -> Vec<canvas::PxSegment> {
        border_edges(triangles)
            .into_iter()
            .map(|(i, j)| {
                let (p, q) = (blanket[i as usize], blanket[j as usize]);
                (self.to_panel_px(p[0], p[1]), self.to_panel_px(q[0], q[1]))
            })
            .collect()
    }

    /// Body points as dots; errors (other body parts uncovered) are drawn last and largest so
    /// nothing hides them, the neutral covered points first and smallest.
    fn draw_points(&self, panel: &mut Pixmap, points: &[[f32; 3]], states: &[PointState]) {
        let outline = Rgb(0x2A, 0x2A, 0x2A).with_alpha(0.85);
        for state in [
            PointState::NonTargetCovered,
            PointState::Head,
            PointState::HeadCovered,
            PointState::TargetCovered,
            PointState::TargetUncovered,
            PointState::NonTargetUncovered,
        ] {
            let fill = Rgb::from_array(state.colour_rgb8()).opaque();
            for (point, _) in points.iter().zip(states).filter(|(_, s)| **s == state) {
                let (u, v) = self.to_panel_px(point[0], point[1]);
                draw_point_marker(panel, u, v, state, fill, outline);
            }
        }
    }

    /// HEAD and FEET beyond the mattress ends, R and L beside it.
    fn draw_orientation_labels(&self, panel: &mut Pixmap, bed: [f32; 2]) {
        let centre_u = 0.5 * self.panel_width_px;
        let (_, head_v) = self.to_panel_px(0.0, -bed[1]);
        let (_, feet_v) = self.to_panel_px(0.0, bed[1]);
        let head_w = canvas::text_width_px("HEAD", 2);
        canvas::draw_text(
            panel,
            "HEAD",
            centre_u - 0.5 * head_w,
            0.5 * head_v - 8.0,
            2,
            LABEL,
        );
        let feet_v_mid = 0.5 * (feet_v + self.panel_height_px);
        canvas::draw_text(
            panel,
            "FEET",
            centre_u - 0.5 * head_w,
            feet_v_mid - 8.0,
            2,
            LABEL,
        );
        let (right_u, _) = self.to_panel_px(bed[0], 0.0);
        let (left_u, _) = self.to_panel_px(-bed[0], 0.0);
        let mid_v = 0.5 * self.panel_height_px;
        canvas::draw_text(panel, "R", 0.5 * right_u - 8.0, mid_v - 12.0, 3, LABEL);
        canvas::draw_text(
            panel,
            "L",
            0.5 * (left_u + self.panel_width_px) - 8.0,
            mid_v - 12.0,
            3,
            LABEL,
        );
    }
}

/// Draws one body point marker at panel pixel (`u`, `v`).
pub(crate) fn draw_point_marker(
    pixmap: &mut Pixmap,
    u: f32,
    v: f32,
    state: PointState,
    fill: tiny_skia::Color,
    outline: tiny_skia::Color,
) {
    match state {
        PointState::NonTargetCovered => canvas::fill_circle(pixmap, u, v, 2.4, fill),
        PointState::Head | PointState::HeadCovered => {
            // A ring: yellow around a white centre.
            canvas::fill_circle(pixmap, u, v, 4.4, outline);
            canvas::fill_circle(pixmap, u, v, 3.5, fill);
            canvas::fill_circle(pixmap, u, v, 1.5, Rgb(0xFF, 0xFF, 0xFF).opaque());
        }
        PointState::NonTargetUncovered => {
            canvas::fill_circle(pixmap, u, v, 4.6, outline);
            canvas::fill_circle(pixmap, u, v, 3.7, fill);
        }
        PointState::TargetUncovered | PointState::TargetCovered => {
            canvas::fill_circle(pixmap, u, v, 4.0, outline);
            canvas::fill_circle(pixmap, u, v, 3.1, fill);
        }
    }
}

/// A transparent pixmap of the given size, pixels.
pub(crate) fn new_pixmap(width_px: f32, height_px: f32) -> Result<Pixmap, RenderError> {
    Pixmap::new(width_px.max(1.0) as u32, height_px.max(1.0) as u32)
        .ok_or_else(|| RenderError::Encode("could not allocate a drawing layer".to_owned()))
}

/// Lambert factor `k_a + k_d * max(n . l, 0)` of triangle (`a`, `b`, `c`), with the normal
/// turned toward `toward_viewer` (a mesh is seen from whichever side faces the viewer).
/// Degenerate triangles get the factor of a surface facing the viewer.
pub(crate) fn lambert_factor(a: Vec3, b: Vec3, c: Vec3, light: Vec3, toward_viewer: Vec3) -> f32 {
    let normal = (b - a)
        .cross(c - a)
        .try_normalize()
        .unwrap_or(toward_viewer);
    let normal = if normal.dot(toward_viewer) < 0.0 {
        -normal
    } else {
        normal
    };
    AMBIENT + DIFFUSE * normal.dot(light).max(0.0)
}

/// Triangle indices sorted back to front by `depth(mean of the corners)` ascending, ties by
/// index, so the order is total and deterministic.
pub(crate) fn back_to_front(
    triangles: &[[u32; 3]],
    vertices: &[[f32; 3]],
    depth: impl Fn(Vec3) -> f32,
) -> Vec<usize> {
    let mut keyed: Vec<(f32, usize)> = triangles
        .iter()
        .enumerate()
        .map(|(index, corners)| {
            let sum = corners
                .iter()
                .fold(Vec3::ZERO, |acc, &i| acc + Vec3::from(vertices[i as usize]));
            (depth(sum / 3.0), index)
        })
        .collect();
    keyed.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    keyed.into_iter().map(|(_, index)| index).collect()
}

/// Edges used by exactly one triangle (the blanket border), as sorted vertex pairs in
/// ascending order.
pub(crate) fn border_edges(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|&[a, b, c]| [(a, b), (b, c), (c, a)])
        .filter(|(i, j)| i != j)
        .map(|(i, j)| (i.min(j), i.max(j)))
        .collect();
    edges.sort_unstable();
    let mut border = Vec::new();
    let mut start = 0;
    while start < edges.len() {
        let mut end = start + 1;
        while end < edges.len() && edges[end] == edges[start] {
            end += 1;
        }
        if end - start == 1 {
            border.push(edges[start]);
        }
        start = end;
    }
    border
}
