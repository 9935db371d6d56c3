//! Combined position and orientation DMPs: Eq. (eq:Combined_DMP_dynamics), the forcing term
//! (eq:forcing_fn), the canonical systems (eq:Canonical System) and the least-squares fit
//! (eq:Optimization).

use crate::check::{Invalid, positive};
use crate::demonstration::Demonstration;
use nalgebra::{DMatrix, DVector, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// How the DMP's canonical systems (eq:Canonical System) run while IBVS is active.
///
/// The paper sets `z(t0) = 1` at the DMP's activation `t0` for its analysis (Assumption 4),
/// which read literally restarts the phase at every DMP activation; an implementation may as
/// well keep one phase for the whole run. Both readings are offered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DmpPhase {
    /// `z` decays with run time, whichever controller is active.
    #[default]
    Continuous,
    /// `z` is held while IBVS is active and resumes where it stopped.
    Paused,
    /// `z` is reset to 1 at every DMP activation (the paper's `z(t0) = 1` read literally).
    Restart,
}

/// What the DMP starts from when it takes over: at the run's start and at every hand-back from
/// IBVS.
///
/// The paper's DMP (eq:Combined_DMP_dynamics) has no start in it: its forcing term ΘᵀΨ is the one
/// fitted to the demonstration, whatever the state, and Algorithm 1 hands it the twist IBVS left.
/// A DMP resumed that way after a short IBVS interval replays the demonstration's forcing from
/// somewhere else and damps the inherited twist at only α_ω/τ (0.16 s⁻¹ with the paper's gains):
/// on the UR5e a 0.13 s burst of IBVS at the usable band's edge left ω = 0.35 rad/s, which turned
/// the camera 1.4 rad away before the DMP's weak orientation spring could bring it back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DmpResume {
    /// As a DMP started from the current state: at rest, its phase at 1, and its forcing term
    /// scaled per component by the current pose error over the demonstration's start
    /// ([`Weights::scale_for`]), the goal-minus-start scaling of Ijspeert's DMPs: a start near
    /// the goal gets a small forcing term. By linearity the DMP then follows the demonstration
    /// scaled to the new start, and reaches the goal when the demonstration did.
    #[default]
    FromState,
    /// As the paper: the DMP goes on with its phase (see [`DmpPhase`]), the demonstration's
    /// forcing term, and the twist IBVS left (bounded with `handover.max_twist`).
    AsPrinted,
}

/// Normalised radial basis functions on one canonical variable, with the paper's centres
/// `c_i = exp(−α_z (i−1)/(N−1))` and widths `h_i = 1/(c_{i+1} − c_i)²`, `h_N = h_{N−1}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Basis {
    /// Centres `c_i`.
    pub centers: Vec<f64>,
    /// Widths `h_i`.
    pub widths: Vec<f64>,
}

impl Basis {
    /// The paper's `N` basis functions for canonical gain `α_z`.
    pub fn new(count: usize, alpha_z: f64) -> Self {
        let last = (count - 1) as f64;
        let centers: Vec<f64> = (0..count)
            .map(|i| (-alpha_z * i as f64 / last).exp())
            .collect();
        let mut widths: Vec<f64> = centers
            .windows(2)
            .map(|pair| 1.0 / (pair[1] - pair[0]).powi(2))
            .collect();
        widths.push(widths[widths.len() - 1]);
        Self { centers, widths }
    }

    /// `Ψ(z) z`: the normalised activations `ψ_i(z) / Σ ψ_i(z)` times `z`.
    ///
    /// Far below the last centre every `ψ_i` underflows (z < 0.0243 for the paper's N = 30,
    /// α_z = 1: t > 92.9 s at τ = 25 s). There the quotient is computed with the exponents
    /// shifted by their smallest, `ψ_i/Σψ = e^{m − a_i}/Σ e^{m − a_j}` (`a_i = h_i(z − c_i)²`,
    /// `m = min a_i`), the same quotient without the 0/0: the plain one went wrong as the sum
    /// went subnormal (z between 0.0156 and 0.0243: sums off z, ∞ or NaN) and was 0 below.
    pub fn weighted(&self, z: f64) -> DVector<f64> {
        let exponents = DVector::from_iterator(
            self.centers.len(),
            self.centers
                .iter()
                .zip(&self.widths)
                .map(|(c, h)| h * (z - c).powi(2)),
        );
        let psi = exponents.map(|a| (-a).exp());
        let sum = psi.sum();
        if sum.is_normal() {
            return psi * (z / sum);
        }
        let smallest = exponents.min();
        let shifted = exponents.map(|a| (smallest - a).exp());
        let sum = shifted.sum();
        shifted * (z / sum)
    }

