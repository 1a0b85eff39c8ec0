//! The design tools as `sledctl design` presents them: each tool's inputs
//! resolved from what was given (Table IV defaults, Table VII foams, a
//! head and tolerance line), its computation, and its result as text for
//! people and as one serialisable document for `--json`.
//!
//! Pure like the rest of the crate: every function returns the text or the
//! document; the caller prints it and draws any plot (`sled-report`).
//! Error texts that name a command-line flag (`--foam`) are the command's,
//! kept here so that they are said the same way by every caller.

use std::fmt::Write as _;

use serde::Serialize;

use crate::DesignError;
use crate::floor::{self, Bulge, Warp};
use crate::head_impact::{
    self, CurvePoint, Cushion, CushionCheck, FoamCurve, Governing, Head, HeadShape, ImpactModel,
    ImpactResult, ImpactSample, ImpactSettings, ImpactSummary, LimitingVelocity, RiseShape,
    ToleranceCurve, ToleranceLine, curves,
};
use crate::load_limiter::{self, LoadLimiterInput, LoadLimiterTerms, TableIvCase};

// ---------------------------------------------------------------- load limiter

/// Eq. 67 for one input, with the Table IV case it started from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoadLimiterReport {
    /// The inputs used.
    pub input: LoadLimiterInput,
    /// Every term of Eq. 67.
    pub terms: LoadLimiterTerms,
    /// The Table IV case the inputs started from, if any.
    pub table_iv_case: Option<TableIvCase>,
}

/// The inputs of Eq. 67 as `sledctl design load-limiter` is given them:
/// a Table IV case to start from, and each value that overrides it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadLimiterGiven {
    /// Table IV case 1 or 2.
    pub case: Option<u8>,
    pub n: Option<f64>,
    pub mu: Option<f64>,
    pub d_in: Option<f64>,
    pub c_in: Option<f64>,
    pub t_in: Option<f64>,
    pub r_in: Option<f64>,
    pub e_psi: Option<f64>,
    pub syp_psi: Option<f64>,
    pub b_in: Option<f64>,
}

impl LoadLimiterGiven {
    /// The Table IV case started from, and the input: each value as given,
    /// else the case's; the error names the first value neither gives (by
    /// its flag).
    pub fn resolve(&self) -> Result<(LoadLimiterInput, Option<TableIvCase>), DesignError> {
        let base = match self.case {
            None => None,
            Some(n) => Some(
                load_limiter::TABLE_IV
                    .into_iter()
                    .find(|c| c.case == n)
                    .ok_or(DesignError::UnknownCase(n))?,
            ),
        };
        let pick = |flag: &'static str, given: Option<f64>, of: fn(&LoadLimiterInput) -> f64| {
            given
                .or(base.map(|b| of(&b.input)))
                .ok_or(DesignError::Missing { flag })
        };
        let input = LoadLimiterInput {
            n: pick("n", self.n, |i| i.n)?,
            mu: pick("mu", self.mu, |i| i.mu)?,
            d_in: pick("d", self.d_in, |i| i.d_in)?,
            c_in: pick("c", self.c_in, |i| i.c_in)?,
            t_in: pick("t", self.t_in, |i| i.t_in)?,
            r_in: pick("r", self.r_in, |i| i.r_in)?,
            e_psi: pick("E", self.e_psi, |i| i.e_psi)?,
            syp_psi: pick("Syp", self.syp_psi, |i| i.syp_psi)?,
            b_in: pick("b", self.b_in, |i| i.b_in)?,
        };
        Ok((input, base))
    }
}

impl LoadLimiterReport {
    /// Computes Eq. 67 for `input` (which may start from `case`).
    pub fn compute(
        input: LoadLimiterInput,
        case: Option<TableIvCase>,
    ) -> Result<Self, DesignError> {
        let terms = load_limiter::load_limiter(&input)
            .map_err(|e| DesignError::within("Eq. 67 load limiter", e))?;
        Ok(LoadLimiterReport {
            input,
            terms,
            table_iv_case: case,
        })
    }

