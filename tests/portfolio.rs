//! The portfolio of starts (issue 16): every distinct extremal reached, the best certified one
//! as the result, failed starts reported as such, and the automatic portfolio when the start
//! as given gives nothing certified. References: `problems/pendulum.toml` (one extremal below
//! T = 9 by its file's independent scan) and `problems/pendulum_strong.toml` (two extremals,
//! 5.8399295 and 6.5690174, by its file's independent shooting and SQP).

#[path = "support/cli.rs"]
mod cli;
use cli::{certified, rigid_tmin, scratch, transcribe_json};
use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
use rigid_tmin::portfolio::{solve_portfolio, PortfolioSettings, StartOutcome, StartProfile};
use rigid_tmin::problem::Problem;
use serde_json::Value;

fn extremal_times(v: &Value) -> Vec<(f64, bool)> {
    v["extremals"]
        .as_array()
        .expect("extremals")
        .iter()
        .map(|e| (e["final_time"].as_f64().unwrap(), e["certified"] == true))
        .collect()
}

#[test]
fn the_straight_line_finds_the_worse_extremal_and_the_portfolio_the_better() {
    let alone = transcribe_json(
        "problems/pendulum_strong.toml",
        &["--starts", "1", "--final-time", "8"],
    );
    assert!(certified(&alone));
    let t = alone["indirect"]["final_time"].as_f64().unwrap();
    assert!((t - 6.5690174).abs() < 1e-6, "T = {t}");
    assert!(alone.get("extremals").is_none());

    let v = transcribe_json(
        "problems/pendulum_strong.toml",
        &["--starts", "8", "--final-time", "8"],
    );
    assert!(certified(&v));
    let best = v["indirect"]["final_time"].as_f64().unwrap();
    assert!((best - 5.8399295).abs() < 1e-6, "T = {best}");
    let times = extremal_times(&v);
    assert_eq!(times.len(), 2, "{times:?}");
    assert!((times[0].0 - 5.8399295).abs() < 1e-6 && times[0].1);
    assert!((times[1].0 - 6.5690174).abs() < 1e-6 && times[1].1);
    let excess = v["extremals"][1]["excess_over_best"].as_f64().unwrap();
    assert!((excess - 0.7290879).abs() < 2e-6, "{excess}");
    assert_eq!(v["extremals"][0]["result"], true);
    assert_eq!(v["portfolio"]["automatic"], false);
    let comparison = v["portfolio"]["comparison"].as_str().unwrap();
    assert!(
        comparison.contains("shorter than the next certified one"),
        "{comparison}"
    );
    // The reference (the better extremal) is met by the portfolio's result.
    let out = rigid_tmin(&[
        "transcribe",
        "problems/pendulum_strong.toml",
        "--starts",
        "8",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("reference vs polished: 3 of 3 values"),
        "{text}"
    );
    assert!(
        text.contains("portfolio: 7 starts, 2 distinct extremal(s)"),
        "{text}"
    );
}

#[test]
fn the_catalogue_pendulum_has_one_extremal_below_9_and_it_is_the_reference() {
    let v = transcribe_json("problems/pendulum.toml", &["--starts", "8"]);
    let below: Vec<(f64, bool)> = extremal_times(&v)
        .into_iter()
        .filter(|(t, _)| *t < 9.0)
        .collect();
    assert_eq!(below.len(), 1, "{below:?}");
    assert!(below[0].1);
    assert!((below[0].0 - 7.5866935).abs() < 1e-6);
    // Starts that fail are rows of their own, not the end of the run.
    for s in v["portfolio"]["starts"].as_array().unwrap() {
        assert!(s["extremal"].is_u64() != s["failure"].is_string(), "{s}");
    }
}

#[test]
fn a_failing_start_as_given_brings_in_the_portfolio_automatically() {
    // umax = 0.65: SCP from the straight line does not converge (without the search for a
    // feasible start in T, which rescues it and is turned off here so that the start as
    // given fails); two of the portfolio's starts reach the swing-back extremal.
    let text = std::fs::read_to_string("problems/pendulum_strong.toml")
        .unwrap()
        .replace("umax = \"0.75*m*g*l\"", "umax = \"0.65*m*g*l\"")
        .replace("final_time = 16.0", "final_time = 8.0")
        + "\n[solver.direct.restoration]\nenabled = false\n";
    let path = scratch("portfolio-auto").join("weak.toml");
    std::fs::write(&path, text).unwrap();
    let file = path.to_str().unwrap();
    let out = rigid_tmin(&["transcribe", file, "--starts", "1", "--quiet"]);
    assert_eq!(out.status.code(), Some(1));
    let v = transcribe_json(file, &[]);
    assert!(certified(&v));
    assert_eq!(v["portfolio"]["automatic"], true);
    let starts = v["portfolio"]["starts"].as_array().unwrap();
    assert!(starts[0]["failure"]
        .as_str()
        .unwrap()
        .contains("direct stage"));
    let arcs = v["extremals"][0]["arcs"].as_str().unwrap();
    assert!(
        arcs.starts_with("u: bang(-0.65) bang(0.65) bang(-0.65)"),
        "{arcs}"
    );
}

#[test]
fn the_portfolio_does_not_depend_on_the_threads() {
    let problem = Problem::load("problems/pendulum_strong.toml").unwrap();
    let pipeline = Pipeline::new(&problem, PipelineSettings::default()).unwrap();
    let run = |threads| {
        let settings = PortfolioSettings {
            threads,
            ..PortfolioSettings::default()
        };
        let start = Start {
            final_time: Some(8.0),
            ..Start::intervals(100)
        };
        solve_portfolio(&pipeline, &start, &settings).unwrap()
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.summary.profiles, two.summary.profiles);
    assert_eq!(one.summary.outcomes, two.summary.outcomes);
    let times = |p: &rigid_tmin::portfolio::Portfolio| -> Vec<f64> {
        p.summary.extremals.iter().map(|e| e.final_time).collect()
    };
    assert_eq!(times(&one), times(&two));
    // The midpoint of symmetric bounds is the zero start: skipped as a duplicate.
    assert_eq!(one.summary.duplicates, vec![StartProfile::Midpoint]);
    assert!(matches!(one.summary.outcomes[0], StartOutcome::Extremal(1)));
}

#[test]
fn absurd_numbers_of_starts_are_exit_2() {
    for bad in ["0", "257", "-3", "many"] {
        let out = rigid_tmin(&["transcribe", "problems/lever.toml", "--starts", bad]);
        assert_eq!(out.status.code(), Some(2), "--starts {bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--starts"), "{bad}: {err}");
    }
}

