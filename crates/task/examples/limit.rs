//! How close one 10 ms step is to this CPU's limit (docs/PERFORMANCE.md section 6). The step's necessary work is
//! counted (distance-constraint projections, the per-vertex prediction and velocity passes, the contacts resolved),
//! each kind is timed at this CPU's best in a probe of the same arithmetic on cache-resident data, and the time the
//! necessary work takes at those rates is set against the step's measured time. The probes and the step alternate in
//! one process, and each figure is a median, so a slower or busier machine moves both sides.
//!
//! ```text
//! cargo run --release -p task --example limit [ROUNDS]
//! ```
//!
//! The scene is `bedding bench`'s: nominal pose, lower-legs, seed 1, the settled blanket, default configuration.
//! The necessary work is a floor: the contact probe has no friction and one capsule, the step's load and store of
//! the state are not counted, so the true limit is slower and the percentages understate how close the step is.

use std::hint::black_box;
use std::time::Instant;

use cloth::{ClothState, CollisionWorld, ConstraintFamily, Solver, StepStats};
use human::Target;
use multiversion::multiversion;
use task::{PoseMode, Scene, SceneSpec, TaskConfig};

/// Lanes of every probe: two runs of this many constraints, vertices or pairs stay in L1 (at most 16 KB each).
const PROBE_LANES: usize = 512;
/// Passes of a probe over its lanes per timing.
const PROBE_PASSES: usize = 400;
/// Floating-point operations of one projection (`cloth` solver/kernels.rs `project`): 14 additions or subtractions,
/// 12 multiplications, 1 square root, 1 division.
const PROJECTION_FLOPS: f64 = 28.0;
/// Bytes a vertex pass moves per vertex and substep: the prediction reads x and v and writes x_prev, v and x
/// (5 x 4 B per coordinate), the velocity update reads x and x_prev and writes v (3 x 4 B per coordinate).
const VERTEX_PASS_BYTES: f64 = 3.0 * (20.0 + 12.0);

