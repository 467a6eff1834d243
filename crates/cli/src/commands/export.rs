//! `bedding export --out DIR`: the bench scene for other simulators (the peer harnesses in bench/peers/).
//!
//! Writes, for the configured target, seed and the nominal pose:
//!
//! - `scene.json`: the frame and units, the whole task configuration, the mattress box, the floor, the body
//!   capsules, the blanket grid (flat pre-drop vertices, triangles, our settled vertices), the body points with
//!   their part and class, which points our settled blanket covers, and the actions with their grasp and release
//!   points in metres, target and source: the fixed bench actions, then one per `--model` (the policy's action on
//!   the nominal pose's observation, as `bedding act` gives it); `points.classes_by_target` holds the point classes
//!   of every target an action names;
//! - `blanket.obj` (flat, before the drop), `blanket_settled.obj` (after our drop), `mattress.obj` and `body.obj`
//!   (the capsules tessellated, for viewing only: the JSON capsules are the exact geometry).
//!
//! The format is versioned by the `format` field; coordinates are metres in the bed frame (z up, head toward -y).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use cloth::{Capsule, ClothState, Vec3};
use human::Target;
use serde_json::{Value, json};
use task::{Action, PoseMode, Scene, SceneSpec};

use super::bench::BENCH_ACTIONS;
use bedding::config::Config;

/// Version tag of `scene.json`.
pub const EXPORT_FORMAT: &str = "bedding-scene/1";

/// Flags of `bedding export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Directory to write scene.json and the OBJ files into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// A model file written by `bedding train` (repeatable): its action on the nominal pose is exported after the
    /// bench actions, scored for the model's target.
    #[arg(long = "model", value_name = "FILE")]
    pub models: Vec<PathBuf>,
}

/// One exported action: the normalised action, the target it is scored for and where it came from.
pub struct ExportAction {
    /// The action.
    pub action: Action,
    /// The target its reward is computed for.
    pub target: Target,
    /// Where it came from: `bench N` or `model PATH`.
    pub source: String,
}

/// The bench actions (scored for `target`), then each model's action on `scene`'s observation.
fn export_actions(
    scene: &Scene,
    target: Target,
    models: &[PathBuf],
    seed: u64,
) -> Result<Vec<ExportAction>> {
    let mut actions: Vec<ExportAction> = BENCH_ACTIONS
        .iter()
        .enumerate()
        .map(|(i, u)| ExportAction {
            action: Action::new(*u).expect("the bench actions are in range"),
            target,
            source: format!("bench {i}"),
        })
        .collect();
    for path in models {
        let policy = super::act::load(path, None, false, None)?;
        let action = policy.act(&scene.observation, seed)?;
        actions.push(ExportAction {
            action,
            target: policy.target().unwrap_or(target),
            source: format!("model {}", path.display()),
        });
    }
    Ok(actions)
}

/// An f32 as the f64 with the same shortest decimal form (0.58f32 -> 0.58, not 0.5799999833), so the JSON
/// reads as the numbers were written; the value parses back to the identical f32.
fn short(x: f32) -> f64 {
    format!("{x}").parse().unwrap_or(f64::NAN)
}

/// A point as three short decimals.
fn xyz(v: Vec3) -> [f64; 3] {
    [short(v.x), short(v.y), short(v.z)]
}

/// A triangle mesh as Wavefront OBJ text (1-based indices).
fn obj(name: &str, vertices: &[Vec3], triangles: &[[u32; 3]]) -> String {
    let mut s = format!("# bedding export: {name}, metres, bed frame (z up)\no {name}\n");
    for v in vertices {
        let _ = writeln!(s, "v {} {} {}", v.x, v.y, v.z);
    }
    for t in triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// The 8 corners and 12 outward-wound triangles of an axis-aligned box.
fn box_mesh(min: Vec3, max: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let v = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        })
        .collect();
    let t = vec![
        [0, 2, 1],
        [1, 2, 3], // bottom (z = min)
        [4, 5, 6],
        [5, 7, 6], // top
        [0, 1, 4],
        [1, 5, 4], // y = min
        [2, 6, 3],
        [3, 6, 7], // y = max
        [0, 4, 2],
        [2, 4, 6], // x = min
        [1, 3, 5],
        [3, 7, 5], // x = max
    ];
    (v, t)
}