    /// Each `(i, [Ψ(z) z]_i)`, the values [`Basis::weighted`] returns bit for bit, handed to
    /// `each` in order; without a heap allocation for up to [`STACK_BASIS`] functions where the
    /// sum of the `ψ_i` is normal (the control loop's case: a step of the DMP).
    pub fn for_each_weighted(&self, z: f64, mut each: impl FnMut(usize, f64)) {
        let n = self.centers.len();
        let mut psi = [0.0; STACK_BASIS];
        if n <= STACK_BASIS {
            for (p, (c, h)) in psi.iter_mut().zip(self.centers.iter().zip(&self.widths)) {
                *p = (-(h * (z - c).powi(2))).exp();
            }
            let sum: f64 = psi[..n].iter().sum();
            if sum.is_normal() {
                let scale = z / sum;
                psi[..n]
                    .iter()
                    .enumerate()
                    .for_each(|(i, p)| each(i, p * scale));
                return;
            }
        }
        self.weighted(z)
            .iter()
            .enumerate()
            .for_each(|(i, w)| each(i, *w));
    }
}

/// Up to this many basis functions, [`Basis::for_each_weighted`] keeps the activations on the
/// stack (the paper uses 30).
pub const STACK_BASIS: usize = 64;

/// DMP gains: `Γ = diag(α_v β_v I₃, α_ω β_ω I₃)`, `Λ = diag(α_v I₃, α_ω I₃)`, `τ`, `α_z`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Gains {
    /// α_v.
    pub alpha_v: f64,
    /// β_v.
    pub beta_v: f64,
    /// α_ω.
    pub alpha_w: f64,
    /// β_ω.
    pub beta_w: f64,
    /// α_{z_p}.
    pub alpha_zp: f64,
    /// α_{z_o}.
    pub alpha_zo: f64,
    /// τ, seconds.
    pub tau: f64,
}

impl Gains {
    /// The paper's gains (its Experiment 1): α_v = 140, β_v = 35, α_ω = 4, β_ω = 1,
    /// α_{z_p} = α_{z_o} = 1, τ = 25 s.
    pub const PAPER: Gains = Gains {
        alpha_v: 140.0,
        beta_v: 35.0,
        alpha_w: 4.0,
        beta_w: 1.0,
        alpha_zp: 1.0,
        alpha_zo: 1.0,
        tau: 25.0,
    };

    /// The first gain that is not a positive number, named by its key (`dmp.alpha_v`, …).
    pub fn check(&self) -> Result<(), Invalid> {
        for (value, key) in [
            (self.alpha_v, "dmp.alpha_v"),
            (self.beta_v, "dmp.beta_v"),
            (self.alpha_w, "dmp.alpha_w"),
            (self.beta_w, "dmp.beta_w"),
            (self.alpha_zp, "dmp.alpha_zp"),
            (self.alpha_zo, "dmp.alpha_zo"),
            (self.tau, "dmp.tau"),
        ] {
            positive(value, key)?;
        }
        Ok(())
    }

    /// Diagonal of Γ.
    pub fn gamma(&self) -> Vector6<f64> {
        let p = self.alpha_v * self.beta_v;
        let o = self.alpha_w * self.beta_w;
        Vector6::new(p, p, p, o, o, o)
    }

    /// Diagonal of Λ.
    pub fn lambda(&self) -> Vector6<f64> {
        let (p, o) = (self.alpha_v, self.alpha_w);
        Vector6::new(p, p, p, o, o, o)
    }
}

