//! Outputs: one [`Sample`] of every Table I output the model defines, the
//! design variables of Chapter 2 ([`DesignVariables`]), and their maxima with
//! times ([`Peaks`]).
//!
//! Signs: the floor frame's x forward, y up. Accelerations of the masses
//! (ACCX*, ACCY*) are absolute (floor acceleration included), in G;
//! velocities and displacements (X*, XD*, …) are relative to the floor, as
//! Table I says.

use crate::integrate::IntState;
use crate::kin::{DEL, N, T2, TB, TS, XS, YS};
use crate::model::Model;
use crate::params::G_IN_S2;

macro_rules! channels {
    ($( $name:literal [$unit:literal] => |$s:ident| $e:expr ;)*) => {
        /// Names of the time-series channels of a [`Sample`], Table I's codes.
        pub const CHANNELS: &[&str] = &[$($name),*];
        /// Units of [`CHANNELS`], same order.
        pub const UNITS: &[&str] = &[$($unit),*];
        impl Sample {
            /// The channel values in the order of [`CHANNELS`].
            pub fn values(&self) -> Vec<f64> {
                vec![$({ let $s = self; $e }),*]
            }
        }
    };
}

/// Every output of one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// T (s).
    pub t_s: f64,
    /// AX, AY: floor acceleration (G).
    pub ax_g: f64,
    /// See `ax_g`.
    pub ay_g: f64,
    /// ACCXS, ACCX1..8: absolute x-accelerations (G); index 0 is the seat.
    pub accx_g: [f64; 9],
    /// ACCY (seat), ACCY1..8 (G).
    pub accy_g: [f64; 9],
    /// TAC6: total head acceleration (G).
    pub tac6_g: f64,
    /// DEL, DELD, DELDD: belt stretch δ and its rates.
    pub del_in: f64,
    /// See `del_in`.
    pub deld_ips: f64,
    /// See `del_in`.
    pub deldd_ips2: f64,
    /// DX1, DY1: pelvis relative to the seat pan, along and normal to it (in).
    pub dx1_in: f64,
    /// See `dx1_in`.
    pub dy1_in: f64,
    /// PB, PC, PH (lb).
    pub pb_lbf: f64,
    /// See `pb_lbf`.
    pub pc_lbf: f64,
    /// See `pb_lbf`.
    pub ph_lbf: f64,
    /// XMOC: cushion moment on the thigh (lb·in).
    pub xmoc_lbin: f64,
    /// RSX: horizontal floor reaction on the seat (lb, forward +; negative in a crash).
    pub rsx_lbf: f64,
    /// RYF, RYR: vertical reactions on front and rear legs (lb, up +).
    pub ryf_lbf: f64,
    /// See `ryf_lbf`.
    pub ryr_lbf: f64,
    /// R_S^M: moment of the floor reactions about A (lb·in, counter-clockwise).
    pub rsm_lbin: f64,
    /// TH2..TH8 (rad) at indices 2..8.
    pub th_rad: [f64; 9],
    /// THB, THS (rad).
    pub thb_rad: f64,
    /// See `thb_rad`.
    pub ths_rad: f64,
    /// V6: head speed relative to the floor (in/s).
    pub v6_ips: f64,
    /// X1..X8, Y1..Y8 (in), index 0 is the seat C.G.
    pub x_in: [f64; 9],
    /// See `x_in`.
    pub y_in: [f64; 9],
    /// XD1..8, YD1..8 relative velocities (in/s), index 0 the seat C.G.
    pub xd_ips: [f64; 9],
    /// See `xd_ips`.
    pub yd_ips: [f64; 9],
    /// XS, YS: belt anchor A (in).
    pub xs_in: f64,
    /// See `xs_in`.
    pub ys_in: f64,
    /// XDS, YDS (in/s), XDDS, YDDS (in/s², relative).
    pub xds_ips: f64,
    /// See `xds_ips`.
    pub yds_ips: f64,
    /// See `xds_ips`.
    pub xdds_ips2: f64,
    /// See `xds_ips`.
    pub ydds_ips2: f64,
    /// YPPS: front-leg shortening; YPS: rear-leg stretch; and the limiter stroke (in).
    pub ypps_in: f64,
    /// See `ypps_in`.
    pub yps_in: f64,
    /// See `ypps_in`.
    pub stroke_in: f64,
    /// Seat friction coefficient μ_S and foot reactions R_x3, R_y3 (lb).
    pub mu_s: f64,
    /// See `mu_s`.
    pub rx3_lbf: f64,
    /// See `mu_s`.
    pub ry3_lbf: f64,
    /// Muscle moments M23 M24 M45 M56 M57 M78 (lb·in).
    pub muscle_lbin: [f64; 6],
    /// Seat-back moment on the torso (lb·in).
    pub back_lbin: f64,
    /// DT: the current time increment (s).
    pub dt_s: f64,
}

