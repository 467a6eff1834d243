//! pycma's BoundTransform: the periodic lin-quad map from the unbounded genotype into a box
//! (`BoxConstraintsLinQuadTransformation`, docs/CMAES.md §1.5).
//!
//! Per coordinate with bounds [lb, ub] and margins a_l = min((ub−lb)/2, max(1, |lb|)/20),
//! a_u = min((ub−lb)/2, max(1, |ub|)/20) (1 for an infinite bound):
//!
//! * T(y) = y on [lb + a_l, ub − a_u] (the identity covers about 90 % of the box);
//! * T(y) = lb + (y − (lb − a_l))² / (4 a_l) on [lb − a_l, lb + a_l], so T(lb − a_l) = lb and
//!   T is C¹ at lb + a_l; mirrored the same way at ub;
//! * outside [lb − a_l, ub + a_u] the genotype is first reflected at lb − a_l or ub + a_u
//!   and, far away, shifted by the period 2 (ub − lb + a_l + a_u).
//!
//! T is not injective, so the genotype of every asked candidate is stored and reused in
//! `tell` (pycma's `sent_solutions` archive). The inverse below is the branch of T⁻¹ onto
//! [lb − a_l, ub + a_u], used for x0 and for candidates the caller made up.

use super::config::BoxBounds;

/// The lin-quad transformation of one box, coordinate by coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxTransform {
    lower: Vec<f64>,
    upper: Vec<f64>,
    margin_lower: Vec<f64>,
    margin_upper: Vec<f64>,
}

/// pycma `margin_width2`: max(1, |bound|) / 20.
fn margin_width(bound: f64) -> f64 {
    bound.abs().max(1.0) / 20.0
}

impl BoxTransform {
    /// Builds the transform of `bounds` in dimension `n` (bounds must be valid for `n`).
    pub fn new(bounds: &BoxBounds, n: usize) -> BoxTransform {
        let mut t = BoxTransform {
            lower: Vec::with_capacity(n),
            upper: Vec::with_capacity(n),
            margin_lower: Vec::with_capacity(n),
            margin_upper: Vec::with_capacity(n),
        };
        for i in 0..n {
            let (lb, ub) = bounds.coordinate(i);
            let half = (ub - lb) / 2.0;
            t.lower.push(lb);
            t.upper.push(ub);
            t.margin_lower.push(if lb.is_finite() {
                half.min(margin_width(lb))
            } else {
                1.0
            });
            t.margin_upper.push(if ub.is_finite() {
                half.min(margin_width(ub))
            } else {
                1.0
            });
        }
        t
    }

    /// Lower bounds per coordinate.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds per coordinate.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Maps coordinate `i` of a genotype into [lb_i, ub_i] (the steps of pycma's vectorised
    /// `__call__`, in its order).
    pub fn transform_coordinate(&self, i: usize, y: f64) -> f64 {
        let (lb, ub) = (self.lower[i], self.upper[i]);
        let (al, au) = (self.margin_lower[i], self.margin_upper[i]);
        let mut y = y;
        // Far outside: shift by whole periods r = 2 (ub − lb + a_l + a_u) into
        // [s, s + r) with s = lb − 2 a_l − (ub − lb)/2.
        if y < lb - 2.0 * al - (ub - lb) / 2.0 || y > ub + 2.0 * au + (ub - lb) / 2.0 {
            let r = 2.0 * (ub - lb + al + au);
            let s = lb - 2.0 * al - (ub - lb) / 2.0;
            y -= r * ((y - s) / r).floor();
        }
        // Reflect at ub + a_u and lb − a_l.
        if y > ub + au {
            y -= 2.0 * (y - ub - au);
        }
        if y < lb - al {
            y += 2.0 * (lb - al - y);
        }
        // Quadratic pieces next to the bounds.
        if y < lb + al {
            y = lb + (y - (lb - al)).powi(2) / 4.0 / al;
        }
        if y > ub - au {
            y = ub - (y - (ub + au)).powi(2) / 4.0 / au;
        }
        y
    }