fn main() {
    let rounds: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 15,
        Some(Ok(n)) if n > 0 => n,
        _ => {
            eprintln!("usage: limit [ROUNDS >= 1]");
            std::process::exit(2)
        }
    };
    let config = TaskConfig::default();
    let spec = SceneSpec {
        target: Target::LowerLegs,
        pose: PoseMode::Nominal,
        vary_blanket: false,
        vary_body: false,
    };
    let scene = Scene::build(&config, spec, 1).expect("the bench scene builds");
    let dt_s = config.physics.control_step_s;
    let substeps = config.physics.substeps;
    let free_world = CollisionWorld::new(Vec::new(), Vec::new(), None);
    let mut solver = Solver::new(&scene.mesh);

    let mut step_us = Vec::new();
    let mut free_step_us = Vec::new();
    let mut projection_ns = Vec::new();
    let mut flop_ns = Vec::new();
    let mut stream_ns_per_byte = Vec::new();
    let mut contact_ns = Vec::new();
    let mut stats = None;
    for _ in 0..rounds {
        let (us, s) = time_step(&mut solver, &scene, &scene.world, dt_s, substeps);
        step_us.push(us);
        stats = Some(s);
        free_step_us.push(time_step(&mut solver, &scene, &free_world, dt_s, substeps).0);
        projection_ns.push(projection_probe_ns());
        flop_ns.push(flop_probe_ns());
        stream_ns_per_byte.push(stream_probe_ns_per_byte(scene.mesh.n_vertices()));
        contact_ns.push(contact_probe_ns());
    }
    let stats = stats.expect("at least one round");
    let step_us = median(&mut step_us);
    let free_step_us = median(&mut free_step_us);
    let projection_ns = median(&mut projection_ns);
    let flop_ns = median(&mut flop_ns);
    let stream_ns_per_byte = median(&mut stream_ns_per_byte);
    let contact_ns = median(&mut contact_ns);

    // The necessary work of one 10 ms step.
    let constraints: usize = ConstraintFamily::ALL
        .iter()
        .map(|&f| scene.mesh.constraint_count(f))
        .sum();
    let projections = (constraints as u32 * substeps) as f64;
    let vertex_bytes = VERTEX_PASS_BYTES * (scene.mesh.n_vertices() as u32 * substeps) as f64;
    let contacts = (stats.contacts_last_substep * substeps) as f64;
    // Every vertex is tested against at least one collider every substep (to know it is free), and every contact
    // needs its own test and push.
    let collision_tests = (scene.mesh.n_vertices() as u32 * substeps) as f64 + contacts;

    // Each at the probes' rates, in us.
    let projections_at_limit_us = projections * projection_ns * 1e-3;
    let vertex_at_limit_us = vertex_bytes * stream_ns_per_byte * 1e-3;
    let contacts_at_limit_us = collision_tests * contact_ns * 1e-3;
    let free_at_limit_us = projections_at_limit_us + vertex_at_limit_us;
    let contact_part_us = (step_us - free_step_us).max(0.0);
    let step_at_limit_us = free_at_limit_us + contacts_at_limit_us;
    let pct = |limit: f64, measured: f64| 100.0 * limit / measured;

    println!(
        "machine: solver SIMD {}, {rounds} rounds, medians; blanket {} vertices, {constraints} constraints, \
         {substeps} substeps per {:.0} ms step",
        cloth::simd_target(),
        scene.mesh.n_vertices(),
        dt_s * 1e3
    );
    println!();
    println!("| probe (this CPU's best, L1-resident data) | rate |");
    println!("|---|---|");
    println!(
        "| distance-constraint projection, 2 x {PROBE_LANES} lanes | {projection_ns:.3} ns each ({:.2} GFLOP/s at {PROJECTION_FLOPS} FLOP) |",
        PROJECTION_FLOPS / projection_ns
    );
    println!(
        "| independent f32 multiply + add (no FMA, as the solver) | {:.2} GFLOP/s |",
        1.0 / flop_ns
    );
    println!(
        "| read 2, write 1 f32 streams over the solver's working set ({} KB) | {:.1} GB/s |",
        working_set_floats(scene.mesh.n_vertices()) * 4 / 1024,
        1.0 / stream_ns_per_byte
    );
    println!(
        "| capsule contact: closest point on the axis, push to the surface | {contact_ns:.3} ns each |"
    );
    println!();
    println!(
        "| part of one 10 ms step | necessary work | at the limit (us) | measured (us) | of the limit |"
    );
    println!("|---|---|---|---|---|");
    println!(
        "| constraints + vertex passes (the step with no colliders) | {projections:.0} projections, {:.0} KB moved | {free_at_limit_us:.1} | {free_step_us:.1} | {:.0} % |",
        vertex_bytes / 1024.0,
        pct(free_at_limit_us, free_step_us)
    );
    println!(
        "| collisions (the step minus the step with no colliders) | {collision_tests:.0} tests ({contacts:.0} contacts) | {contacts_at_limit_us:.1} | {contact_part_us:.1} | {:.0} % |",
        pct(contacts_at_limit_us, contact_part_us)
    );
    println!(
        "| whole step | | {step_at_limit_us:.1} | {step_us:.1} | {:.0} % |",
        pct(step_at_limit_us, step_us)
    );
    println!();
    println!(
        "projections alone: {projections_at_limit_us:.1} us at the limit; the projection probe runs at {:.0} % of the multiply-add rate (square root and division)",
        pct(PROJECTION_FLOPS * flop_ns, projection_ns)
    );
}

