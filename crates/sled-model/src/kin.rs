//! Kinematics of the twelve-coordinate model: positions, velocities and
//! velocity-product ("bias") accelerations of the seat C.G. and the eight
//! masses, the derivative vectors ∂r/∂q_j, and the mass matrix.
//!
//! Every position is a tree of rotating links hung from the belt anchor A =
//! (x_S, y_S), so a point depends on a column q_j through one 2-vector d_j
//! that is the same for every point below that link. Hence
//! `M_jk = m(j,k) · d_j·d_k` with m(j,k) the constant mass shared by the
//! subtrees of j and k, and the generalized force of point forces is
//! `Q_j = d_j · Σ_{p below j} F_p`. The derivation is in `docs/model.md`.

mod chol_unrolled;

/// Number of generalized coordinates.
pub const N: usize = 12;

/// θ_S: seat pitch, clockwise (front down) positive.
pub const TS: usize = 0;
/// x_S: belt anchor A, forward.
pub const XS: usize = 1;
/// y_S: belt anchor A, up.
pub const YS: usize = 2;
/// δ: stretch of the mathematical belt.
pub const DEL: usize = 3;
/// θ_B: belt angle above the floor's horizontal (absolute).
pub const TB: usize = 4;
/// θ_2: thigh below horizontal.
pub const T2: usize = 5;
/// θ_3: lower leg below horizontal.
pub const T3: usize = 6;
/// θ_4: pelvis → chest base, forward of vertical.
pub const T4: usize = 7;
/// θ_5: chest base → shoulders, forward of vertical.
pub const T5: usize = 8;
/// θ_6: neck → head, forward of vertical.
pub const T6: usize = 9;
/// θ_7: upper arm, forward of the hanging vertical.
pub const T7: usize = 10;
/// θ_8: forearm, forward of the hanging vertical.
pub const T8: usize = 11;

/// Number of points: the seat C.G. (index 0) and masses 1…8.
pub const NP: usize = 9;

/// Which columns each point depends on (bit j = column j).
pub const POINT_COLS: [u16; NP] = {
    let seat = (1 << TS) | (1 << XS) | (1 << YS);
    let m1 = (1 << XS) | (1 << YS) | (1 << DEL) | (1 << TB);
    let m2 = m1 | (1 << T2);
    let m3 = m2 | (1 << T3);
    let m4 = m1 | (1 << T4);
    let m5 = m4 | (1 << T5);
    let m6 = m5 | (1 << T6);
    let m7 = m5 | (1 << T7);
    let m8 = m7 | (1 << T8);
    [seat, m1, m2, m3, m4, m5, m6, m7, m8]
};

/// Geometry constants the kinematics needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geom {
    /// L_B (in).
    pub lb: f64,
    /// L_2…L_8 at indices 2…8 (in).
    pub l: [f64; 9],
    /// c_1, c_2 (in).
    pub c1: f64,
    /// See `c1`.
    pub c2: f64,
}

/// Positions, velocities, bias accelerations and derivative vectors at one state.
#[derive(Debug, Clone, Copy)]
pub struct Kin {
    /// ∂r/∂q_j for every point that depends on q_j.
    pub d: [[f64; 2]; N],
    /// Positions (in), floor frame.
    pub pos: [[f64; 2]; NP],
    /// Velocities relative to the floor (in/s).
    pub vel: [[f64; 2]; NP],
    /// The part of each point's acceleration that does not depend on q̈ (J̇ q̇).
    pub bias: [[f64; 2]; NP],
    /// (sin, cos) of θ_S and of θ_B, for the force elements.
    pub trig_s: (f64, f64),
    /// See `trig_s`.
    pub trig_b: (f64, f64),
}

