//! The side view: the bed seen from the person's right side (from +x), with the body, the
//! blanket after the rollout as a shaded silhouette and the blanket profile before and after.

use glam::Vec3;
use tiny_skia::{Pixmap, PixmapPaint, Transform};

use super::canvas::{self, Rgb};
use super::picture::{BLANKET_OPACITY, RenderError, RolloutPicture};
use super::top_view::{
    BLANKET_EDGE, BLANKET_HIGH, BLANKET_LOW, BODY, BODY_EDGE, EARLIER_BLANKET_EDGE, FLOOR,
    MATTRESS, MATTRESS_EDGE, back_to_front, lambert_factor, new_pixmap,
};

/// Mattress thickness drawn under its top, metres (the workspace mattress spans z in
/// [0.43, 0.58]); below it the bed frame reaches the floor.
pub(crate) const MATTRESS_DRAWN_THICKNESS_M: f32 = 0.15;
/// The wall behind the bed.
const WALL: Rgb = Rgb(0xF3, 0xF2, 0xEE);
/// The bed frame under the mattress.
const BED_FRAME: Rgb = Rgb(0xD2, 0xCD, 0xC3);
/// Height grid lines and their labels.
const GRID: Rgb = Rgb(0xBD, 0xB9, 0xB1);
/// Labels (HEAD, FEET, heights).
const LABEL: Rgb = Rgb(0x6A, 0x66, 0x60);
/// Room kept free on each side of the drawing for the HEAD / FEET labels, pixels.
const LABEL_MARGIN_PX: f32 = 84.0;
/// Width of one bin of the blanket profile (upper envelope), pixels.
const PROFILE_BIN_PX: f32 = 3.0;

/// The side-view strip and its mapping from bed-frame (y, z) to canvas pixels.
pub(crate) struct SideView {
    /// Left edge of the strip on the canvas, pixels.
    pub panel_left_px: f32,
    /// Top edge of the strip on the canvas, pixels.
    pub panel_top_px: f32,
    /// Strip width, pixels.
    pub panel_width_px: f32,
    /// Strip height, pixels.
    pub panel_height_px: f32,
    /// Pixels per metre (equal along both axes).
    pub scale_px_per_m: f32,
    /// Shown y range is [-view_half_y_m, view_half_y_m], metres.
    pub view_half_y_m: f32,
    /// Lowest shown height, metres.
    pub z_low_m: f32,
    /// Highest shown height, metres.
    pub z_high_m: f32,
    /// Panel pixel column of y = -view_half_y_m.
    pub origin_u_px: f32,
}

impl SideView {
    /// A strip at the given canvas rectangle whose height range fits the mattress, the body
    /// and both blanket states, at the largest scale that fits both directions.
    pub fn new(
        left_px: f32,
        top_px: f32,
        width_px: f32,
        height_px: f32,
        picture: &RolloutPicture,
    ) -> SideView {
        let top_z_m = picture.mattress_top_z_m;
        let view_half_y_m = picture.bed_half_extent_m[1] + 0.15;
        let mut z_low_m = top_z_m - MATTRESS_DRAWN_THICKNESS_M - 0.1;
        let mut z_high_m = top_z_m + 0.3;
        let blanket = picture.blanket_before.iter().chain(picture.blanket_after);
        for position in blanket {
            z_low_m = z_low_m.min(position[2] - 0.03);
            z_high_m = z_high_m.max(position[2] + 0.04);
        }
        for (a, b, radius_m) in picture.body_capsules {
            z_high_m = z_high_m.max(a[2].max(b[2]) + radius_m + 0.04);
        }
        // Nothing below the floor is worth showing but the floor line itself.
        let z_low_m = z_low_m.max(-0.03);
        let z_high_m = z_high_m.max(z_low_m + 0.1);
        let drawing_width_px = (width_px - 2.0 * LABEL_MARGIN_PX).max(1.0);
        let scale_px_per_m =
            (drawing_width_px / (2.0 * view_half_y_m)).min(height_px / (z_high_m - z_low_m));
        SideView {
            panel_left_px: left_px,
            panel_top_px: top_px,
            panel_width_px: width_px,
            panel_height_px: height_px,
            scale_px_per_m,
            view_half_y_m,
            z_low_m,
            z_high_m,
            origin_u_px: (0.5 * (width_px - (2.0 * view_half_y_m * scale_px_per_m).round()))
                .round(),
        }
    }