channels! {
    "T" ["s"] => |s| s.t_s;
    "AX" ["G"] => |s| s.ax_g;
    "AY" ["G"] => |s| s.ay_g;
    "TAC6" ["G"] => |s| s.tac6_g;
    "ACCXS" ["G"] => |s| s.accx_g[0];
    "ACCX1" ["G"] => |s| s.accx_g[1];
    "ACCX2" ["G"] => |s| s.accx_g[2];
    "ACCX3" ["G"] => |s| s.accx_g[3];
    "ACCX4" ["G"] => |s| s.accx_g[4];
    "ACCX5" ["G"] => |s| s.accx_g[5];
    "ACCX6" ["G"] => |s| s.accx_g[6];
    "ACCX7" ["G"] => |s| s.accx_g[7];
    "ACCX8" ["G"] => |s| s.accx_g[8];
    "ACCYS" ["G"] => |s| s.accy_g[0];
    "ACCY1" ["G"] => |s| s.accy_g[1];
    "ACCY2" ["G"] => |s| s.accy_g[2];
    "ACCY3" ["G"] => |s| s.accy_g[3];
    "ACCY4" ["G"] => |s| s.accy_g[4];
    "ACCY5" ["G"] => |s| s.accy_g[5];
    "ACCY6" ["G"] => |s| s.accy_g[6];
    "ACCY7" ["G"] => |s| s.accy_g[7];
    "ACCY8" ["G"] => |s| s.accy_g[8];
    "DEL" ["in"] => |s| s.del_in;
    "DELD" ["in/s"] => |s| s.deld_ips;
    "DELDD" ["in/s^2"] => |s| s.deldd_ips2;
    "DX1" ["in"] => |s| s.dx1_in;
    "DY1" ["in"] => |s| s.dy1_in;
    "PB" ["lbf"] => |s| s.pb_lbf;
    "PC" ["lbf"] => |s| s.pc_lbf;
    "PH" ["lbf"] => |s| s.ph_lbf;
    "XMOC" ["lbf*in"] => |s| s.xmoc_lbin;
    "RSX" ["lbf"] => |s| s.rsx_lbf;
    "RYF" ["lbf"] => |s| s.ryf_lbf;
    "RYR" ["lbf"] => |s| s.ryr_lbf;
    "RSM" ["lbf*in"] => |s| s.rsm_lbin;
    "TH2" ["rad"] => |s| s.th_rad[2];
    "TH3" ["rad"] => |s| s.th_rad[3];
    "TH4" ["rad"] => |s| s.th_rad[4];
    "TH5" ["rad"] => |s| s.th_rad[5];
    "TH6" ["rad"] => |s| s.th_rad[6];
    "TH7" ["rad"] => |s| s.th_rad[7];
    "TH8" ["rad"] => |s| s.th_rad[8];
    "THB" ["rad"] => |s| s.thb_rad;
    "THS" ["rad"] => |s| s.ths_rad;
    "V6" ["in/s"] => |s| s.v6_ips;
    "X1" ["in"] => |s| s.x_in[1];
    "X2" ["in"] => |s| s.x_in[2];
    "X3" ["in"] => |s| s.x_in[3];
    "X4" ["in"] => |s| s.x_in[4];
    "X5" ["in"] => |s| s.x_in[5];
    "X6" ["in"] => |s| s.x_in[6];
    "X7" ["in"] => |s| s.x_in[7];
    "X8" ["in"] => |s| s.x_in[8];
    "Y1" ["in"] => |s| s.y_in[1];
    "Y2" ["in"] => |s| s.y_in[2];
    "Y3" ["in"] => |s| s.y_in[3];
    "Y4" ["in"] => |s| s.y_in[4];
    "Y5" ["in"] => |s| s.y_in[5];
    "Y6" ["in"] => |s| s.y_in[6];
    "Y7" ["in"] => |s| s.y_in[7];
    "Y8" ["in"] => |s| s.y_in[8];
    "XD1" ["in/s"] => |s| s.xd_ips[1];
    "XD2" ["in/s"] => |s| s.xd_ips[2];
    "XD3" ["in/s"] => |s| s.xd_ips[3];
    "XD4" ["in/s"] => |s| s.xd_ips[4];
    "XD5" ["in/s"] => |s| s.xd_ips[5];
    "XD6" ["in/s"] => |s| s.xd_ips[6];
    "XD7" ["in/s"] => |s| s.xd_ips[7];
    "XD8" ["in/s"] => |s| s.xd_ips[8];
    "YD1" ["in/s"] => |s| s.yd_ips[1];
    "YD2" ["in/s"] => |s| s.yd_ips[2];
    "YD3" ["in/s"] => |s| s.yd_ips[3];
    "YD4" ["in/s"] => |s| s.yd_ips[4];
    "YD5" ["in/s"] => |s| s.yd_ips[5];
    "YD6" ["in/s"] => |s| s.yd_ips[6];
    "YD7" ["in/s"] => |s| s.yd_ips[7];
    "YD8" ["in/s"] => |s| s.yd_ips[8];
    "XS" ["in"] => |s| s.xs_in;
    "YS" ["in"] => |s| s.ys_in;
    "XDS" ["in/s"] => |s| s.xds_ips;
    "YDS" ["in/s"] => |s| s.yds_ips;
    "XDDS" ["in/s^2"] => |s| s.xdds_ips2;
    "YDDS" ["in/s^2"] => |s| s.ydds_ips2;
    "YPPS" ["in"] => |s| s.ypps_in;
    "YPS" ["in"] => |s| s.yps_in;
    "STROKE" ["in"] => |s| s.stroke_in;
    "MUS" ["1"] => |s| s.mu_s;
    "RX3" ["lbf"] => |s| s.rx3_lbf;
    "RY3" ["lbf"] => |s| s.ry3_lbf;
    "M23" ["lbf*in"] => |s| s.muscle_lbin[0];
    "M24" ["lbf*in"] => |s| s.muscle_lbin[1];
    "M45" ["lbf*in"] => |s| s.muscle_lbin[2];
    "M56" ["lbf*in"] => |s| s.muscle_lbin[3];
    "M57" ["lbf*in"] => |s| s.muscle_lbin[4];
    "M78" ["lbf*in"] => |s| s.muscle_lbin[5];
    "MBACK" ["lbf*in"] => |s| s.back_lbin;
    "DT" ["s"] => |s| s.dt_s;
}