/// Bilimoria and Wie's spacecraft (`problems/spacecraft_reorientation.toml`): the eigen-axis
/// rotation (T = 2 sqrt(pi) = 3.5449 in the continuum) is the worse extremal, the published
/// optimum T = 3.2431 tumbles about all three axes. From the straight line with zero torques
/// IPOPT on the same trapezoid stops at the eigen-axis point (measured T(100) = 3.5452684, not
/// run here). With the direct stage's saddle retry switched off, so does the straight line
/// here, and its polish finds no extremal; the portfolio reaches the published optimum. With
/// the retry (the default) the straight line alone reaches it.
#[test]
fn the_spacecraft_eigen_axis_trap_and_the_published_optimum() {
    let problem = Problem::load("problems/spacecraft_reorientation.toml").unwrap();
    let mut settings = PipelineSettings::default();
    settings.direct.saddle_perturbation = 0.0;
    settings.refinement_check = false;
    let pipeline = Pipeline::new(&problem, settings).unwrap();
    let start = Start::intervals(100);
    let alone = pipeline.solve(&start, &mut ());
    let eigen_axis = alone.direct.trajectory.final_time;
    assert!(
        (eigen_axis - 3.545268).abs() < 1e-5,
        "T(100) = {eigen_axis}"
    );
    assert!(alone.extremal().is_none());
    let second = alone.direct.second_order.expect("the crossover's inertia");
    assert!(!second.holds(), "the eigen-axis point is a saddle");

    let portfolio = solve_portfolio(&pipeline, &start, &PortfolioSettings::default()).unwrap();
    assert!(matches!(
        portfolio.summary.outcomes[0],
        StartOutcome::Failed(_)
    ));
    let best = portfolio.summary.best().expect("a certified extremal");
    assert!(
        (best.final_time - 3.2431).abs() < 1e-4,
        "T = {}",
        best.final_time
    );
    // Its mirror images under the symmetries of the body are certified with the same T.
    assert!(portfolio
        .summary
        .extremals
        .iter()
        .all(|e| e.certified && (e.final_time - best.final_time).abs() < 1e-9));

    let default = Pipeline::new(&problem, PipelineSettings::default()).unwrap();
    let retried = default.solve(&start, &mut ());
    assert!(retried.direct.perturbed_start.is_some());
    let t = retried.extremal().expect("certified").final_time;
    assert!((t - 3.2431).abs() < 1e-4, "T = {t}");
}