    /// Bed-frame (y, z) in metres to strip pixels: head (-y) on the left, z up.
    pub fn to_panel_px(&self, y_m: f32, z_m: f32) -> (f32, f32) {
        let (u, v) = self.to_view_px(y_m, z_m);
        (u + self.origin_u_px, v)
    }

    /// Bed-frame (y, z) in metres to pixels of the drawing area (the strip minus the label
    /// margins), which clips the scene to the shown y range.
    fn to_view_px(&self, y_m: f32, z_m: f32) -> (f32, f32) {
        (
            (y_m + self.view_half_y_m) * self.scale_px_per_m,
            (self.z_high_m - z_m) * self.scale_px_per_m,
        )
    }

    /// Width of the drawing area, pixels.
    fn view_width_px(&self) -> f32 {
        (2.0 * self.view_half_y_m * self.scale_px_per_m).round()
    }

    /// Draws the strip onto the canvas.
    pub fn draw(
        &self,
        canvas_pixmap: &mut Pixmap,
        picture: &RolloutPicture,
    ) -> Result<(), RenderError> {
        let mut panel = new_pixmap(self.panel_width_px, self.panel_height_px)?;
        panel.fill(WALL.opaque());
        let mut view = new_pixmap(self.view_width_px(), self.panel_height_px)?;
        view.fill(WALL.opaque());
        self.draw_floor_and_grid(&mut view);
        self.draw_bed(&mut view, picture);
        for (outline_px, colour) in [(1.5, BODY_EDGE), (0.0, BODY)] {
            for &(a, b, radius_m) in picture.body_capsules {
                canvas::fill_stadium(
                    &mut view,
                    self.to_view_px(a[1], a[2]),
                    self.to_view_px(b[1], b[2]),
                    radius_m * self.scale_px_per_m + outline_px,
                    colour.opaque(),
                );
            }
        }
        self.draw_silhouette(&mut view, picture, picture.blanket_before, None, 0.22)?;
        self.draw_silhouette(
            &mut view,
            picture,
            picture.blanket_after,
            Some(picture.mattress_top_z_m),
            BLANKET_OPACITY,
        )?;
        let before = self.profile(picture.triangles, picture.blanket_before);
        let after = self.profile(picture.triangles, picture.blanket_after);
        for run in &before {
            canvas::stroke_polyline(
                &mut view,
                run,
                &canvas::round_stroke(2.0, Some([7.0, 5.0])),
                EARLIER_BLANKET_EDGE.opaque(),
            );
        }
        for run in &after {
            canvas::stroke_polyline(
                &mut view,
                run,
                &canvas::round_stroke(2.0, None),
                BLANKET_EDGE.opaque(),
            );
        }
        panel.draw_pixmap(
            self.origin_u_px as i32,
            0,
            view.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            None,
        );
        self.draw_labels(&mut panel, picture);
        canvas::place_framed(
            canvas_pixmap,
            &panel,
            (self.panel_left_px, self.panel_top_px),
            (self.panel_width_px, self.panel_height_px),
            MATTRESS_EDGE.opaque(),
        );
        Ok(())
    }

