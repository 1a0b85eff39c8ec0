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
use sled_design::head_impact::{
    self, Cushion, FoamCurve, Governing, Head, HeadShape, ImpactModel, ImpactSettings,
    ImpactSummary, RiseShape, ToleranceCurve, ToleranceLine, curves,
};
use sled_design::load_limiter::{self, LoadLimiterInput, TABLE_IV};
use sled_report::plot::{LineChart, Series};
use sled_units::{Dimension, Expected, STANDARD_GRAVITY_MPS2, UnitError};

use super::common::{self, outln};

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

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Rise {
    Linear,
    Parabolic,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Tolerance {
    /// The report's lower line, through its stated 62 G at 13.6 ms.
    ReportLower,
    /// The Wayne State curve itself (Gadd's SI = 1000 representation).
    WayneState,
    /// Half the curve (curve read as the peak of a triangular pulse).
    TriangleHalf,
    /// The triangle with the same Gadd severity index as the constant pulse.
    TriangleEqualSeverity,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum DesignCurve {
    /// Figures 157/158: strain-limit and tolerance-limit velocity against
    /// thickness for this foam and k.
    Fig157,
    /// Figure 159: optimum thickness and limiting velocity of Table VII
    /// foams 1–5 for k = 1.0, 1.5, 2.0.
    Fig159,
    /// Figure 167: the dynamic yield stress that makes each thickness
    /// optimum, for k = 1.0, 1.5, 2.0 (foam shape of --foam).
    Fig167,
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
    #[arg(long, value_enum, default_value_t = Rise::Linear)]
    rise: Rise,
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
    #[arg(long, value_parser = semi_axes_in, conflicts_with = "head_radius")]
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
    #[arg(long, value_enum)]
    design_curve: Option<DesignCurve>,
    /// Tolerance line the pulse is judged against.
    #[arg(long, value_enum, default_value_t = Tolerance::ReportLower, conflicts_with = "tolerance_factor")]
    tolerance: Tolerance,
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

// ---------------------------------------------------------------- load limiter

#[derive(Serialize)]
struct LoadLimiterReport {
    input: LoadLimiterInput,
    terms: load_limiter::LoadLimiterTerms,
    table_iv_case: Option<load_limiter::TableIvCase>,
}

fn load_limiter_cmd(a: LoadLimiterArgs) -> anyhow::Result<ExitCode> {
    let mut out = String::new();
    let base = a.case.map(|c| TABLE_IV[usize::from(c) - 1]);
    let pick = |flag: &str, given: Option<f64>, from_case: Option<f64>| -> anyhow::Result<f64> {
        given
            .or(from_case)
            .with_context(|| format!("--{flag} is required (or start from --case 1|2)"))
    };
    let input = LoadLimiterInput {
        n: pick("n", a.n, base.map(|b| b.input.n))?,
        mu: pick("mu", a.mu, base.map(|b| b.input.mu))?,
        d_in: pick("d", a.d, base.map(|b| b.input.d_in))?,
        c_in: pick("c", a.c, base.map(|b| b.input.c_in))?,
        t_in: pick("t", a.t, base.map(|b| b.input.t_in))?,
        r_in: pick("r", a.r, base.map(|b| b.input.r_in))?,
        e_psi: pick("E", a.e, base.map(|b| b.input.e_psi))?,
        syp_psi: pick("Syp", a.syp, base.map(|b| b.input.syp_psi))?,
        b_in: pick("b", a.b, base.map(|b| b.input.b_in))?,
    };
    let terms = load_limiter::load_limiter(&input).context("Eq. 67 load limiter")?;
    if a.json {
        let report = LoadLimiterReport {
            input,
            terms,
            table_iv_case: base,
        };
        outln!(out, "{}", serde_json::to_string_pretty(&report)?);
        return finish(&out);
    }
    let i = input;
    outln!(out, "Load limiter, Eq. 67 (Chapter 3, Figure 128)");
    outln!(
        out,
        "  inputs: n = {}, mu = {}, d = {} in, c = {} in, t = {} in, r = {} in, E = {} psi, Syp = {} psi, b = {} in",
        i.n,
        i.mu,
        i.d_in,
        i.c_in,
        i.t_in,
        i.r_in,
        i.e_psi,
        i.syp_psi,
        i.b_in
    );
    let t = terms;
    let rows: [(&str, f64, &str); 12] = [
        ("I      = b t^3 / 12", t.i_in4, "in^4"),
        ("P_yp   = 8 I S / (c t)", t.p_yp_lb, "lb"),
        ("d_yp   = P_yp c^3 / (24 E I)", t.d_yp_in, "in"),
        ("E_r    = 3 Syp (2r + t) / (2t)", t.e_r_psi, "psi"),
        ("P_lim  = 4 E_r I / (c (r + t/2))", t.p_lim_lb, "lb"),
        ("d_lim  = P_lim c^3 / (24 E_r I)", t.d_lim_in, "in"),
        ("d / d_lim", t.d_over_d_lim, ""),
        (
            "P_max  = 0.9 (d/d_lim)(P_lim - P_yp) + P_yp",
            t.p_max_lb,
            "lb",
        ),
        (
            "F_b    = (2n/c) ((P_max + P_yp)/2) ((d - d_yp)/2)",
            t.f_b_lb,
            "lb",
        ),
        ("sin θ  = d / sqrt(c^2 + d^2)", t.slope_sin, ""),
        ("1 - n mu d / sqrt(c^2 + d^2)", t.friction_denominator, ""),
        (
            "F_LL   = F_b / (1 - n mu d / sqrt(c^2 + d^2))",
            t.f_ll_lb,
            "lb",
        ),
    ];
    for (name, value, unit) in rows {
        outln!(out, "  {name:<50} {:>14} {unit}", significant(value));
    }
    if let Some(case) = base {
        let changed = if input == case.input {
            ""
        } else {
            " (some inputs changed from the table's)"
        };
        outln!(
            out,
            "  Table IV case {}: calculated {} lb, measured {} lb; ours {:.0} lb, {:+.1} % of calculated{changed}",
            case.case,
            case.calculated_lb,
            case.measured_lb,
            t.f_ll_lb,
            100.0 * (t.f_ll_lb / case.calculated_lb - 1.0)
        );
    }
    finish(&out)
}

/// Six significant digits, in exponent form for small numbers.
fn significant(v: f64) -> String {
    if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.5e}")
    } else {
        format!("{v:.6}")
    }
}

// ---------------------------------------------------------------- floor

fn floor_cmd(a: FloorArgs) -> anyhow::Result<ExitCode> {
    let mut out = String::new();
    match a.mode {
        FloorMode::Bulge { rise, span, json } => {
            let b = floor::bulge(rise, span).context("floor bulge (Eqs. 68-70)")?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&b)?);
            } else {
                outln!(
                    out,
                    "Floor bulge (Eqs. 68-72): rise {} in between tie-downs {} in apart",
                    b.rise_in,
                    b.span_in
                );
                outln!(
                    out,
                    "  delta_B / d                     {:.5}",
                    b.rise_over_span
                );
                outln!(
                    out,
                    "  psi, Eq. 68 exact               {:.5} rad = {:.2} deg",
                    b.psi_exact_rad,
                    b.psi_exact_deg
                );
                outln!(
                    out,
                    "  psi, Eq. 70 small angle 4 dB/d  {:.5} rad = {:.2} deg",
                    b.psi_small_angle_rad,
                    b.psi_small_angle_deg
                );
                outln!(
                    out,
                    "  arc radius rho                  {:.3} in",
                    b.arc_radius_in
                );
            }
        }
        FloorMode::Warp {
            k,
            beta,
            corner,
            d,
            json,
        } => {
            let beta = match (beta, corner) {
                (Some(b), _) => b,
                (None, Some(c)) => {
                    floor::warpage_angle_rad(c, d).context("floor warpage angle (Eq. 74)")?
                }
                (None, None) => bail!("give --beta or --corner"),
            };
            let w = floor::warp(k, beta, d).context("floor warping (Eqs. 73-77)")?;
            if json {
                outln!(out, "{}", serde_json::to_string_pretty(&w)?);
            } else {
                outln!(
                    out,
                    "Floor warping (Eqs. 73-77): K = {} in*lb/rad, beta = {} rad, d = {} in",
                    w.rigidity_in_lb_per_rad,
                    w.twist_rad,
                    w.leg_spacing_in
                );
                outln!(out, "  T = K beta   {:.1} in*lb", w.torque_in_lb);
                outln!(out, "  F = T / d    {:.1} lb", w.leg_force_lb);
            }
        }
    }
    finish(&out)
}

