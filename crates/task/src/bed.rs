//! The hospital bed: a mattress box on a floor plane.
//!
//! Frame (docs/REFERENCE.md section 1.3): z up, floor at z = 0, bed centre at x = 0, y = 0, long axis y, head toward
//! -y. The mattress of the reference's `hospital_bed.urdf` spans x in [-0.44, 0.44], y in [-1.05, 1.05] and z in
//! [0.43, 0.58] (docs/REFERENCE.md section 1.2). Under the mattress the reference's bed frame fills the space down to
//! the floor (its parts lie below z = 0.5, docs/REFERENCE.md 1.2), so the blanket collides with one solid box from the
//! floor to the mattress top ([`Bed::collider`]). The frame's head and foot boards are not modelled (see
//! ARCHITECTURE.md).

use cloth::{BoxCollider, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, positive};

/// The mattress and the floor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Bed {
    /// Half the mattress width (x), metres (default: 0.44).
    pub half_width_m: f32,
    /// Half the mattress length (y), metres (default: 1.05).
    pub half_length_m: f32,
    /// Height of the mattress top above the floor, metres (default: 0.58).
    pub top_z_m: f32,
    /// Mattress thickness, metres (default: 0.15).
    pub thickness_m: f32,
}

impl Default for Bed {
    fn default() -> Self {
        // docs/REFERENCE.md 1.2: 0.88 m x 2.10 m mattress, top at 0.58 m, two 0.15 m thick boxes.
        Bed {
            half_width_m: 0.44,
            half_length_m: 1.05,
            top_z_m: 0.58,
            thickness_m: 0.15,
        }
    }
}

impl Bed {
    /// Checks that every dimension is finite and positive and the mattress sits above the floor.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, v) in [
            ("bed.half_width_m", self.half_width_m),
            ("bed.half_length_m", self.half_length_m),
            ("bed.top_z_m", self.top_z_m),
            ("bed.thickness_m", self.thickness_m),
        ] {
            positive(name, v)?;
        }
        if self.thickness_m > self.top_z_m {
            return Err(ConfigError::new(
                "bed.thickness_m",
                "is larger than bed.top_z_m (mattress would go below the floor)",
            ));
        }
        Ok(())
    }

    /// The bed's collision box: the mattress and the frame below it down to the floor, as one solid axis-aligned
    /// box. With the mattress alone (a 15 cm slab over empty space) a flap hanging below its bottom can be pulled
    /// up under it, enter through the bottom face and be pushed out through the top in one substep (a 16 cm jump,
    /// 65 m/s at 4 substeps): 6 % of the varied-blanket evaluation rollouts of one policy diverged that way.
    pub fn collider(&self) -> BoxCollider {
        BoxCollider {
            min: Vec3::new(-self.half_width_m, -self.half_length_m, self.floor_z_m()),
            max: Vec3::new(self.half_width_m, self.half_length_m, self.top_z_m),
        }
    }

    /// The mattress alone (for pictures): top at `top_z_m`, `thickness_m` thick.
    pub fn mattress(&self) -> BoxCollider {
        BoxCollider {
            min: Vec3::new(
                -self.half_width_m,
                -self.half_length_m,
                self.top_z_m - self.thickness_m,
            ),
            max: Vec3::new(self.half_width_m, self.half_length_m, self.top_z_m),
        }
    }

    /// Height of the floor plane, metres (always 0 in the bed frame).
    pub fn floor_z_m(&self) -> f32 {
        0.0
    }

    /// Maps a normalised bed-plane coordinate pair in [-1, 1]^2 to metres: (0.44 u, 1.05 v) by default
    /// (docs/REFERENCE.md section 6, step 2).
    pub fn unit_to_m(&self, u: f32, v: f32) -> [f32; 2] {
        [u * self.half_width_m, v * self.half_length_m]
    }

    /// Inverse of [`Bed::unit_to_m`].
    pub fn m_to_unit(&self, x_m: f32, y_m: f32) -> [f32; 2] {
        [x_m / self.half_width_m, y_m / self.half_length_m]
    }
}