    /// The inputs, every term with its formula, and the comparison with the
    /// Table IV case.
    pub fn text(&self) -> String {
        let mut out = String::new();
        let i = self.input;
        _ = writeln!(out, "Load limiter, Eq. 67 (Chapter 3, Figure 128)");
        _ = writeln!(
            out,
            "  inputs: n = {}, mu = {}, d = {} in, c = {} in, t = {} in, r = {} in, E = {} psi, Syp = {} psi, b = {} in",
            i.n, i.mu, i.d_in, i.c_in, i.t_in, i.r_in, i.e_psi, i.syp_psi, i.b_in
        );
        let t = self.terms;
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
            _ = writeln!(out, "  {name:<50} {:>14} {unit}", significant(value));
        }
        if let Some(case) = self.table_iv_case {
            let changed = if i == case.input {
                ""
            } else {
                " (some inputs changed from the table's)"
            };
            _ = writeln!(
                out,
                "  Table IV case {}: calculated {} lb, measured {} lb; ours {:.0} lb, {:+.1} % of calculated{changed}",
                case.case,
                case.calculated_lb,
                case.measured_lb,
                t.f_ll_lb,
                100.0 * (t.f_ll_lb / case.calculated_lb - 1.0)
            );
        }
        out
    }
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

/// A floor bulge (Eqs. 68–72) for people.
pub fn bulge_text(b: &Bulge) -> String {
    let mut out = String::new();
    _ = writeln!(
        out,
        "Floor bulge (Eqs. 68-72): rise {} in between tie-downs {} in apart",
        b.rise_in, b.span_in
    );
    _ = writeln!(
        out,
        "  delta_B / d                     {:.5}",
        b.rise_over_span
    );
    _ = writeln!(
        out,
        "  psi, Eq. 68 exact               {:.5} rad = {:.2} deg",
        b.psi_exact_rad, b.psi_exact_deg
    );
    _ = writeln!(
        out,
        "  psi, Eq. 70 small angle 4 dB/d  {:.5} rad = {:.2} deg",
        b.psi_small_angle_rad, b.psi_small_angle_deg
    );
    _ = writeln!(
        out,
        "  arc radius rho                  {:.3} in",
        b.arc_radius_in
    );
    out
}

/// Floor warping (Eqs. 73–77) for people.
pub fn warp_text(w: &Warp) -> String {
    let mut out = String::new();
    _ = writeln!(
        out,
        "Floor warping (Eqs. 73-77): K = {} in*lb/rad, beta = {} rad, d = {} in",
        w.rigidity_in_lb_per_rad, w.twist_rad, w.leg_spacing_in
    );
    _ = writeln!(out, "  T = K beta   {:.1} in*lb", w.torque_in_lb);
    _ = writeln!(out, "  F = T / d    {:.1} lb", w.leg_force_lb);
    out
}

// ---------------------------------------------------------------- head impact

/// How the floor's warpage is given: the angle β, or the displacement Δ of
/// one corner out of the plane of the other three (β = Δ/d, Eq. 74).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Warpage {
    /// β, rad.
    AngleRad(f64),
    /// Δ, in.
    CornerIn(f64),
}

/// Eqs. 73–77 for a seat pan of rigidity `k_in_lb_per_rad` on legs `d_in`
/// apart over a floor warped by `warpage`.
pub fn warp_of(k_in_lb_per_rad: f64, warpage: Warpage, d_in: f64) -> Result<Warp, DesignError> {
    let beta_rad = match warpage {
        Warpage::AngleRad(b) => b,
        Warpage::CornerIn(c) => floor::warpage_angle_rad(c, d_in)
            .map_err(|e| DesignError::within("floor warpage angle (Eq. 74)", e))?,
    };
    floor::warp(k_in_lb_per_rad, beta_rad, d_in)
        .map_err(|e| DesignError::within("floor warping (Eqs. 73-77)", e))
}

/// Head semi-axes as the command line gives them,
/// `half-breadth,half-height,depth` (`3in,4.5in,114.3mm`; a plain number in
/// in), checked.
pub fn parse_semi_axes_in(text: &str) -> Result<HeadShape, DesignError> {
    let parts: Vec<&str> = text.split(',').collect();
    let [a, b, c] = parts.as_slice() else {
        return Err(DesignError::Input(format!(
            "\"{text}\": give three lengths half-breadth,half-height,depth (e.g. 3in,4.5in,4.5in)"
        )));
    };
    let length = |t: &str| {
        sled_units::report_units::length_in(t).map_err(|e| DesignError::Input(e.to_string()))
    };
    let shape = HeadShape {
        half_breadth_in: length(a)?,
        half_height_in: length(b)?,
        depth_in: length(c)?,
    };
    shape.validate()?;
    Ok(shape)
}

