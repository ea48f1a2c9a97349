//! Readings of the structure as hypotheses (docs/numerics.md §5b): a fast turn of a
//! norm-bounded control read as a singular arc on the mesh, and a polish that does not converge
//! from a coarse mesh's guess, both certified by the readings the polish tries next.

use rigid_tmin::pipeline::{Pipeline, PipelineSettings, ReadingVerdict, Start};
use rigid_tmin::problem::Problem;
use rigid_tmin::structure::Reading;

fn load(name: &str) -> Problem {
    Problem::load(&format!(
        "{}/problems/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

#[test]
fn a_fast_turn_read_as_a_singular_arc_is_polished_as_a_turn() {
    // ‖λ_v‖ dips to 3.9 % of its maximum at t = 1.807: the mesh shows a run inside the ball,
    // the group has no singular law, so the turn is read first and certified.
    let problem = load("norm_turn");
    let pipeline = Pipeline::new(&problem, PipelineSettings::default()).unwrap();
    let solution = pipeline.solve(&Start::intervals(100), &mut ());
    let stage = solution.polish.as_ref().unwrap().as_ref().unwrap();
    assert!(stage.certified());
    let last = stage.readings.last().unwrap();
    assert!(
        matches!(last.reading, Reading::FastTurns { .. }),
        "{:?}",
        stage.readings
    );
    assert_eq!(last.verdict, ReadingVerdict::Certified);
    // The independent shooting of the file's derivation.
    assert!((stage.indirect.final_time - 2.7527481826176).abs() < 1e-9);
}

#[test]
fn a_polish_that_does_not_converge_from_a_coarse_guess_is_tried_again_on_2n() {
    // problems/norm_singular.toml at N = 60 without the junction refinement: from the uniform
    // mesh's guess the shooting of its singular arcs stalls; the readings of the solution on
    // N = 120 are certified.
    let problem = load("norm_singular");
    let mut settings = PipelineSettings::default();
    settings.structure.junction_refinement = 1;
    settings.refinement_check = false;
    let pipeline = Pipeline::new(&problem, settings).unwrap();
    let solution = pipeline.solve(&Start::intervals(60), &mut ());
    let stage = solution.polish.as_ref().unwrap().as_ref().unwrap();
    assert!(stage.certified(), "{:?}", stage.readings);
    let meshes: Vec<usize> = stage.readings.iter().map(|r| r.intervals).collect();
    assert_eq!(meshes.first(), Some(&60));
    assert_eq!(meshes.last(), Some(&120), "{:?}", stage.readings);
    assert!(matches!(
        stage.readings[0].verdict,
        ReadingVerdict::NotConverged { .. } | ReadingVerdict::Failed { .. }
    ));
    assert!((stage.indirect.final_time - 2.0757777778).abs() < 1e-8);
}
