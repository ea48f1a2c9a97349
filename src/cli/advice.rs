//! The direct stage's suggestions ([`Advice`]) in the command line's words: each names the
//! option or setting that makes the change.

use crate::direct::Advice;
use crate::numbers::{Fixed, Shown};

/// One sentence: what to change, with its option, and why it may help.
pub(super) fn words(advice: &Advice) -> String {
    match advice {
        Advice::CheckReachability => "the final state is most likely not reachable under the control bounds: check [controls] and [final]".into(),
        Advice::FinerMeshOrNearbyStart { feasible_time } => format!(
            "a start meeting the dynamics was found at T = {}, but the minimum-time solve from it stalled: a finer mesh (--intervals) or a start from a solution of a nearby problem (--guess) may help",
            Fixed(*feasible_time, 6)
        ),
        Advice::LargerFinalTime => "a larger guess of the final time (--final-time, [guess] final_time) starts where the target can be reached".into(),
        Advice::MoreIterations { setting, value } => format!(
            "the iterations were still making progress or stalled at the limit: a higher [direct] {setting} (now {value}) in --settings, or a finer mesh (--intervals)"
        ),
        Advice::LongerTimeLimit { limit } => format!(
            "the iterates were still moving when the time ran out: a larger [direct] time_limit (now {} s) in --settings",
            limit.shown()
        ),
        Advice::SmallerFinalTime => "a smaller guess of the final time (--final-time, [guess] final_time) lowers the transcription's lower bound on T".into(),
        Advice::StayInTheDomain => "the trajectory left the dynamics' domain: state bounds ([state_bounds]) that keep it inside, or a start that avoids the singular point (--guess)".into(),
        Advice::OffTheSymmetry => "a start off the symmetry the straight line keeps (--guess, or [guess] controls with non-zero values)".into(),
        Advice::MidpointControls => "a start with the controls at the middle of their bounds (--controls midpoint)".into(),
        Advice::Portfolio => "other starts (--starts 8): the control profiles and T guesses of a portfolio".into(),
        Advice::InfeasibleStateConstraints { relaxed_time, culprits } => format!(
            "a limit of {} must give: no start or mesh helps while the constraints stand as written",
            culprits.iter().map(|c| c.0.as_str()).collect::<Vec<_>>().join(", ")
        ) + &format!(" (without the state constraints T = {})", Fixed(*relaxed_time, 6)),
    }
}

/// The error line of a direct solve whose state constraints are why it failed, or `None`.
pub(super) fn infeasible(advice: &[Advice]) -> Option<String> {
    advice.iter().find_map(|a| match a {
        Advice::InfeasibleStateConstraints { relaxed_time, culprits } => {
            let crossed: Vec<String> = culprits
                .iter()
                .map(|(c, g, t)| match *g > 0.0 {
                    true => format!("{c} (crossed by {} at t = {})", Fixed(*g, 6), Fixed(*t, 6)),
                    false => format!("{c} (held at its limit by the last iterate)"),
                })
                .collect();
            Some(format!(
                "infeasible: no motion meeting the state constraints was found; the defects stay open with {} in force, while without the state constraints the target is reached at T = {} by a motion that breaks them: {}",
                culprits.iter().map(|c| c.0.as_str()).collect::<Vec<_>>().join(", "),
                Fixed(*relaxed_time, 6),
                crossed.join("; ")
            ))
        }
        _ => None,
    })
}
