//! Reports of a recorded shot: plots (PNG/SVG), the self-contained HTML
//! report, replay (re-simulation) and export (CSV, ISO-MME).
//!
//! * [`shot`] reads a record in the layout of `sled_record::shot`.
//! * [`analysis`] computes the report's numbers ([`analyze`]).
//! * [`figures`] and [`html`] draw them; [`write_report`] writes the files.
//! * [`sim`] rebuilds the simulator's set-up and re-runs the lockstep
//!   simulation; [`replay`] re-scores a shot against it.
//! * [`export`] writes CSV per channel and ISO/TS 13499 (ISO-MME) folders.
//! * [`plot`] is the generic chart API; [`atlas`] the Chapter 2 atlas;
//!   [`design_plot`] the design tools' plots.
//!
//! The host's `sledctl demo` calls [`report_file`] on its own record.

pub mod analysis;
pub mod atlas;
pub mod design_plot;
pub mod error;
pub mod export;
pub mod figures;
// Test fixture only: built with the `test-fixtures` feature (dev-dependencies turn it on).
#[cfg(feature = "test-fixtures")]
#[doc(hidden)]
pub mod fixture;
pub mod html;
pub mod plot;
pub mod replay;
pub mod shot;
pub mod signal;
pub mod sim;
pub mod summary;

use std::path::{Path, PathBuf};

use serde::Serialize;

pub use analysis::{CushionChoice, Report, ReportOptions, analyze};
pub use error::{ReportError, Result};
pub use shot::Shot;

/// One figure's files.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigureFiles {
    pub id: String,
    pub title: String,
    pub svg: PathBuf,
    pub png: PathBuf,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Written {
    pub dir: PathBuf,
    pub html: PathBuf,
    pub figures: Vec<FigureFiles>,
}

/// Writes the report's figures (`<dir>/figures/<id>.svg|.png`) and its HTML
/// page (`<dir>/<test-id>.html`, figures inline) into `dir`, creating it.
pub fn write_report(report: &Report, dir: &Path) -> Result<Written> {
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir)
        .map_err(|e| ReportError::io(&fig_dir, "creating the report directory", e))?;
    let mut files = Vec::new();
    let mut inline = Vec::new();
    for f in &report.figures {
        let svg_text = f.chart.render_svg()?;
        let png_bytes = f.chart.render_png()?;
        let svg = fig_dir.join(format!("{}.svg", f.id));
        let png = fig_dir.join(format!("{}.png", f.id));
        std::fs::write(&svg, &svg_text)
            .map_err(|e| ReportError::io(&svg, "writing a figure", e))?;
        std::fs::write(&png, &png_bytes)
            .map_err(|e| ReportError::io(&png, "writing a figure", e))?;
        inline.push((
            f.id.clone(),
            f.title.clone(),
            f.caption.clone(),
            svg_text,
            format!("figures/{}.png", f.id),
        ));
        files.push(FigureFiles {
            id: f.id.clone(),
            title: f.title.clone(),
            svg,
            png,
        });
    }
    let html = dir.join(format!("{}.html", report.test.test_id));
    std::fs::write(&html, html::page(report, &inline))
        .map_err(|e| ReportError::io(&html, "writing the HTML report", e))?;
    Ok(Written {
        dir: dir.to_path_buf(),
        html,
        figures: files,
    })
}

/// The default report directory of a record: `<record dir>/<test-id>-report`.
pub fn default_dir(record: &Path, test_id: &str) -> PathBuf {
    record
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(format!("{test_id}-report"))
}

/// Reads `record`, computes its report and writes it into `dir` (default:
/// [`default_dir`]): the one call `sledctl demo` and `sledctl report` make.
pub fn report_file(
    record: &Path,
    dir: Option<&Path>,
    options: &ReportOptions,
) -> Result<(Report, Written)> {
    let shot = Shot::open(record)?;
    let report = analyze(&shot, options)?;
    let dir = dir
        .map(Path::to_path_buf)
        .unwrap_or_else(|| default_dir(record, &shot.spec.test_id));
    let written = write_report(&report, &dir)?;
    Ok((report, written))
}
