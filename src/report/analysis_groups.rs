//! The singular arcs of the norm-bounded groups in the analysis report (docs/numerics.md §17).

use super::analysis::{GroupSingularReport, NormGroupReport, Printer};
use crate::expr::ExprId;
use crate::pmp::GroupSingularArc;
use std::fmt::Write;

/// The report of a group's singular arc; `names` are its components.
pub(super) fn group_singular_report(
    arc: &GroupSingularArc,
    names: &[&str],
    printer: &mut Printer,
) -> GroupSingularReport {
    let mut rows = |m: &[ExprId]| -> Vec<Vec<String>> {
        m.chunks(names.len())
            .map(|r| r.iter().map(|&e| printer.show(e)).collect())
            .collect()
    };
    let coefficients = rows(&arc.coefficients);
    let kelley = rows(&arc.kelley);
    GroupSingularReport {
        order: arc.order,
        derivatives: (names.iter().zip(&arc.derivatives))
            .map(|(n, d)| (n.to_string(), d.iter().map(|&e| printer.show(e)).collect()))
            .collect(),
        remainder: arc.remainder.iter().map(|&e| printer.show(e)).collect(),
        coefficients,
        kelley,
    }
}

impl NormGroupReport {
    /// The group's singular analysis as a markdown subsection.
    pub(super) fn singular_markdown(&self, md: &mut String) {
        let _ = writeln!(
            md,
            "### Singular arcs of {} (nu = 0 identically)\n\n{}\n",
            self.name, self.singular_note
        );
        let Some(s) = &self.singular else {
            return;
        };
        let _ = writeln!(md, "```");
        for (u, derivatives) in &s.derivatives {
            for (j, d) in derivatives.iter().enumerate() {
                let _ = writeln!(md, "d^{j}/dt^{j} dH/d{u} = {d}");
            }
        }
        let components: Vec<&str> = s.derivatives.keys().map(|k| k.as_str()).collect();
        let _ = writeln!(
            md,
            "d^{q}/dt^{q} nu = A + B ({}) with",
            components.join(", "),
            q = 2 * s.order
        );
        let _ = writeln!(md, "A = ({})", s.remainder.join(", "));
        let rows = |m: &[Vec<String>]| {
            m.iter()
                .map(|r| format!("[{}]", r.join(", ")))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(md, "B = [{}]", rows(&s.coefficients));
        let _ = writeln!(
            md,
            "singular law: B ({}) = -A (a coast where A = 0)",
            components.join(", ")
        );
        let _ = writeln!(md, "L = (-1)^{} B = [{}]", s.order, rows(&s.kelley));
        let _ = writeln!(md, "```\n");
        let _ = writeln!(md, "Kelley (generalised Legendre-Clebsch): the symmetric part of L is negative semidefinite on the arc, and the singular control stays inside |({})| <= {}.\n", components.join(", "), self.max);
    }
}