impl Sample {
    /// Builds the outputs of the integrator's current state.
    pub fn from_state(model: &Model, st: &IntState) -> Sample {
        let e = &st.eval;
        let f = &e.forces;
        let q = &st.q;
        let qd = &st.qd;
        let acc = e.kin.accelerations(&e.qdd);
        let mut s = Sample {
            t_s: st.t,
            ax_g: e.accel.ax / G_IN_S2,
            ay_g: e.accel.ay / G_IN_S2,
            ..Sample::default()
        };
        for i in 0..9 {
            s.accx_g[i] = (e.accel.ax + acc[i][0]) / G_IN_S2;
            s.accy_g[i] = (e.accel.ay + acc[i][1]) / G_IN_S2;
            s.x_in[i] = e.kin.pos[i][0];
            s.y_in[i] = e.kin.pos[i][1];
            s.xd_ips[i] = e.kin.vel[i][0];
            s.yd_ips[i] = e.kin.vel[i][1];
        }
        s.tac6_g = s.accx_g[6].hypot(s.accy_g[6]);
        s.del_in = q[DEL];
        s.deld_ips = qd[DEL];
        s.deldd_ips2 = e.qdd[DEL];
        let q0 = model.q0();
        let along0 = model.geom().lb * (q0[TB] + q0[TS]).cos();
        let h0 = model.geom().lb * (q0[TB] + q0[TS]).sin();
        s.dx1_in = f.pelvis_along - along0;
        s.dy1_in = f.pelvis_height - h0;
        s.pb_lbf = f.pb;
        s.pc_lbf = f.pc;
        s.ph_lbf = f.ph;
        s.xmoc_lbin = f.mc;
        s.rsx_lbf = f.rsx();
        s.ryf_lbf = f.ryf();
        s.ryr_lbf = f.ryr();
        s.rsm_lbin = f.rsm;
        for i in 2..=8 {
            s.th_rad[i] = q[T2 + i - 2];
        }
        s.thb_rad = q[TB];
        s.ths_rad = q[TS];
        s.v6_ips = e.kin.vel[6][0].hypot(e.kin.vel[6][1]);
        s.xs_in = q[XS];
        s.ys_in = q[YS];
        s.xds_ips = qd[XS];
        s.yds_ips = qd[YS];
        s.xdds_ips2 = e.qdd[XS];
        s.ydds_ips2 = e.qdd[YS];
        s.stroke_in = f.seat_def[0];
        s.ypps_in = f.seat_def[1];
        s.yps_in = f.seat_def[2];
        s.mu_s = f.mu_s;
        s.rx3_lbf = f.foot.rx;
        s.ry3_lbf = f.foot.ry;
        s.muscle_lbin = f.muscle;
        s.back_lbin = f.back;
        s.dt_s = st.dt_last_s;
        let _ = N;
        s
    }