// ---------------------------------------------------------------- head impact

#[derive(Serialize)]
struct HeadImpactSetup {
    foam: FoamCurve,
    foam_number: Option<u32>,
    thickness_in: Option<f64>,
    head: Head,
    settings: ImpactSettings,
}

fn head_impact_cmd(a: HeadImpactArgs) -> anyhow::Result<ExitCode> {
    let mut out = String::new();
    let rise = match a.rise {
        Rise::Linear => RiseShape::Linear,
        Rise::Parabolic => RiseShape::Parabolic,
    };
    let (foam, foam_number) = match (a.foam, a.yield_stress, a.max_stress) {
        (_, Some(sy), Some(sb)) => (
            FoamCurve::new(sy, sb, a.strain_a, a.strain_c, a.strain_b, rise)
                .context("foam parameters")?,
            None,
        ),
        (number, _, _) => {
            let n = number.unwrap_or(3);
            let f = FoamCurve::table_vii(n).context("--foam")?;
            (FoamCurve { rise, ..f }, Some(n))
        }
    };
    let shape = match (a.head_semi_axes, a.head_radius) {
        (Some(s), _) => s,
        (None, Some(r)) => HeadShape::sphere(r).context("--head-radius")?,
        (None, None) => HeadShape::DEFAULT,
    };
    let head = Head::new(a.head_weight, a.k, shape).context("head")?;
    let tolerance = match a.tolerance_factor {
        Some(f) => ToleranceCurve::with_factor(f).context("--tolerance-factor")?,
        None => ToleranceCurve::from_line(match a.tolerance {
            Tolerance::ReportLower => ToleranceLine::ReportLower,
            Tolerance::WayneState => ToleranceLine::WayneState,
            Tolerance::TriangleHalf => ToleranceLine::TriangleHalf,
            Tolerance::TriangleEqualSeverity => ToleranceLine::TriangleEqualSeverity,
        }),
    };
    let settings = ImpactSettings {
        step_s: a.step,
        strain_limit: a.strain_limit,
        tolerance,
    };
    settings.validate().context("settings")?;
    let setup = HeadImpactSetup {
        foam,
        foam_number,
        thickness_in: a.thickness,
        head,
        settings,
    };
    let foam_name = match foam_number {
        Some(n) => format!("foam {n}"),
        None => format!("foam S_y {} psi", foam.yield_stress_psi),
    };

    if let Some(curve) = a.design_curve {
        return design_curve_cmd(curve, &setup, &foam_name, a.plot.as_deref(), a.json);
    }
    let thickness = a
        .thickness
        .context("--thickness is required (e.g. --thickness 6in)")?;
    let cushion = Cushion::new(foam, thickness).context("cushion")?;
    if a.limit {
        return limit_cmd(
            &setup,
            &cushion,
            &foam_name,
            a.velocity,
            a.plot.as_deref(),
            a.json,
        );
    }
    let velocity = a
        .velocity
        .context("--velocity is required (or use --limit or --design-curve)")?;
    let model = ImpactModel::new(cushion, head)?;
    let result = model.simulate(velocity, &settings).context("head impact")?;
    let s = result.summary;
    if let Some(path) = a.plot.as_deref() {
        let ms = |t: f64| 1e3 * t;
        let tau = ms(s.pulse_duration_s);
        LineChart::new(
            format!(
                "Head impact: {foam_name}, {thickness} in, k = {}, {velocity} in/s",
                head.mass_parameter_k
            ),
            "time (ms)",
            "deceleration (G)",
        )
        .with_series(Series::solid(
            "deceleration",
            result
                .samples
                .iter()
                .map(|p| (ms(p.time_s), p.decel_g))
                .collect(),
        ))
        .with_series(Series::dashed(
            "average",
            vec![(0.0, s.average_decel_g), (tau, s.average_decel_g)],
        ))
        .with_series(Series::dashed(
            "tolerance at this duration",
            vec![(0.0, s.tolerance_g), (tau, s.tolerance_g)],
        ))
        .save(path)
        .with_context(|| format!("--plot {}", path.display()))?;
    }
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            setup: &'a HeadImpactSetup,
            summary: ImpactSummary,
            /// About 200 of the samples, evenly spaced, and the last.
            samples: Vec<head_impact::ImpactSample>,
        }
        let stride = (result.samples.len() / 200).max(1);
        let mut samples: Vec<_> = result.samples.iter().step_by(stride).copied().collect();
        if let Some(last) = result.samples.last()
            && samples.last() != Some(last)
        {
            samples.push(*last);
        }
        outln!(
            out,
            "{}",
            serde_json::to_string_pretty(&Out {
                setup: &setup,
                summary: s,
                samples
            })?
        );
        return finish(&out);
    }
    print_setup(&mut out, &setup, &foam_name);
    outln!(out, "Impact at {velocity} in/s:");
    outln!(
        out,
        "  pulse duration        {:.2} ms",
        1e3 * s.pulse_duration_s
    );
    outln!(out, "  average deceleration  {:.1} G", s.average_decel_g);
    outln!(out, "  peak deceleration     {:.1} G", s.peak_decel_g);
    outln!(
        out,
        "  maximum penetration   {:.3} in (strain {:.3}, limit {})",
        s.max_penetration_in,
        s.max_strain,
        s.strain_limit
    );
    outln!(
        out,
        "  tolerance at {:.2} ms {:.1} G -> {}",
        1e3 * s.pulse_duration_s,
        s.tolerance_g,
        if s.within_tolerance {
            "within tolerance"
        } else {
            "EXCEEDS tolerance"
        }
    );
    if s.exceeds_strain_limit {
        outln!(out, "  the maximum strain EXCEEDS the strain limit");
    }
    finish(&out)
}

