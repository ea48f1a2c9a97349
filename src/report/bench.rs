//! The benchmark's results written out: Markdown (`bench.md`, standard output) and the log-log
//! figure (`bench.svg`) of a study, and the one-row-per-problem dashboard of `bench --all`
//! (the results themselves, and their JSON, are [`crate::benchmark::results`]).

use super::svg::{palette, Figure, Panel, Scale, Series, Style};
use crate::benchmark::results::{BenchReport, DashboardRow};
use crate::benchmark::MeshRun;
use std::fmt::Write;

/// The N asked for, and where the mesh sequence stopped when it did not reach it.
fn mesh_label(m: &MeshRun) -> String {
    if m.intervals == m.requested_intervals {
        m.requested_intervals.to_string()
    } else {
        format!("{} (stopped at {})", m.requested_intervals, m.intervals)
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".to_string(), |x| format!("{x:.digits$e}"))
}

/// A log-log panel against N.
fn log_panel(title: &str, y: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: Some(title.into()),
        x_label: "N (intervals)".into(),
        y_label: y.into(),
        x_scale: Scale::Log10,
        y_scale: Scale::Log10,
        series,
        bands: Vec::new(),
        horizontal_lines: Vec::new(),
        vertical_lines: Vec::new(),
    }
}

impl BenchReport {
    /// Markdown for `bench.md` and standard output.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Benchmark: {}\n\nDirect (trapezoidal collocation: SCP on Clarabel, interior point and crossover to the discrete optimum) against the indirect polish; medians of {} run(s); {} logical CPUs.\n",
            self.problem, self.repeat, self.cpus
        );
        self.meshes_markdown(&mut s);
        let o = &self.orders;
        let _ = writeln!(
            s,
            "\nObserved order of T(N) − T*: {}; of the switching times: {}; wall time ∝ N^{}.",
            o.final_time.map_or("—".into(), |p| format!("{p:.2}")),
            o.switching_times.map_or("—".into(), |p| format!("{p:.2}")),
            o.wall_time.map_or("—".into(), |p| format!("{p:.2}"))
        );
        self.polish_markdown(&mut s);
        self.headline_markdown(&mut s);
        s
    }

    /// One row per mesh: T(N), its errors, iterations, wall time and memory; then the
    /// structure read from each mesh.
    fn meshes_markdown(&self, s: &mut String) {
        s.push_str("| N | T(N) | T(N) − T* | switching error | SCP | Newton | interior-point | wall (s) | memory peak (MiB) |\n|---|---|---|---|---|---|---|---|---|\n");
        for m in &self.meshes {
            let _ = writeln!(
                s,
                "| {} | {}{} | {} | {} | {} | {} | {} | {} | {} |",
                mesh_label(m),
                crate::numbers::Fixed(m.final_time, 10),
                if m.converged { "" } else { " (not converged)" },
                opt(m.error, 2),
                opt(m.switching_error, 2),
                m.scp_iterations,
                m.newton_iterations,
                m.conic_iterations,
                crate::numbers::Fixed(m.wall_time_s, 4),
                m.memory_peak_mib
                    .map_or("—".to_string(), |v| format!("{v:.1}"))
            );
        }
        if self.meshes.iter().any(|m| m.structure.is_some()) {
            s.push_str("\nStructure read from each uniform mesh (no junction refinement):\n\n");
            for m in &self.meshes {
                if let Some(text) = &m.structure {
                    let _ = writeln!(s, "- N = {}: {}", mesh_label(m), text);
                }
            }
        }
    }

    /// The indirect polish, its repairs, its cross-check from the finest mesh, or why it failed.
    fn polish_markdown(&self, s: &mut String) {
        if let Some(p) = &self.polish {
            let _ = writeln!(
                s,
                "\nIndirect polish from N = {}: {}{}, T* = {}, residual {:.1e}, {} Levenberg–Marquardt iterations, polish {:.4} s, pipeline (direct + structure + polish) {:.4} s.\nStructure: {}.",
                p.intervals,
                if p.converged { "converged" } else { "NOT converged" },
                if p.certified { " and certified" } else { ", certificate not passed" }, crate::numbers::Fixed(p.final_time, 12),
                p.residual,
                p.newton_iterations,
                p.polish_time_s,
                p.pipeline_time_s,
                p.structure
            );
            for r in &p.repairs {
                let _ = writeln!(s, "Repair: {r}");
            }
        }
        if let Some(c) = &self.cross_check {
            let _ = writeln!(
                s,
                "\nThe polish from N = {} gives T = {}: |ΔT| = {:.1e}, switching times within {:.1e}.",
                c.intervals, crate::numbers::Fixed(c.final_time, 12), c.difference, c.switching_difference
            );
        }
        if let Some(why) = &self.polish_failure {
            if self.polish.is_some() {
                let _ = writeln!(s, "\n{}{}.", why[..1].to_uppercase(), &why[1..]);
            } else {
                let _ = writeln!(s, "\nNo indirect polish: {why}.");
            }
        }
    }

    /// Accuracy per second: the smallest N the direct method needs against the pipeline.
    fn headline_markdown(&self, s: &mut String) {
        let Some(h) = &self.headline else {
            return;
        };
        let _ = writeln!(s, "\n## Accuracy per second\n");
        match (h.smallest_intervals, h.direct_time_s) {
            (Some(n), Some(t)) => {
                let _ = writeln!(
                    s,
                    "- direct: the smallest N with |T(N) − T*| ≤ {:.0e} is N = {n}, {t:.4} s;",
                    h.tolerance
                );
            }
            _ => {
                let _ = writeln!(
                    s,
                    "- direct: no N in the list reaches |T(N) − T*| ≤ {:.0e};",
                    h.tolerance
                );
            }
        }
        let _ = writeln!(
            s,
            "- pipeline (coarse direct + indirect polish): {:.4} s to {}.",
            h.pipeline_time_s,
            h.pipeline_accuracy.map_or(
                "T*, not cross-checked (the polish from the finest mesh failed)".to_string(),
                |a| format!("T determined within {a:.1e}")
            )
        );
    }

    /// The log-log figure: errors against N, wall time against N, direct and indirect.
    pub fn to_svg(&self) -> String {
        let (errors, times) = self.series();
        Figure {
            title: format!(
                "{}: direct against indirect{}",
                self.problem,
                self.polish.as_ref().map_or(String::new(), |p| format!(
                    ", T* = {}",
                    crate::numbers::fixed(p.final_time, 10)
                ))
            ),
            width: 800.0,
            height: 800.0,
            panels: vec![
                log_panel("error against the polished extremal", "error", errors),
                log_panel("cost", "wall time (s)", times),
            ],
        }
        .to_svg()
    }

    /// The figure's series against N: the direct errors and wall times, and the polish's
    /// accuracy and time at its mesh.
    fn series(&self) -> (Vec<Series>, Vec<Series>) {
        let ns: Vec<f64> = self.meshes.iter().map(|m| m.intervals as f64).collect();
        let points = |f: &dyn Fn(&MeshRun) -> Option<f64>| -> Vec<(f64, f64)> {
            self.meshes
                .iter()
                .zip(&ns)
                .filter_map(|(m, &n)| f(m).map(|v| (n, v.abs())))
                .collect()
        };
        let mut errors = vec![
            Series {
                name: "direct |T(N) − T*|".into(),
                points: points(&|m| m.error),
                style: Style::LineAndMarkers,
                color: palette(0),
            },
            Series {
                name: "direct switching-time error".into(),
                points: points(&|m| m.switching_error),
                style: Style::LineAndMarkers,
                color: palette(1),
            },
        ];
        let mut times = vec![Series {
            name: "direct wall time (s)".into(),
            points: points(&|m| Some(m.wall_time_s)),
            style: Style::LineAndMarkers,
            color: palette(0),
        }];
        if let (Some(p), Some(h)) = (&self.polish, &self.headline) {
            let n = p.intervals as f64;
            errors.push(Series {
                name: format!("indirect from N = {}: |ΔT| (floored at 1e-16)", p.intervals),
                points: h
                    .pipeline_accuracy
                    .map(|a| (n, a.max(1e-16)))
                    .into_iter()
                    .collect(),
                style: Style::Markers,
                color: palette(2),
            });
            times.push(Series {
                name: format!("pipeline: direct N = {} + polish (s)", p.intervals),
                points: vec![(n, p.pipeline_time_s)],
                style: Style::Markers,
                color: palette(2),
            });
            times.push(Series {
                name: "polish alone (s)".into(),
                points: vec![(n, p.polish_time_s)],
                style: Style::Markers,
                color: palette(3),
            });
        }
        (errors, times)
    }
}