    /// The design variables of Chapter 2 at this instant.
    pub fn design(&self) -> DesignVariables {
        DesignVariables {
            seat_displacement_in: self.xs_in,
            belt_load_lbf: self.pb_lbf,
            front_leg_vertical_lbf: self.ryf_lbf,
            rear_leg_vertical_lbf: self.ryr_lbf,
            horizontal_seat_lbf: -self.rsx_lbf,
            pelvis_displacement_in: self.dx1_in,
            pelvis_decel_g: -self.accx_g[1],
            head_velocity_ips: self.v6_ips,
            harness_load_lbf: self.ph_lbf,
            belt_stretch_in: self.del_in,
        }
    }
}

/// The eight design variables of Chapter 2 plus harness load and belt stretch.
///
/// Signs: seat and pelvis displacement forward positive; leg reactions up
/// positive (the rear legs are in tension, negative, in a forward crash);
/// horizontal seat load positive when the floor holds the seat back;
/// pelvic deceleration positive when the pelvis decelerates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DesignVariables {
    /// Seat displacement relative to the floor, fore–aft (in).
    pub seat_displacement_in: f64,
    /// Seat-belt load (lb).
    pub belt_load_lbf: f64,
    /// Vertical reaction on the front legs (lb).
    pub front_leg_vertical_lbf: f64,
    /// Vertical reaction on the rear legs (lb).
    pub rear_leg_vertical_lbf: f64,
    /// Horizontal force on the seat legs (lb).
    pub horizontal_seat_lbf: f64,
    /// Pelvic displacement relative to the seat (in).
    pub pelvis_displacement_in: f64,
    /// Longitudinal pelvic deceleration (G).
    pub pelvis_decel_g: f64,
    /// Head speed relative to the floor (in/s).
    pub head_velocity_ips: f64,
    /// Shoulder-harness load (lb).
    pub harness_load_lbf: f64,
    /// Belt stretch δ (in).
    pub belt_stretch_in: f64,
}

/// One design variable as files and people name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Variable {
    /// Field name with its unit suffix (`belt_load_lbf`), as in CSV and JSON.
    pub name: &'static str,
    /// Plain words (`seat belt load`), for tables and plot titles.
    pub words: &'static str,
    /// The report's figure-caption words (`Seat Belt Load`).
    pub caption: &'static str,
    /// The report's unit (`in`, `lb`, `G`, `in/s`).
    pub unit: &'static str,
}

impl Variable {
    /// A value of this variable with its unit, as many decimals as the unit
    /// deserves ([`format_value`]).
    pub fn format(&self, value: f64) -> String {
        format_value(value, self.unit)
    }

    /// Axis label: words and unit (`seat belt load (lb)`).
    pub fn axis_label(&self) -> String {
        format!("{} ({})", self.words, self.unit)
    }
}

/// A value with its unit and as many decimals as the unit deserves: two for
/// inches, one for G, none for pounds, in/s and the rest.
pub fn format_value(value: f64, unit: &str) -> String {
    match unit {
        "in" => format!("{value:.2} {unit}"),
        "G" => format!("{value:.1} {unit}"),
        _ => format!("{value:.0} {unit}"),
    }
}

/// Names of `table`, in its order (for [`DesignVariables::NAMES`]).
const fn names_of(table: &[Variable; 10]) -> [&'static str; 10] {
    let mut out = [""; 10];
    let mut i = 0;
    while i < 10 {
        out[i] = table[i].name;
        i += 1;
    }
    out
}

