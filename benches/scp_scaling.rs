//! Scaling of one SCP iteration with the mesh: manipulator3 on uniform meshes
//! N = 100 … 6400 (no mesh sequencing, no Newton), the first four SCP iterations from the
//! straight line; prints the mean wall time per iteration, the Clarabel share and its
//! interior-point iterations, and the exponent of a least-squares fit time ∝ N^p.
//! Run with `cargo bench --bench scp_scaling`.

use rigid_tmin::model::Model;
use rigid_tmin::problem::Problem;
use rigid_tmin::scp::{
    solve_direct, ControlGuess, DirectOptions, IterationRecord, Phase, ScpObserver, ScpSettings,
};

struct Collect(Vec<IterationRecord>);

impl ScpObserver for Collect {
    fn iteration(&mut self, r: &IterationRecord) {
        if r.phase == Phase::Scp {
            self.0.push(r.clone());
        }
    }
}

fn slope(points: &[(f64, f64)]) -> f64 {
    let logs: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let n = logs.len() as f64;
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / n,
        logs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/manipulator3.toml");
    let problem = Problem::load(path).expect("manipulator3.toml loads");
    let model = Model::new(&problem);
    println!(
        "{:>6} {:>12} {:>12} {:>10}",
        "N", "s/iteration", "Clarabel s", "IPM its"
    );
    let mut points = Vec::new();
    for n in [100usize, 200, 400, 800, 1600, 3200, 6400] {
        let settings = ScpSettings {
            coarsest_intervals: 0,
            max_iterations: 4,
            newton_on_refined_meshes: false,
            ..ScpSettings::default()
        };
        let options = DirectOptions {
            intervals: n,
            settings,
            guess: None,
            final_time: None,
            controls: ControlGuess::Zero,
        };
        let mut records = Collect(Vec::new());
        let _ = solve_direct(&problem, &model, &options, &mut records);
        let k = records.0.len().max(1) as f64;
        let wall = records.0.iter().map(|r| r.wall_time).sum::<f64>() / k;
        let conic = records.0.iter().map(|r| r.conic_time).sum::<f64>() / k;
        let ipm = records
            .0
            .iter()
            .map(|r| f64::from(r.conic_iterations))
            .sum::<f64>()
            / k;
        println!("{n:>6} {wall:>12.4} {conic:>12.4} {ipm:>10.1}");
        points.push((n as f64, wall));
    }
    println!(
        "fitted exponent p (time per iteration ∝ N^p): {:.2}",
        slope(&points)
    );
}
