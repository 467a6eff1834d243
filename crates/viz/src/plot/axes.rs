//! Axis ranges: widened to "nice" steps of 1, 2 or 5 times a power of ten (Heckbert, "Nice numbers for graph
//! labels", Graphics Gems, 1990) on linear axes, to whole decades on logarithmic ones. The ticks and their labels
//! within a range are plotters' (see `panel`).

/// Linear or base-10 logarithmic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scale {
    /// Equal distances for equal differences.
    Linear,
    /// Equal distances for equal ratios (positive values only).
    Log10,
}

/// One axis: the shown range and its scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Axis {
    /// Lowest value shown.
    pub lo: f64,
    /// Highest value shown.
    pub hi: f64,
}

/// Ticks aimed for along a linear axis.
const TARGET_TICKS: f64 = 6.0;

/// The nice number nearest `x` (> 0) among 1, 2, 5 and 10 times a power of ten (Heckbert's rounding rule).
pub(crate) fn nice_step(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let exponent = x.log10().floor();
    let base = 10f64.powf(exponent);
    let fraction = x / base;
    let nice = if fraction < 1.5 {
        1.0
    } else if fraction < 3.0 {
        2.0
    } else if fraction < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * base
}

impl Axis {
    /// An axis showing `range`: exactly when `exact`, otherwise widened to whole tick steps (linear) or whole
    /// decades (log). A degenerate or reversed range is widened around its value.
    pub(crate) fn fit(range: [f64; 2], scale: Scale, exact: bool) -> Axis {
        let [mut lo, mut hi] = if range[0] <= range[1] {
            range
        } else {
            [range[1], range[0]]
        };
        match scale {
            Scale::Linear => {
                if hi - lo <= f64::EPSILON * lo.abs().max(1.0) {
                    let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
                    lo -= pad;
                    hi += pad;
                }
                let step = nice_step((hi - lo) / (TARGET_TICKS - 1.0));
                if !exact {
                    lo = (lo / step).floor() * step;
                    hi = (hi / step).ceil() * step;
                }
                Axis { lo, hi }
            }
            Scale::Log10 => {
                if lo.is_nan() || lo <= 0.0 {
                    lo = if hi > 0.0 { hi / 10.0 } else { 0.1 };
                }
                if hi.is_nan() || hi <= lo {
                    hi = lo * 10.0;
                }
                if !exact {
                    lo = 10f64.powf(lo.log10().floor());
                    hi = 10f64.powf(hi.log10().ceil());
                    if hi <= lo {
                        hi = lo * 10.0;
                    }
                }
                Axis { lo, hi }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(0.013), 0.01);
        assert_eq!(nice_step(0.25), 0.2);
        assert_eq!(nice_step(42.0), 50.0);
        assert_eq!(nice_step(800.0), 1000.0);
    }

    #[test]
    fn a_fitted_linear_axis_covers_the_data_with_whole_steps() {
        let a = Axis::fit([-316.0, 97.0], Scale::Linear, false);
        assert!(a.lo <= -316.0 && a.hi >= 97.0);
        // Whole steps of 100 (a fifth of the span, rounded to a nice number).
        assert_eq!((a.lo, a.hi), (-400.0, 100.0));
    }

    #[test]
    fn an_exact_axis_keeps_its_range() {
        let a = Axis::fit([0.0, 1.0], Scale::Linear, true);
        assert_eq!((a.lo, a.hi), (0.0, 1.0));
    }

    #[test]
    fn a_log_axis_spans_whole_decades() {
        let a = Axis::fit([0.003, 0.4], Scale::Log10, false);
        assert_eq!((a.lo, a.hi), (0.001, 1.0));
    }

    #[test]
    fn a_degenerate_range_is_widened() {
        let a = Axis::fit([5.0, 5.0], Scale::Linear, false);
        assert!(a.lo < 5.0 && a.hi > 5.0);
    }
}