#[inline]
fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
fn axpy(a: [f64; 2], s: f64, b: [f64; 2]) -> [f64; 2] {
    [a[0] + s * b[0], a[1] + s * b[1]]
}
/// Dot product of two 2-vectors.
#[inline]
pub fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl Kin {
    /// Evaluates the kinematics at (q, q̇).
    pub fn new(g: &Geom, q: &[f64; N], qd: &[f64; N]) -> Kin {
        let mut d = [[0.0; 2]; N];
        let mut pos = [[0.0; 2]; NP];
        let mut vel = [[0.0; 2]; NP];
        let mut bias = [[0.0; 2]; NP];

        let a = [q[XS], q[YS]];
        let va = [qd[XS], qd[YS]];
        d[XS] = [1.0, 0.0];
        d[YS] = [0.0, 1.0];

        // Seat C.G.: A + R(θ_S)(c1, c2), R clockwise.
        let (s, c) = q[TS].sin_cos();
        let uc = [g.c1 * c + g.c2 * s, -g.c1 * s + g.c2 * c];
        d[TS] = [-g.c1 * s + g.c2 * c, -g.c1 * c - g.c2 * s];
        pos[0] = add(a, uc);
        vel[0] = axpy(va, qd[TS], d[TS]);
        bias[0] = [-qd[TS] * qd[TS] * uc[0], -qd[TS] * qd[TS] * uc[1]];

        // Pelvis m1 = A + (L_B + δ)(cos θ_B, sin θ_B).
        let r = g.lb + q[DEL];
        let rd = qd[DEL];
        let (sb, cb) = q[TB].sin_cos();
        let w = qd[TB];
        d[DEL] = [cb, sb];
        d[TB] = [-r * sb, r * cb];
        pos[1] = [a[0] + r * cb, a[1] + r * sb];
        vel[1] = [va[0] + rd * cb - r * w * sb, va[1] + rd * sb + r * w * cb];
        bias[1] = [
            -2.0 * rd * w * sb - r * w * w * cb,
            2.0 * rd * w * cb - r * w * w * sb,
        ];

        // Links: (column, parent point, child point, link vector form).
        // Forms: 0 = L(cos, −sin) legs; 1 = L(sin, cos) torso/head; 2 = L(sin, −cos) arms.
        const LINKS: [(usize, usize, usize, u8, usize); 7] = [
            (T2, 1, 2, 0, 2),
            (T3, 2, 3, 0, 3),
            (T4, 1, 4, 1, 4),
            (T5, 4, 5, 1, 5),
            (T6, 5, 6, 1, 6),
            (T7, 5, 7, 2, 7),
            (T8, 7, 8, 2, 8),
        ];
        for &(j, parent, child, form, li) in &LINKS {
            let l = g.l[li];
            let (s, c) = q[j].sin_cos();
            let (u, dj) = match form {
                0 => ([l * c, -l * s], [-l * s, -l * c]),
                1 => ([l * s, l * c], [l * c, -l * s]),
                _ => ([l * s, -l * c], [l * c, l * s]),
            };
            d[j] = dj;
            pos[child] = add(pos[parent], u);
            vel[child] = axpy(vel[parent], qd[j], dj);
            let w2 = qd[j] * qd[j];
            bias[child] = [bias[parent][0] - w2 * u[0], bias[parent][1] - w2 * u[1]];
        }
        Kin {
            d,
            pos,
            vel,
            bias,
            trig_s: (s, c),
            trig_b: (sb, cb),
        }
    }

    /// Acceleration of every point relative to the floor for given q̈.
    pub fn accelerations(&self, qdd: &[f64; N]) -> [[f64; 2]; NP] {
        let mut acc = self.bias;
        for (p, a) in acc.iter_mut().enumerate() {
            let cols = POINT_COLS[p];
            for (j, dj) in self.d.iter().enumerate() {
                if cols & (1 << j) != 0 {
                    a[0] += dj[0] * qdd[j];
                    a[1] += dj[1] * qdd[j];
                }
            }
        }
        acc
    }
}

/// The constant subtree-mass table m(j,k) = Σ m_p over points depending on
/// both q_j and q_k.
pub fn mass_table(masses: &[f64; NP]) -> [[f64; N]; N] {
    let mut t = [[0.0; N]; N];
    for (p, m) in masses.iter().enumerate() {
        let cols = POINT_COLS[p];
        for (j, row) in t.iter_mut().enumerate() {
            if cols & (1 << j) == 0 {
                continue;
            }
            for (k, cell) in row.iter_mut().enumerate() {
                if cols & (1 << k) != 0 {
                    *cell += m;
                }
            }
        }
    }
    t
}

/// For each column, the points that depend on it (bit p = point p).
pub const COL_POINTS: [u16; N] = {
    let mut out = [0u16; N];
    let mut p = 0;
    while p < NP {
        let mut j = 0;
        while j < N {
            if POINT_COLS[p] & (1 << j) != 0 {
                out[j] |= 1 << p;
            }
            j += 1;
        }
        p += 1;
    }
    out
};