/// Markdown of the dashboard: one row per file (an unusable one with its error).
pub fn dashboard_markdown(rows: &[DashboardRow]) -> String {
    let mut s = String::from("| file | problem | states | controls | N | T direct | T polished | difference | structure | certificate | reference | direct (s) | pipeline (s) | starts | run (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        if r.problem.is_empty() {
            let why = r.failure.as_deref().unwrap_or("not usable");
            let _ = writeln!(
                s,
                "| {} | **not usable**: {} | | | | | | | | | | | | | |",
                super::markdown_cell(&r.file_name()),
                super::markdown_cell(why)
            );
            continue;
        }
        let f = |v: Option<f64>| {
            v.map_or("—".to_string(), |x| {
                format!("{x_fixed}", x_fixed = crate::numbers::Fixed(x, 10))
            })
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} of {} | {} | {} | {} | {} |",
            super::markdown_cell(&r.file_name()),
            super::markdown_cell(&r.problem),
            r.states,
            r.controls,
            r.intervals,
            if r.direct_converged {
                f(r.direct_final_time)
            } else {
                format!("{} (not converged)", f(r.direct_final_time))
            },
            f(r.polished_final_time),
            r.difference.map_or("—".to_string(), |d| format!("{d:.1e}")),
            super::markdown_cell(&r.structure),
            if r.certified { "pass" } else { "**FAIL**" },
            r.reference.0,
            r.reference.1,
            crate::numbers::Fixed(r.direct_time_s, 3),
            crate::numbers::Fixed(r.pipeline_time_s, 3),
            r.starts,
            crate::numbers::Fixed(r.run_time_s, 3)
        );
    }
    for r in rows.iter().filter(|r| !r.problem.is_empty()) {
        if let Some(why) = &r.failure {
            let _ = writeln!(s, "\n{}: {why}", r.file);
        }
        for f in &r.reference_failures {
            let _ = writeln!(s, "\n{}: reference not met: {f}", r.file);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::benchmark::results::Orders;

    fn mesh(requested: usize, reached: usize) -> MeshRun {
        MeshRun {
            requested_intervals: requested,
            intervals: reached,
            converged: requested == reached,
            status: String::new(),
            final_time: 1.0,
            error: None,
            switching_error: None,
            structure: None,
            scp_iterations: 0,
            newton_iterations: 0,
            conic_iterations: 0,
            wall_time_s: 0.0,
            wall_times_s: Vec::new(),
            memory_peak_mib: None,
        }
    }

    #[test]
    fn a_row_shows_the_requested_mesh_and_where_the_sequence_stopped() {
        let report = BenchReport {
            problem: "p".into(),
            repeat: 1,
            meshes: vec![mesh(25, 25), mesh(50, 25), mesh(100, 25)],
            polish: None,
            cross_check: None,
            orders: Orders {
                final_time: None,
                switching_times: None,
                wall_time: None,
            },
            headline: None,
            polish_failure: None,
            cpus: 1,
        };
        let md = report.to_markdown();
        let labels: Vec<&str> = md
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| N "))
            .map(|l| l.split(" | ").next().unwrap())
            .collect();
        assert_eq!(
            labels,
            ["| 25", "| 50 (stopped at 25)", "| 100 (stopped at 25)"]
        );
    }
}
