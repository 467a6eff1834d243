//! Structure-of-arrays vertex data shared by the solver and the collision passes.

use glam::Vec3;

/// Vertex coordinates as three `f32` arrays (structure of arrays), m or m/s.
#[derive(Clone, Debug, Default)]
pub(crate) struct Coords {
    /// x coordinates.
    pub(crate) x: Vec<f32>,
    /// y coordinates.
    pub(crate) y: Vec<f32>,
    /// z coordinates.
    pub(crate) z: Vec<f32>,
}

impl Coords {
    pub(crate) fn resize(&mut self, n: usize) {
        self.x.resize(n, 0.0);
        self.y.resize(n, 0.0);
        self.z.resize(n, 0.0);
    }

    /// Loads the row-major grid vertices `v` (rows of `nx`), row `j` into memory row `slot_of_row[j]`.
    pub(crate) fn load_rows(&mut self, v: &[Vec3], nx: usize, slot_of_row: &[u32]) {
        for (row, &slot) in v.chunks_exact(nx).zip(slot_of_row) {
            let at = slot as usize * nx;
            for (i, p) in row.iter().enumerate() {
                self.x[at + i] = p.x;
                self.y[at + i] = p.y;
                self.z[at + i] = p.z;
            }
        }
    }

    /// The inverse of [`Coords::load_rows`].
    pub(crate) fn store_rows(&self, v: &mut [Vec3], nx: usize, slot_of_row: &[u32]) {
        for (row, &slot) in v.chunks_exact_mut(nx).zip(slot_of_row) {
            let at = slot as usize * nx;
            for (i, p) in row.iter_mut().enumerate() {
                *p = Vec3::new(self.x[at + i], self.y[at + i], self.z[at + i]);
            }
        }
    }

    #[inline]
    pub(crate) fn get(&self, k: usize) -> Vec3 {
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    #[inline]
    pub(crate) fn set(&mut self, k: usize, p: Vec3) {
        self.x[k] = p.x;
        self.y[k] = p.y;
        self.z[k] = p.z;
    }
}