/// Wraps an error as one step, `what`, of the set-up.
fn within(what: &'static str) -> impl Fn(DesignError) -> DesignError {
    move |e| DesignError::within(what, e)
}

/// The foam of a head impact: a Table VII foam or one given by parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FoamChoice {
    /// Table VII foam 1–5 (3 when `None`).
    TableVii(Option<u32>),
    /// A foam by its parameters.
    Parameters {
        /// S_y, psi.
        yield_stress_psi: f64,
        /// S_b, psi.
        max_stress_psi: f64,
        /// a.
        strain_a: f64,
        /// c.
        strain_c: f64,
        /// b.
        strain_b: f64,
    },
}

/// The tolerance line a pulse is judged against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ToleranceChoice {
    /// One of the report's lines.
    Line(ToleranceLine),
    /// This multiple of the Wayne State curve.
    Factor(f64),
}

/// What a head-impact set-up is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetupRequest {
    /// The foam.
    pub foam: FoamChoice,
    /// The shape of the rise from (c, S_y) to (b, S_b).
    pub rise: RiseShape,
    /// The cushion's thickness, in (not needed for Figures 159/167).
    pub thickness_in: Option<f64>,
    /// Head-mass parameter k.
    pub k: f64,
    /// Head weight, lb.
    pub head_weight_lb: f64,
    /// The contact ellipsoid's semi-axes (default [`HeadShape::DEFAULT`]).
    pub head_semi_axes: Option<HeadShape>,
    /// A spherical head of this radius, in, instead.
    pub head_radius_in: Option<f64>,
    /// The tolerance line.
    pub tolerance: ToleranceChoice,
    /// Strain limit of the design.
    pub strain_limit: f64,
    /// Integration step, s.
    pub step_s: f64,
}

/// A head impact's set-up: the foam, the head, the settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeadImpactSetup {
    /// The foam's stress–strain curve.
    pub foam: FoamCurve,
    /// Its Table VII number, when it is one.
    pub foam_number: Option<u32>,
    /// The cushion's thickness, in.
    pub thickness_in: Option<f64>,
    /// The head.
    pub head: Head,
    /// Step, strain limit and tolerance line.
    pub settings: ImpactSettings,
}

impl HeadImpactSetup {
    /// Builds and checks the set-up; an error names the input.
    pub fn new(r: &SetupRequest) -> Result<Self, DesignError> {
        let (foam, foam_number) = match r.foam {
            FoamChoice::Parameters {
                yield_stress_psi,
                max_stress_psi,
                strain_a,
                strain_c,
                strain_b,
            } => (
                FoamCurve::new(
                    yield_stress_psi,
                    max_stress_psi,
                    strain_a,
                    strain_c,
                    strain_b,
                    r.rise,
                )
                .map_err(within("foam parameters"))?,
                None,
            ),
            FoamChoice::TableVii(number) => {
                let n = number.unwrap_or(3);
                let f = FoamCurve::table_vii(n).map_err(within("--foam"))?;
                (FoamCurve { rise: r.rise, ..f }, Some(n))
            }
        };
        let shape = match (r.head_semi_axes, r.head_radius_in) {
            (Some(s), _) => s,
            (None, Some(radius)) => HeadShape::sphere(radius).map_err(within("--head-radius"))?,
            (None, None) => HeadShape::DEFAULT,
        };
        let head = Head::new(r.head_weight_lb, r.k, shape).map_err(within("head"))?;
        let tolerance = match r.tolerance {
            ToleranceChoice::Factor(f) => {
                ToleranceCurve::with_factor(f).map_err(within("--tolerance-factor"))?
            }
            ToleranceChoice::Line(line) => ToleranceCurve::from_line(line),
        };
        let settings = ImpactSettings {
            step_s: r.step_s,
            strain_limit: r.strain_limit,
            tolerance,
        };
        settings.validate().map_err(within("settings"))?;
        Ok(HeadImpactSetup {
            foam,
            foam_number,
            thickness_in: r.thickness_in,
            head,
            settings,
        })
    }

