//! `sledctl design`: the report's design tools. `load-limiter` (Chapter 3,
//! Eq. 67), `floor bulge` / `floor warp` (Eqs. 68–77) and `head-impact`
//! (Chapter 4), each printing text or, with `--json`, one JSON document.
//!
//! Values may carry units (`0.125in`, `3.2mm`, `10e6psi`, `69GPa`, `35ksi`,
//! `347in/s`, `12.3lb`, `0.15rad`, `8.6deg`); a plain number is in the
//! report's units: in, lb, psi, in/s, rad, in·lb/rad. `sled-units` reads them
//! (`sled_units::parse_in_or_bare`); the computations are `sled-design`'s.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use serde::Serialize;
use sled_design::floor;
use sled_design::head_impact::curves::DesignCurve;
use sled_design::head_impact::{HeadShape, RiseShape, ToleranceLine};
use sled_design::tools::{
    self, Curve, FoamChoice, HeadImpactSetup, Impact, Limit, LoadLimiterGiven, LoadLimiterReport,
    SetupRequest, ToleranceChoice, Warpage, parse_semi_axes_in, warp_of,
};
use sled_report::design_plot;
use sled_report::plot::LineChart;

use super::common;

#[derive(Debug, clap::Args)]
pub struct Args {
    // Boxed: the head-impact arguments are large and `Command` holds this.
    #[command(subcommand)]
    tool: Box<Tool>,
}

/// Shown under each design tool's `--help`.
const UNITS_HELP: &str = "Values may carry units: lengths 0.125in, 3.2mm, 1.5cm; stresses 35ksi, 10e6psi, 240MPa, \
69GPa; velocities 347in/s, 8.8m/s, 20mph; weights 12.3lb, 54.7N, 5.6kg; angles 0.15rad, 8.6deg; \
rigidity 50000in*lb/rad, 5650N*m/rad; times 5us, 0.01ms. A plain number is in the report's units: \
in, psi, lb, in/s, rad, in*lb/rad, s.";

#[derive(Debug, clap::Subcommand)]
enum Tool {
    /// Chapter 3, Eq. 67: the force level of the floor-track load limiter
    /// (a wavy track flange drawn through a clamped tie-down fixture).
    #[command(after_help = UNITS_HELP)]
    LoadLimiter(LoadLimiterArgs),
    /// Chapter 3, Eqs. 68–77: seat-leg rotation from floor bulging, leg
    /// force from floor warping.
    Floor(FloorArgs),
    /// Chapter 4: a head striking a crushable-foam seat-back cushion.
    #[command(after_help = UNITS_HELP)]
    HeadImpact(HeadImpactArgs),
}

