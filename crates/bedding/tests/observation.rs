//! Observations typed by a user: parsed, and refused for a wrong count, a non-number, a non-finite value or a value
//! out of range, each with one line naming the component.

use bedding::observation::{ObservationError, check_observation, parse_observation};
use proptest::prelude::*;
use task::Observation;

fn observation() -> Observation {
    Observation([
        0.08, 0.25, 3.09, -0.12, 0.24, -2.99, 0.28, -0.34, 2.69, -0.3, -0.3, -2.7,
    ])
}

#[test]
fn observations_are_checked_for_count_finiteness_and_range() {
    let good = "0.08,0.25,3.09,-0.12,0.24,-2.99,0.28,-0.34,2.69,-0.3,-0.3,-2.7";
    assert_eq!(parse_observation(good).unwrap(), observation());
    assert_eq!(
        parse_observation(" 0.08, 0.25,3.09,-0.12,0.24,-2.99,0.28,-0.34,2.69,-0.3,-0.3,-2.7 ")
            .unwrap(),
        observation()
    );
    assert_eq!(
        parse_observation("1,2,3"),
        Err(ObservationError::WrongCount(3))
    );
    assert_eq!(parse_observation(""), Err(ObservationError::WrongCount(0)));
    assert!(matches!(
        parse_observation(&good.replacen("0.25", "abc", 1)),
        Err(ObservationError::NotANumber { index: 1, .. })
    ));
    assert!(matches!(
        parse_observation(&good.replacen("3.09", "NaN", 1)),
        Err(ObservationError::NonFinite { index: 2, .. })
    ));
    assert!(matches!(
        parse_observation(&good.replacen("0.28", "inf", 1)),
        Err(ObservationError::NonFinite { index: 6, .. })
    ));
    let e = parse_observation(&good.replacen("0.08", "1.5", 1))
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "component 0 (right_knee_x_m) is 1.5, outside [-1, 1] m: far outside the bed"
    );
    assert!(matches!(
        parse_observation(&good.replacen("0.25", "-1.7", 1)),
        Err(ObservationError::OutOfRange { index: 1, .. })
    ));
    let e = parse_observation(&good.replacen("3.09", "3.2", 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("right_shin_yaw_rad") && e.contains("a yaw is in (-pi, pi]"),
        "{e}"
    );
    // The tolerance admits a yaw a hair beyond pi.
    let mut v = observation().0;
    v[2] = std::f32::consts::PI + 0.005;
    assert!(check_observation(&v).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_observation_text_never_panics(text in ".{0,200}") {
        let _ = parse_observation(&text);
    }
}