/// One 10 ms step from the settled blanket against `world`, in us, and its statistics.
fn time_step(
    solver: &mut Solver,
    scene: &Scene,
    world: &CollisionWorld,
    dt_s: f32,
    substeps: u32,
) -> (f64, StepStats) {
    let mut best = f64::INFINITY;
    let mut stats = None;
    // The fastest of a few, as the probes: the least disturbed by other load.
    for _ in 0..5 {
        let mut state: ClothState = scene.cloth.clone();
        let t = Instant::now();
        let s = solver
            .step(
                &scene.mesh,
                &mut state,
                world,
                &scene.config.cloth,
                None,
                dt_s,
                substeps,
            )
            .expect("the settled blanket steps");
        best = best.min(t.elapsed().as_secs_f64() * 1e6);
        stats = Some(s);
        black_box(&state);
    }
    (best, stats.expect("stepped"))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Floats the solver keeps per vertex: position, previous position, velocity (3 each) and inverse mass.
fn working_set_floats(n_vertices: usize) -> usize {
    10 * n_vertices
}

/// The fastest of a few timings of `f`, in ns per `units`.
fn fastest_ns(units: f64, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / units);
    }
    best
}

/// ns per projection of the solver's distance-constraint projection over two disjoint runs of independent
/// constraints (the best case of a sweep: one long unmasked run).
fn projection_probe_ns() -> f64 {
    let n = PROBE_LANES;
    let ramp = |k: usize, s: f32| (k as f32 * 0.0317 + s).sin() * 0.01;
    let (mut xa, mut ya, mut za): (Vec<f32>, Vec<f32>, Vec<f32>) = (
        (0..n).map(|k| ramp(k, 0.0)).collect(),
        (0..n).map(|k| ramp(k, 1.0)).collect(),
        (0..n).map(|k| 0.6 + ramp(k, 2.0)).collect(),
    );
    let (mut xb, mut yb, mut zb): (Vec<f32>, Vec<f32>, Vec<f32>) = (
        (0..n).map(|k| 0.0226 + ramp(k, 3.0)).collect(),
        (0..n).map(|k| ramp(k, 4.0)).collect(),
        (0..n).map(|k| 0.6 + ramp(k, 5.0)).collect(),
    );
    let w = vec![1.0f32; n];
    fastest_ns((n * PROBE_PASSES) as f64, || {
        for _ in 0..PROBE_PASSES {
            project_runs(
                &mut xa, &mut ya, &mut za, &w, &mut xb, &mut yb, &mut zb, &w, 0.0226, 1e-3,
            );
        }
        black_box((&xa, &xb));
    })
}

/// The projection of `cloth`'s solver/kernels.rs, lane by lane (Macklin et al. 2016 eq. 18 from lambda = 0).
#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
#[allow(clippy::too_many_arguments)]
fn project_runs(
    xa: &mut [f32],
    ya: &mut [f32],
    za: &mut [f32],
    wa: &[f32],
    xb: &mut [f32],
    yb: &mut [f32],
    zb: &mut [f32],
    wb: &[f32],
    rest_m: f32,
    alpha_tilde: f32,
) {
    let len = xa.len();
    let (ya, za, wa) = (&mut ya[..len], &mut za[..len], &wa[..len]);
    let (xb, yb, zb, wb) = (&mut xb[..len], &mut yb[..len], &mut zb[..len], &wb[..len]);
    for k in 0..len {
        let (dx, dy, dz) = (xa[k] - xb[k], ya[k] - yb[k], za[k] - zb[k]);
        let l = (dx * dx + dy * dy + dz * dz).sqrt();
        let denom_w = wa[k] + wb[k];
        let s = -(l - rest_m) / ((denom_w + alpha_tilde) * l);
        let s = if denom_w != 0.0 && (l > 1e-9 || l.is_nan()) {
            s
        } else {
            0.0
        };
        let (si, sj) = (s * wa[k], s * wb[k]);
        xa[k] += dx * si;
        ya[k] += dy * si;
        za[k] += dz * si;
        xb[k] -= dx * sj;
        yb[k] -= dy * sj;
        zb[k] -= dz * sj;
    }
}

/// ns per floating-point operation of independent multiply-add chains held in registers (separate multiply and
/// add, as the solver computes them: no FMA, for bit-identical results on every width).
fn flop_probe_ns() -> f64 {
    const CHAINS: usize = 64;
    const ITERATIONS: usize = 20_000;
    let mut acc = [1.0f32; CHAINS];
    fastest_ns((2 * CHAINS * ITERATIONS) as f64, || {
        multiply_add_chains(&mut acc, ITERATIONS);
        black_box(&acc);
    })
}