/// Inputs of Eq. 67. With `--case`, Table IV's values are the defaults.
#[derive(Debug, clap::Args)]
struct LoadLimiterArgs {
    /// Start from Table IV case 1 or 2 (each flag below overrides one value).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=2))]
    case: Option<u8>,
    /// n: effective number of clamped track undulations.
    #[arg(long, allow_hyphen_values = true)]
    n: Option<f64>,
    /// μ: friction coefficient between track and fixture, in [0, 1).
    #[arg(long, allow_hyphen_values = true)]
    mu: Option<f64>,
    /// d: top-to-bottom depth of the track undulations (e.g. 0.300in).
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    d: Option<f64>,
    /// c: crest-to-valley distance of the undulations (e.g. 0.765in).
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    c: Option<f64>,
    /// t: flange thickness (e.g. 0.125in).
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    t: Option<f64>,
    /// r: radius of curvature of the fixture die (e.g. 0.5in).
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    r: Option<f64>,
    /// E: modulus of elasticity of the flange (e.g. 10e6psi, 69GPa).
    #[arg(long = "E", value_parser = stress_psi, allow_hyphen_values = true)]
    e: Option<f64>,
    /// S_yp: yield strength of the flange (e.g. 35ksi).
    #[arg(long = "Syp", value_parser = stress_psi, allow_hyphen_values = true)]
    syp: Option<f64>,
    /// b: flange width (e.g. 1.5in).
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    b: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct FloorArgs {
    #[command(subcommand)]
    mode: FloorMode,
}

#[derive(Debug, clap::Subcommand)]
enum FloorMode {
    /// Leg rotation ψ from a bulge of rise Δ_B between tie-downs d apart
    /// (Eq. 68 exactly, and the small-angle Eq. 70).
    #[command(after_help = UNITS_HELP)]
    Bulge {
        /// Δ_B: rise of the bulge (e.g. 1.5in).
        #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
        rise: f64,
        /// d: distance between the tie-downs (e.g. 15in).
        #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
        span: f64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Seat-pan torque T = Kβ and leg force F = T/d from floor warping.
    #[command(after_help = UNITS_HELP)]
    Warp {
        /// K: torsional rigidity of the seat pan (e.g. 50000, in·lb/rad; or 5650N*m/rad).
        #[arg(long = "K", value_parser = rigidity_in_lb_per_rad)]
        k: f64,
        /// β: floor warpage angle (e.g. 0.15rad, 8.6deg).
        #[arg(long, value_parser = angle_rad, required_unless_present = "corner", conflicts_with = "corner")]
        beta: Option<f64>,
        /// Δ: displacement of one corner out of the plane of the other three;
        /// β = Δ/d (Eq. 74).
        #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
        corner: Option<f64>,
        /// d: distance between fore and aft legs (e.g. 15in).
        #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
        d: f64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// A head striking a foam cushion (Chapter 4).
#[derive(Debug, clap::Args)]
struct HeadImpactArgs {
    /// Table VII foam 1–5 (default 3 unless --yield-stress is given).
    #[arg(long, conflicts_with = "yield_stress")]
    foam: Option<u32>,
    /// S_y: dynamic yield (plateau) stress of a foam given by parameters.
    #[arg(long, value_parser = stress_psi, requires = "max_stress")]
    yield_stress: Option<f64>,
    /// S_b: maximum allowable stress, at strain b.
    #[arg(long, value_parser = stress_psi, requires = "yield_stress")]
    max_stress: Option<f64>,
    /// a: strain at the end of the linear elastic part.
    #[arg(long, default_value_t = 0.05)]
    strain_a: f64,
    /// c: strain at the end of the plateau.
    #[arg(long, default_value_t = 0.30)]
    strain_c: f64,
    /// b: strain at which the stress reaches S_b.
    #[arg(long, default_value_t = 0.80)]
    strain_b: f64,
    /// Shape of the rise from (c, S_y) to (b, S_b).
    #[arg(long, value_parser = common::named(&RiseShape::NAMES, |_| None), default_value = "linear")]
    rise: RiseShape,
    /// Original cushion thickness (e.g. 6in); not needed for fig159/fig167.
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    thickness: Option<f64>,
    /// k: head-mass parameter, effective mass / head mass (report: 1.0 to 2.0).
    #[arg(long, default_value_t = 1.5)]
    k: f64,
    /// Head weight (Table II's head: 12.3lb).
    #[arg(long, value_parser = weight_lb, default_value = "12.3lb")]
    head_weight: f64,
    /// Head contact ellipsoid semi-axes: half-breadth,half-height,depth
    /// (e.g. 3in,4.5in,4.5in — the default).
    #[arg(long, value_parser = parse_semi_axes_in, conflicts_with = "head_radius")]
    head_semi_axes: Option<HeadShape>,
    /// A spherical head of this radius instead of the ellipsoid.
    #[arg(long, value_parser = length_in, allow_hyphen_values = true)]
    head_radius: Option<f64>,
    /// Initial head velocity relative to the seat back (e.g. 347in/s, 8.8m/s).
    #[arg(long, value_parser = velocity_in_s)]
    velocity: Option<f64>,
    /// Find the cushion's limiting velocity (strain and tolerance limits);
    /// with --velocity, say whether that velocity exceeds it.
    #[arg(long, conflicts_with = "design_curve")]
    limit: bool,
    /// Compute one of the report's design curves.
    #[arg(long, value_parser = common::named(&DesignCurve::NAMES, |c| Some(c.help())))]
    design_curve: Option<DesignCurve>,
    /// Tolerance line the pulse is judged against.
    #[arg(long, value_parser = common::named(&ToleranceLine::NAMES, |t| Some(t.help())),
        default_value = "report-lower", conflicts_with = "tolerance_factor")]
    tolerance: ToleranceLine,
    /// Custom tolerance line: this multiple of the Wayne State curve.
    #[arg(long)]
    tolerance_factor: Option<f64>,
    /// Strain limit of the design (report: 0.80).
    #[arg(long, default_value_t = 0.80)]
    strain_limit: f64,
    /// Integration step (e.g. 5us, 0.01ms).
    #[arg(long, value_parser = time_s, default_value = "5us")]
    step: f64,
    /// Write a plot: the deceleration history, or the limit lines, or the
    /// design curve (.svg or .png).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match *args.tool {
        Tool::LoadLimiter(a) => load_limiter_cmd(a),
        Tool::Floor(a) => floor_cmd(a),
        Tool::HeadImpact(a) => head_impact_cmd(a),
    }
}

fn load_limiter_cmd(a: LoadLimiterArgs) -> anyhow::Result<ExitCode> {
    let (input, base) = LoadLimiterGiven {
        case: a.case,
        n: a.n,
        mu: a.mu,
        d_in: a.d,
        c_in: a.c,
        t_in: a.t,
        r_in: a.r,
        e_psi: a.e,
        syp_psi: a.syp,
        b_in: a.b,
    }
    .resolve()?;
    let report = LoadLimiterReport::compute(input, base)?;
    finish(&report, a.json, LoadLimiterReport::text)
}

fn floor_cmd(a: FloorArgs) -> anyhow::Result<ExitCode> {
    match a.mode {
        FloorMode::Bulge { rise, span, json } => {
            let b = floor::bulge(rise, span).context("floor bulge (Eqs. 68-70)")?;
            finish(&b, json, tools::bulge_text)
        }
        FloorMode::Warp {
            k,
            beta,
            corner,
            d,
            json,
        } => {
            let warpage = match (beta, corner) {
                (Some(b), _) => Warpage::AngleRad(b),
                (None, Some(c)) => Warpage::CornerIn(c),
                (None, None) => bail!("give --beta or --corner"),
            };
            let w = warp_of(k, warpage, d)?;
            finish(&w, json, tools::warp_text)
        }
    }
}

fn head_impact_cmd(a: HeadImpactArgs) -> anyhow::Result<ExitCode> {
    let foam = match (a.yield_stress, a.max_stress) {
        (Some(yield_stress_psi), Some(max_stress_psi)) => FoamChoice::Parameters {
            yield_stress_psi,
            max_stress_psi,
            strain_a: a.strain_a,
            strain_c: a.strain_c,
            strain_b: a.strain_b,
        },
        _ => FoamChoice::TableVii(a.foam),
    };
    let setup = HeadImpactSetup::new(&SetupRequest {
        foam,
        rise: a.rise,
        thickness_in: a.thickness,
        k: a.k,
        head_weight_lb: a.head_weight,
        head_semi_axes: a.head_semi_axes,
        head_radius_in: a.head_radius,
        tolerance: match a.tolerance_factor {
            Some(f) => ToleranceChoice::Factor(f),
            None => ToleranceChoice::Line(a.tolerance),
        },
        strain_limit: a.strain_limit,
        step_s: a.step,
    })?;
    let plot = a.plot.as_deref();
    if let Some(curve) = a.design_curve {
        let curve = Curve::compute(&setup, curve)?;
        if let Some(path) = plot {
            save(&design_plot::curve_chart(&curve), path)?;
        }
        return finish(&curve.doc(), a.json, |_| curve.text());
    }
    let thickness = a
        .thickness
        .context("--thickness is required (e.g. --thickness 6in)")?;
    let cushion = setup.cushion(thickness)?;
    if a.limit {
        let limit = Limit::compute(&setup, &cushion, a.velocity)?;
        if let Some(path) = plot {
            let chart = design_plot::limit_chart(&limit, limit.lines()?, a.velocity);
            save(&chart, path)?;
        }
        return finish(&limit, a.json, Limit::text);
    }
    let velocity = a
        .velocity
        .context("--velocity is required (or use --limit or --design-curve)")?;
    let impact = Impact::simulate(&setup, cushion, velocity)?;
    if let Some(path) = plot {
        save(&design_plot::impact_chart(&impact), path)?;
    }
    finish(&impact.doc(), a.json, |_| impact.text())
}

fn save(chart: &LineChart, path: &Path) -> anyhow::Result<()> {
    chart
        .save(path)
        .with_context(|| format!("--plot {}", path.display()))
}

/// Prints a tool's result: its document with `--json`, else its text; a
/// closed pipe ends quietly (see `common::print`).
fn finish<T: Serialize>(
    doc: &T,
    json: bool,
    text: impl FnOnce(&T) -> String,
) -> anyhow::Result<ExitCode> {
    if json {
        common::print(&format!("{}\n", serde_json::to_string_pretty(doc)?))?;
    } else {
        common::print(&text(doc))?;
    }
    Ok(ExitCode::SUCCESS)
}

// Every value is read by `sled_units::report_units`: any unit of its
// dimension, a plain number in the report's unit. clap puts the option's
// name in front of the message.
use sled_units::report_units::{
    angle_rad, length_in, rigidity_in_lb_per_rad, stress_psi, time_s, velocity_in_s, weight_lb,
};
