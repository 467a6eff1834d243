//! Serde mirrors of the Foxglove message types the recorder writes, in their JSON encoding.
//!
//! Field names and nesting follow the vendored schemas in `schemas/` (`foxglove.SceneUpdate`,
//! `foxglove.FrameTransform`). Foxglove's JSON schemas list every field as required, so nothing here is optional and
//! the primitive kinds the recorder never draws (arrows, lines, models) are serialised as empty arrays.
//! Lengths are metres, colours are linear 0-1 RGBA, times are `{sec, nsec}` objects (not integers).

use serde::Serialize;

/// Schema name (the JSON schema's `title`) of [`SceneUpdate`].
pub const SCENE_UPDATE_SCHEMA: &str = "foxglove.SceneUpdate";
/// Schema name (the JSON schema's `title`) of [`FrameTransform`].
pub const FRAME_TRANSFORM_SCHEMA: &str = "foxglove.FrameTransform";
/// The vendored JSON schema of `foxglove.SceneUpdate` (see `schemas/README.md`).
pub const SCENE_UPDATE_JSON_SCHEMA: &str = include_str!("schemas/SceneUpdate.json");
/// The vendored JSON schema of `foxglove.FrameTransform` (see `schemas/README.md`).
pub const FRAME_TRANSFORM_JSON_SCHEMA: &str = include_str!("schemas/FrameTransform.json");

/// A point in time (`time` in the schemas): whole seconds plus nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds past `sec`, in [0, 999 999 999].
    pub nsec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch.
    pub fn from_ns(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// A length of time (`duration` in the schemas); zero means "forever" for an entity's lifetime.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, in [0, 999 999 999].
    pub nsec: u32,
}

impl Duration {
    /// The zero duration: an entity with this lifetime stays until it is replaced.
    pub const FOREVER: Duration = Duration { sec: 0, nsec: 0 };
}

/// `foxglove.Vector3` (and `foxglove.Point3`, which has the same fields): metres, or a scale.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Vector3 {
    /// x component.
    pub x: f32,
    /// y component.
    pub y: f32,
    /// z component.
    pub z: f32,
}

impl Vector3 {
    /// The vector (x, y, z) rounded to 0.1 mm (1e-4 m) so that it prints short; far below what a viewer resolves,
    /// and it roughly halves the size of a blanket mesh in JSON.
    pub fn rounded(v: glam::Vec3) -> Vector3 {
        let r = |c: f32| (c * 1e4).round() / 1e4;
        Vector3 {
            x: r(v.x),
            y: r(v.y),
            z: r(v.z),
        }
    }

    /// The vector (x, y, z), unrounded.
    pub fn exact(v: glam::Vec3) -> Vector3 {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

/// `foxglove.Quaternion`: a unit rotation quaternion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quaternion {
    /// x (vector part).
    pub x: f32,
    /// y (vector part).
    pub y: f32,
    /// z (vector part).
    pub z: f32,
    /// w (scalar part).
    pub w: f32,
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// From a glam quaternion.
    pub fn from_glam(q: glam::Quat) -> Quaternion {
        Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }
    }
}

/// `foxglove.Pose`: position (metres) and orientation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The identity pose (the origin of the entity's frame).
    pub const IDENTITY: Pose = Pose {
        position: Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        orientation: Quaternion::IDENTITY,
    };

    /// A pose at `position` (rounded to 0.1 mm) with no rotation.
    pub fn at(position: glam::Vec3) -> Pose {
        Pose {
            position: Vector3::rounded(position),
            orientation: Quaternion::IDENTITY,
        }
    }
}

/// `foxglove.Color`: linear RGBA, each in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Alpha (1 = opaque).
    pub a: f32,
}

impl Color {
    /// From 8-bit sRGB channel values and an alpha in [0, 1] (channels divided by 255, rounded to 3 decimals).
    pub fn from_rgb8(rgb: [u8; 3], a: f32) -> Color {
        let c = |v: u8| (v as f32 / 255.0 * 1000.0).round() / 1000.0;
        Color {
            r: c(rgb[0]),
            g: c(rgb[1]),
            b: c(rgb[2]),
            a,
        }
    }
}