    /// `foam 3`, or `foam S_y 60 psi` for a foam given by parameters.
    pub fn foam_name(&self) -> String {
        match self.foam_number {
            Some(n) => format!("foam {n}"),
            None => format!("foam S_y {} psi", self.foam.yield_stress_psi),
        }
    }

    /// The cushion of `thickness_in` of this set-up's foam.
    pub fn cushion(&self, thickness_in: f64) -> Result<Cushion, DesignError> {
        Cushion::new(self.foam, thickness_in).map_err(|e| DesignError::within("cushion", e))
    }

    /// The set-up's line at the top of every text.
    fn line(&self) -> String {
        let f = self.foam;
        let h = self.head;
        format!(
            "{}: S_y {} psi, S_b {} psi, a {} c {} b {}, {:?} rise; head {} lb, k {}, semi-axes {}/{}/{} in; \
             tolerance {:.3} x Wayne State; strain limit {}\n",
            self.foam_name(),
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
            self.settings.tolerance.factor,
            self.settings.strain_limit
        )
    }
}

/// One impact simulated: the head at `velocity_in_s` into `cushion`.
#[derive(Debug, Clone, PartialEq)]
pub struct Impact {
    /// The set-up.
    pub setup: HeadImpactSetup,
    /// The cushion struck.
    pub cushion: Cushion,
    /// Initial head velocity relative to the seat back, in/s.
    pub velocity_in_s: f64,
    /// The deceleration history and its summary.
    pub result: ImpactResult,
}

/// [`Impact`] as one document: about 200 of the samples, evenly spaced, and
/// the last.
#[derive(Debug, Serialize)]
pub struct ImpactDoc<'a> {
    /// The set-up.
    pub setup: &'a HeadImpactSetup,
    /// The summary.
    pub summary: ImpactSummary,
    /// About 200 of the samples, evenly spaced, and the last.
    pub samples: Vec<ImpactSample>,
}

impl Impact {
    /// Simulates the impact.
    pub fn simulate(
        setup: &HeadImpactSetup,
        cushion: Cushion,
        velocity_in_s: f64,
    ) -> Result<Self, DesignError> {
        let model = ImpactModel::new(cushion, setup.head)?;
        let result = model
            .simulate(velocity_in_s, &setup.settings)
            .map_err(|e| DesignError::within("head impact", e))?;
        Ok(Impact {
            setup: *setup,
            cushion,
            velocity_in_s,
            result,
        })
    }

    /// The document of `--json`.
    pub fn doc(&self) -> ImpactDoc<'_> {
        let all = &self.result.samples;
        let stride = (all.len() / 200).max(1);
        let mut samples: Vec<_> = all.iter().step_by(stride).copied().collect();
        if let Some(last) = all.last()
            && samples.last() != Some(last)
        {
            samples.push(*last);
        }
        ImpactDoc {
            setup: &self.setup,
            summary: self.result.summary,
            samples,
        }
    }

    /// The set-up and the impact's summary for people.
    pub fn text(&self) -> String {
        let s = self.result.summary;
        let mut out = self.setup.line();
        _ = writeln!(out, "Impact at {} in/s:", self.velocity_in_s);
        _ = writeln!(
            out,
            "  pulse duration        {:.2} ms",
            1e3 * s.pulse_duration_s
        );
        _ = writeln!(out, "  average deceleration  {:.1} G", s.average_decel_g);
        _ = writeln!(out, "  peak deceleration     {:.1} G", s.peak_decel_g);
        _ = writeln!(
            out,
            "  maximum penetration   {:.3} in (strain {:.3}, limit {})",
            s.max_penetration_in, s.max_strain, s.strain_limit
        );
        _ = writeln!(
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
            _ = writeln!(out, "  the maximum strain EXCEEDS the strain limit");
        }
        out
    }
}

/// A cushion's limiting velocity, the impact at it, and a head velocity
/// judged against it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limit {
    /// The set-up.
    pub setup: HeadImpactSetup,
    /// The strain- and tolerance-limit velocities.
    pub limits: LimitingVelocity,
    /// The impact at the limiting velocity.
    pub at_limit: ImpactSummary,
    /// The given head velocity against the limit.
    pub check: Option<CushionCheck>,
    /// The cushion's thickness, in.
    #[serde(skip)]
    pub thickness_in: f64,
}