/// A capsule tessellated as a UV sphere of `rings` x `segments` stretched along its axis: the upper half-rings sit
/// around end `b`, the lower ones around end `a` (exact on the surface at every vertex).
fn capsule_mesh(c: &Capsule, rings: u32, segments: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (a, b, r) = (c.segment.a, c.segment.b, c.radius);
    let axis = (b - a).try_normalize().unwrap_or(Vec3::Z);
    let u = axis.any_orthonormal_vector();
    let w = axis.cross(u);
    let mut vertices = Vec::new();
    // Ring k at polar angle theta_k = pi k / rings from +axis; the rings with theta <= pi/2 belong to end b.
    for k in 0..=rings {
        let theta = std::f32::consts::PI * k as f32 / rings as f32;
        let centre = if 2 * k <= rings { b } else { a };
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let dir = axis * theta.cos() + (u * phi.cos() + w * phi.sin()) * theta.sin();
            vertices.push(centre + r * dir);
        }
    }
    let mut triangles = Vec::new();
    for k in 0..rings {
        for s in 0..segments {
            let i0 = k * segments + s;
            let i1 = k * segments + (s + 1) % segments;
            let j0 = i0 + segments;
            let j1 = i1 + segments;
            triangles.push([i0, j0, i1]);
            triangles.push([i1, j0, j1]);
        }
    }
    (vertices, triangles)
}

/// The `scene.json` document of `scene` (built from the nominal pose), with `flat` the pre-drop blanket.
pub fn scene_json(scene: &Scene, flat: &ClothState, exported: &[ExportAction]) -> Value {
    let cfg = &scene.config;
    // The bed's collision box (mattress and frame down to the floor), what the blanket collides with.
    let mattress = cfg.bed.collider();
    let capsules: Vec<Value> = scene
        .body
        .capsules()
        .iter()
        .map(|(part, c)| {
            json!({
                "part": part,
                "a_m": xyz(c.segment.a),
                "b_m": xyz(c.segment.b),
                "radius_m": short(c.radius),
            })
        })
        .collect();
    let actions: Vec<Value> = exported
        .iter()
        .map(|e| {
            let (g, r) = (e.action.grasp_m(&cfg.bed), e.action.release_m(&cfg.bed));
            json!({
                "unit": e.action.unit().iter().map(|&v| short(v)).collect::<Vec<_>>(),
                "grasp_m": g.map(short),
                "release_m": r.map(short),
                "target": e.target,
                "source": e.source,
            })
        })
        .collect();
    let mut classes_by_target = serde_json::Map::new();
    for e in exported {
        classes_by_target
            .entry(e.target.name())
            .or_insert_with(|| json!(scene.points.classify(e.target)));
    }
    json!({
        "format": EXPORT_FORMAT,
        "units": "SI (m, kg, s)",
        "frame": "z up, floor z = 0, bed centre x = y = 0, head toward -y, the person's right side toward +x",
        "seed": scene.seed,
        "target": scene.spec.target,
        "pose": "nominal",
        "config": cfg,
        "mattress": { "min_m": xyz(mattress.min), "max_m": xyz(mattress.max) },
        "floor_z_m": short(cfg.bed.floor_z_m()),
        "capsules": capsules,
        "blanket": {
            "n_x": cfg.grid.n_x,
            "n_y": cfg.grid.n_y,
            "width_m": cfg.grid.width_m,
            "length_m": cfg.grid.length_m,
            "vertex_mass_kg": scene.mesh.vertex_mass_kg(),
            "drop_centre_m": scene.blanket_pose.centre_m,
            "drop_yaw_rad": scene.blanket_pose.yaw_rad,
            "drop_steps": scene.drop_steps,
            "flat_positions_m": flat.positions.iter().map(|p| xyz(*p)).collect::<Vec<_>>(),
            "settled_positions_m": scene.cloth.positions.iter().map(|p| xyz(*p)).collect::<Vec<_>>(),
            "triangles": scene.mesh.triangles(),
        },
        "points": {
            "positions_m": scene.points.positions.iter().map(|p| xyz(*p)).collect::<Vec<_>>(),
            "parts": scene.points.parts,
            "classes": scene.classes,
            "covered_after_drop": scene.covered,
            "classes_by_target": classes_by_target,
        },
        "counts_after_drop": scene.counts,
        "actions": actions,
    })
}