fn print_setup(out: &mut String, setup: &HeadImpactSetup, foam_name: &str) {
    let f = setup.foam;
    let h = setup.head;
    outln!(
        out,
        "{foam_name}: S_y {} psi, S_b {} psi, a {} c {} b {}, {:?} rise; head {} lb, k {}, semi-axes {}/{}/{} in; \
         tolerance {:.3} x Wayne State; strain limit {}",
        f.yield_stress_psi,
        f.max_stress_psi,
        f.yield_strain,
        f.plateau_end_strain,
        f.max_stress_strain,
        f.rise,
        h.weight_lb,
        h.mass_parameter_k,
        h.shape.half_breadth_in,
        h.shape.half_height_in,
        h.shape.depth_in,
        setup.settings.tolerance.factor,
        setup.settings.strain_limit
    );
}

fn limit_cmd(
    setup: &HeadImpactSetup,
    cushion: &Cushion,
    foam_name: &str,
    velocity: Option<f64>,
    plot: Option<&Path>,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let mut out = String::new();
    let limits = head_impact::limiting_velocity(cushion, &setup.head, &setup.settings)
        .context("limiting velocity")?;
    let check = match velocity {
        Some(v) => Some(head_impact::check_head_velocity(
            v,
            cushion,
            &setup.head,
            &setup.settings,
        )?),
        None => None,
    };
    let at_limit = ImpactModel::new(*cushion, setup.head)?
        .summarize(limits.limiting_velocity_in_s, &setup.settings)?;
    if let Some(path) = plot {
        let l = cushion.thickness_in;
        let thicknesses = curves::limit_line_thicknesses_in(l);
        let lines =
            head_impact::limit_lines(&setup.foam, &setup.head, &thicknesses, &setup.settings)?;
        let strain: Vec<_> = lines
            .iter()
            .map(|p| (p.thickness_in, p.limits.strain_limit_velocity_in_s))
            .collect();
        let tol: Vec<_> = lines
            .iter()
            .filter_map(|p| {
                p.limits
                    .tolerance_limit_velocity_in_s
                    .map(|v| (p.thickness_in, v))
            })
            .collect();
        let top = strain.iter().chain(&tol).map(|p| p.1).fold(0.0, f64::max);
        let mut chart = LineChart::new(
            format!(
                "Limiting velocity (Figs. 157/158): {foam_name}, k = {}",
                setup.head.mass_parameter_k
            ),
            "original foam thickness (in)",
            "initial head velocity (in/s)",
        )
        .with_series(Series::solid("strain limit", strain))
        .with_series(Series::solid("tolerance limit", tol))
        .with_series(Series::dashed(
            format!("{l} in cushion"),
            vec![(l, 0.0), (l, top)],
        ));
        if let Some(v) = velocity {
            chart = chart.with_series(Series::dashed(
                format!("head velocity {v} in/s"),
                vec![(0.0, v), (3.0 * l, v)],
            ));
        }
        chart
            .save(path)
            .with_context(|| format!("--plot {}", path.display()))?;
    }
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            setup: &'a HeadImpactSetup,
            limits: head_impact::LimitingVelocity,
            at_limit: ImpactSummary,
            check: Option<head_impact::CushionCheck>,
        }
        outln!(
            out,
            "{}",
            serde_json::to_string_pretty(&Out {
                setup,
                limits,
                at_limit,
                check
            })?
        );
        return finish(&out);
    }
    print_setup(&mut out, setup, foam_name);
    outln!(
        out,
        "Limiting velocity of a {} in cushion:",
        cushion.thickness_in
    );
    outln!(
        out,
        "  strain-limit velocity     {:.1} in/s",
        limits.strain_limit_velocity_in_s
    );
    match limits.tolerance_limit_velocity_in_s {
        Some(v) => outln!(out, "  tolerance-limit velocity  {v:.1} in/s"),
        None => outln!(
            out,
            "  tolerance-limit velocity  not reached before the cushion bottoms out"
        ),
    }
    let governing = match limits.governed_by {
        Governing::StrainLimit => "strain limit",
        Governing::Tolerance => "human tolerance",
    };
    outln!(
        out,
        "  limiting velocity         {:.1} in/s ({governing})",
        limits.limiting_velocity_in_s
    );
    outln!(
        out,
        "  at the limit: {:.1} G average over {:.2} ms, strain {:.3}",
        at_limit.average_decel_g,
        1e3 * at_limit.pulse_duration_s,
        at_limit.max_strain
    );
    if let Some(c) = check {
        outln!(
            out,
            "  head velocity {:.1} in/s {} the limit (margin {:+.1} in/s)",
            c.head_velocity_in_s,
            if c.exceeds { "EXCEEDS" } else { "is within" },
            c.margin_in_s
        );
    }
    finish(&out)
}