/// Learned weights Θ = blockdiag(θ_p, θ_o) with the bases they multiply.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Weights {
    /// The gains the weights were fitted with (the fit depends on them).
    pub gains: Gains,
    /// Position basis (on z_p).
    pub basis_p: Basis,
    /// Orientation basis (on z_o).
    pub basis_o: Basis,
    /// θ_p, N_p × 3, row-major.
    pub theta_p: Vec<[f64; 3]>,
    /// θ_o, N_o × 3, row-major.
    pub theta_o: Vec<[f64; 3]>,
    /// The demonstration's first pose error e_p: the start the forcing term was fitted for
    /// (m, rad).
    pub start: [f64; 6],
}

/// Below this magnitude a demonstration's start component is taken as zero: its forcing term is
/// not scaled up from it (m, rad).
const START_FLOOR: f64 = 1e-6;

impl Weights {
    /// The per-component scale of the forcing term for a DMP started at pose error `e_p`:
    /// `e_p / start`, and 0 where the demonstration's start is 0 ([`START_FLOOR`]). Position
    /// components are clamped to [−1, 1]: beyond the demonstration's start the spring alone
    /// brings the camera in. Orientation components are not clamped, by measurement: the paper's
    /// orientation spring is too slow to converge in a run without the forcing term, and the
    /// UR5e's (generated, noise-free) demonstration starts at rx = 4.2e-6 rad, so its rx and ry
    /// scales reach ~1e4; clamped to ±1, or capped at ±10 with the floor at 1e-3 of ‖θu‖, the
    /// UR5e's seed-2 sweep fell to 22 of 24 (`docs/paper.md`). A recorded demonstration whose start
    /// component is noise would have that noise amplified as much.
    pub fn scale_for(&self, e_p: &Vector6<f64>) -> Vector6<f64> {
        Vector6::from_fn(|k, _| {
            let start = self.start[k];
            let limit = if k < 3 { 1.0 } else { f64::INFINITY };
            if start.abs() < START_FLOOR {
                0.0
            } else {
                (e_p[k] / start).clamp(-limit, limit)
            }
        })
    }

    /// Whether the position and orientation blocks have the same activations at `(z_p, z_o)`:
    /// one basis on one phase. With the paper's α_{z_p} = α_{z_o} and as many position as
    /// orientation functions, that is every step, and what is computed from the activations of
    /// one block serves the other bit for bit.
    pub fn shares_activations(&self, z_p: f64, z_o: f64) -> bool {
        z_p == z_o && self.basis_p == self.basis_o
    }

    /// The forcing term `Θᵀ Ψ(z_p, z_o)` of (eq:forcing_fn). Where the two blocks share their
    /// activations ([`Weights::shares_activations`]), they are computed once for both, the same
    /// values in the same order.
    pub fn forcing(&self, z_p: f64, z_o: f64) -> Vector6<f64> {
        let mut f = Vector6::zeros();
        if self.shares_activations(z_p, z_o) {
            self.basis_p.for_each_weighted(z_p, |i, psi| {
                add_row(&mut f, 0, self.theta_p.get(i), psi);
                add_row(&mut f, 3, self.theta_o.get(i), psi);
            });
            return f;
        }
        let parts = [
            (0, &self.basis_p, z_p, &self.theta_p),
            (3, &self.basis_o, z_o, &self.theta_o),
        ];
        for (offset, basis, z, theta) in parts {
            basis.for_each_weighted(z, |i, psi| add_row(&mut f, offset, theta.get(i), psi));
        }
        f
    }
}

/// `f[offset..offset + 3] += ψ θ_i`, for a weight row θ_i that exists.
fn add_row(f: &mut Vector6<f64>, offset: usize, row: Option<&[f64; 3]>, psi: f64) {
    if let Some(row) = row {
        for k in 0..3 {
            f[offset + k] += psi * row[k];
        }
    }
}

