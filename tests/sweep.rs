//! Sweeps through the library: the seed's family over q2(τ) across the change of its initial
//! bang arc, every point against a standalone pipeline run of the same problem and the
//! file's published (re-measured) minimum time; a varied control bound continued on the same
//! side of its box; invalid points named.

use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
use rigid_tmin::sweep::{
    ArcEvent, Axis, Location, PointStart, Sweep, SweepError, SweepSettings, Verdict,
};

const SEED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/manipulator3.toml");

fn sweep(varies: &[&str]) -> Sweep {
    let text = std::fs::read_to_string(SEED).unwrap();
    let axes = varies.iter().map(|v| Axis::parse(v).unwrap()).collect();
    Sweep::new(
        SEED,
        &text,
        axes,
        SweepSettings::new(100, PipelineSettings::default()),
    )
    .unwrap()
}

/// T of the certified extremal of the sweep's problem at `values`, solved on its own.
fn standalone(sweep: &Sweep, values: &[f64]) -> f64 {
    let problem = sweep.problem_at(values).unwrap();
    let pipeline = Pipeline::new(&problem, sweep.settings.pipeline.clone()).unwrap();
    let solution = pipeline.solve(&Start::intervals(100), &mut ());
    solution
        .extremal()
        .expect("certified on its own")
        .final_time
}

#[test]
fn the_seed_family_over_q2_is_continued_and_its_initial_arc_change_located() {
    let sweep = sweep(&["final.q2=0.3,0.363,0.4,0.45"]);
    let result = sweep.run_all(2, &|_| {});
    assert!(result.all_certified(), "{:#?}", result.points);
    // The chunk starts once by the direct stage; the rest are continued (or re-detected where
    // the structure changed).
    assert_eq!(result.points[0].start, PointStart::Direct);
    assert!(result.points[1..]
        .iter()
        .all(|p| p.start != PointStart::Direct));
    assert_eq!(result.points[3].start, PointStart::Continuation);
    // The file's own values: T = 3.9009407500 (nine conditions in nine unknowns, see its note).
    let seed = result.points[1].final_time.unwrap();
    assert!((seed - 3.90094075).abs() < 1e-9, "{seed}");
    for p in &result.points {
        let t = standalone(&sweep, &p.values);
        let diff = (p.final_time.unwrap() - t).abs();
        assert!(
            diff < 1e-10,
            "q2 = {}: sweep {} vs standalone {t}",
            p.values[0],
            p.final_time.unwrap()
        );
    }
    // Between 0.363 and 0.4 the initial bang of u2 changes side: at 0.363 it lasts 7.2e-5,
    // so it vanishes just above the file's value.
    assert_eq!(result.changes.len(), 1, "{:#?}", result.changes);
    let c = &result.changes[0];
    assert_eq!(c.between, (1, 2));
    assert!(c.resolved, "{c:#?}");
    // To 1e-6: a bracket that narrow, or (where no structure can be shot that close to the
    // change) the vanishing arc durations' estimates agreeing to 1e-6 inside the bracket.
    match c.method {
        Location::Bisection => assert!(c.bracket.1 - c.bracket.0 <= 1e-6, "{c:#?}"),
        Location::ArcDuration => assert!(c.bracket.0 <= c.located && c.located <= c.bracket.1),
    }
    assert!((0.364..0.3641).contains(&c.located), "{}", c.located);
    let dies = c.arcs.iter().find(|a| a.event == ArcEvent::Dies).unwrap();
    let born = c.arcs.iter().find(|a| a.event == ArcEvent::Born).unwrap();
    assert_eq!((dies.arc.as_str(), dies.position), ("bang(-6)", 0));
    assert_eq!((born.arc.as_str(), born.position), ("bang(6)", 0));
    assert_eq!(dies.control, "u2");
}

#[test]
fn a_varied_bound_keeps_each_bang_arc_on_its_side_of_the_box() {
    // c2 is the bound of u2: continued from c2 = 6, the bang arcs move to ±6.5.
    let sweep = sweep(&["parameters.c2=6,6.5"]);
    let result = sweep.run_all(1, &|_| {});
    assert!(result.all_certified());
    let p = &result.points[1];
    assert_eq!(p.start, PointStart::Continuation);
    assert_eq!(
        p.structure[1].arcs,
        ["bang(-6.5)", "singular", "bang(6.5)", "bang(-6.5)"]
    );
    let t = standalone(&sweep, &p.values);
    assert!((p.final_time.unwrap() - t).abs() < 1e-10);
    assert!(
        t < result.points[0].final_time.unwrap(),
        "a larger bound is faster"
    );
}

