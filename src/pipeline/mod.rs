//! The whole pipeline as one call: direct solve → subsystems → junction refinement →
//! refinement check → indirect polish → certificate.
//!
//! [`Pipeline::solve`] runs, on a validated [`Problem`]:
//!
//! 1. the direct stage ([`crate::scp`]): the trapezoidal transcription with free final time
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

mod polish;
mod structure;

pub use polish::PolishStage;
pub use structure::{JunctionRefinement, RefinementOutcome, StructureStage};

use crate::model::Model;
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::scp::{
    at_least_one, positive, read_toml, solve_direct, ControlGuess, DirectOptions, DirectSolution,
    DirectStatus, InvalidSetting, IterationRecord, ScpObserver, ScpSettings, SettingsError,
    Trajectory,
};
use crate::shooting::newton::NewtonRecord;
use crate::shooting::{IndirectSolution, ShootingError, ShootingSettings};
use crate::structure::StructureSettings;
use serde::{Deserialize, Serialize};

/// The settings of every stage, with the stages to run. Every field has a default; read from
/// TOML with tables `[direct]` (and `[direct.interior]`), `[structure]` (and
/// `[structure.arcs]`), `[shooting]` (and its sub-tables); unknown keys are rejected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineSettings {
    /// The direct stage.
    pub direct: ScpSettings,
    /// The structure stage.
    pub structure: StructureSettings,
    /// The indirect polish and its certificate.
    pub shooting: ShootingSettings,
    /// Run the structure stage after a converged direct solve.
    pub run_structure: bool,
    /// Check the structure on 2N intervals.
    pub refinement_check: bool,
    /// Run the indirect polish after the structure stage.
    pub run_polish: bool,
}

impl Default for PipelineSettings {
    fn default() -> PipelineSettings {
        PipelineSettings {
            direct: ScpSettings::default(),
            structure: StructureSettings::default(),
            shooting: ShootingSettings::default(),
            run_structure: true,
            refinement_check: true,
            run_polish: true,
        }
    }
}

impl PipelineSettings {
    /// Checks every setting against its range.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.direct.validate()?;
        let s = &self.structure;
        positive("structure.switching_tolerance", s.switching_tolerance)?;
        positive("structure.hamiltonian_tolerance", s.hamiltonian_tolerance)?;
        positive("structure.arcs.bound_tolerance", s.arcs.bound_tolerance)?;
        positive(
            "structure.arcs.transition_fraction",
            s.arcs.transition_fraction,
        )?;
        at_least_one("structure.junction_refinement", s.junction_refinement)?;
        at_least_one(
            "structure.arcs.junction_fit_points",
            s.arcs.junction_fit_points,
        )?;
        let p = &self.shooting;
        positive("shooting.integrator.rtol", p.integrator.rtol)?;
        positive("shooting.integrator.atol", p.integrator.atol)?;
        positive("shooting.newton.tolerance", p.newton.tolerance)?;
        at_least_one("shooting.newton.max_iterations", p.newton.max_iterations)?;
        positive("shooting.newton.initial_damping", p.newton.initial_damping)?;
        positive("shooting.newton.minimum_damping", p.newton.minimum_damping)?;
        positive("shooting.newton.maximum_damping", p.newton.maximum_damping)?;
        positive(
            "shooting.newton.acceptance_ratio",
            p.newton.acceptance_ratio,
        )?;
        positive("shooting.newton.stall_decrease", p.newton.stall_decrease)?;
        at_least_one(
            "shooting.newton.stall_iterations",
            p.newton.stall_iterations,
        )?;
        positive("shooting.inserted_arc", p.inserted_arc)?;
        positive("shooting.collapse", p.collapse)?;
        at_least_one("shooting.grid_points", p.grid_points)?;
        at_least_one("shooting.repair_grid_points", p.repair_grid_points)?;
        let t = &p.tolerances;
        positive("shooting.tolerances.hamiltonian", t.hamiltonian)?;
        positive("shooting.tolerances.sign", t.sign)?;
        positive("shooting.tolerances.singular", t.singular)?;
        positive("shooting.tolerances.boundary", t.boundary)
    }

    /// Reads settings from TOML text and validates them; `path` names the file in messages.
    pub fn from_toml(path: &str, text: &str) -> Result<PipelineSettings, SettingsError> {
        read_toml(path, text, PipelineSettings::validate)
    }
}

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
}

/// A stage that ran and could not produce its result (the earlier stages' results stand).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StageError {
    /// The structure could not be read from the direct solution.
    #[error("the structure stage failed: {0}")]
    Structure(String),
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
        let direct = solve_direct(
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
        if solution.direct.status != DirectStatus::Converged || !self.settings.run_structure {
            return solution;
        }
        let options = self.direct_options(start);
        let system = PontryaginSystem::derive(self.problem, &self.model);
        let stage = structure::run(self, system, &options, &solution.direct, observer);
        if let (Ok(found), true) = (&stage, self.settings.run_polish) {
            solution.polish = Some(polish::run(self, found, observer));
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

    #[test]
    fn settings_read_from_toml_and_are_checked() {
        let s = PipelineSettings::from_toml(
            "s.toml",
            "refinement_check = false\n[direct]\nkkt_tolerance = 1e-10\n[shooting.newton]\nmax_iterations = 9\n",
        )
        .unwrap();
        assert!(!s.refinement_check);
        assert_eq!(s.direct.kkt_tolerance, 1e-10);
        assert_eq!(s.shooting.newton.max_iterations, 9);
        let e = PipelineSettings::from_toml("s.toml", "[structure]\nno_such = 1\n").unwrap_err();
        assert!(matches!(e, SettingsError::Syntax { line: 2, .. }), "{e}");
        let e = PipelineSettings::from_toml("s.toml", "[shooting]\ncollapse = -1.0\n").unwrap_err();
        assert!(e.to_string().contains("shooting.collapse"), "{e}");
    }
}