impl DesignVariables {
    /// The design variables in the report's order, then harness load and
    /// belt stretch: the one table of their names, words and units.
    pub const TABLE: [Variable; 10] = [
        Variable {
            name: "seat_displacement_in",
            words: "seat displacement",
            caption: "Seat Displacement",
            unit: "in",
        },
        Variable {
            name: "belt_load_lbf",
            words: "seat belt load",
            caption: "Seat Belt Load",
            unit: "lb",
        },
        Variable {
            name: "front_leg_vertical_lbf",
            words: "front-leg vertical reaction",
            caption: "Vertical Reaction on Front Seat Legs",
            unit: "lb",
        },
        Variable {
            name: "rear_leg_vertical_lbf",
            words: "rear-leg vertical reaction",
            caption: "Vertical Reaction on Rear Seat Legs",
            unit: "lb",
        },
        Variable {
            name: "horizontal_seat_lbf",
            words: "horizontal seat reaction",
            caption: "Horizontal Reaction on Seat Legs",
            unit: "lb",
        },
        Variable {
            name: "pelvis_displacement_in",
            words: "pelvic displacement w.r.t. seat",
            caption: "Longitudinal Pelvic Displacement With Respect to Seat",
            unit: "in",
        },
        Variable {
            name: "pelvis_decel_g",
            words: "pelvic deceleration",
            caption: "Longitudinal Pelvic Deceleration",
            unit: "G",
        },
        Variable {
            name: "head_velocity_ips",
            words: "head velocity",
            caption: "Head Velocity",
            unit: "in/s",
        },
        Variable {
            name: "harness_load_lbf",
            words: "shoulder-harness load",
            caption: "Shoulder Harness Load",
            unit: "lb",
        },
        Variable {
            name: "belt_stretch_in",
            words: "seat belt stretch",
            caption: "Seat Belt Stretch",
            unit: "in",
        },
    ];

    /// Names (with units), in the report's order, then harness and belt
    /// stretch: [`DesignVariables::TABLE`]'s names.
    pub const NAMES: [&'static str; 10] = names_of(&DesignVariables::TABLE);

    /// Each variable's signal name and unit as records and channel files
    /// write them (`belt_load`, `lbf`): its name without the unit suffix,
    /// and the unit the suffix stands for (`ips` is `in/s`). The one source
    /// of the host's lockstep signals, the report's, the plan's peak checks
    /// and the mock rig's simulated channels.
    pub fn signals() -> [(&'static str, &'static str); 10] {
        let mut out = [("", ""); 10];
        for (slot, name) in out.iter_mut().zip(DesignVariables::NAMES) {
            let (base, suffix) = name.rsplit_once('_').unwrap_or((name, "1"));
            let unit = match suffix {
                "ips" => "in/s",
                other => other,
            };
            *slot = (base, unit);
        }
        out
    }

    /// The unit of the signal `name` (`belt_load` → `lbf`), if it is one of
    /// [`DesignVariables::signals`].
    pub fn signal_unit(name: &str) -> Option<&'static str> {
        DesignVariables::signals()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, u)| u)
    }

    /// Values in the order of [`DesignVariables::NAMES`].
    pub fn values(&self) -> [f64; 10] {
        [
            self.seat_displacement_in,
            self.belt_load_lbf,
            self.front_leg_vertical_lbf,
            self.rear_leg_vertical_lbf,
            self.horizontal_seat_lbf,
            self.pelvis_displacement_in,
            self.pelvis_decel_g,
            self.head_velocity_ips,
            self.harness_load_lbf,
            self.belt_stretch_in,
        ]
    }

    /// Looks a design variable up by name, with or without its unit suffix
    /// (`"belt_load"` or `"belt_load_lbf"`).
    pub fn index_of(name: &str) -> Option<usize> {
        DesignVariables::NAMES
            .iter()
            .position(|n| *n == name || n.rsplit_once('_').is_some_and(|(stem, _)| stem == name))
    }
}

/// A maximum: the value of largest magnitude (sign kept) and when it occurred.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Peak {
    /// Value (signed).
    pub value: f64,
    /// Time (s).
    pub t_s: f64,
}

impl Peak {
    fn update(&mut self, v: f64, t: f64) {
        if v.abs() > self.value.abs() {
            self.value = v;
            self.t_s = t;
        }
    }
}

/// Maxima over a run, tracked at every accepted step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Peaks {
    /// One per [`DesignVariables::NAMES`].
    pub design: [Peak; 10],
    /// PCM: cushion load (lb).
    pub cushion_lbf: Peak,
    /// Maximum cushion moment XMOC (lb·in).
    pub cushion_moment_lbin: Peak,
    /// Total head acceleration TAC6 (G).
    pub tac6_g: Peak,
}

