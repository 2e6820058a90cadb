//! Searches rest postures for a robot: for random postures within the joint limits, the
//! inverse kinematics goes from the posture to the home pose and on through the task's
//! key poses (above the bowl, dip, drag, lift, before the mouth, at the mouth); prints
//! the postures whose worst residual is smallest, with their smallest limit margins.
//!
//! `cargo run --example task_reach -p feedlab-sim -- assets/feeding_scene.xml assets/robots/fr3/robot.toml`

use feedlab_sim::Scene;
use feedlab_sim::ik::{IkParams, IkSolver, Pose};
use feedlab_sim::scene::world_from_site;
use mujoco_rs::prelude::*;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(args[1].as_ref(), args[2].as_ref())?;
    let tries: usize = args.get(3).map_or(Ok(200), |s| s.parse())?;
    let (m, ids, robot) = (&scene.model, &scene.ids, &scene.robot);
    let mut data = MjData::new(m);
    data.forward();
    let base = world_from_site(&data, ids.base_site);
    let length = 0.17;
    let home = Pose {
        position_m: (base * Point3::from(Vector3::from(robot.file.task.home_m) + Vector3::x() * length)).coords,
        rotation: base.rotation,
    };
    let food = Vector3::from(data.site_xpos()[ids.food]);
    let surface = food.z + m.site_size()[ids.food][1];
    let shoulder = (base * Point3::from(robot.shoulder_m())).coords;
    let to_bowl = food - shoulder;
    let heading = to_bowl.y.atan2(to_bowl.x);
    let dir = Vector3::new(heading.cos(), heading.sin(), 0.0);
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading);
    let pitched = |p: f64| yaw * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), p);
    let mouth = Vector3::from(scene.nominal_mouth_m);
    let level = |p: Vector3<f64>| Pose { position_m: p, rotation: UnitQuaternion::identity() };
    let in_food = |along: f64, depth: f64| (food + dir * along).xy().push(surface - depth);
    let drag = in_food(0.045, 0.005);
    let poses = [
        ("home", home),
        ("above", Pose { position_m: food - dir * 0.01 + Vector3::z() * (surface - food.z + 0.08), rotation: yaw }),
        ("dip", Pose { position_m: in_food(-0.005, 0.006), rotation: pitched(0.7) }),
        ("drag", Pose { position_m: drag, rotation: pitched(0.3) }),
        ("lift", Pose { position_m: drag + Vector3::z() * 0.1, rotation: yaw }),
        ("pre", level(mouth - Vector3::x() * 0.15)),
        ("mouth", level(mouth)),
        ("back", level(mouth - Vector3::x() * 0.15)),
    ];
    let limits: Vec<[f64; 2]> = robot.chain.joints.iter().map(|j| j.range_rad.unwrap_or([-3.0, 3.0])).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut results = Vec::new();
    for k in 0..=tries {
        let rest: [f64; 7] = if k == 0 {
            robot.file.task.rest_posture_rad
        } else {
            std::array::from_fn(|i| rng.random_range(limits[i][0] * 0.8..=limits[i][1] * 0.8))
        };
        let mut ik = IkSolver::new(m, ids.into(), IkParams::default(), rest);
        let mut q = rest;
        let (mut worst, mut margin, mut travel) = (0.0_f64, f64::INFINITY, 0.0);
        for (_, pose) in &poses {
            let before = q;
            // Interpolated as the controller moves: many small solves along the way.
            let start = ik.forward(&q);
            for s in 1..=25 {
                let f = s as f64 / 25.0;
                let p = Pose { position_m: start.position_m.lerp(&pose.position_m, f), rotation: start.rotation.slerp(&pose.rotation, f) };
                ik.solve(&mut q, &p);
            }
            let r = ik.solve_for(&mut q, pose, 50);
            worst = worst.max(r);
            travel += q.iter().zip(before).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            for (v, [lo, hi]) in q.iter().zip(&limits) {
                margin = margin.min((v - lo).min(hi - v));
            }
        }
        results.push((worst, margin, travel, rest, q));
    }
    println!("given rest: residual {:.4} m, margin {:.2} rad", results[0].0, results[0].1);
    results.sort_by(|a, b| (a.0 > 0.002, -a.1).partial_cmp(&(b.0 > 0.002, -b.1)).unwrap_or(std::cmp::Ordering::Equal));
    for (worst, margin, travel, rest, _) in results.iter().take(8) {
        println!(
            "residual {worst:.4} m, margin {margin:.2} rad, travel {travel:.2} rad: rest {:?}",
            rest.map(|v| (v * 100.0).round() / 100.0)
        );
    }
    Ok(())
}