/// Mass matrix M(q) = Σ m_p J_pᵀ J_p + I_S e_θS e_θSᵀ, row-major.
pub fn mass_matrix(table: &[[f64; N]; N], i_s: f64, kin: &Kin) -> [[f64; N]; N] {
    let mut m = [[0.0; N]; N];
    for j in 0..N {
        for k in j..N {
            let t = table[j][k];
            if t != 0.0 {
                let v = t * dot(kin.d[j], kin.d[k]);
                m[j][k] = v;
                m[k][j] = v;
            }
        }
    }
    m[TS][TS] += i_s;
    m
}

/// Generalized forces of point forces: Q_j = d_j · Σ_{p below j} F_p,
/// with the subtree sums accumulated from the hands and feet inwards.
pub fn point_forces_to_q(kin: &Kin, f: &[[f64; 2]; NP], q: &mut [f64; N]) {
    let s8 = f[8];
    let s7 = add(f[7], s8);
    let s6 = f[6];
    let s5 = add(add(f[5], s6), s7);
    let s4 = add(f[4], s5);
    let s3 = f[3];
    let s2 = add(f[2], s3);
    let s1 = add(add(f[1], s2), s4);
    let all = add(s1, f[0]);
    let sums: [[f64; 2]; N] = [f[0], all, all, s1, s1, s2, s3, s4, s5, s6, s7, s8];
    for j in 0..N {
        q[j] += dot(kin.d[j], sums[j]);
    }
}

/// Elimination order of the factorization: hands, head, chest, legs, belt,
/// then the seat's θ_S, x_S, y_S last. Leaves before their parents means no
/// fill-in (the tree structure), and the seat last makes the seat block of
/// M⁻¹ a 3×3 computation (see [`Chol::seat_block_inverse`]).
pub const ORDER: [usize; N] = [T8, T7, T6, T5, T4, T3, T2, TB, DEL, TS, XS, YS];

/// For each row of the factor (in [`ORDER`]), the columns left of the
/// diagonal that are structurally non-zero: the rows' couplings in the mass
/// matrix, which the tree order keeps free of fill-in (checked against
/// [`mass_table`] in the tests).
pub const ROW_PATTERN: [&[usize]; N] = [
    &[],                                 // θ8
    &[0],                                // θ7
    &[],                                 // θ6
    &[0, 1, 2],                          // θ5
    &[0, 1, 2, 3],                       // θ4
    &[],                                 // θ3
    &[5],                                // θ2
    &[0, 1, 2, 3, 4, 5, 6],              // θ_B
    &[0, 1, 2, 3, 4, 5, 6, 7],           // δ
    &[],                                 // θ_S
    &[0, 1, 2, 3, 4, 5, 6, 7, 8, 9],     // x_S
    &[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10], // y_S
];

/// Cholesky factor of the mass matrix, hand-written for the fixed 12×12
/// case in the tree order [`ORDER`]; `tests/dynamics.rs` checks it against
/// nalgebra's factorization.
#[derive(Debug, Clone, Copy)]
pub struct Chol {
    /// Lower-triangular factor of P M Pᵀ.
    l: [[f64; N]; N],
    /// 1 / diagonal of `l` (divisions are the slow part of a 12×12 factor).
    inv: [f64; N],
}

/// [`ROW_PATTERN`] as ranges: row i's structural non-zeros left of the
/// diagonal are exactly the columns `ROW_SPAN[i].0..ROW_SPAN[i].1` (empty
/// where start = end), so the factor and the solves run over contiguous
/// slices without an index list (checked against [`ROW_PATTERN`] in the tests).
pub const ROW_SPAN: [(usize, usize); N] = [
    (0, 0),
    (0, 1),
    (2, 2),
    (0, 3),
    (0, 4),
    (5, 5),
    (5, 6),
    (0, 7),
    (0, 8),
    (9, 9),
    (0, 10),
    (0, 11),
];

/// Σ a_k b_k in ascending k (the order the factor has always summed in, so
/// the results do not move with the storage).
#[cfg(test)]
#[inline(always)]
fn sub_dot(mut s: f64, a: &[f64], b: &[f64]) -> f64 {
    for (x, y) in a.iter().zip(b) {
        s -= x * y;
    }
    s
}

impl Chol {
    /// Factors a symmetric positive-definite matrix; `None` if it is not.
    /// Only the structurally non-zero entries of the factor are computed
    /// (the tree order has no fill-in: [`ROW_PATTERN`], as [`ROW_SPAN`]).
    pub fn new(a: &[[f64; N]; N]) -> Option<Chol> {
        let mut out = Chol::placeholder();
        out.refactor(a).then_some(out)
    }