impl Limit {
    /// Finds the limiting velocity of `cushion`; with `velocity_in_s`, says
    /// whether that velocity exceeds it.
    pub fn compute(
        setup: &HeadImpactSetup,
        cushion: &Cushion,
        velocity_in_s: Option<f64>,
    ) -> Result<Self, DesignError> {
        let limits = head_impact::limiting_velocity(cushion, &setup.head, &setup.settings)
            .map_err(|e| DesignError::within("limiting velocity", e))?;
        let check = match velocity_in_s {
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
        Ok(Limit {
            setup: *setup,
            limits,
            at_limit,
            check,
            thickness_in: cushion.thickness_in,
        })
    }

    /// The limit lines of Figures 157/158 around this cushion, as (thickness
    /// in, velocity in/s): the strain limit's and the tolerance limit's
    /// (which stops where the cushion bottoms out first).
    pub fn lines(&self) -> Result<LimitLines, DesignError> {
        let thicknesses = curves::limit_line_thicknesses_in(self.thickness_in);
        let lines = head_impact::limit_lines(
            &self.setup.foam,
            &self.setup.head,
            &thicknesses,
            &self.setup.settings,
        )?;
        Ok(LimitLines {
            strain: lines
                .iter()
                .map(|p| (p.thickness_in, p.limits.strain_limit_velocity_in_s))
                .collect(),
            tolerance: lines
                .iter()
                .filter_map(|p| {
                    p.limits
                        .tolerance_limit_velocity_in_s
                        .map(|v| (p.thickness_in, v))
                })
                .collect(),
        })
    }

    /// The set-up and the limits for people.
    pub fn text(&self) -> String {
        let limits = self.limits;
        let mut out = self.setup.line();
        _ = writeln!(
            out,
            "Limiting velocity of a {} in cushion:",
            self.thickness_in
        );
        _ = writeln!(
            out,
            "  strain-limit velocity     {:.1} in/s",
            limits.strain_limit_velocity_in_s
        );
        match limits.tolerance_limit_velocity_in_s {
            Some(v) => _ = writeln!(out, "  tolerance-limit velocity  {v:.1} in/s"),
            None => {
                _ = writeln!(
                    out,
                    "  tolerance-limit velocity  not reached before the cushion bottoms out"
                )
            }
        }
        let governing = match limits.governed_by {
            Governing::StrainLimit => "strain limit",
            Governing::Tolerance => "human tolerance",
        };
        _ = writeln!(
            out,
            "  limiting velocity         {:.1} in/s ({governing})",
            limits.limiting_velocity_in_s
        );
        _ = writeln!(
            out,
            "  at the limit: {:.1} G average over {:.2} ms, strain {:.3}",
            self.at_limit.average_decel_g,
            1e3 * self.at_limit.pulse_duration_s,
            self.at_limit.max_strain
        );
        if let Some(c) = self.check {
            _ = writeln!(
                out,
                "  head velocity {:.1} in/s {} the limit (margin {:+.1} in/s)",
                c.head_velocity_in_s,
                if c.exceeds { "EXCEEDS" } else { "is within" },
                c.margin_in_s
            );
        }
        out
    }
}

/// The limit lines of [`Limit::lines`], as (thickness in, velocity in/s).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitLines {
    /// The strain-limit velocity against thickness.
    pub strain: Vec<(f64, f64)>,
    /// The tolerance-limit velocity against thickness.
    pub tolerance: Vec<(f64, f64)>,
}

/// One of the report's design curves, computed, with its plot's labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The set-up.
    pub setup: HeadImpactSetup,
    /// Which curve.
    pub curve: curves::DesignCurve,
    /// Its points and lines.
    pub data: curves::CurveData,
    /// The plot's title.
    pub title: String,
    /// The plot's x axis.
    pub x_label: &'static str,
    /// The plot's y axis.
    pub y_label: &'static str,
}

/// [`Curve`] as one document.
#[derive(Debug, Serialize)]
pub struct CurveDoc<'a> {
    /// The set-up.
    pub setup: &'a HeadImpactSetup,
    /// Which curve.
    pub curve: curves::DesignCurve,
    /// Every point.
    pub points: &'a [CurvePoint],
}

