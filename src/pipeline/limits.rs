//! The documented ranges of the structure-stage and shooting settings (the direct stage's are
//! in `scp::settings`), checked together with the combinations that must hold between them.
//!
//! A tolerance has an upper limit as well as a lower one: a check whose tolerance is larger
//! than the quantity it bounds can take no longer tells an extremal from a non-extremal (with
//! the shooting and certificate tolerances at 1e300 a shooting stopped far from the optimum is
//! "certified"). The limits are a few orders of magnitude above the defaults, below where a
//! check loses its meaning. A size (grid points, a refinement factor) is bounded so that what
//! it allocates fits in memory; an iteration count so that the run ends.

use crate::numbers::Shown;
use crate::scp::{count_within, positive, tolerance_at_most, InvalidSetting};
use crate::shooting::ShootingSettings;
use crate::structure::StructureSettings;

/// `v` in the open interval (0, 1), else the error naming the setting.
fn fraction(name: &'static str, v: f64) -> Result<(), InvalidSetting> {
    if v > 0.0 && v < 1.0 {
        return Ok(());
    }
    Err(InvalidSetting {
        name: name.into(),
        value: v.shown(),
        requirement: "a number between 0 and 1 (exclusive)".into(),
    })
}

/// The structure stage's settings against their ranges.
pub fn validate_structure(s: &StructureSettings) -> Result<(), InvalidSetting> {
    tolerance_at_most("structure.switching_tolerance", s.switching_tolerance, 0.5)?;
    tolerance_at_most(
        "structure.hamiltonian_tolerance",
        s.hamiltonian_tolerance,
        0.5,
    )?;
    positive("structure.critical_tie", s.critical_tie)?;
    positive("structure.critical_consistency", s.critical_consistency)?;
    if s.critical_consistency >= 1.0 || s.critical_tie > s.critical_consistency {
        return Err(InvalidSetting {
            name: "structure.critical_consistency".into(),
            value: format!(
                "{} (critical_tie {})",
                s.critical_consistency, s.critical_tie
            ),
            requirement: "below 1 and at least structure.critical_tie".into(),
        });
    }
    tolerance_at_most(
        "structure.arcs.bound_tolerance",
        s.arcs.bound_tolerance,
        0.1,
    )?;
    tolerance_at_most(
        "structure.arcs.transition_fraction",
        s.arcs.transition_fraction,
        0.5,
    )?;
    let mesh = "the refined mesh grows with it";
    count_within(
        "structure.junction_refinement",
        s.junction_refinement,
        (1, 64),
        mesh,
    )?;
    count_within("structure.junction_reach", s.junction_reach, (0, 64), mesh)?;
    let fit = "points per junction fit";
    let a = &s.arcs;
    count_within(
        "structure.arcs.junction_fit_points",
        a.junction_fit_points,
        (1, 1000),
        fit,
    )?;
    count_within(
        "structure.arcs.singular_min_intervals",
        a.singular_min_intervals,
        (0, 100_000),
        "intervals",
    )?;
    count_within(
        "structure.arcs.junction_guard_intervals",
        a.junction_guard_intervals,
        (0, 100_000),
        "intervals",
    )?;
    s.hypotheses.validate()
}

/// The shooting's settings (integrator, Newton, repair, certificate) against their ranges.
pub fn validate_shooting(p: &ShootingSettings) -> Result<(), InvalidSetting> {
    let i = &p.integrator;
    tolerance_at_most("shooting.integrator.rtol", i.rtol, 1e-3)?;
    tolerance_at_most("shooting.integrator.atol", i.atol, 1e-3)?;
    count_within(
        "shooting.integrator.max_steps",
        i.max_steps,
        (1, 100_000_000),
        "steps per integration, which bound its run time",
    )?;
    for (name, step) in [
        ("shooting.integrator.initial_step", i.initial_step),
        ("shooting.integrator.max_step", i.max_step),
    ] {
        if let Some(h) = step {
            positive(name, h)?;
        }
    }
    if i.scale.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
        return Err(InvalidSetting {
            name: "shooting.integrator.scale".into(),
            value: format!("{:?}", i.scale),
            requirement: "a list of positive numbers".into(),
        });
    }
    validate_newton(p)?;
    if p.inserted_arc_lengths.is_empty()
        || p.inserted_arc_lengths.len() > 16
        || !p
            .inserted_arc_lengths
            .iter()
            .all(|&l| l.is_finite() && l > 0.0 && l < 1.0)
    {
        return Err(InvalidSetting {
            name: "shooting.inserted_arc_lengths".into(),
            value: format!("{:?}", p.inserted_arc_lengths),
            requirement: "a list of 1 to 16 lengths between 0 and 1 (relative to T)".into(),
        });
    }
    tolerance_at_most("shooting.collapse", p.collapse, 1e-2)?;
    count_within(
        "shooting.repair_rounds",
        p.repair_rounds,
        (0, 100),
        "rounds",
    )?;
    let memory = "samples of every state, costate and control are kept for each";
    count_within("shooting.grid_points", p.grid_points, (2, 200_000), memory)?;
    count_within(
        "shooting.repair_grid_points",
        p.repair_grid_points,
        (2, 200_000),
        memory,
    )?;
    let t = &p.tolerances;
    tolerance_at_most("shooting.tolerances.hamiltonian", t.hamiltonian, 1e-4)?;
    tolerance_at_most("shooting.tolerances.sign", t.sign, 1e-4)?;
    tolerance_at_most("shooting.tolerances.singular", t.singular, 1e-4)?;
    tolerance_at_most("shooting.tolerances.boundary", t.boundary, 1e-6)?;
    tolerance_at_most("shooting.tolerances.junction", t.junction, 1e-3)
}