fn design_curve_cmd(
    curve: DesignCurve,
    setup: &HeadImpactSetup,
    foam_name: &str,
    plot: Option<&Path>,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let curve = match curve {
        DesignCurve::Fig157 => curves::DesignCurve::Fig157,
        DesignCurve::Fig159 => curves::DesignCurve::Fig159,
        DesignCurve::Fig167 => curves::DesignCurve::Fig167,
    };
    let data = curves::design_curve(
        curve,
        &setup.foam,
        setup.foam_number,
        setup.thickness_in,
        &setup.head,
        &setup.settings,
    )?;
    let (title, x_label, y_label) = match curve {
        curves::DesignCurve::Fig157 => (
            format!(
                "Figs. 157/158: limiting velocity, {foam_name}, k = {}",
                setup.head.mass_parameter_k
            ),
            "original foam thickness (in)",
            "initial head velocity (in/s)",
        ),
        curves::DesignCurve::Fig159 => (
            "Fig. 159: limiting head velocity at the optimum thickness".to_string(),
            "optimum original thickness (in)",
            "limiting head velocity (in/s)",
        ),
        curves::DesignCurve::Fig167 => (
            format!("Fig. 167: dynamic yield stress for an optimum cushion ({foam_name} shape)"),
            "original foam thickness (in)",
            "dynamic yield stress S_y (psi)",
        ),
    };
    if let Some(path) = plot {
        let mut chart = LineChart::new(title.clone(), x_label, y_label);
        for line in &data.lines {
            chart = chart.with_series(Series::solid(line.label.clone(), line.points.clone()));
        }
        chart
            .save(path)
            .with_context(|| format!("--plot {}", path.display()))?;
    }
    let mut out = String::new();
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            setup: &'a HeadImpactSetup,
            curve: curves::DesignCurve,
            points: &'a [curves::CurvePoint],
        }
        outln!(
            out,
            "{}",
            serde_json::to_string_pretty(&Out {
                setup,
                curve,
                points: &data.points
            })?
        );
        return finish(&out);
    }
    print_setup(&mut out, setup, foam_name);
    outln!(out, "{title}");
    outln!(
        out,
        "  {:>4} {:>5} {:>14} {:>16} {:>16}",
        "k",
        "foam",
        "thickness (in)",
        "yield (psi)",
        "velocity (in/s)"
    );
    for p in &data.points {
        let foam = p.foam.map_or("-".to_string(), |f| f.to_string());
        outln!(
            out,
            "  {:>4} {:>5} {:>14.2} {:>16.1} {:>16.1}",
            p.k,
            foam,
            p.thickness_in,
            p.yield_stress_psi,
            p.velocity_in_s
        );
    }
    finish(&out)
}

