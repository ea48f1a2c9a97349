//! The polish stage: multiple shooting on the structure the structure stage found, started
//! from its costates, with the structure repairs and the certificate; then `[reference]`
//! against the polished extremal.

use super::{Pipeline, PipelineObserver, Stage, StageError, StructureStage};
use crate::shooting::source::IndirectSource;
use crate::shooting::{polish, DirectGuess, IndirectSolution};
use crate::structure::{compare_reference, ReferenceComparison};

/// What the polish found.
pub struct PolishStage {
    /// The shooting solution, its repairs and its certificate.
    pub indirect: IndirectSolution,
    /// `[reference]` against the polished extremal (None without a reference, or when the
    /// polish did not converge).
    pub reference: Option<ReferenceComparison>,
}

impl PolishStage {
    /// Converged, with every check of the certificate passed.
    pub fn certified(&self) -> bool {
        self.indirect.converged
            && !self.indirect.certificate.is_empty()
            && self.indirect.certificate.iter().all(|c| c.passed)
    }
}

/// Runs the stage after a structure stage.
pub(super) fn run(
    pipeline: &Pipeline,
    structure: &StructureStage,
    observer: &mut dyn PipelineObserver,
) -> Result<PolishStage, StageError> {
    observer.stage(Stage::Polish);
    let guess = DirectGuess {
        trajectory: &structure.trajectory,
        costates: &structure.analysis.costates,
    };
    let indirect = polish(
        pipeline.problem,
        &structure.system,
        &structure.analysis,
        &guess,
        &pipeline.settings.shooting,
        &mut |r| observer.shooting_iteration(r),
    )
    .map_err(StageError::Polish)?;
    let reference = if indirect.converged {
        let source =
            IndirectSource::new(pipeline.problem, &indirect, &structure.analysis.subsystems);
        compare_reference(pipeline.problem, &source)
    } else {
        None
    };
    Ok(PolishStage {
        indirect,
        reference,
    })
}