    /// The floor (if in view) and dotted height lines every 0.25 m, labelled in metres.
    fn draw_floor_and_grid(&self, panel: &mut Pixmap) {
        let (_, floor_v) = self.to_view_px(0.0, 0.0);
        if floor_v < self.panel_height_px {
            canvas::fill_rect(
                panel,
                0.0,
                floor_v,
                self.view_width_px(),
                self.panel_height_px - floor_v,
                FLOOR.opaque(),
            );
        }
        for z_m in self.grid_heights_m() {
            let (_, v) = self.to_view_px(0.0, z_m);
            canvas::stroke_segments(
                panel,
                &[((0.0, v), (self.view_width_px(), v))],
                &canvas::round_stroke(1.0, Some([2.0, 4.0])),
                GRID.opaque(),
            );
        }
    }

    /// Heights of the dotted grid lines: every 0.25 m in view, metres.
    fn grid_heights_m(&self) -> impl Iterator<Item = f32> {
        let first_step = (self.z_low_m / 0.25).ceil() as i32;
        let last_step = (self.z_high_m / 0.25).floor() as i32;
        (first_step..=last_step).map(|step| step as f32 * 0.25)
    }

    /// HEAD and FEET in the side margins at mattress height, and the grid heights in the
    /// right margin wherever they do not collide with FEET.
    fn draw_labels(&self, panel: &mut Pixmap, picture: &RolloutPicture) {
        let half_y = self.view_half_y_m;
        let (head_u, label_v) = self.to_panel_px(-half_y, picture.mattress_top_z_m);
        let (feet_u, _) = self.to_panel_px(half_y, 0.0);
        let label_top_v = (label_v - 8.0).clamp(2.0, self.panel_height_px - 18.0);
        let head_width_px = canvas::text_width_px("HEAD", 2);
        canvas::draw_text(
            panel,
            "HEAD",
            head_u - head_width_px - 10.0,
            label_top_v,
            2,
            LABEL,
        );
        canvas::draw_text(panel, "FEET", feet_u + 10.0, label_top_v, 2, LABEL);
        for z_m in self.grid_heights_m() {
            let (_, v) = self.to_panel_px(0.0, z_m);
            let tick_top_v = v - 4.0;
            if tick_top_v + 8.0 > label_top_v - 2.0 && tick_top_v < label_top_v + 22.0 {
                continue;
            }
            canvas::draw_text(
                panel,
                &format!("{z_m:.2} m"),
                feet_u + 10.0,
                tick_top_v,
                1,
                LABEL,
            );
        }
    }

    /// The mattress and the frame under it.
    fn draw_bed(&self, panel: &mut Pixmap, picture: &RolloutPicture) {
        let half_y = picture.bed_half_extent_m[1];
        let top_z = picture.mattress_top_z_m;
        let bottom_z = top_z - MATTRESS_DRAWN_THICKNESS_M;
        let (left, top) = self.to_view_px(-half_y, top_z);
        let (right, mattress_bottom) = self.to_view_px(half_y, bottom_z);
        let (_, floor_v) = self.to_view_px(0.0, 0.0_f32.min(bottom_z));
        canvas::fill_rect(
            panel,
            left + 6.0,
            mattress_bottom,
            right - left - 12.0,
            floor_v - mattress_bottom,
            BED_FRAME.opaque(),
        );
        canvas::fill_rect(
            panel,
            left,
            top,
            right - left,
            mattress_bottom - top,
            MATTRESS.opaque(),
        );
        canvas::stroke_rect(
            panel,
            left,
            top,
            right - left,
            mattress_bottom - top,
            1.5,
            MATTRESS_EDGE.opaque(),
        );
    }