/// Prints what a tool built; a closed pipe ends quietly (see `common::print`).
fn finish(out: &str) -> anyhow::Result<ExitCode> {
    common::print(out)?;
    Ok(ExitCode::SUCCESS)
}

// ---------------------------------------------------------------- quantities
// Each value is read by `sled-units`; a plain number is in the report's unit
// (the second argument). clap puts the option's name in front of the message.

fn quantity(text: &str, unit: &str, expected: &Expected) -> Result<f64, String> {
    sled_units::parse_in_or_bare(text, unit, expected).map_err(|e| e.to_string())
}

fn length_in(text: &str) -> Result<f64, String> {
    quantity(text, "in", &Expected::dim(Dimension::LENGTH))
}

fn stress_psi(text: &str) -> Result<f64, String> {
    let stress = Expected::described(Dimension::PRESSURE, "a stress (psi, ksi, MPa, GPa)", "psi");
    quantity(text, "psi", &stress)
}

/// A weight; a mass (`5.6kg`) is taken as its weight under standard gravity.
fn weight_lb(text: &str) -> Result<f64, String> {
    let weight = Expected::described(Dimension::FORCE, "a weight (lb, N, or a mass in kg)", "lb");
    match sled_units::parse_in_or_bare(text, "lbf", &weight) {
        Err(e @ UnitError::WrongDimension { .. }) => {
            let mass_kg = sled_units::parse_in_or_bare(text, "kg", &Expected::dim(Dimension::MASS))
                .map_err(|_| e.to_string())?;
            sled_units::convert_value(mass_kg * STANDARD_GRAVITY_MPS2, "N", "lbf")
                .map_err(|e| e.to_string())
        }
        r => r.map_err(|e| e.to_string()),
    }
}