/// Runs `bedding export`.
pub fn run(config: Config, args: &ExportArgs, json_output: bool) -> Result<ExitCode> {
    config.validate()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let spec = SceneSpec {
        target: config.target,
        pose: PoseMode::Nominal,
        vary_blanket: false,
        vary_body: false,
    };
    let scene = Scene::build(&config.task(), spec, config.seed)?;
    let flat = ClothState::placed(
        &scene.mesh,
        Vec3::from(scene.blanket_pose.centre_m),
        scene.blanket_pose.yaw_rad,
    );
    let exported = export_actions(&scene, config.target, &args.models, config.seed)?;
    let doc = scene_json(&scene, &flat, &exported);
    let mattress = scene.config.bed.mattress();
    let (box_v, box_t) = box_mesh(mattress.min, mattress.max);
    let mut body_v = Vec::new();
    let mut body_t = Vec::new();
    for (_, c) in scene.body.capsules() {
        let (v, t) = capsule_mesh(c, 8, 12);
        let base = body_v.len() as u32;
        body_v.extend(v);
        body_t.extend(t.into_iter().map(|f| f.map(|i| i + base)));
    }
    let files: [(&str, String); 5] = [
        ("scene.json", serde_json::to_string(&doc)?),
        (
            "blanket.obj",
            obj("blanket", &flat.positions, scene.mesh.triangles()),
        ),
        (
            "blanket_settled.obj",
            obj(
                "blanket_settled",
                &scene.cloth.positions,
                scene.mesh.triangles(),
            ),
        ),
        ("mattress.obj", obj("mattress", &box_v, &box_t)),
        ("body.obj", obj("body", &body_v, &body_t)),
    ];
    for (name, text) in &files {
        bedding::io::write_file(&args.out.join(name), text.as_bytes())?;
    }
    if json_output {
        println!(
            "{}",
            json!({
                "out": args.out,
                "files": files.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
                "vertices": scene.mesh.n_vertices(),
                "triangles": scene.mesh.triangles().len(),
                "capsules": scene.body.capsules().len(),
                "points": scene.points.positions.len(),
                "actions": exported.len(),
            })
        );
    } else {
        println!(
            "wrote {} ({} vertices, {} capsules, {} points, {} actions) and 4 OBJ files",
            args.out.join("scene.json").display(),
            scene.mesh.n_vertices(),
            scene.body.capsules().len(),
            scene.points.positions.len(),
            exported.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_triangles_face_outward() {
        let (v, t) = box_mesh(Vec3::new(-1.0, -2.0, 0.0), Vec3::new(1.0, 2.0, 3.0));
        let centre = Vec3::new(0.0, 0.0, 1.5);
        for f in &t {
            let (a, b, c) = (v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]);
            let normal = (b - a).cross(c - a);
            assert!(normal.dot((a + b + c) / 3.0 - centre) > 0.0, "{f:?}");
        }
    }

    #[test]
    fn capsule_mesh_vertices_lie_on_the_capsule_surface() {
        let c = Capsule::new(Vec3::new(0.1, -0.3, 0.7), Vec3::new(0.2, 0.4, 0.65), 0.06);
        let (v, t) = capsule_mesh(&c, 8, 12);
        assert_eq!(v.len(), 9 * 12);
        assert_eq!(t.len(), 2 * 8 * 12);
        for p in &v {
            let d = cloth::capsule_signed_distance_m(&c, *p);
            assert!(d.abs() < 1e-5, "{p} is {d} m off the surface");
        }
    }

    #[test]
    fn short_keeps_the_written_decimal_and_the_bits() {
        assert_eq!(short(0.58), 0.58);
        assert_eq!(short(-1.05), -1.05);
        for x in [0.1f32, 1.0 / 3.0, 1e-7, 12345.678] {
            assert_eq!(short(x) as f32, x);
        }
    }

    #[test]
    fn obj_indices_are_one_based() {
        let text = obj("t", &[Vec3::ZERO, Vec3::X, Vec3::Y], &[[0, 1, 2]]);
        assert!(text.contains("\nf 1 2 3\n"), "{text}");
        assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 3);
    }
}
