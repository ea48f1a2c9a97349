//! The settings readers: any bytes as a `--settings` file (alone, laid over a problem's
//! `[solver]` table, and as a sweep's settings) or as the `[solver]` table of a problem file
//! must give settings or an error, never a panic, a hang or unbounded memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigid_tmin::pipeline::PipelineSettings;
use rigid_tmin::problem::Problem;
use rigid_tmin::sweep::SweepSettings;
use std::sync::OnceLock;

/// A small valid problem whose own `[solver]` table the fuzzed file is laid over.
const BASE: &str = "name = \"di\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n\
    [controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1.0\nv = 1.0\n\
    [final]\nx = 0.0\nv = 0.0\n";

fn base() -> &'static Problem {
    static PROBLEM: OnceLock<Problem> = OnceLock::new();
    PROBLEM.get_or_init(|| {
        let text = format!("{BASE}[solver]\nrefinement_check = false\n[solver.direct]\nmax_iterations = 50\n");
        Problem::parse("base.toml", &text).expect("the base problem is valid")
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = PipelineSettings::from_toml("fuzz.toml", text);
    if let Ok(settings) = PipelineSettings::for_problem(base(), Some(("fuzz.toml", text))) {
        let _ = SweepSettings::new(100, settings).validate();
    }
    // The same text as the problem's own [solver] table (its sub-tables as [solver.NAME]).
    let solver: String = text
        .lines()
        .map(|l| match l.trim_start().strip_prefix('[') {
            Some(rest) if !rest.starts_with('[') => format!("[solver.{rest}\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    if let Ok(problem) = Problem::parse("fuzz.toml", &format!("{BASE}[solver]\n{solver}")) {
        let _ = PipelineSettings::for_problem(&problem, None);
    }
});