    /// Factors `a` into `self` (no copy of the factor); false if `a` is not
    /// positive definite (then `self` holds garbage). Straight-line code
    /// generated from [`ROW_SPAN`] (`chol_unrolled.rs`); it computes exactly
    /// what `Chol::refactor_loops` (tests) does.
    pub fn refactor(&mut self, a: &[[f64; N]; N]) -> bool {
        chol_unrolled::factor(a, &mut self.l, &mut self.inv)
    }

    /// The factor as loops over [`ROW_SPAN`]: the reference the generated
    /// code is tested against.
    #[cfg(test)]
    fn refactor_loops(&mut self, a: &[[f64; N]; N]) -> bool {
        let inv = &mut self.inv;
        for i in 0..N {
            let ai = ORDER[i];
            let (lo, hi) = ROW_SPAN[i];
            let (done, rest) = self.l.split_at_mut(i);
            let li = &mut rest[0];
            for j in lo..hi {
                // l[i][j] = (a_ij − Σ_k l[i][k] l[j][k]) / l[j][j] over the
                // columns in both patterns (row i is zero left of lo).
                let k0 = lo.max(ROW_SPAN[j].0);
                let s = sub_dot(a[ai][ORDER[j]], &li[k0..j], &done[j][k0..j]);
                li[j] = s * inv[j];
            }
            let d = sub_dot(a[ai][ai], &li[lo..hi], &li[lo..hi]);
            if d.is_nan() || d <= 0.0 {
                return false;
            }
            li[i] = d.sqrt();
            inv[i] = 1.0 / li[i];
        }
        true
    }

    /// A factor of nothing (zeros), a placeholder to be overwritten.
    pub(crate) fn placeholder() -> Chol {
        Chol {
            l: [[0.0; N]; N],
            inv: [0.0; N],
        }
    }

    /// Solves A x = b (straight-line code, the same as `Chol::solve_loops` (tests)).
    pub fn solve(&self, b: &[f64; N]) -> [f64; N] {
        chol_unrolled::solve(&self.l, &self.inv, b)
    }

    /// The solve as loops over [`ROW_SPAN`]: the reference of the generated code.
    #[cfg(test)]
    fn solve_loops(&self, b: &[f64; N]) -> [f64; N] {
        let l = &self.l;
        let mut y = [0.0; N];
        for i in 0..N {
            let (lo, hi) = ROW_SPAN[i];
            let s = sub_dot(b[ORDER[i]], &l[i][lo..hi], &y[lo..hi]);
            y[i] = s * self.inv[i];
        }
        // Back substitution with Lᵀ, row by row of L.
        for i in (0..N).rev() {
            y[i] *= self.inv[i];
            let yi = y[i];
            let (lo, hi) = ROW_SPAN[i];
            for (yk, lk) in y[lo..hi].iter_mut().zip(&l[i][lo..hi]) {
                *yk -= lk * yi;
            }
        }
        let mut x = [0.0; N];
        for (i, &o) in ORDER.iter().enumerate() {
            x[o] = y[i];
        }
        x
    }

    /// The block of M⁻¹ on (θ_S, x_S, y_S): with those last in the order,
    /// (M⁻¹)_SS = L_SS⁻ᵀ L_SS⁻¹ for the trailing 3×3 block L_SS of the factor.
    pub fn seat_block_inverse(&self) -> [[f64; 3]; 3] {
        let o = N - 3;
        // Inverse of the lower-triangular trailing block.
        let b = |i: usize, j: usize| self.l[o + i][o + j];
        let mut li = [[0.0; 3]; 3];
        for i in 0..3 {
            li[i][i] = 1.0 / b(i, i);
            for j in 0..i {
                let mut s = 0.0;
                for k in j..i {
                    s += b(i, k) * li[k][j];
                }
                li[i][j] = -s / b(i, i);
            }
        }
        // (Li)ᵀ Li, in the order (TS, XS, YS) = positions 0, 1, 2.
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let mut s = 0.0;
                for k in 0..3 {
                    s += li[k][i] * li[k][j];
                }
                m[i][j] = s;
            }
        }
        m
    }
}

