//! Solve a problem file with the whole pipeline and print T and the arcs of every control.
//!
//! ```sh
//! cargo run --release --example solve -- problems/manipulator3.toml [N]
//! ```

use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
use rigid_tmin::problem::Problem;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: solve FILE [INTERVALS]");
        return ExitCode::from(2);
    };
    let intervals = match args.next().map(|n| n.parse::<usize>()) {
        None => 100,
        Some(Ok(n)) if n >= 1 => n,
        Some(_) => {
            eprintln!("error: INTERVALS must be a positive integer");
            return ExitCode::from(2);
        }
    };
    let problem = match Problem::load(&path) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let pipeline = Pipeline::new(&problem, PipelineSettings::default()).expect("default settings");
    let solution = pipeline.solve(&Start::intervals(intervals), &mut ());
    println!(
        "direct: T(N = {}) = {:.12} ({})",
        solution.direct.intervals,
        solution.direct.trajectory.final_time,
        solution.direct.status.describe()
    );
    let Some(extremal) = solution.extremal() else {
        eprintln!(
            "no certified extremal: the direct solve, the structure stage or the polish failed"
        );
        return ExitCode::from(1);
    };
    println!("polished and certified: T = {:.12}", extremal.final_time);
    for (k, control) in problem.controls.iter().enumerate() {
        let Some(local) = extremal.shot.controls.iter().position(|&j| j == k) else {
            println!("  {}: free (its subsystem is not critical)", control.name);
            continue;
        };
        let arcs: Vec<String> = extremal
            .sequence
            .control_arcs(local)
            .iter()
            .map(|(mode, start, end)| format!("{} on [{start:.6}, {end:.6}]", mode.describe()))
            .collect();
        println!("  {}: {}", control.name, arcs.join(", "));
    }
    ExitCode::SUCCESS
}
