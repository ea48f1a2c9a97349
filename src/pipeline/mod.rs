//! The whole pipeline as one call: direct solve → subsystems → junction refinement →
//! refinement check → indirect polish → certificate.
//!
//! [`Pipeline::solve`] runs, on a validated [`Problem`]:
//!
//! 1. the direct stage ([`crate::direct`]): the trapezoidal transcription with free final time
//!    solved to its discrete optimum on the requested mesh;
//! 2. the structure stage ([`crate::structure`], here in `structure.rs`): the Pontryagin system,
//!    the minimum time of every independent subsystem, the costates from the defect
//!    multipliers, the arcs of every control read from the mesh, the problem solved again on a
//!    mesh split around every junction (the structure is read from that solution), the same
//!    read on 2N as a refinement check, and the comparison with the file's `[reference]`;
//! 3. the indirect polish ([`crate::shooting`], here in `polish.rs`): multiple shooting of the
//!    maximum principle on the detected structure, the structure repairs, the certificate of
//!    every necessary condition, and `[reference]` against the polished extremal.
//!
//! A later stage runs only when the one before it succeeded; every stage's outcome is in the
//! returned [`Solution`], and its progress goes to one [`PipelineObserver`]. The pipeline
//! owns its model and holds no global state, so pipelines on different threads are
//! independent (`Pipeline`, [`Start`], [`PipelineSettings`] and [`Solution`] are `Send`).
//!
//! ```
//! use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
//! use rigid_tmin::problem::Problem;
//!
//! let problem = Problem::parse(
//!     "di.toml",
//!     r#"
//!     name = "double integrator"
//!     [dynamics]
//!     x = "v"
//!     v = "u"
//!     [controls]
//!     u = { min = -1, max = 1 }
//!     [initial]
//!     x = 1.0
//!     v = 1.0
//!     [final]
//!     x = 0.0
//!     v = 0.0
//!     "#,
//! )
//! .unwrap();
//! let pipeline = Pipeline::new(&problem, PipelineSettings::default()).unwrap();
//! let solution = pipeline.solve(&Start::intervals(50), &mut ());
//! let polished = solution.extremal().expect("polished and certified");
//! assert!((polished.final_time - (1.0 + 6f64.sqrt())).abs() < 1e-12);
//! ```

pub mod arcs;
mod polish;
mod settings;
mod structure;

pub use polish::{PolishStage, ReadingOutcome, ReadingVerdict};
pub use settings::PipelineSettings;
pub use structure::{JunctionRefinement, RefinementOutcome, StructureStage};

use crate::direct::{
    solve_validated, ControlGuess, DirectOptions, DirectSolution, DirectStatus, Interruption,
    InvalidSetting, IterationRecord, ScpObserver, Trajectory,
};
use crate::model::Model;
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::shooting::newton::{NewtonObserver, NewtonRecord};
use crate::shooting::{IndirectSolution, ShootingError};
use crate::structure::NormalizationError;

/// Where the direct stage starts and on which mesh it ends.
#[derive(Clone, Debug)]
pub struct Start {
    /// Intervals N of the final mesh.
    pub intervals: usize,
    /// A starting trajectory (a previous solution); `None` for the straight line.
    pub guess: Option<Trajectory>,
    /// Final time of the straight-line guess (default: `[guess] final_time` or an estimate).
    pub final_time: Option<f64>,
    /// Controls of the straight-line guess.
    pub controls: ControlGuess,
}

impl Start {
    /// The straight line with zero controls to a uniform mesh of `n` intervals.
    pub fn intervals(n: usize) -> Start {
        Start {
            intervals: n,
            guess: None,
            final_time: None,
            controls: ControlGuess::Zero,
        }
    }
}

/// The stages, as the observer sees them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The direct solve on the requested mesh.
    Direct,
    /// The direct solve of one independent subsystem (index into the system's subsystems).
    Subsystem(usize),
    /// The direct solve on the mesh refined at the junctions.
    JunctionRefinement,
    /// The direct solve on 2N for the refinement check.
    RefinementCheck,
    /// The indirect polish (Levenberg–Marquardt on the shooting equations).
    Polish,
}

/// Progress of every stage. Every method has an empty default.
pub trait PipelineObserver {
    /// A stage begins.
    fn stage(&mut self, _stage: Stage) {}
    /// One SCP iteration or Newton step of the direct solve of `stage`.
    fn direct_iteration(&mut self, _stage: Stage, _record: &IterationRecord) {}
    /// One Levenberg–Marquardt iteration of the polish.
    fn shooting_iteration(&mut self, _record: &NewtonRecord) {}
    /// Whether the run is to stop now (a cancelled run); asked before every iteration of
    /// every stage. A stopped direct solve ends [`DirectStatus::Stopped`], a stopped polish
    /// with [`crate::shooting::newton::LmStop::Stopped`], and no later stage starts.
    fn stop(&self) -> bool {
        false
    }
}