/// Solves the leading m×m block of `a x = b` by Gaussian elimination with
/// partial pivoting (the last of the largest |a[i][col]| is the pivot); `None`
/// for a singular or NaN pivot. The one small dense solver: the seat
/// ratchet's 3×3 active sets and the integrator's implicit dampers.
///
/// A NaN pivot is refused rather than carried (the damper solve's rule):
/// the ratchet's copy used to return a NaN solution there, which its
/// complementarity check then clamped to a lock force of zero
/// (`f64::max(NaN, 0) = 0`).
pub(crate) fn solve_pivoted<const M: usize>(
    mut a: [[f64; M]; M],
    mut b: [f64; M],
    m: usize,
) -> Option<[f64; M]> {
    for col in 0..m {
        let mut piv = col;
        for i in col + 1..m {
            if a[i][col].abs().total_cmp(&a[piv][col].abs()).is_ge() {
                piv = i;
            }
        }
        if a[piv][col].is_nan() || a[piv][col].abs() <= 1e-300 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..m {
            let f = a[row][col] / a[col][col];
            for k in col..m {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; M];
    for row in (0..m).rev() {
        let mut s = b[row];
        for k in row + 1..m {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_pivoted_solves_with_row_exchanges_and_refuses_bad_pivots() {
        // The leading 3×3 block; the first pivot needs a row exchange.
        let a = [
            [0.0, 2.0, 1.0, 9.0],
            [4.0, 1.0, 0.0, 9.0],
            [1.0, 0.0, 3.0, 9.0],
            [9.0, 9.0, 9.0, 9.0],
        ];
        let x_true = [1.0, -2.0, 0.5, 0.0];
        let mut b = [0.0; 4];
        for i in 0..3 {
            b[i] = (0..3).map(|j| a[i][j] * x_true[j]).sum();
        }
        let x = solve_pivoted(a, b, 3).expect("regular");
        for i in 0..3 {
            assert!((x[i] - x_true[i]).abs() < 1e-14, "{x:?}");
        }
        assert_eq!(x[3], 0.0, "outside the block stays zero");
        // Singular block.
        let s = [[1.0, 2.0], [2.0, 4.0]];
        assert_eq!(solve_pivoted(s, [1.0, 1.0], 2), None);
        // A NaN pivot is refused, not carried into the solution.
        let n = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert_eq!(solve_pivoted(n, [1.0, 1.0], 2), None);
        assert_eq!(solve_pivoted([[f64::NAN]], [1.0], 1), None);
    }

    /// A mass matrix of the model's structure at a random-ish posture.
    fn matrix(seed: u64) -> [[f64; N]; N] {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let masses: [f64; NP] = std::array::from_fn(|_| 0.01 + next());
        let geom = Geom {
            lb: 5.0 + next(),
            l: std::array::from_fn(|_| 5.0 + 10.0 * next()),
            c1: next(),
            c2: -next(),
        };
        let q: [f64; N] = std::array::from_fn(|_| 2.0 * next() - 1.0);
        let kin = Kin::new(&geom, &q, &[0.0; N]);
        mass_matrix(&mass_table(&masses), 0.5 + next(), &kin)
    }

    #[test]
    fn row_span_is_row_pattern() {
        for i in 0..N {
            let (lo, hi) = ROW_SPAN[i];
            let span: Vec<usize> = (lo..hi).collect();
            assert_eq!(span, ROW_PATTERN[i], "row {i}");
        }
    }

    #[test]
    fn generated_factor_and_solve_equal_the_loops_to_the_bit() {
        for seed in 0..200 {
            let a = matrix(seed);
            let mut gen_ = Chol::placeholder();
            let mut loops = Chol::placeholder();
            assert!(gen_.refactor(&a) && loops.refactor_loops(&a), "seed {seed}");
            for i in 0..N {
                for j in 0..N {
                    assert_eq!(
                        gen_.l[i][j].to_bits(),
                        loops.l[i][j].to_bits(),
                        "l[{i}][{j}]"
                    );
                }
                assert_eq!(gen_.inv[i].to_bits(), loops.inv[i].to_bits());
            }
            let b: [f64; N] = std::array::from_fn(|k| (k as f64 - 5.5) * (seed as f64 + 1.0));
            let (x1, x2) = (gen_.solve(&b), loops.solve_loops(&b));
            for k in 0..N {
                assert_eq!(x1[k].to_bits(), x2[k].to_bits(), "x[{k}]");
            }
        }
        // Not positive definite: both refuse.
        let mut a = matrix(7);
        a[T5][T5] = -1.0;
        assert!(!Chol::placeholder().refactor(&a));
        assert!(!Chol::placeholder().refactor_loops(&a));
    }
}