#[test]
fn when_no_start_is_certified_the_start_as_given_is_the_result_and_the_run_fails() {
    // Three intervals: no start of the seed gives a polished extremal.
    let out = rigid_tmin(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--intervals",
        "3",
        "--starts",
        "3",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["extremals"], serde_json::json!([]));
    let starts = v["portfolio"]["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 3);
    assert!(starts.iter().all(|s| s["failure"].is_string()));
    // The result is the start as given: its direct solution on 3 intervals.
    assert_eq!(v["direct"]["intervals"], 3);
    assert_eq!(
        v["direct"]["final_time"].as_f64(),
        starts[0]["direct_final_time"].as_f64()
    );
}

#[test]
fn a_three_arc_start_finds_the_swing_back_when_the_extremals_nearly_tie() {
    // umax = 0.78: the forward swing (T = 5.6932976) and the swing back first (T = 5.6886758)
    // differ by 0.08 %; only the three-arc start min, max, min reaches the better one.
    let text = std::fs::read_to_string("problems/pendulum_strong.toml")
        .unwrap()
        .replace("umax = \"0.75*m*g*l\"", "umax = \"0.78*m*g*l\"")
        .replace("final_time = 16.0", "final_time = 8.0");
    let text = &text[..text.find("[reference]").unwrap()];
    let path = scratch("portfolio-three-arcs").join("tie.toml");
    std::fs::write(&path, text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &["--starts", "10"]);
    let times = extremal_times(&v);
    assert_eq!(times.len(), 2, "{times:?}");
    assert!(times.iter().all(|(_, c)| *c));
    assert!(
        (times[1].0 - times[0].0 - 4.622e-3).abs() < 1e-5,
        "{times:?}"
    );
    assert_eq!(
        v["extremals"][0]["starts"],
        serde_json::json!(["bang-bang min, max, min"])
    );
    assert!(v["extremals"][0]["arcs"]
        .as_str()
        .unwrap()
        .starts_with("u: bang(-0.78) bang(0.78) bang(-0.78)"));
}

#[test]
fn a_start_certified_within_the_budget_brings_in_a_small_portfolio_and_starts_1_does_not() {
    let v = transcribe_json("problems/double_integrator.toml", &[]);
    assert!(certified(&v));
    let p = &v["portfolio"];
    assert_eq!(p["reason"]["kind"], "within_budget", "{p}");
    assert_eq!(p["automatic"], true);
    assert_eq!(p["starts"].as_array().unwrap().len(), 4);
    // One extremal: every start that converged reached it.
    assert!(p["result_reached_by"].as_u64().unwrap() >= 1);
    let one = transcribe_json("problems/double_integrator.toml", &["--starts", "1"]);
    assert!(one.get("portfolio").is_none() && one.get("extremals").is_none());
    assert!(certified(&one));
}

#[test]
fn a_periodic_final_value_brings_starts_on_the_neighbouring_branches() {
    // problems/dubins_turns.toml: from the nearest branch the straight line reaches LRL,
    // T = 9.2889734078; the start one turn up reaches the optimum RLR, T = 6.4313391985.
    let v = transcribe_json("problems/dubins_turns.toml", &[]);
    assert!(certified(&v));
    let labels: Vec<&str> = v["portfolio"]["starts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["start"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels[1..3],
        ["final angle +1 period(s)", "final angle -1 period(s)"]
    );
    let best = v["extremals"][0]["final_time"].as_f64().unwrap();
    assert!((best - 6.43133919851).abs() < 1e-9, "{best}");
    assert_eq!(v["extremals"][0]["starts"][0], "final angle +1 period(s)");
}