impl Curve {
    /// Computes `curve` for the set-up.
    pub fn compute(
        setup: &HeadImpactSetup,
        curve: curves::DesignCurve,
    ) -> Result<Self, DesignError> {
        let data = curves::design_curve(
            curve,
            &setup.foam,
            setup.foam_number,
            setup.thickness_in,
            &setup.head,
            &setup.settings,
        )?;
        let foam_name = setup.foam_name();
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
                format!(
                    "Fig. 167: dynamic yield stress for an optimum cushion ({foam_name} shape)"
                ),
                "original foam thickness (in)",
                "dynamic yield stress S_y (psi)",
            ),
        };
        Ok(Curve {
            setup: *setup,
            curve,
            data,
            title,
            x_label,
            y_label,
        })
    }

    /// The document of `--json`.
    pub fn doc(&self) -> CurveDoc<'_> {
        CurveDoc {
            setup: &self.setup,
            curve: self.curve,
            points: &self.data.points,
        }
    }

    /// The set-up and the curve's table for people.
    pub fn text(&self) -> String {
        let mut out = self.setup.line();
        _ = writeln!(out, "{}", self.title);
        _ = writeln!(
            out,
            "  {:>4} {:>5} {:>14} {:>16} {:>16}",
            "k", "foam", "thickness (in)", "yield (psi)", "velocity (in/s)"
        );
        for p in &self.data.points {
            let foam = p.foam.map_or("-".to_string(), |f| f.to_string());
            _ = writeln!(
                out,
                "  {:>4} {:>5} {:>14.2} {:>16.1} {:>16.1}",
                p.k, foam, p.thickness_in, p.yield_stress_psi, p.velocity_in_s
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::load_limiter::TABLE_IV;

    fn request() -> SetupRequest {
        SetupRequest {
            foam: FoamChoice::TableVii(None),
            rise: RiseShape::Linear,
            thickness_in: Some(6.0),
            k: 1.5,
            head_weight_lb: 12.3,
            head_semi_axes: None,
            head_radius_in: None,
            tolerance: ToleranceChoice::Line(ToleranceLine::ReportLower),
            strain_limit: 0.8,
            step_s: 5e-6,
        }
    }

    #[test]
    fn load_limiter_inputs_start_from_a_case_and_name_what_is_missing() {
        let (input, case) = LoadLimiterGiven {
            case: Some(2),
            t_in: Some(0.1),
            ..LoadLimiterGiven::default()
        }
        .resolve()
        .unwrap();
        assert_eq!(case, Some(TABLE_IV[1]));
        assert_eq!(input.t_in, 0.1);
        assert_eq!(input.d_in, TABLE_IV[1].input.d_in);
        let e = LoadLimiterGiven {
            n: Some(4.0),
            mu: Some(0.47),
            ..LoadLimiterGiven::default()
        }
        .resolve()
        .unwrap_err();
        assert_eq!(e.to_string(), "--d is required (or start from --case 1|2)");
        let given = LoadLimiterGiven {
            n: Some(1.0),
            mu: Some(0.1),
            d_in: Some(0.3),
            c_in: Some(0.7),
            t_in: Some(0.1),
            r_in: Some(0.5),
            e_psi: Some(1e7),
            syp_psi: Some(3e4),
            b_in: Some(1.0),
            case: None,
        };
        assert_eq!(given.resolve().unwrap().0.b_in, 1.0);
        let e = LoadLimiterGiven {
            case: Some(3),
            ..given
        }
        .resolve()
        .unwrap_err();
        assert_eq!(e, DesignError::UnknownCase(3));
    }

    #[test]
    fn warpage_is_an_angle_or_a_corner_displacement() {
        let by_angle = warp_of(50_000.0, Warpage::AngleRad(0.1), 15.0).unwrap();
        let by_corner = warp_of(50_000.0, Warpage::CornerIn(1.5), 15.0).unwrap();
        assert_eq!(by_angle, by_corner);
        assert!((by_corner.leg_force_lb - 5000.0 / 15.0).abs() < 1e-9);
        let e = warp_of(50_000.0, Warpage::CornerIn(-1.0), 15.0).unwrap_err();
        assert!(
            e.to_string().starts_with("floor warpage angle (Eq. 74): "),
            "{e}"
        );
        let e = warp_of(-1.0, Warpage::AngleRad(0.1), 15.0).unwrap_err();
        assert!(
            e.to_string().starts_with("floor warping (Eqs. 73-77): "),
            "{e}"
        );
    }

    #[test]
    fn semi_axes_need_three_lengths() {
        let s = parse_semi_axes_in("3in,4.5in,114.3mm").unwrap();
        assert_eq!((s.half_breadth_in, s.half_height_in), (3.0, 4.5));
        assert!((s.depth_in - 4.5).abs() < 1e-12);
        let e = parse_semi_axes_in("3in,4in").unwrap_err().to_string();
        assert!(e.contains("give three lengths"), "{e}");
        let e = parse_semi_axes_in("3in,4in,5psi").unwrap_err().to_string();
        assert!(e.contains("expected a length"), "{e}");
        let e = parse_semi_axes_in("3in,0in,4in").unwrap_err().to_string();
        assert!(e.contains("head half-height"), "{e}");
    }

    #[test]
    fn table_iv_case_is_compared_with_the_table() {
        let case = TABLE_IV[0];
        let r = LoadLimiterReport::compute(case.input, Some(case)).unwrap();
        let text = r.text();
        assert!(text.starts_with("Load limiter, Eq. 67"), "{text}");
        assert!(text.contains("Table IV case 1: calculated"), "{text}");
        assert!(!text.contains("some inputs changed"), "{text}");
        let changed = LoadLimiterInput {
            n: case.input.n + 1.0,
            ..case.input
        };
        let r = LoadLimiterReport::compute(changed, Some(case)).unwrap();
        assert!(r.text().contains("(some inputs changed from the table's)"));
    }

    #[test]
    fn small_terms_are_written_with_an_exponent() {
        assert_eq!(significant(0.001_234_5), "1.23450e-3");
        assert_eq!(significant(12.5), "12.500000");
        assert_eq!(significant(0.0), "0.000000");
    }

    #[test]
    fn setup_errors_name_the_input() {
        let bad_foam = SetupRequest {
            foam: FoamChoice::TableVii(Some(9)),
            ..request()
        };
        let e = HeadImpactSetup::new(&bad_foam).unwrap_err().to_string();
        assert!(e.starts_with("--foam: foam 9 is not in Table VII"), "{e}");
        let bad_radius = SetupRequest {
            head_radius_in: Some(-1.0),
            ..request()
        };
        let e = HeadImpactSetup::new(&bad_radius).unwrap_err().to_string();
        assert!(e.starts_with("--head-radius: "), "{e}");
    }

    #[test]
    fn impact_document_keeps_about_200_samples_and_the_last() {
        let setup = HeadImpactSetup::new(&request()).unwrap();
        assert_eq!(setup.foam_name(), "foam 3");
        let impact = Impact::simulate(&setup, setup.cushion(6.0).unwrap(), 347.0).unwrap();
        let doc = impact.doc();
        // A whole stride of len/200 keeps between 200 and 400 of them.
        let kept = doc.samples.len();
        assert!(impact.result.samples.len() > 400, "enough samples to thin");
        assert!((200..=401).contains(&kept), "{kept}");
        assert_eq!(doc.samples.last(), impact.result.samples.last());
        let text = impact.text();
        assert!(text.starts_with("foam 3: S_y "), "{text}");
        assert!(text.contains("Impact at 347 in/s:"), "{text}");
    }

    #[test]
    fn limit_and_curve_texts() {
        let setup = HeadImpactSetup::new(&request()).unwrap();
        let limit = Limit::compute(&setup, &setup.cushion(6.0).unwrap(), Some(2000.0)).unwrap();
        let text = limit.text();
        assert!(
            text.contains("Limiting velocity of a 6 in cushion:"),
            "{text}"
        );
        assert!(text.contains("EXCEEDS the limit"), "{text}");
        let curve = Curve::compute(&setup, curves::DesignCurve::Fig159).unwrap();
        let text = curve.text();
        assert!(text.contains(&curve.title), "{text}");
        assert_eq!(
            text.lines().count(),
            3 + curve.data.points.len(),
            "set-up, title, header, one line a point: {text}"
        );
    }
}