    /// Maps a whole genotype into the box, writing the phenotype into `out`.
    pub fn transform(&self, genotype: &[f64], out: &mut [f64]) {
        for (i, (o, &y)) in out.iter_mut().zip(genotype).enumerate() {
            *o = self.transform_coordinate(i, y);
        }
    }

    /// Inverse of coordinate `i` onto [lb − a_l, ub + a_u]; `None` if `x` is outside
    /// [lb_i, ub_i] (pycma `_inverse_i`).
    pub fn inverse_coordinate(&self, i: usize, x: f64) -> Option<f64> {
        let (lb, ub) = (self.lower[i], self.upper[i]);
        let (al, au) = (self.margin_lower[i], self.margin_upper[i]);
        if !(lb <= x && x <= ub) {
            return None;
        }
        Some(if x < lb + al {
            (lb - al) + 2.0 * (al * (x - lb)).sqrt()
        } else if x < ub - au {
            x
        } else {
            (ub + au) - 2.0 * (au * (ub - x)).sqrt()
        })
    }

    /// Inverse of a whole phenotype; on failure returns the first coordinate outside the box.
    pub fn inverse(&self, phenotype: &[f64], out: &mut [f64]) -> Result<(), usize> {
        for (i, (o, &x)) in out.iter_mut().zip(phenotype).enumerate() {
            *o = self.inverse_coordinate(i, x).ok_or(i)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> BoxTransform {
        BoxTransform::new(&BoxBounds::uniform(-1.0, 1.0), 1)
    }

    #[test]
    fn identity_inside_and_bound_reached_at_the_margin() {
        let t = unit_box();
        for y in [-0.95, -0.3, 0.0, 0.7, 0.949] {
            assert_eq!(t.transform_coordinate(0, y), y);
        }
        // a = 0.05 on [-1, 1]: the bound is reached at lb − a.
        assert!((t.transform_coordinate(0, -1.05) + 1.0).abs() < 1e-15);
        assert!((t.transform_coordinate(0, 1.05) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn always_feasible_continuous_and_periodic() {
        let t = unit_box();
        let period = 2.0 * (2.0 + 0.1);
        let mut previous = t.transform_coordinate(0, -20.0);
        let mut y = -20.0;
        while y < 20.0 {
            y += 1e-3;
            let x = t.transform_coordinate(0, y);
            assert!((-1.0..=1.0).contains(&x), "T({y}) = {x}");
            // C¹ with slope at most 1, so steps of 1e-3 move by at most 1e-3.
            assert!((x - previous).abs() <= 1e-3 + 1e-12, "jump at {y}");
            let shifted = t.transform_coordinate(0, y + period);
            assert!((shifted - x).abs() < 1e-9, "period broken at {y}");
            previous = x;
        }
    }

    #[test]
    fn inverse_round_trips_on_the_invertible_domain() {
        let t = BoxTransform::new(
            &BoxBounds {
                lower: vec![-1.0, 0.0, -30.0],
                upper: vec![1.0, 0.01, 50.0],
            },
            3,
        );
        for i in 0..3 {
            let (lb, ub) = (t.lower[i], t.upper[i]);
            for k in 0..=100 {
                let x = lb + (ub - lb) * k as f64 / 100.0;
                let y = t.inverse_coordinate(i, x).unwrap();
                assert!((t.transform_coordinate(i, y) - x).abs() < 1e-12 * (1.0 + x.abs()));
            }
            assert_eq!(t.inverse_coordinate(i, ub + 1e-9 * (1.0 + ub.abs())), None);
        }
    }

    #[test]
    fn infinite_bounds_leave_that_side_unbounded() {
        let t = BoxTransform::new(
            &BoxBounds {
                lower: vec![0.0],
                upper: vec![f64::INFINITY],
            },
            1,
        );
        assert_eq!(t.transform_coordinate(0, 1e6), 1e6);
        assert!(t.transform_coordinate(0, -3.0) >= 0.0);
    }
}
