//! What `twip design` prints: the linear model, its checks and every designed matrix, as text
//! or as JSON.

use nalgebra::Complex;
use serde::Serialize;

use crate::control::design::Design;
use crate::error::Result;
use crate::lti::{controllability_rank, eigenvalues, observability_rank};

/// What `twip design` reports, as plain lists (serialises to the JSON of `twip design --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSummary {
    /// A (rows).
    pub a: Vec<Vec<f64>>,
    /// B (rows).
    pub b: Vec<Vec<f64>>,
    /// eig(A) as [re, im].
    pub eigenvalues: Vec<[f64; 2]>,
    /// rank [B, AB, …, A⁵B].
    pub ctrb_rank: usize,
    /// rank [C; CA; …; CA⁵].
    pub obsv_rank: usize,
    /// K (rows), u = −K·x.
    pub k: Vec<Vec<f64>>,
    /// eig(A − B·K) as [re, im].
    pub placed_poles: Vec<[f64; 2]>,
    /// The observer gain L1 (rows).
    pub l1: Vec<Vec<f64>>,
    /// Aq (rows).
    pub aq: Vec<Vec<f64>>,
    /// eig(Aq) as [re, im].
    pub observer_poles: Vec<[f64; 2]>,
    /// G = (BᵀB)⁻¹Bᵀ (rows).
    pub g: Vec<Vec<f64>>,
    /// The LQR gain (rows), when the design has LQR weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_lqr: Option<Vec<Vec<f64>>>,
    /// eig(A − B·K_lqr) as [re, im], when the design has LQR weights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lqr_poles: Option<Vec<[f64; 2]>>,
    /// The unit of the input u (B's columns, K's rows) when it is not a torque: `V` for a DC
    /// motor, `rad/s` for a speed loop (docs/actuators.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command_unit: Option<&'static str>,
}

fn rows<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn pairs(p: &[Complex<f64>]) -> Vec<[f64; 2]> {
    p.iter().map(|z| [z.re, z.im]).collect()
}

impl Design {
    /// The design's matrices and checks, for reports.
    ///
    /// # Errors
    /// As [`eigenvalues`] and the rank functions (not expected for a computed design).
    pub fn summary(&self) -> Result<DesignSummary> {
        let (a, b, c) = (
            self.linear.a_dyn(),
            self.linear.b_dyn(),
            self.linear.c_dyn(),
        );
        Ok(DesignSummary {
            a: rows(&self.linear.a),
            b: rows(&self.linear.b),
            eigenvalues: pairs(&eigenvalues(&a)?),
            ctrb_rank: controllability_rank(&a, &b)?,
            obsv_rank: observability_rank(&a, &c)?,
            k: rows(&self.feedback.k),
            placed_poles: pairs(&self.feedback.achieved),
            l1: rows(&self.observer.l1),
            aq: rows(&self.observer.aq),
            observer_poles: pairs(&self.observer_design.achieved_poles),
            g: rows(self.ismc.g()),
            k_lqr: self.lqr.as_ref().map(|l| rows(&l.k)),
            lqr_poles: self.lqr.as_ref().map(|l| pairs(&l.closed_loop_poles)),
            command_unit: (!self.spec.drive.torque).then_some(self.spec.drive.command_unit),
        })
    }
}

impl Design {
    /// Every matrix of the design by name, as rows: `A`, `B`, `C` (the linearised plant),
    /// `K` (u = −K·x), `L1`, `Aq`, `Bq`, `Lq`, `Fy`, `F1` (the reduced-order observer,
    /// Eq. 65), `G` and `GB_inv` (the sliding surface), and `K_lqr` when the design has LQR
    /// weights. What the Python binding's `design()` returns.
    #[must_use]
    pub fn matrices(&self) -> Vec<(&'static str, Vec<Vec<f64>>)> {
        let (l, o) = (&self.linear, &self.observer);
        let mut out = vec![
            ("A", rows(&l.a)),
            ("B", rows(&l.b)),
            ("C", rows(&l.c)),
            ("K", rows(self.ismc.k_gain())),
            ("L1", rows(&o.l1)),
            ("Aq", rows(&o.aq)),
            ("Bq", rows(&o.bq)),
            ("Lq", rows(&o.lq)),
            ("Fy", rows(&o.fy)),
            ("F1", rows(&o.f1)),
            ("G", rows(self.ismc.g())),
            ("GB_inv", rows(self.ismc.gb_inv())),
        ];
        out.extend(self.lqr.as_ref().map(|q| ("K_lqr", rows(&q.k))));
        out
    }
}

impl DesignSummary {
    /// A readable multi-line text.
    #[must_use]
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let mat = |s: &mut String, name: &str, m: &[Vec<f64>]| {
            let _ = writeln!(s, "{name} =");
            for r in m {
                let cells: Vec<String> = r.iter().map(|v| format!("{v:>12.6}")).collect();
                let _ = writeln!(s, "  [{} ]", cells.join(""));
            }
        };
        let poles = |s: &mut String, name: &str, p: &[[f64; 2]]| {
            let cells: Vec<String> = p
                .iter()
                .map(|[re, im]| {
                    if *im == 0.0 {
                        format!("{re:.6}")
                    } else {
                        format!("{re:.6}{im:+.6}i")
                    }
                })
                .collect();
            let _ = writeln!(s, "{name} = {}", cells.join(", "));
        };
        if let Some(u) = self.command_unit {
            let _ = writeln!(
                s,
                "u is the motors' command in {u}: A holds their drive and frictions, B is per {u}"
            );
        }
        mat(&mut s, "A", &self.a);
        mat(&mut s, "B", &self.b);
        poles(&mut s, "eig(A)", &self.eigenvalues);
        let _ = writeln!(
            s,
            "controllability rank = {} of 6, observability rank = {} of 6",
            self.ctrb_rank, self.obsv_rank
        );
        mat(&mut s, "K (u = -K x)", &self.k);
        poles(&mut s, "eig(A - B K)", &self.placed_poles);
        mat(&mut s, "L1", &self.l1);
        mat(&mut s, "Aq", &self.aq);
        poles(&mut s, "eig(Aq)", &self.observer_poles);
        mat(&mut s, "G = (B^T B)^-1 B^T", &self.g);
        if let (Some(k), Some(p)) = (&self.k_lqr, &self.lqr_poles) {
            mat(&mut s, "K_lqr (u = -K_lqr x)", k);
            poles(&mut s, "eig(A - B K_lqr)", p);
        }
        s
    }
}
