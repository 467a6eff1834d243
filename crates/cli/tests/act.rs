//! `bedding act`: metres in the bed frame for a valid observation, one-line exit-2 errors for bad ones.

use std::path::PathBuf;

use bedding::model::Model;
use human::Target;

mod common;
use common::bedding;

const OBS: &str = "0.08,0.25,3.09,-0.12,0.24,-2.99,0.28,-0.34,2.69,-0.3,-0.3,-2.7";

/// A model file with seeded random weights, for target left-arm.
fn model_file(name: &str) -> (PathBuf, Model) {
    let d = std::env::temp_dir().join(format!("bedding-act-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let model = common::random_model(Target::LeftArm, 2);
    let path = d.join("m.safetensors");
    std::fs::write(&path, model.to_bytes().unwrap()).unwrap();
    (path, model)
}

#[test]
fn act_gives_the_grasp_and_release_in_metres() {
    let (path, model) = model_file("ok");
    let out = bedding(&[
        "act",
        "--model",
        path.to_str().unwrap(),
        "--obs",
        OBS,
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let action = model
        .act(&bedding::observation::parse_observation(OBS).unwrap())
        .unwrap()
        .unit()
        .to_vec();
    let got: Vec<f32> = serde_json::from_value(v["action"].clone()).unwrap();
    assert_eq!(
        got,
        action.to_vec(),
        "the binary's action is the library's, bit for bit"
    );
    let grasp: Vec<f64> = serde_json::from_value(v["grasp_m"].clone()).unwrap();
    // Default bed: x = 0.44 u, y = 1.05 v.
    assert!(
        (grasp[0] - 0.44 * action[0] as f64).abs() < 1e-6
            && (grasp[1] - 1.05 * action[1] as f64).abs() < 1e-6
    );
    assert_eq!(v["target"], "left-arm");
    let text = bedding(&[
        "act",
        "--model",
        path.to_str().unwrap(),
        "--obs",
        OBS,
        "--target",
        "left-arm",
    ]);
    assert!(text.status.success());
    let s = String::from_utf8(text.stdout).unwrap();
    assert!(
        s.contains("grasp") && s.contains("release") && s.contains(" m"),
        "{s}"
    );
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn bad_observations_and_models_are_one_line_errors_with_exit_2() {
    let (path, _) = model_file("bad");
    let m = path.to_str().unwrap();
    let cases: Vec<(String, &str)> = vec![
        ("1,2,3".into(), "--obs: expected 12 comma-separated numbers"),
        (format!("{OBS},0"), "got 13"),
        (
            OBS.replacen("0.25", "x", 1),
            "component 1 (right_knee_y_m) is \"x\", not a number",
        ),
        (
            OBS.replacen("3.09", "NaN", 1),
            "component 2 (right_shin_yaw_rad) is NaN, not a finite number",
        ),
        (OBS.replacen("0.28", "inf", 1), "not a finite number"),
        (
            OBS.replacen("0.08", "1.2", 1),
            "component 0 (right_knee_x_m) is 1.2, outside [-1, 1] m: far outside the bed",
        ),
        (
            OBS.replacen("-0.34", "-1.7", 1),
            "right_elbow_y_m) is -1.7, outside [-1.6, 1.6]",
        ),
        (OBS.replacen("2.69", "4", 1), "a yaw is in (-pi, pi]"),
    ];
    for (obs, needle) in cases {
        let out = bedding(&["act", "--model", m, "--obs", &obs]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{obs}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{obs}: {err:?} lacks {needle:?}");
        assert!(out.stdout.is_empty());
    }
    let out = bedding(&["act", "--model", m, "--obs", OBS, "--target", "legs"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("the model is for target left-arm, not lower-legs (--target)"),
        "{err}"
    );
    let bad = path.with_file_name("bad.safetensors");
    std::fs::write(&bad, &std::fs::read(&path).unwrap()[..100]).unwrap();
    let out = bedding(&["act", "--model", bad.to_str().unwrap(), "--obs", OBS]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(err.lines().count(), 1);
    assert!(err.contains("truncated model file"), "{err}");
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}