#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn multiply_add_chains(acc: &mut [f32; 64], iterations: usize) {
    let (m, a) = (black_box(0.999_9f32), black_box(1e-4f32));
    for _ in 0..iterations {
        for x in acc.iter_mut() {
            *x = *x * m + a;
        }
    }
}

/// ns per byte of `a = a + b * c` over arrays that together hold the solver's working set for `n_vertices`
/// (L1 or L2 resident): two reads and one write of 4 bytes per element.
fn stream_probe_ns_per_byte(n_vertices: usize) -> f64 {
    let n = working_set_floats(n_vertices) / 3;
    let mut a = vec![0.5f32; n];
    let b = vec![0.25f32; n];
    let c = vec![0.125f32; n];
    let passes = 200;
    fastest_ns((12 * n * passes) as f64, || {
        for _ in 0..passes {
            stream_triad(&mut a, &b, &c);
        }
        black_box(&a);
    })
}

#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn stream_triad(a: &mut [f32], b: &[f32], c: &[f32]) {
    let n = a.len();
    let (b, c) = (&b[..n], &c[..n]);
    for i in 0..n {
        a[i] += b[i] * c[i];
    }
}

/// ns per contact of the narrow phase's necessary work, branch-free over independent vertex-capsule pairs: the
/// closest point on the capsule's axis (docs/SOLVER.md 3.4), the distance, and the push to the surface when inside.
fn contact_probe_ns() -> f64 {
    let n = PROBE_LANES;
    let ramp = |k: usize, s: f32| (k as f32 * 0.0417 + s).sin() * 0.05;
    let mut px: Vec<f32> = (0..n).map(|k| ramp(k, 0.0)).collect();
    let mut py: Vec<f32> = (0..n).map(|k| 0.1 + ramp(k, 1.0)).collect();
    let mut pz: Vec<f32> = (0..n).map(|k| 0.62 + ramp(k, 2.0)).collect();
    // One capsule along y at the body's height: radius 6 cm.
    let capsule = CapsuleProbe {
        a: [0.0, 0.0, 0.6],
        ab: [0.0, 0.4, 0.0],
        inv_len2: 1.0 / 0.16,
        radius_m: 0.06,
    };
    fastest_ns((n * PROBE_PASSES) as f64, || {
        for _ in 0..PROBE_PASSES {
            push_out_of_capsule(&mut px, &mut py, &mut pz, capsule);
        }
        black_box((&px, &py, &pz));
    })
}

/// A capsule as the probe needs it: axis start and direction (m), 1 / |ab|^2, radius.
#[derive(Clone, Copy)]
struct CapsuleProbe {
    a: [f32; 3],
    ab: [f32; 3],
    inv_len2: f32,
    radius_m: f32,
}

#[multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn push_out_of_capsule(px: &mut [f32], py: &mut [f32], pz: &mut [f32], c: CapsuleProbe) {
    let n = px.len();
    let (py, pz) = (&mut py[..n], &mut pz[..n]);
    for i in 0..n {
        let (rx, ry, rz) = (px[i] - c.a[0], py[i] - c.a[1], pz[i] - c.a[2]);
        // t = clamp(dot(p - a, ab) / |ab|^2, 0, 1), closest = a + t ab.
        let t = ((rx * c.ab[0] + ry * c.ab[1] + rz * c.ab[2]) * c.inv_len2).clamp(0.0, 1.0);
        let (dx, dy, dz) = (rx - t * c.ab[0], ry - t * c.ab[1], rz - t * c.ab[2]);
        let d = (dx * dx + dy * dy + dz * dz).sqrt();
        let push = if d < c.radius_m && d > 1e-9 {
            (c.radius_m - d) / d
        } else {
            0.0
        };
        px[i] += dx * push;
        py[i] += dy * push;
        pz[i] += dz * push;
    }
}
