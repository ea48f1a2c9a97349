//! Sweeps of a state bound (`state_bounds.NAME.min|max`): the double integrator of
//! `problems/constrained/di_speed_limit.toml` with its speed limit written as a bound of `v`
//! instead of a path constraint, over the limit. Every point is certified at the analytic
//! minimum time T = vmax + L/vmax (L = 4) while the limit bites (vmax ≤ 2) and 2 sqrt(L) = 4
//! above, and the boundary arc dies where the free extremal's peak speed 2 meets the limit.

use rigid_tmin::pipeline::PipelineSettings;
use rigid_tmin::sweep::{Axis, Sweep, SweepError, SweepSettings, Verdict};

const FILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/problems/constrained/di_speed_limit.toml"
);

/// The speed-limited double integrator with `[state_bounds] v = { max = 1 }` in place of its
/// `[path]` constraint.
fn bounded() -> String {
    let text = std::fs::read_to_string(FILE).unwrap();
    text.replace(
        "[path]\nconstraints = [\"v - vmax\"]\n",
        "[state_bounds]\nv = { max = 1.0 }\n",
    )
}

fn sweep(text: &str, vary: &str) -> Result<Sweep, SweepError> {
    let settings = SweepSettings::new(100, PipelineSettings::default());
    Sweep::new(FILE, text, vec![Axis::parse(vary)?], settings)
}

/// The minimum time of the double integrator from rest to rest over L = 4 with |u| ≤ 1 and
/// v ≤ vmax.
fn analytic(vmax: f64) -> f64 {
    if vmax < 2.0 {
        vmax + 4.0 / vmax
    } else {
        4.0
    }
}

#[test]
fn a_sweep_of_a_speed_limit_certifies_every_point_and_locates_where_the_arc_dies() {
    let text = bounded();
    assert!(text.contains("[state_bounds]") && !text.contains("[path]"));
    let values = [1.0, 1.5, 3.0];
    let result = sweep(&text, "state_bounds.v.max=1,1.5,3")
        .unwrap()
        .run_all(1, &|_| {});
    assert_eq!(result.points.len(), 3);
    for (p, vmax) in result.points.iter().zip(values) {
        let t = analytic(vmax);
        if let Some(direct) = p.direct_final_time {
            // The mesh's error in T at N = 100: about 1e-3 at the corners of the speed profile.
            assert!(
                (direct - t).abs() < 2e-3 * t,
                "vmax {vmax}: {direct} vs {t}"
            );
        }
        assert_eq!(p.verdict, Verdict::Certified, "{p:?}");
        let polished = p.final_time.expect("T");
        assert!(
            (polished - t).abs() < 1e-9,
            "vmax {vmax}: {polished} vs {t}"
        );
        let boundary = p.structure[0].arcs.iter().any(|a| a == "boundary");
        assert_eq!(boundary, vmax < 2.0, "{p:?}");
    }
    // The boundary arc dies where the limit stops biting: vmax = 2, the free extremal's peak.
    assert_eq!(result.changes.len(), 1, "{:#?}", result.changes);
    let c = &result.changes[0];
    assert!((c.located - 2.0).abs() < 1e-5, "{c:?}");
    // The same sweep through the path constraint's parameter.
    let text = std::fs::read_to_string(FILE).unwrap();
    let by_parameter = sweep(&text, "parameters.vmax=1.5")
        .unwrap()
        .run_all(1, &|_| {});
    let t = by_parameter.points[0].final_time.unwrap();
    assert!((t - analytic(1.5)).abs() < 2e-3 * analytic(1.5), "{t}");
}

#[test]
fn a_state_bound_of_no_state_or_across_the_other_bound_is_refused_before_anything_is_solved() {
    let text = bounded();
    let e = sweep(&text, "state_bounds.w.max=1,2")
        .err()
        .unwrap()
        .to_string();
    assert_eq!(e, "state_bounds.w.max: unknown state `w`; states: x v");
    // A bound the file does not give is added: the lower bound of x.
    sweep(&text, "state_bounds.x.min=-1,-0.5").unwrap();
    let text = text.replace("v = { max = 1.0 }", "v = { min = -1.0, max = 1.0 }");
    match sweep(&text, "state_bounds.v.max=0.5,-2") {
        Err(e @ SweepError::InvalidPoint { .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("state_bounds.v.max = -2") && m.contains("greater than max"),
                "{m}"
            );
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted"),
    }
    // The initial rest v = 0 outside the bound: the problem is infeasible there.
    let e = sweep(&text, "state_bounds.v.min=0.5")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("lies outside state_bounds.v"), "{e}");
    let e = sweep(&text, "state_bounds.v.max=1,inf")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("not a finite number"), "{e}");
}