impl Peaks {
    /// Folds one sample in.
    pub fn update(&mut self, s: &Sample) {
        let d = s.design().values();
        for (p, v) in self.design.iter_mut().zip(d) {
            p.update(v, s.t_s);
        }
        self.cushion_lbf.update(s.pc_lbf, s.t_s);
        self.cushion_moment_lbin.update(s.xmoc_lbin, s.t_s);
        self.tac6_g.update(s.tac6_g, s.t_s);
    }

    /// Folds in the integrator's current state without building a full
    /// [`Sample`] (the per-step path: only the peaked quantities).
    pub fn update_state(&mut self, model: &Model, st: &IntState) {
        let e = &st.eval;
        let f = &e.forces;
        let kin = &e.kin;
        // Absolute accelerations of the pelvis and the head only.
        let point_acc = |p: usize| -> [f64; 2] {
            let mut a = kin.bias[p];
            let cols = crate::kin::POINT_COLS[p];
            for (j, dj) in kin.d.iter().enumerate() {
                if cols & (1 << j) != 0 {
                    a[0] += dj[0] * e.qdd[j];
                    a[1] += dj[1] * e.qdd[j];
                }
            }
            a
        };
        let a1 = point_acc(1);
        let a6 = point_acc(6);
        let q0 = model.q0();
        let along0 = model.geom().lb * (q0[TB] + q0[TS]).cos();
        let t = st.t;
        let d = [
            st.q[XS],
            f.pb,
            f.ryf(),
            f.ryr(),
            f.seat[0],
            f.pelvis_along - along0,
            -(e.accel.ax + a1[0]) / G_IN_S2,
            kin.vel[6][0].hypot(kin.vel[6][1]),
            f.ph,
            st.q[DEL],
        ];
        for (p, v) in self.design.iter_mut().zip(d) {
            p.update(v, t);
        }
        self.cushion_lbf.update(f.pc, t);
        self.cushion_moment_lbin.update(f.mc, t);
        let tac6 = ((e.accel.ax + a6[0]) / G_IN_S2).hypot((e.accel.ay + a6[1]) / G_IN_S2);
        self.tac6_g.update(tac6, t);
    }

    /// The peak of a design variable by name (with or without unit suffix).
    pub fn get(&self, name: &str) -> Option<Peak> {
        DesignVariables::index_of(name).map(|i| self.design[i])
    }

    /// (name, peak) for every design variable.
    pub fn named(&self) -> impl Iterator<Item = (&'static str, Peak)> + '_ {
        DesignVariables::NAMES
            .iter()
            .copied()
            .zip(self.design.iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channel_tables_line_up() {
        assert_eq!(CHANNELS.len(), UNITS.len());
        assert_eq!(Sample::default().values().len(), CHANNELS.len());
        let mut seen = std::collections::BTreeSet::new();
        for c in CHANNELS {
            assert!(seen.insert(*c), "duplicate channel {c}");
        }
    }

    #[test]
    fn the_design_table_names_the_fields_in_order() {
        // Each name's unit suffix agrees with its unit, and the names are
        // those of the struct's fields in the order of `values`.
        let suffix_unit = |n: &str| match n.rsplit_once('_').map(|(_, u)| u) {
            Some("in") => "in",
            Some("lbf") => "lb",
            Some("g") => "G",
            Some("ips") => "in/s",
            _ => "?",
        };
        for v in DesignVariables::TABLE {
            assert_eq!(suffix_unit(v.name), v.unit, "{}", v.name);
        }
        let d = DesignVariables {
            belt_load_lbf: 1.0,
            ..DesignVariables::default()
        };
        assert_eq!(
            d.values()[DesignVariables::index_of("belt_load_lbf").unwrap()],
            1.0
        );
        assert_eq!(DesignVariables::NAMES[9], "belt_stretch_in");
        assert_eq!(DesignVariables::TABLE[1].format(5660.4), "5660 lb");
        assert_eq!(DesignVariables::TABLE[0].format(1.234), "1.23 in");
        assert_eq!(DesignVariables::TABLE[6].format(31.26), "31.3 G");
    }

    #[test]
    fn design_names_resolve_with_and_without_units() {
        assert_eq!(DesignVariables::index_of("belt_load"), Some(1));
        assert_eq!(DesignVariables::index_of("belt_load_lbf"), Some(1));
        assert_eq!(DesignVariables::index_of("pelvis_decel"), Some(6));
        assert_eq!(DesignVariables::index_of("head_velocity"), Some(7));
        assert_eq!(DesignVariables::index_of("nope"), None);
    }
}