#[test]
fn a_point_outside_a_bound_is_named_before_anything_is_solved() {
    let text = std::fs::read_to_string(SEED).unwrap();
    let axes = vec![Axis::parse("controls.u1.min=-1,3").unwrap()];
    let settings = SweepSettings::new(100, PipelineSettings::default());
    match Sweep::new(SEED, &text, axes, settings) {
        Err(e @ SweepError::InvalidPoint { .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("controls.u1.min = 3") && m.contains("greater than max"),
                "{m}"
            );
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted"),
    }
    assert_eq!(Verdict::Certified.word(), "certified");
}

/// The switching times of every control of a point, counted.
fn switches(p: &rigid_tmin::sweep::PointRecord) -> usize {
    p.structure.iter().map(|c| c.switching_times.len()).sum()
}

#[test]
fn the_papers_two_claims_one_more_switch_for_a_small_q1_or_q2() {
    // §4: decreasing q1(τ) increases the number of discontinuity points; changing q2(τ)
    // needs one more unknown instant, "so we could have five of them". Both times it is a
    // bang(-6) arc of u2 between the singular arc and bang(6) (arc 3), born below a value.
    for (vary, low, high) in [
        ("final.q1=0.7,1.0", 0.82, 0.84),
        ("final.q2=0.03,0.1", 0.063, 0.067),
    ] {
        let result = sweep(&[vary]).run_all(2, &|_| {});
        assert!(result.all_certified(), "{vary}");
        let (small, large) = (&result.points[0], &result.points[1]);
        assert_eq!((switches(small), switches(large)), (5, 4), "{vary}");
        assert_eq!(result.changes.len(), 1, "{vary}");
        let c = &result.changes[0];
        assert!((low..high).contains(&c.located), "{vary}: {}", c.located);
        assert_eq!(c.arcs.len(), 1, "{vary}");
        assert_eq!(
            (c.arcs[0].event, c.arcs[0].arc.as_str(), c.arcs[0].position),
            (ArcEvent::Dies, "bang(-6)", 2),
            "{vary}"
        );
    }
}

#[test]
fn a_step_too_long_for_newton_is_halved_not_taken_for_a_structure_change() {
    // At q2(τ) = 0 the straight line is a saddle of the direct problem, and from q1(τ) = 2 the
    // extremal moves too far by 2.2 for one Newton start: the continuation goes through
    // 2.1 (and 2.05), and 2.4 follows; the whole pipeline alone does not solve 2.4.
    let sweep = sweep(&["final.q2=0", "final.q1=2.0,2.2,2.4"]);
    let result = sweep.run_all(1, &|_| {});
    assert!(result.all_certified(), "{:#?}", result.points);
    assert!(result.points[1..]
        .iter()
        .all(|p| p.start == PointStart::Continuation));
    assert!(result.changes.is_empty());
    // The mirror-image pair of extremals at q2(τ) = 0 share T (docs/numerics.md §2c).
    assert!((result.points[0].final_time.unwrap() - 3.957693237060).abs() < 1e-10);
}

/// A sweep of `text` over `vary` in chunks of one point (every point begins a chunk), without
/// the search for a feasible start in T (so that the straight line from a poor guess fails).
fn sweep_of(text: &str, vary: &str) -> Sweep {
    let mut settings = SweepSettings::new(100, PipelineSettings::default());
    settings.pipeline.direct.restoration.enabled = false;
    settings.chunk = 1;
    Sweep::new(
        "test.toml",
        text,
        vec![Axis::parse(vary).unwrap()],
        settings,
    )
    .unwrap()
}

/// The spring of `problems/oscillator_si.toml` with its guess of T as a parameter `Tg`: from
/// T guess 0.13 (a quarter of T*) SCP alone settles with open defects, from 2.0 it converges.
fn spring_with_guess() -> String {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/oscillator_si.toml");
    let text = std::fs::read_to_string(file).unwrap();
    let text = text
        .replace("[parameters]\n", "[parameters]\nTg = 1.0\n")
        .replace("final_time = 0.3\n", "final_time = \"Tg\"\n");
    text.split_once("[reference]").unwrap().0.to_string()
}

#[test]
fn a_failed_last_point_of_a_chunk_is_continued_back_from_the_next_chunk() {
    let sweep = sweep_of(&spring_with_guess(), "parameters.Tg=0.13,2.0");
    let result = sweep.run_all(1, &|_| {});
    let (first, second) = (&result.points[0], &result.points[1]);
    assert_eq!(second.start, PointStart::Direct);
    assert_eq!(second.verdict, Verdict::Certified);
    // Its own chunk's direct solve failed; the next chunk's extremal, continued backward (the
    // same problem: only the guess differs), certifies it at the exact T of the file.
    assert_eq!(first.start, PointStart::Continuation, "{first:?}");
    assert_eq!(first.verdict, Verdict::Certified);
    assert!((first.final_time.unwrap() - 0.519863233043925).abs() < 1e-9);
}

#[test]
fn a_point_that_nothing_else_certifies_is_solved_from_a_portfolio() {
    // The weak pendulum of tests/portfolio.rs (|u| ≤ 0.65 m g l, T guess 8, no search for a
    // feasible start in T): the straight line fails, and there is no neighbour to continue
    // from; the portfolio's swing back first is certified.
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/pendulum_strong.toml");
    let text = std::fs::read_to_string(file)
        .unwrap()
        .replace("umax = \"0.75*m*g*l\"", "umax = \"a*m*g*l\"")
        .replace("[parameters]\n", "[parameters]\na = 0.65\n")
        .replace("final_time = 16.0", "final_time = 8.0");
    let sweep = sweep_of(&text, "parameters.a=0.65");
    let result = sweep.run_all(1, &|_| {});
    let point = &result.points[0];
    assert_eq!(point.start, PointStart::Portfolio, "{point:?}");
    assert_eq!(point.verdict, Verdict::Certified);
    assert!((point.final_time.unwrap() - 6.378416227).abs() < 1e-8);
    assert_eq!(result.summary.portfolio, 1);
}