fn velocity_in_s(text: &str) -> Result<f64, String> {
    quantity(text, "in/s", &Expected::dim(Dimension::VELOCITY))
}

fn angle_rad(text: &str) -> Result<f64, String> {
    quantity(text, "rad", &Expected::dim(Dimension::ANGLE))
}

fn time_s(text: &str) -> Result<f64, String> {
    quantity(text, "s", &Expected::dim(Dimension::TIME))
}

fn rigidity_in_lb_per_rad(text: &str) -> Result<f64, String> {
    let rigidity = Expected::described(
        Dimension::MOMENT / Dimension::ANGLE,
        "a torsional rigidity (in*lb/rad, N*m/rad)",
        "in*lb/rad",
    );
    quantity(text, "in*lb/rad", &rigidity)
}

fn semi_axes_in(text: &str) -> Result<HeadShape, String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [a, b, c] = parts.as_slice() else {
        return Err(format!(
            "\"{text}\": give three lengths half-breadth,half-height,depth (e.g. 3in,4.5in,4.5in)"
        ));
    };
    let shape = HeadShape {
        half_breadth_in: length_in(a)?,
        half_height_in: length_in(b)?,
        depth_in: length_in(c)?,
    };
    shape.validate().map_err(|e| e.to_string())?;
    Ok(shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_with_units() {
        assert_eq!(length_in("0.125in").unwrap(), 0.125);
        assert_eq!(length_in("0.125").unwrap(), 0.125);
        assert!((length_in("3.175mm").unwrap() - 0.125).abs() < 1e-12);
        assert_eq!(stress_psi("10e6psi").unwrap(), 1.0e7);
        assert!((stress_psi("35ksi").unwrap() - 35_000.0).abs() < 1e-9);
        assert_eq!(stress_psi("1e7").unwrap(), 1.0e7);
        assert!((stress_psi("68.9476GPa").unwrap() / 1.0e7 - 1.0).abs() < 1e-6);
        assert!((velocity_in_s("8.8138m/s").unwrap() - 347.0).abs() < 1e-3);
        assert!((angle_rad("180deg").unwrap() - std::f64::consts::PI).abs() < 1e-12);
        assert!((time_s("5us").unwrap() - 5e-6).abs() < 1e-18);
        assert_eq!(length_in("-1in").unwrap(), -1.0);
        assert!((rigidity_in_lb_per_rad("50000 in*lb/rad").unwrap() - 50_000.0).abs() < 1e-9);
        assert!((rigidity_in_lb_per_rad("5649.24N*m/rad").unwrap() - 50_000.0).abs() < 0.1);
    }

    #[test]
    fn wrong_units_are_named() {
        let err = length_in("3psi").unwrap_err();
        assert_eq!(
            err, "expected a length (in, mm, m), got a pressure (`3psi`)",
            "{err}"
        );
        let err = stress_psi("abc").unwrap_err();
        assert!(err.contains("is not a number with a unit"), "{err}");
        let err = weight_lb("3in").unwrap_err();
        assert!(
            err.contains("expected a weight (lb, N, or a mass in kg)"),
            "{err}"
        );
        let err = time_s("5").map(|t| t == 5.0);
        assert_eq!(err, Ok(true), "a plain number is in the report's unit");
        assert!(semi_axes_in("3in,4in").is_err());
    }

    #[test]
    fn weights_and_masses() {
        assert_eq!(weight_lb("12.3lb").unwrap(), 12.3);
        assert_eq!(weight_lb("12.3").unwrap(), 12.3);
        assert!((weight_lb("54.7N").unwrap() - 12.297).abs() < 1e-3);
        // A mass in kg is its weight under standard gravity.
        assert!((weight_lb("5.6kg").unwrap() - 5.6 / 0.453_592_37).abs() < 1e-9);
        assert!((velocity_in_s("20mph").unwrap() - 352.0).abs() < 1e-9);
        assert!((stress_psi("240MPa").unwrap() - 34_809.0).abs() < 1.0);
    }
}