    /// The blanket projected on the y-z plane, far triangles (low x) first. With
    /// `shaded_top_z_m` the triangles get the height tint and Lambert shading of the top
    /// views (light from above and from the viewer's side); without it they are flat grey.
    fn draw_silhouette(
        &self,
        panel: &mut Pixmap,
        picture: &RolloutPicture,
        blanket: &[[f32; 3]],
        shaded_top_z_m: Option<f32>,
        opacity: f32,
    ) -> Result<(), RenderError> {
        let mut layer = new_pixmap(self.view_width_px(), self.panel_height_px)?;
        let light = Vec3::new(0.6, -0.3, 0.75).normalize();
        for triangle_index in back_to_front(picture.triangles, blanket, |mean| mean.x) {
            let [a, b, c] =
                picture.triangles[triangle_index].map(|i| Vec3::from(blanket[i as usize]));
            let colour = match shaded_top_z_m {
                Some(top_z_m) => {
                    let mean_z_m = (a.z + b.z + c.z) / 3.0;
                    let height_t = (mean_z_m - (top_z_m - 0.12)) / 0.35;
                    BLANKET_LOW
                        .lerp(BLANKET_HIGH, height_t)
                        .scaled(lambert_factor(a, b, c, light, Vec3::X))
                }
                None => EARLIER_BLANKET_EDGE,
            };
            let corners = [a, b, c].map(|p| self.to_view_px(p.y, p.z));
            canvas::fill_polygon(&mut layer, &corners, colour.opaque(), false);
        }
        panel.draw_pixmap(
            0,
            0,
            layer.as_ref(),
            &PixmapPaint {
                opacity,
                ..PixmapPaint::default()
            },
            Transform::identity(),
            None,
        );
        Ok(())
    }

    /// Upper envelope of the blanket seen from the side: the highest blanket point in each
    /// [`PROFILE_BIN_PX`] column, sampled along every triangle edge so that coarse meshes
    /// leave no gaps; returned as runs of consecutive occupied columns in strip pixels.
    fn profile(&self, triangles: &[[u32; 3]], blanket: &[[f32; 3]]) -> Vec<Vec<(f32, f32)>> {
        let width_px = self.view_width_px();
        let bin_count = (width_px / PROFILE_BIN_PX).ceil() as usize;
        if bin_count == 0 {
            return Vec::new();
        }
        let mut highest_v: Vec<Option<f32>> = vec![None; bin_count];
        for &[a, b, c] in triangles {
            for (i, j) in [(a, b), (b, c), (c, a)] {
                let p = self.to_view_px(blanket[i as usize][1], blanket[i as usize][2]);
                let q = self.to_view_px(blanket[j as usize][1], blanket[j as usize][2]);
                // Clip the edge to the drawing area's columns, then sample it once per bin.
                let du = q.0 - p.0;
                let (t_start, t_end) = if du.abs() < 1e-6 {
                    if (0.0..width_px).contains(&p.0) {
                        (0.0, 1.0)
                    } else {
                        continue;
                    }
                } else {
                    let (t0, t1) = ((0.0 - p.0) / du, (width_px - p.0) / du);
                    (t0.min(t1).max(0.0), t0.max(t1).min(1.0))
                };
                if t_start > t_end {
                    continue;
                }
                let span_px = du.abs() * (t_end - t_start);
                let samples = (span_px / PROFILE_BIN_PX).ceil() as usize + 1;
                for sample in 0..=samples {
                    let t = t_start + (t_end - t_start) * sample as f32 / samples as f32;
                    let (u, v) = (p.0 + du * t, p.1 + (q.1 - p.1) * t);
                    if !(0.0..width_px).contains(&u) {
                        continue;
                    }
                    let bin = ((u / PROFILE_BIN_PX) as usize).min(bin_count - 1);
                    // Smaller v is higher up.
                    let slot = &mut highest_v[bin];
                    *slot = Some(slot.map_or(v, |current| current.min(v)));
                }
            }
        }
        let mut runs = Vec::new();
        let mut run = Vec::new();
        for (bin, slot) in highest_v.into_iter().enumerate() {
            match slot {
                Some(v) => run.push(((bin as f32 + 0.5) * PROFILE_BIN_PX, v)),
                None if !run.is_empty() => runs.push(std::mem::take(&mut run)),
                None => {}
            }
        }
        if !run.is_empty() {
            runs.push(run);
        }
        runs
    }
}