/// Canonical state `z(t)` of `τ ż = −α_z z` (eq:Canonical System) at time `t` since `z = 1`.
pub fn canonical(alpha_z: f64, tau: f64, t: f64) -> f64 {
    (-alpha_z * t / tau).exp()
}

/// The phase of the two canonical systems (eq:Canonical System), `(z_p, z_o)`, each 1 at the
/// start and decaying to 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// z_p, the position system's.
    pub z_p: f64,
    /// z_o, the orientation system's.
    pub z_o: f64,
}

impl Phase {
    /// `z_p = z_o = 1`, where a DMP starts.
    pub const START: Phase = Phase { z_p: 1.0, z_o: 1.0 };

    /// Advance both by `dt` seconds with the exact solution of `τ ż = −α_z z`.
    pub fn advance(&mut self, gains: &Gains, dt: f64) {
        self.z_p *= canonical(gains.alpha_zp, gains.tau, dt);
        self.z_o *= canonical(gains.alpha_zo, gains.tau, dt);
    }
}

/// Eq. (eq:Combined_DMP_dynamics) solved for the acceleration:
/// `ξ̇_{c*} = (−Γ e_p − τ Λ ξ_{c*} + S Θᵀ Ψ(z_p, z_o)) / τ²`, with the forcing term scaled per
/// component by `scale` (S = I as the paper; see [`DmpResume::FromState`]).
pub fn acceleration(
    weights: &Weights,
    e_p: &Vector6<f64>,
    xi: &Vector6<f64>,
    phase: &Phase,
    scale: &Vector6<f64>,
) -> Vector6<f64> {
    let g = &weights.gains;
    let tau = g.tau;
    let forcing = weights.forcing(phase.z_p, phase.z_o).component_mul(scale);
    (-g.gamma().component_mul(e_p) - tau * g.lambda().component_mul(xi) + forcing) / (tau * tau)
}

/// The target of the fit at one sample: `τ² ξ̇ + Γ e_p + τ Λ ξ` (eq:Optimization).
fn forcing_target(
    g: &Gains,
    e_p: &Vector6<f64>,
    xi: &Vector6<f64>,
    xi_dot: &Vector6<f64>,
) -> Vector6<f64> {
    g.tau * g.tau * xi_dot + g.gamma().component_mul(e_p) + g.tau * g.lambda().component_mul(xi)
}

/// A demonstration the weights cannot be fitted to.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// Too few samples for the number of basis functions.
    #[error("the demonstration has {samples} samples, fewer than the {basis} basis functions")]
    TooShort {
        /// Samples in the demonstration.
        samples: usize,
        /// Basis functions to fit.
        basis: usize,
    },
    /// The least-squares problem is degenerate.
    #[error("the least-squares fit failed: {0}")]
    Solve(&'static str),
}

/// Eq. (eq:Optimization): Θ* = argmin Σ_k ‖τ²ξ̇ + Γe_p + τΛξ − ΘᵀΨ‖², solved column by column
/// with the pseudo-inverse of the stacked Ψ rows; `z(t_k)` from the demonstration's own time.
pub fn fit(
    demonstration: &Demonstration,
    gains: Gains,
    basis_p: usize,
    basis_o: usize,
) -> Result<Weights, FitError> {
    let samples = demonstration.len();
    if samples < basis_p.max(basis_o) {
        return Err(FitError::TooShort {
            samples,
            basis: basis_p.max(basis_o),
        });
    }
    let basis_p = Basis::new(basis_p, gains.alpha_zp);
    let basis_o = Basis::new(basis_o, gains.alpha_zo);
    let t0 = demonstration.samples[0].t;
    let mut rows_p = DMatrix::zeros(samples, basis_p.centers.len());
    let mut rows_o = DMatrix::zeros(samples, basis_o.centers.len());
    let mut targets = DMatrix::zeros(samples, 6);
    for (k, sample) in demonstration.samples.iter().enumerate() {
        let t = sample.t - t0;
        rows_p.set_row(
            k,
            &basis_p
                .weighted(canonical(gains.alpha_zp, gains.tau, t))
                .transpose(),
        );
        rows_o.set_row(
            k,
            &basis_o
                .weighted(canonical(gains.alpha_zo, gains.tau, t))
                .transpose(),
        );
        let target = forcing_target(&gains, &sample.e_p, &sample.xi, &sample.xi_dot);
        targets.set_row(k, &target.transpose());
    }
    let solve = |rows: DMatrix<f64>, columns: std::ops::Range<usize>| {
        let pinv = rows.pseudo_inverse(1e-12).map_err(FitError::Solve)?;
        let theta = pinv * targets.columns(columns.start, columns.len());
        Ok::<_, FitError>(
            theta
                .row_iter()
                .map(|r| [r[0], r[1], r[2]])
                .collect::<Vec<_>>(),
        )
    };
    let e_p = demonstration.samples[0].e_p;
    Ok(Weights {
        theta_p: solve(rows_p, 0..3)?,
        theta_o: solve(rows_o, 3..6)?,
        gains,
        basis_p,
        basis_o,
        start: [e_p[0], e_p[1], e_p[2], e_p[3], e_p[4], e_p[5]],
    })
}

