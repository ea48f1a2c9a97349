//! `rigid-tmin analyze`.

use super::{emit, load, EXIT_FAILED};
use crate::model::Model;
use crate::pmp::PontryaginSystem;
use crate::report::analysis::AnalysisReport;
use std::process::ExitCode;

pub(super) fn run(file: &str, json: bool) -> ExitCode {
    let problem = match load(file) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let model = Model::new(&problem);
    let system = PontryaginSystem::derive(&problem, &model);
    let report = AnalysisReport::new(&problem, &system);
    if json {
        match serde_json::to_string_pretty(&report) {
            Ok(s) => emit(&format!("{s}\n")),
            Err(e) => {
                eprintln!("error: cannot serialise the report: {e}");
                return ExitCode::from(EXIT_FAILED);
            }
        }
    } else {
        emit(&report.to_markdown());
    }
    ExitCode::SUCCESS
}