/// The observer that ignores everything.
impl PipelineObserver for () {}

/// Forwards the iterations of one direct solve to a pipeline observer, tagged with its stage.
pub(crate) struct Tagged<'a> {
    pub stage: Stage,
    pub observer: &'a mut dyn PipelineObserver,
}

impl ScpObserver for Tagged<'_> {
    fn iteration(&mut self, record: &IterationRecord) {
        self.observer.direct_iteration(self.stage, record);
    }
    fn interruption(&self) -> Option<Interruption> {
        self.observer.stop().then_some(Interruption::Stopped)
    }
}

/// Forwards the iterations of the polish to a pipeline observer, and its stop.
pub(crate) struct Polishing<'a> {
    pub observer: &'a mut dyn PipelineObserver,
}

impl NewtonObserver for Polishing<'_> {
    fn iteration(&mut self, record: &NewtonRecord) {
        self.observer.shooting_iteration(record);
    }
    fn interruption(&self) -> Option<Interruption> {
        self.observer.stop().then_some(Interruption::Stopped)
    }
}

/// A stage that ran and could not produce its result (the earlier stages' results stand).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StageError {
    /// The structure could not be read from the direct solution (the costates cannot be
    /// normalised as asked).
    #[error("the structure stage failed: {0}")]
    Structure(#[from] NormalizationError),
    /// The shooting problem could not be set up or solved.
    #[error("the indirect polish failed: {0}")]
    Polish(#[from] ShootingError),
}

/// Every stage's outcome.
pub struct Solution {
    /// The direct solution on the requested mesh.
    pub direct: DirectSolution,
    /// The structure stage: `None` when it did not run (skipped, or the direct solve did not
    /// converge).
    pub structure: Option<Result<StructureStage, StageError>>,
    /// The polish: `None` when it did not run.
    pub polish: Option<Result<PolishStage, StageError>>,
}

impl Solution {
    /// The polished extremal, when the polish converged and every check of its certificate
    /// passed.
    pub fn extremal(&self) -> Option<&IndirectSolution> {
        match &self.polish {
            Some(Ok(p)) if p.certified() => Some(&p.indirect),
            _ => None,
        }
    }
}

/// One problem, its model and the settings: the pipeline, ready to solve from any start.
pub struct Pipeline<'a> {
    problem: &'a Problem,
    model: Model,
    settings: PipelineSettings,
}

impl<'a> Pipeline<'a> {
    /// Validates `settings` and expands the problem's model.
    pub fn new(problem: &'a Problem, settings: PipelineSettings) -> Result<Self, InvalidSetting> {
        settings.validate()?;
        Ok(Pipeline {
            problem,
            model: Model::new(problem),
            settings,
        })
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        self.problem
    }

    /// The expanded model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &PipelineSettings {
        &self.settings
    }

    /// The options of the direct solves started from `start`.
    pub fn direct_options(&self, start: &Start) -> DirectOptions {
        DirectOptions {
            intervals: start.intervals,
            settings: self.settings.direct.clone(),
            guess: start.guess.clone(),
            final_time: start.final_time,
            controls: start.controls,
        }
    }

    /// Runs every stage from `start`.
    pub fn solve(&self, start: &Start, observer: &mut dyn PipelineObserver) -> Solution {
        let options = self.direct_options(start);
        observer.stage(Stage::Direct);
        let direct = solve_validated(
            self.problem,
            &self.model,
            &options,
            &mut Tagged {
                stage: Stage::Direct,
                observer,
            },
        );
        self.after_direct(start, direct, observer)
    }

    /// Runs the stages after the direct one on a direct solution of `start` (as
    /// [`Pipeline::solve`] does after its own direct solve).
    pub fn after_direct(
        &self,
        start: &Start,
        direct: DirectSolution,
        observer: &mut dyn PipelineObserver,
    ) -> Solution {
        let mut solution = Solution {
            direct,
            structure: None,
            polish: None,
        };
        if solution.direct.status != DirectStatus::Converged
            || !self.settings.run_structure
            || observer.stop()
        {
            return solution;
        }
        let options = self.direct_options(start);
        let system = PontryaginSystem::derive(self.problem, &self.model);
        let stage = structure::run(self, system, &options, &solution.direct, observer);
        if let (Ok(found), true, false) = (&stage, self.settings.run_polish, observer.stop()) {
            solution.polish = Some(polish::run(self, found, &options, observer));
        }
        solution.structure = Some(stage);
        solution
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn send<T: Send>() {}

    #[test]
    fn the_pipeline_and_its_results_can_move_to_threads() {
        send::<Pipeline<'static>>();
        send::<Solution>();
        send::<PipelineSettings>();
        send::<Start>();
    }
}
