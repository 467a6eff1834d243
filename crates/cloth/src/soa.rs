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

    /// Loads the vertices `v`, vertex `k` into memory slot `slot[k]` (a permutation).
    pub(crate) fn load_permuted(&mut self, v: &[Vec3], slot: &[u32]) {
        for (p, &m) in v.iter().zip(slot) {
            let m = m as usize;
            self.x[m] = p.x;
            self.y[m] = p.y;
            self.z[m] = p.z;
        }
    }

    /// The inverse of [`Coords::load_permuted`].
    pub(crate) fn store_permuted(&self, v: &mut [Vec3], slot: &[u32]) {
        for (p, &m) in v.iter_mut().zip(slot) {
            *p = self.get(m as usize);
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
