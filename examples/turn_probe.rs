//! How well the pattern turn (`minimize::turn`) maps one relaxed state onto another: for
//! each turn φ of state A, the distance to state B modulo the rigid rotation about the axis
//! (a zero mode of the energy), and the energy of the turned state before any relaxation
//! (its excess over A's is the linear interpolation's cost). README, "The pattern turn".
//!   cargo run --release --example turn_probe -- SCENE.toml A.vtu B.vtu
use std::path::Path;
use thinsheet::backend::cpu_eval::{evaluate, Scratch};
use thinsheet::minimize::turn::PatternTurn;

fn main() {
    if let Err(e) = probe() {
        eprintln!("turn_probe: {e}");
        std::process::exit(2);
    }
}

fn probe() -> Result<(), String> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 4 {
        return Err("usage: turn_probe SCENE.toml A.vtu B.vtu".into());
    }
    let cfg = thinsheet::config::SceneConfig::from_file(Path::new(&a[1])).map_err(|e| e.to_string())?;
    let scene = thinsheet::scene::Scene::build(&cfg).map_err(|e| e.to_string())?;
    let n = scene.lattice.n_points();
    let x = thinsheet::io::state::read_positions(Path::new(&a[2]), n)?;
    let y = thinsheet::io::state::read_positions(Path::new(&a[3]), n)?;
    let m = &scene.model;
    let turn = PatternTurn::new(&scene.lattice).ok_or("the scene is not a flat sheet: nothing to turn")?;
    let mut s = Scratch::new(m);
    let mut g = vec![0.0; 3 * n];
    println!("phi_deg,rms_distance,energy,rigid_rotation_deg");
    for k in -150..=150 {
        let deg = 0.1 * k as f64;
        let z = turn.turned(&x, deg.to_radians(), &m.held);
        let (mut c, mut sn) = (0.0, 0.0);
        for (p, q) in z.chunks(3).zip(y.chunks(3)) {
            c += p[0] * q[0] + p[1] * q[1];
            sn += p[0] * q[1] - p[1] * q[0];
        }
        let al = sn.atan2(c);
        let (sa, ca) = al.sin_cos();
        let d2: f64 = z
            .chunks(3)
            .zip(y.chunks(3))
            .map(|(p, q)| {
                (ca * p[0] - sa * p[1] - q[0]).powi(2) + (sa * p[0] + ca * p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
            })
            .sum();
        let e = evaluate(m, &z, &mut g, &mut s).energy.total();
        println!("{deg:.1},{:.6e},{e:.9e},{:.4}", (d2 / n as f64).sqrt(), al.to_degrees());
    }
    Ok(())
}