/// `foxglove.KeyValuePair`: one metadata entry of an entity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeyValuePair {
    /// Key (unique within the entity).
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.CubePrimitive`: a box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Full edge lengths along the local x, y, z axes, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive`: a sphere or ellipsoid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along the local x, y, z axes, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`: a cylinder whose axis is the local z axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CylinderPrimitive {
    /// Centre and orientation (the flat faces are perpendicular to local z).
    pub pose: Pose,
    /// Bounding box: diameters along local x and y, length along local z, metres.
    pub size: Vector3,
    /// Diameter of the bottom face (min z) relative to the bounding box, in [0, 1].
    pub bottom_scale: f32,
    /// Diameter of the top face (max z) relative to the bounding box, in [0, 1].
    pub top_scale: f32,
    /// Colour.
    pub color: Color,
}

/// `foxglove.TriangleListPrimitive`: a triangle mesh.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TriangleListPrimitive {
    /// Origin of the vertices.
    pub pose: Pose,
    /// Vertices, metres; with `indices`, each is sent once.
    pub points: Vec<Vector3>,
    /// Colour of the whole mesh (used because `colors` is empty).
    pub color: Color,
    /// Per-vertex colours; empty here (one colour for the whole mesh).
    pub colors: Vec<Color>,
    /// Vertex indices, three per triangle.
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`: a text label.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TextPrimitive {
    /// Centre of the text box.
    pub pose: Pose,
    /// Always face the camera.
    pub billboard: bool,
    /// Height of one line: pixels when `scale_invariant`, metres otherwise.
    pub font_size: f32,
    /// Whether `font_size` is in screen pixels.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text (may contain newlines).
    pub text: String,
}

/// `foxglove.SceneEntity`: one visual element, made of primitives in one frame of reference.
///
/// Every field is required by Foxglove's schema; `arrows`, `lines` and `models` are always empty here (serialised as
/// `[]`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Time,
    /// Frame of reference of every primitive.
    pub frame_id: String,
    /// Identifier; an entity replaces any earlier one with the same id on the same topic.
    pub id: String,
    /// How long it stays after `timestamp` (zero: until replaced).
    pub lifetime: Duration,
    /// Whether the entity follows `frame_id` as that frame moves.
    pub frame_locked: bool,
    /// Extra key-value information shown by Foxglove on selection.
    pub metadata: Vec<KeyValuePair>,
    /// Arrow primitives (none drawn).
    pub arrows: [(); 0],
    /// Cube primitives.
    pub cubes: Vec<CubePrimitive>,
    /// Sphere primitives.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinder primitives.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Line primitives (none drawn).
    pub lines: [(); 0],
    /// Triangle-list primitives.
    pub triangles: Vec<TriangleListPrimitive>,
    /// Text primitives.
    pub texts: Vec<TextPrimitive>,
    /// Model primitives (none drawn).
    pub models: [(); 0],
}

impl SceneEntity {
    /// An entity with no primitives, lifetime "until replaced", not frame-locked.
    pub fn empty(timestamp: Time, frame_id: &str, id: &str) -> SceneEntity {
        SceneEntity {
            timestamp,
            frame_id: frame_id.to_string(),
            id: id.to_string(),
            lifetime: Duration::FOREVER,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: [],
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: [],
            triangles: Vec::new(),
            texts: Vec::new(),
            models: [],
        }
    }
}

/// `foxglove.SceneUpdate`: entities to add or replace (deletions are never sent, so always `[]`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneUpdate {
    /// Deletions (none).
    pub deletions: [(); 0],
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.FrameTransform`: where a child frame sits in its parent frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameTransform {
    /// Time of the transform.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// Position of the child frame's origin in the parent frame, metres.
    pub translation: Vector3,
    /// Orientation of the child frame in the parent frame.
    pub rotation: Quaternion,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_primitive_lists_serialise_as_empty_arrays_and_times_as_objects() {
        let e = SceneEntity::empty(Time::from_ns(1_500_000_001), "bed", "x");
        let v = serde_json::to_value(&e).unwrap();
        assert_eq!(v["arrows"], serde_json::json!([]));
        assert_eq!(v["models"], serde_json::json!([]));
        assert_eq!(
            v["timestamp"],
            serde_json::json!({"sec": 1, "nsec": 500_000_001})
        );
        assert_eq!(v["lifetime"], serde_json::json!({"sec": 0, "nsec": 0}));
    }

    #[test]
    fn rounding_keeps_positions_within_a_twentieth_of_a_millimetre() {
        let p = glam::Vec3::new(0.123_456, -1.049_99, 0.580_04);
        let r = Vector3::rounded(p);
        for (a, b) in [(r.x, p.x), (r.y, p.y), (r.z, p.z)] {
            assert!((a - b).abs() <= 0.5e-4 + 1e-7, "{a} vs {b}");
        }
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            r#"{"x":0.1235,"y":-1.05,"z":0.58}"#
        );
    }

    #[test]
    fn the_vendored_schemas_are_json_with_the_expected_titles() {
        for (text, title) in [
            (SCENE_UPDATE_JSON_SCHEMA, SCENE_UPDATE_SCHEMA),
            (FRAME_TRANSFORM_JSON_SCHEMA, FRAME_TRANSFORM_SCHEMA),
        ] {
            let v: serde_json::Value = serde_json::from_str(text).unwrap();
            assert_eq!(v["title"], title);
        }
    }
}