/// Integrate the DMP open loop from `(e_p, ξ)` for `steps` steps of `dt`, with the pose error
/// evolved by the exact kinematics of `e_p = [t; r]` (positions integrate `v`, orientation
/// integrates `ω` on SO(3)). Returns the pose-error trajectory, one entry per step, starting at
/// the initial state. Used to check the fit against its demonstration.
pub fn rollout(
    weights: &Weights,
    e_p: Vector6<f64>,
    xi: Vector6<f64>,
    dt: f64,
    steps: usize,
) -> Vec<Vector6<f64>> {
    use crate::pose::{quaternion_exp2, quaternion_log2};
    let g = &weights.gains;
    let mut position: Vector3<f64> = e_p.fixed_rows::<3>(0).into_owned();
    let mut rotation = quaternion_exp2(&e_p.fixed_rows::<3>(3).into_owned());
    let mut xi = xi;
    let mut out = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let r = quaternion_log2(&rotation);
        let current = Vector6::new(position.x, position.y, position.z, r.x, r.y, r.z);
        out.push(current);
        if k == steps {
            break;
        }
        let t = k as f64 * dt;
        let phase = Phase {
            z_p: canonical(g.alpha_zp, g.tau, t),
            z_o: canonical(g.alpha_zo, g.tau, t),
        };
        let xi_dot = acceleration(weights, &current, &xi, &phase, &Vector6::repeat(1.0));
        xi += xi_dot * dt;
        position += xi.fixed_rows::<3>(0) * dt;
        // ω is expressed in c*, the fixed frame: R ← exp(ω dt) R.
        rotation = quaternion_exp2(&(xi.fixed_rows::<3>(3) * dt)) * rotation;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{Basis, Gains, STACK_BASIS, Weights};
    use nalgebra::Vector6;

    /// The centres `c_i = exp(−α_z (i−1)/(N−1))` and widths `h_i = 1/(c_{i+1} − c_i)²`,
    /// `h_N = h_{N−1}`, evaluated by hand for N = 3, α_z = 2; the paper asks c_i, h_i > 0.
    #[test]
    fn the_basis_centres_and_widths_are_the_documented_ones() {
        let basis = Basis::new(3, 2.0);
        let e = std::f64::consts::E;
        let centres = [1.0, 1.0 / e, 1.0 / (e * e)];
        let widths = [
            1.0 / (1.0 / e - 1.0).powi(2),
            1.0 / (1.0 / (e * e) - 1.0 / e).powi(2),
            1.0 / (1.0 / (e * e) - 1.0 / e).powi(2),
        ];
        for i in 0..3 {
            assert!((basis.centers[i] - centres[i]).abs() < 1e-15, "c_{i}");
            assert!(
                (basis.widths[i] - widths[i]).abs() < 1e-9 * widths[i],
                "h_{i}"
            );
        }
        let paper = Basis::new(30, 1.0);
        assert!(paper.centers.iter().chain(&paper.widths).all(|v| *v > 0.0));
        // Ψ(z) z: the normalised activations sum to 1, times z.
        let z = 0.6;
        assert!((paper.weighted(z).sum() - z).abs() < 1e-12);
    }

    /// Ψ(z) z stays finite and sums to z however small z gets: below z = 0.0243 every ψ_i of
    /// the paper's basis underflows, and the plain quotient went wrong, then to 0.
    #[test]
    fn the_normalised_basis_is_finite_and_sums_to_z_for_every_phase() {
        let paper = Basis::new(30, 1.0);
        let mut z = 1.0;
        while z > 1e-12 {
            let weighted = paper.weighted(z);
            assert!(
                weighted.iter().all(|v| v.is_finite() && *v >= 0.0),
                "z = {z}"
            );
            assert!(
                (weighted.sum() - z).abs() <= 1e-12 * z.max(1e-300) + 1e-300,
                "z = {z}"
            );
            z *= 0.97;
        }
    }

    /// The control loop's allocation-free basis hands on exactly [`Basis::weighted`]'s values,
    /// where the ψ_i underflow too, and for more functions than it keeps on the stack.
    #[test]
    fn each_weighted_value_is_the_weighted_vectors_bit_for_bit() {
        for basis in [Basis::new(30, 1.0), Basis::new(STACK_BASIS + 6, 1.0)] {
            let mut z = 1.0;
            while z > 1e-12 {
                let mut each = Vec::new();
                basis.for_each_weighted(z, |i, w| each.push((i, w.to_bits())));
                let whole: Vec<(usize, u64)> = basis
                    .weighted(z)
                    .iter()
                    .enumerate()
                    .map(|(i, w)| (i, w.to_bits()))
                    .collect();
                assert_eq!(each, whole, "z = {z}, N = {}", basis.centers.len());
                z *= 0.97;
            }
        }
    }

    /// `Θᵀ Ψ(z_p, z_o)` summed by hand from [`Basis::weighted`]'s vectors, block by block.
    fn forcing_by_hand(weights: &Weights, z_p: f64, z_o: f64) -> Vector6<f64> {
        let mut f = Vector6::zeros();
        let blocks = [
            (0, &weights.basis_p, z_p, &weights.theta_p),
            (3, &weights.basis_o, z_o, &weights.theta_o),
        ];
        for (offset, basis, z, theta) in blocks {
            for (w, row) in basis.weighted(z).iter().zip(theta) {
                for k in 0..3 {
                    f[offset + k] += w * row[k];
                }
            }
        }
        f
    }

    /// The forcing term is the block-by-block sum bit for bit, whether the two bases are one
    /// (the paper's α_{z_p} = α_{z_o}, where the activations are computed once) or not.
    #[test]
    fn the_forcing_term_is_the_sum_over_each_block_bit_for_bit() {
        let theta = |n: usize, seed: f64| -> Vec<[f64; 3]> {
            (0..n)
                .map(|i| {
                    let x = seed + i as f64;
                    [x.sin() * 40.0, (1.3 * x).cos() * 7.0, (0.7 * x).sin() - 0.2]
                })
                .collect()
        };
        let weights = |basis_o: Basis| Weights {
            gains: Gains::PAPER,
            basis_p: Basis::new(30, 1.0),
            theta_o: theta(basis_o.centers.len(), 11.0),
            basis_o,
            theta_p: theta(30, 0.5),
            start: [0.3, -0.2, 0.1, 0.4, 0.5, -0.6],
        };
        let one = weights(Basis::new(30, 1.0));
        let two = weights(Basis::new(24, 2.0));
        let mut z = 1.0;
        while z > 1e-9 {
            for (weights, z_o) in [(&one, z), (&one, 0.9 * z), (&two, z)] {
                let fast = weights.forcing(z, z_o).map(f64::to_bits);
                let slow = forcing_by_hand(weights, z, z_o).map(f64::to_bits);
                assert_eq!(fast, slow, "z_p = {z}, z_o = {z_o}");
            }
            z *= 0.93;
        }
    }
}
