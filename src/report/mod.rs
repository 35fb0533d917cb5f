//! One self-contained HTML report of a case and of what was computed for it (`gearsim report`,
//! and `--report` on `sweep`, `modes` and `study`): the model drawn to scale, the case data as
//! tables with units, natural frequencies and the interference table, the sweep's DSLR, DTE and
//! bearing-force plots with their stability verdicts and a convergence summary, and the
//! load-distribution STE and mesh stiffness. docs/report.md describes it.
//!
//! The report only reads results that exist ([`Model`], [`ModalResult`], [`SweepResult`],
//! [`LdpResult`], [`StudyResult`]) and returns the page as a `String`: it computes nothing of
//! its own but the drawing's geometry, which it takes from the case. Whatever was not computed
//! is left out of the page.

pub mod drawing;
pub mod html;
mod sections;

use crate::case::LoadedCase;
use crate::ldp::LdpResult;
use crate::modal::ModalResult;
use crate::model::Model;
use crate::output::OutputError;
use crate::study::StudyResult;
use crate::sweep::SweepResult;

/// What a report covers: the case and its model always, and any result that was computed.
#[derive(Debug, Clone, Copy)]
pub struct ReportInput<'a> {
    /// The validated case (its geometry is drawn, its data tabulated).
    pub case: &'a LoadedCase,
    /// The model assembled from it.
    pub model: &'a Model,
    /// Natural frequencies and interference (`gearsim modes`).
    pub modes: Option<&'a ModalResult>,
    /// The speed sweep (`gearsim sweep`).
    pub sweep: Option<&'a SweepResult>,
    /// Wall-clock time of the sweep (s), shown in the convergence summary when known.
    pub sweep_time_s: Option<f64>,
    /// Load-distribution results, one per mesh that has an `[meshes.ldp]` table: (mesh name,
    /// result).
    pub ldp: &'a [(String, LdpResult)],
    /// A parameter study whose base case this is (`gearsim study`).
    pub study: Option<&'a StudyResult>,
}

impl<'a> ReportInput<'a> {
    /// A report of the case and model only; add results with struct update syntax.
    pub fn new(case: &'a LoadedCase, model: &'a Model) -> Self {
        ReportInput {
            case,
            model,
            modes: None,
            sweep: None,
            sweep_time_s: None,
            ldp: &[],
            study: None,
        }
    }
}

/// The report as one XHTML-compatible HTML page (inline CSS and SVG, no external reference).
/// Errors only if a plot cannot be drawn for a reason other than missing data.
pub fn html(input: &ReportInput<'_>) -> Result<String, OutputError> {
    sections::build(input)
}