/// Levenberg–Marquardt's settings: tolerances, iteration counts, the damping range.
fn validate_newton(p: &ShootingSettings) -> Result<(), InvalidSetting> {
    let n = &p.newton;
    tolerance_at_most("shooting.newton.tolerance", n.tolerance, 1e-6)?;
    tolerance_at_most(
        "shooting.newton.junction_tolerance",
        n.junction_tolerance,
        1e-3,
    )?;
    fraction("shooting.newton.extra_decrease", n.extra_decrease)?;
    fraction(
        "shooting.newton.junction_extra_decrease",
        n.junction_extra_decrease,
    )?;
    let time = "iterations, which bound the run time";
    for (name, v, min) in [
        ("shooting.newton.max_iterations", n.max_iterations, 1),
        (
            "shooting.newton.junction_max_iterations",
            n.junction_max_iterations,
            1,
        ),
        ("shooting.newton.extra_steps", n.extra_steps, 0),
        (
            "shooting.newton.junction_extra_steps",
            n.junction_extra_steps,
            0,
        ),
        ("shooting.newton.stall_iterations", n.stall_iterations, 1),
    ] {
        count_within(name, v, (min, 10_000), time)?;
    }
    positive("shooting.newton.initial_damping", n.initial_damping)?;
    positive("shooting.newton.minimum_damping", n.minimum_damping)?;
    positive("shooting.newton.maximum_damping", n.maximum_damping)?;
    if !(n.minimum_damping <= n.initial_damping && n.initial_damping <= n.maximum_damping) {
        return Err(InvalidSetting {
            name: "shooting.newton.initial_damping".into(),
            value: format!(
                "{} (minimum_damping {}, maximum_damping {})",
                n.initial_damping, n.minimum_damping, n.maximum_damping
            ),
            requirement: "between shooting.newton.minimum_damping and maximum_damping".into(),
        });
    }
    fraction("shooting.newton.acceptance_ratio", n.acceptance_ratio)?;
    fraction("shooting.newton.stall_decrease", n.stall_decrease)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::PipelineSettings;

    #[test]
    fn the_defaults_are_within_their_ranges() {
        let s = PipelineSettings::default();
        validate_structure(&s.structure).unwrap();
        validate_shooting(&s.shooting).unwrap();
    }

    #[test]
    fn a_tolerance_that_would_make_a_check_meaningless_is_refused() {
        let mut s = PipelineSettings::default();
        s.shooting.newton.tolerance = 1e300;
        let e = validate_shooting(&s.shooting).unwrap_err();
        assert_eq!(e.name, "shooting.newton.tolerance");
        assert!(e.to_string().contains("at most 1e-6"), "{e}");
        let mut s = PipelineSettings::default();
        s.shooting.tolerances.hamiltonian = 1.0;
        assert!(validate_shooting(&s.shooting).is_err());
        let mut s = PipelineSettings::default();
        s.structure.switching_tolerance = f64::INFINITY;
        assert!(validate_structure(&s.structure).is_err());
    }

    #[test]
    fn sizes_and_integrator_steps_are_bounded() {
        let mut s = PipelineSettings::default();
        s.shooting.grid_points = 100_000_000;
        let e = validate_shooting(&s.shooting).unwrap_err();
        assert!(e.to_string().contains("from 2 to 200000"), "{e}");
        let mut s = PipelineSettings::default();
        s.shooting.integrator.max_step = Some(0.0);
        assert!(validate_shooting(&s.shooting).is_err());
        s.shooting.integrator.max_step = None;
        s.shooting.integrator.initial_step = Some(f64::NAN);
        assert!(validate_shooting(&s.shooting).is_err());
        s.shooting.integrator.initial_step = None;
        s.shooting.integrator.max_steps = 0;
        assert!(validate_shooting(&s.shooting).is_err());
        let mut s = PipelineSettings::default();
        s.structure.junction_refinement = 1 << 40;
        assert!(validate_structure(&s.structure).is_err());
        let mut s = PipelineSettings::default();
        s.shooting.newton.initial_damping = 1e20;
        assert!(validate_shooting(&s.shooting).is_err());
    }
}
