//! Image-based visual servoing with an acceleration law: Eq. (eq:Li), (eq:IBVS_control), the
//! Lyapunov function (eq:IBVS_Lyapunov) and the feature-rate estimate ė̂_i (Assumption 1).

use crate::check::{Invalid, check, positive};
use crate::features::{FeatureVector, POINTS};
use crate::theory::corrected::CorrectedLyapunov;
use nalgebra::{SMatrix, SVector, Vector6};
use serde::Deserialize;

mod feature_rate;

pub use feature_rate::{FeatureRate, FeatureRateEstimator};

/// IBVS parameters (paper: k_p = 5, k_v = 10).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IbvsSpec {
    /// k_p.
    pub k_p: f64,
    /// k_v.
    pub k_v: f64,
    /// Source of ė̂_i.
    pub feature_rate: FeatureRate,
    /// Time constant of the first-order filter on the finite difference, seconds.
    pub rate_filter: f64,
    /// ε_1 of Q in (eq:IBVS_Lyapunov): in (0, 2], where Q ≥ 0.
    pub epsilon_1: f64,
    /// ε_c of the corrected Lyapunov function (eq:Vc) (`docs/theorem1.md`): in
    /// (0, min{k_v, √k_p}), where V_c > 0; none for k_p/k_v, where the interaction-matrix
    /// mismatch drops out of the corrected gain condition.
    pub epsilon_c: Option<f64>,
    /// Feed the Kalman estimator's filtered `ê_i` to (eq:IBVS_control) instead of the measured
    /// `e_i` (the features measured through the filter; `false` is the paper's law literally).
    pub filtered_error: bool,
    /// σ of the corner measurements the Kalman estimator assumes, pixels.
    pub kalman_measurement_px: f64,
    /// σ of the Kalman estimator's bias random walk, (1/s)/√s in normalised coordinates.
    pub kalman_rate_noise: f64,
}

impl Default for IbvsSpec {
    fn default() -> Self {
        Self {
            k_p: 5.0,
            k_v: 10.0,
            feature_rate: FeatureRate::Kalman,
            rate_filter: 0.05,
            epsilon_1: 1.0,
            epsilon_c: None,
            filtered_error: true,
            kalman_measurement_px: 3.0,
            kalman_rate_noise: 0.0003,
        }
    }
}

impl IbvsSpec {
    /// The first parameter out of its range, named by its key (`ibvs.k_p`, …): every gain,
    /// time constant and noise level positive, ε_1 where the paper's Q ≥ 0 (Q = K ⊗ M with
    /// K = [[½, ε₁/4], [ε₁/4, ½]], whose eigenvalues ½ ± ε₁/4 are ≥ 0 for ε₁ ≤ 2), ε_c where
    /// V_c > 0.
    pub fn check(&self) -> Result<(), Invalid> {
        positive(self.k_p, "ibvs.k_p")?;
        positive(self.k_v, "ibvs.k_v")?;
        positive(self.rate_filter, "ibvs.rate_filter")?;
        positive(self.kalman_measurement_px, "ibvs.kalman_measurement_px")?;
        positive(self.kalman_rate_noise, "ibvs.kalman_rate_noise")?;
        positive(self.epsilon_1, "ibvs.epsilon_1")?;
        check(
            self.epsilon_1 <= 2.0,
            "ibvs.epsilon_1",
            format!(
                "must be at most 2 (the paper's Q is indefinite above: its eigenvalues are ½ ± ε₁/4), got {}",
                self.epsilon_1
            ),
        )?;
        let limit = self.k_v.min(self.k_p.sqrt());
        match self.epsilon_c {
            Some(epsilon_c) => check(
                epsilon_c > 0.0 && epsilon_c < limit,
                "ibvs.epsilon_c",
                format!(
                    "must be in (0, min{{k_v, √k_p}}) = (0, {limit:.4}) for V_c > 0, got {epsilon_c}"
                ),
            ),
            // k_p/k_v < min{k_v, √k_p} ⇔ k_p < k_v².
            None => check(
                self.k_p < self.k_v * self.k_v,
                "ibvs.epsilon_c",
                format!(
                    "unset, it defaults to k_p/k_v = {:.4}, outside (0, min{{k_v, √k_p}}) = (0, {limit:.4}) since k_p ≥ k_v²: set it",
                    self.k_p / self.k_v
                ),
            ),
        }
    }
}

/// The interaction matrix `L_i ∈ R^{2m×6}`.
pub type InteractionMatrix = SMatrix<f64, { 2 * POINTS }, 6>;
/// Its pseudo-inverse `L̂_i^+ ∈ R^{6×2m}`.
pub type InteractionPseudoInverse = SMatrix<f64, 6, { 2 * POINTS }>;
type FeatureMatrix = SMatrix<f64, { 2 * POINTS }, { 2 * POINTS }>;

/// Eq. (eq:Li): `L_i(s_i, Z)`, stacking for each point `j` the rows
/// `[-1/Z, 0, x/Z, xy, -(1+x²), y]` and `[0, -1/Z, y/Z, 1+y², -xy, -x]`
/// with `x = y_{2j-1}`, `y = y_{2j}`, so that `ṡ_i = L_i ξ_c` (eq:Feature-Dyn).
pub fn interaction_matrix(s: &FeatureVector, depths: &[f64; POINTS]) -> InteractionMatrix {
    let mut l = InteractionMatrix::zeros();
    for j in 0..POINTS {
        let (x, y, z) = (s[2 * j], s[2 * j + 1], depths[j]);
        let rows = [
            [-1.0 / z, 0.0, x / z, x * y, -(1.0 + x * x), y],
            [0.0, -1.0 / z, y / z, 1.0 + y * y, -x * y, -x],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                l[(2 * j + r, c)] = *value;
            }
        }
    }
    l
}

/// `L̂_i^+ = (L̂_iᵀ L̂_i)^{-1} L̂_iᵀ`. For the full-column-rank `L̂_i` the paper assumes, as it
/// writes it, by a Cholesky factorisation `L̂_iᵀ L̂_i = G Gᵀ` when `L̂_i` is well conditioned
/// (the smallest diagonal entry of `G` above [`NORMAL_TOLERANCE`] of the largest; that ratio
/// estimates `L̂_i`'s inverse condition number, and squaring a condition number near 10³ in
/// `L̂_iᵀ L̂_i` costs about 6 of the 16 digits; the factorisation is a fraction of a QR's cost);
/// else through the QR decomposition `L̂_i = Q R` as `R^{-1} Qᵀ` (the same matrix, without
/// squaring the condition number); by SVD, still well defined, when `R` is singular.
pub fn pseudo_inverse(l: &InteractionMatrix) -> InteractionPseudoInverse {
    let l_transpose = l.transpose();
    if let Some(cholesky) = (l_transpose * l).cholesky() {
        let diagonal = cholesky.l_dirty().diagonal();
        if diagonal.min() > NORMAL_TOLERANCE * diagonal.max() {
            return cholesky.solve(&l_transpose);
        }
    }
    let qr = l.qr();
    let r = qr.r();
    let diagonal = r.diagonal().abs();
    if diagonal.min() > RANK_TOLERANCE * diagonal.max()
        && let Some(inverse) = r.solve_upper_triangular(&qr.q().transpose())
    {
        return inverse;
    }
    l.pseudo_inverse(1e-12)
        .unwrap_or_else(|_| InteractionPseudoInverse::zeros())
}

/// Below this ratio of its smallest to its largest diagonal entry, `R` counts as singular.
const RANK_TOLERANCE: f64 = 1e-10;

/// Below this ratio of the Cholesky factor's smallest to its largest diagonal entry (those of
/// `R`, up to sign), [`pseudo_inverse`] takes the QR route instead of the normal equations.
const NORMAL_TOLERANCE: f64 = 1e-3;

/// The IBVS controller of Eq. (eq:IBVS_control) around the goal features `s_i^*`.
#[derive(Debug, Clone)]
pub struct Ibvs {
    /// k_p.
    pub k_p: f64,
    /// k_v.
    pub k_v: f64,
    /// ε_1 of Q in (eq:IBVS_Lyapunov).
    pub epsilon_1: f64,
    /// ε_c of (eq:Vc), if the scene sets it.
    pub epsilon_c: Option<f64>,
    /// `s_i^*`, recorded at the DMP's goal pose (as in the paper's experiments).
    pub s_star: FeatureVector,
    /// `Z^*`: the constant desired depth of each point, metres.
    pub z_star: [f64; POINTS],
}

impl Ibvs {
    /// The controller for goal features `s_star` at depths `z_star`.
    pub fn new(spec: &IbvsSpec, s_star: FeatureVector, z_star: [f64; POINTS]) -> Self {
        Self {
            k_p: spec.k_p,
            k_v: spec.k_v,
            epsilon_1: spec.epsilon_1,
            epsilon_c: spec.epsilon_c,
            s_star,
            z_star,
        }
    }

    /// `e_i = s_i − s_i^*`.
    pub fn error(&self, s: &FeatureVector) -> FeatureVector {
        s - self.s_star
    }

    /// The corrected Lyapunov function (eq:Vc) at these gains, with ε_c = k_p/k_v unless the
    /// scene set it.
    pub fn corrected(&self) -> CorrectedLyapunov {
        CorrectedLyapunov {
            k_p: self.k_p,
            k_v: self.k_v,
            epsilon_c: self.epsilon_c.unwrap_or(self.k_p / self.k_v),
        }
    }

    /// `L̂_i = L_i(s_i, Z^*)`.
    pub fn interaction_estimate(&self, s: &FeatureVector) -> InteractionMatrix {
        interaction_matrix(s, &self.z_star)
    }

    /// Eq. (eq:IBVS_control): `ξ̇_c = L̂_i^+(s_i, Z^*) (−k_p e_i − k_v ė̂_i)`, the camera
    /// acceleration in the camera frame.
    pub fn acceleration(&self, s: &FeatureVector, e_i_rate: &FeatureVector) -> Vector6<f64> {
        self.law(s, e_i_rate).0
    }

    /// Eq. (eq:IBVS_Lyapunov): `V_v = ρᵀ Q ρ` with `ρ = [e_i; ė_i]` and
    /// `Q = [[½M, ε₁/4 M], [ε₁/4 M, ½M]]`, `M = (L̂_i^+)ᵀ L̂_i^+`.
    pub fn lyapunov(&self, s: &FeatureVector, e_i_rate: &FeatureVector) -> f64 {
        self.law(s, e_i_rate).1
    }

    /// The acceleration of (eq:IBVS_control) and `V_v` of (eq:IBVS_Lyapunov) together, sharing
    /// one pseudo-inverse `L̂_i^+` (what a control step needs).
    pub fn law(&self, s: &FeatureVector, e_i_rate: &FeatureVector) -> (Vector6<f64>, f64) {
        self.law_with(&pseudo_inverse(&self.interaction_estimate(s)), s, e_i_rate)
    }

    /// [`Ibvs::law`] with `L̂_i^+` already computed at `s` (see [`PseudoInverses`]).
    pub fn law_with(
        &self,
        l_pinv: &InteractionPseudoInverse,
        s: &FeatureVector,
        e_i_rate: &FeatureVector,
    ) -> (Vector6<f64>, f64) {
        self.law_with_gain(l_pinv, s, e_i_rate, self.k_p)
    }

    /// [`Ibvs::law_with`] at another k_p (an adaptive gain's value, see
    /// [`crate::servo::AdaptiveGain`]).
    pub fn law_with_gain(
        &self,
        l_pinv: &InteractionPseudoInverse,
        s: &FeatureVector,
        e_i_rate: &FeatureVector,
        k_p: f64,
    ) -> (Vector6<f64>, f64) {
        let e = self.error(s);
        let acceleration = l_pinv * (-k_p * e - self.k_v * e_i_rate);
        (acceleration, self.lyapunov_with(l_pinv, &e, e_i_rate))
    }

    /// `V_v = ρᵀ Q ρ` of (eq:IBVS_Lyapunov) for `ρ = [e_i; ė_i]` and a given `L̂_i^+`.
    pub fn lyapunov_with(
        &self,
        l_pinv: &InteractionPseudoInverse,
        e_i: &FeatureVector,
        e_i_rate: &FeatureVector,
    ) -> f64 {
        // ρᵀQρ with M = (L̂⁺)ᵀL̂⁺, as products of y = L̂⁺e_i and ẏ = L̂⁺ė_i (eᵀMė = y·ẏ).
        let (y, y_rate) = (l_pinv * e_i, l_pinv * e_i_rate);
        0.5 * y.norm_squared() + 0.5 * self.epsilon_1 * y.dot(&y_rate) + 0.5 * y_rate.norm_squared()
    }
}

/// `L̂_i^+(s_i, Z*)` of the last two feature vectors it was asked for, computed again only for
/// another one: the features change at camera frames and the law runs at every control step
/// (4 per frame at the paper's rates), with the filtered error at two vectors per step (the
/// law's and V_v's of the measured features). The same matrices [`pseudo_inverse`] gives, for
/// one [`Ibvs`], whose Z* stays what it was built with.
#[derive(Debug, Clone, Default)]
pub struct PseudoInverses {
    /// The most recent first.
    recent: [Option<(FeatureVector, InteractionPseudoInverse)>; 2],
}

impl PseudoInverses {
    /// `L̂_i^+` at `s` of `ibvs`: the one kept when `s` is one of the last two, else computed.
    pub fn at(&mut self, ibvs: &Ibvs, s: &FeatureVector) -> InteractionPseudoInverse {
        if let Some((_, l_pinv)) = self.recent.iter().flatten().find(|(at, _)| at == s) {
            return *l_pinv;
        }
        let l_pinv = pseudo_inverse(&ibvs.interaction_estimate(s));
        self.recent = [Some((*s, l_pinv)), self.recent[0]];
        l_pinv
    }
}

/// Quantities of the IBVS gain condition (eq:IBVS_gain_cond) at one instant: `k̲`, `k̄`
/// (extreme non-zero eigenvalues of `sym{(L̂⁺)ᵀL̂⁺ L L̂⁺}`), `l̄`, and `λ_v` for the scene's ε₁
/// and for the best ε₁ found by a scan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IbvsGainCheck {
    /// k̲.
    pub k_lower: f64,
    /// k̄.
    pub k_upper: f64,
    /// l̄ = ‖(L̂⁺)ᵀ L̂⁺‖.
    pub l_bar: f64,
    /// λ_v with the scene's ε₁.
    pub lambda_v: f64,
    /// The ε₁ maximising λ_v over a logarithmic scan of (0, 2], where Q ≥ 0.
    pub best_epsilon_1: f64,
    /// λ_v at that ε₁.
    pub best_lambda_v: f64,
}

/// Evaluate (eq:IBVS_gain_cond) at the goal features, where `L_i = L̂_i`.
pub fn gain_check(ibvs: &Ibvs) -> IbvsGainCheck {
    let l = ibvs.interaction_estimate(&ibvs.s_star);
    gain_check_with(ibvs, &l, &pseudo_inverse(&l))
}

/// Evaluate (eq:IBVS_gain_cond) with the true interaction matrix `l` (`L_i(s_i, Z)`) and the
/// pseudo-inverse `l_pinv` of the controller's estimate (`L̂_i^+`, `L̂_i = L_i(s_i, Z*)`): the
/// condition along a run.
pub fn gain_check_with(
    ibvs: &Ibvs,
    l: &InteractionMatrix,
    l_pinv: &InteractionPseudoInverse,
) -> IbvsGainCheck {
    let m: FeatureMatrix = l_pinv.transpose() * l_pinv;
    let product = m * l * l_pinv;
    let sym = (product + product.transpose()) * 0.5;
    let eigen = sym.symmetric_eigenvalues();
    let scale = eigen.amax();
    let nonzero: Vec<f64> = eigen
        .iter()
        .copied()
        .filter(|v| v.abs() > 1e-9 * scale)
        .collect();
    let k_lower = nonzero.iter().copied().fold(f64::INFINITY, f64::min);
    let k_upper = nonzero.iter().copied().fold(0.0, f64::max);
    let l_bar = m.symmetric_eigenvalues().amax();
    let lambda = |epsilon_1: f64| lambda_v(ibvs, epsilon_1, k_lower, k_upper, l_bar);
    let (best_epsilon_1, best_lambda_v) = (-60..=3)
        .map(|i| 10f64.powf(f64::from(i) / 10.0))
        .map(|e| (e, lambda(e)))
        .fold((f64::NAN, f64::NEG_INFINITY), |best, candidate| {
            if candidate.1 > best.1 {
                candidate
            } else {
                best
            }
        });
    IbvsGainCheck {
        k_lower,
        k_upper,
        l_bar,
        lambda_v: lambda(ibvs.epsilon_1),
        best_epsilon_1,
        best_lambda_v,
    }
}

/// λ_v of (eq:IBVS_gain_cond): the smaller eigenvalue of
/// `[[ε₁k_p k̲/2, k*], [k*, k_v k̲ − ε₁l̄/2]]`, `k* = −l̄/2 − (k̄/2)(k_p + ε₁k_v/2)`.
pub fn lambda_v(ibvs: &Ibvs, epsilon_1: f64, k_lower: f64, k_upper: f64, l_bar: f64) -> f64 {
    let k_star = -l_bar / 2.0 - k_upper / 2.0 * (ibvs.k_p + epsilon_1 * ibvs.k_v / 2.0);
    let a = epsilon_1 * ibvs.k_p * k_lower / 2.0;
    let d = ibvs.k_v * k_lower - epsilon_1 * l_bar / 2.0;
    (a + d) / 2.0 - (((a - d) / 2.0).powi(2) + k_star * k_star).sqrt()
}

/// `ė_i = L̂_i ξ_c`: the model-based feature rate for a camera twist `ξ_c` (camera frame).
pub fn model_feature_rate(ibvs: &Ibvs, s: &FeatureVector, xi_c: &Vector6<f64>) -> SVector<f64, 8> {
    ibvs.interaction_estimate(s) * xi_c
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Point3, Vector3};

    /// ε₁ above 2 makes the paper's Q indefinite and ε_c at √k_p makes V_c semidefinite, as does
    /// the default ε_c = k_p/k_v when k_p ≥ k_v²: each is refused by its key; the defaults and
    /// values inside the ranges pass.
    #[test]
    fn epsilon_1_and_epsilon_c_are_refused_out_of_their_ranges() {
        let with = |epsilon_1: f64, epsilon_c: Option<f64>| {
            IbvsSpec {
                epsilon_1,
                epsilon_c,
                ..IbvsSpec::default()
            }
            .check()
            .map_err(|e| e.key)
        };
        assert_eq!(with(1.0, None), Ok(()));
        assert_eq!(with(2.0, Some(2.2)), Ok(()));
        assert_eq!(with(2.01, None), Err("ibvs.epsilon_1".to_owned()));
        // √k_p = √5 = 2.236 < k_v = 10.
        assert_eq!(
            with(1.0, Some(5f64.sqrt())),
            Err("ibvs.epsilon_c".to_owned())
        );
        assert_eq!(with(1.0, Some(0.0)), Err("ibvs.epsilon_c".to_owned()));
        let stiff = IbvsSpec {
            k_p: 200.0,
            ..IbvsSpec::default()
        };
        assert_eq!(
            stiff.check().map_err(|e| e.key),
            Err("ibvs.epsilon_c".to_owned())
        );
    }

    fn corners() -> [Point3<f64>; 4] {
        [
            Point3::new(-0.05, 0.05, 0.0),
            Point3::new(0.05, 0.05, 0.0),
            Point3::new(0.05, -0.05, 0.0),
            Point3::new(-0.05, -0.05, 0.0),
        ]
    }

    fn features(world_from_camera: &Isometry3<f64>) -> (FeatureVector, [f64; 4]) {
        let mut s = FeatureVector::zeros();
        let mut z = [0.0; 4];
        for (j, c) in corners().iter().enumerate() {
            let p = world_from_camera.inverse() * c;
            s[2 * j] = p.x / p.z;
            s[2 * j + 1] = p.y / p.z;
            z[j] = p.z;
        }
        (s, z)
    }

    /// A camera 0.4 m in front of the marker, tilted, looking at it.
    fn tilted_camera() -> Isometry3<f64> {
        Isometry3::new(
            Vector3::new(0.03, -0.02, -0.4),
            Vector3::new(0.15, -0.1, 0.05),
        )
    }

    /// ṡ = L_i ξ_c (eq:Feature-Dyn): move the camera by a small body twist and compare.
    #[test]
    fn interaction_matrix_matches_finite_differences_of_the_projection() {
        let world_from_camera = tilted_camera();
        let (s, z) = features(&world_from_camera);
        let l = interaction_matrix(&s, &z);
        for axis in 0..6 {
            let mut xi = Vector6::zeros();
            xi[axis] = 1.0;
            let h = 1e-6;
            let plus = world_from_camera
                * Isometry3::new(xi.fixed_rows::<3>(0) * h, xi.fixed_rows::<3>(3) * h);
            let minus = world_from_camera
                * Isometry3::new(-xi.fixed_rows::<3>(0) * h, -xi.fixed_rows::<3>(3) * h);
            let numeric = (features(&plus).0 - features(&minus).0) / (2.0 * h);
            let analytic = l * xi;
            assert!(
                (numeric - analytic).norm() < 1e-6,
                "axis {axis}: numeric {numeric} vs L ξ {analytic}"
            );
        }
    }

    #[test]
    fn the_control_law_is_the_pseudo_inverse_of_the_pd_term() {
        let world_from_camera = Isometry3::translation(0.0, 0.0, -0.3);
        let (s_star, z_star) = features(&world_from_camera);
        let ibvs = Ibvs::new(&IbvsSpec::default(), s_star, z_star);
        let (s, _) = features(&(world_from_camera * Isometry3::translation(0.01, 0.0, 0.0)));
        let rate = FeatureVector::from_element(0.01);
        let accel = ibvs.acceleration(&s, &rate);
        let l = ibvs.interaction_estimate(&s);
        let expected = (l.transpose() * l).try_inverse().map(|m| m * l.transpose());
        let expected = expected.map(|p| p * (-5.0 * (s - s_star) - 10.0 * rate));
        assert!(expected.is_some_and(|e| (e - accel).norm() < 1e-9));
        assert_eq!(ibvs.lyapunov(&s_star, &FeatureVector::zeros()), 0.0);
        assert!(ibvs.lyapunov(&s, &rate) > 0.0);
    }

    /// (eq:IBVS_Lyapunov) evaluated independently: ρ = [e_i; ė_i] ∈ R¹⁶ and the 16×16
    /// Q = [[½M, ε₁/4 M], [ε₁/4 M, ½M]] built block by block with M = (L̂⁺)ᵀL̂⁺ from the SVD
    /// pseudo-inverse; V_v = ρᵀQρ against [`Ibvs::lyapunov`].
    #[test]
    fn v_v_is_rho_transpose_q_rho() {
        let (s_star, z_star) = features(&Isometry3::translation(0.0, 0.0, -0.3));
        let spec = IbvsSpec {
            epsilon_1: 0.7,
            ..IbvsSpec::default()
        };
        let ibvs = Ibvs::new(&spec, s_star, z_star);
        let (s, _) = features(&tilted_camera());
        let rate = FeatureVector::from_fn(|i, _| 0.01 * (i as f64 - 3.5));
        let l_pinv = ibvs
            .interaction_estimate(&s)
            .pseudo_inverse(1e-12)
            .expect("svd");
        let m = l_pinv.transpose() * l_pinv;
        let mut q = SMatrix::<f64, 16, 16>::zeros();
        q.view_mut((0, 0), (8, 8)).copy_from(&(m * 0.5));
        q.view_mut((0, 8), (8, 8)).copy_from(&(m * (0.7 / 4.0)));
        q.view_mut((8, 0), (8, 8)).copy_from(&(m * (0.7 / 4.0)));
        q.view_mut((8, 8), (8, 8)).copy_from(&(m * 0.5));
        let mut rho = SVector::<f64, 16>::zeros();
        rho.fixed_rows_mut::<8>(0).copy_from(&(s - s_star));
        rho.fixed_rows_mut::<8>(8).copy_from(&rate);
        let expected = rho.dot(&(q * rho));
        let v_v = ibvs.lyapunov(&s, &rate);
        assert!(expected > 0.0);
        assert!(
            (v_v - expected).abs() < 1e-9 * expected,
            "{v_v} vs ρᵀQρ {expected}"
        );
    }

    /// (eq:IBVS_gain_cond) at the goal, evaluated independently: there L = L̂, so
    /// sym{(L̂⁺)ᵀL̂⁺ L L̂⁺} = M = (L̂⁺)ᵀL̂⁺ and k̲, k̄, l̄ are the extreme non-zero eigenvalues of
    /// M, i.e. 1/σ² of L̂'s singular values; λ_v the smaller eigenvalue of the 2×2 matrix of the
    /// condition, by nalgebra's eigen solver.
    #[test]
    fn the_ibvs_gain_check_is_the_papers_condition_at_the_goal() {
        let (s_star, z_star) = features(&tilted_camera());
        let ibvs = Ibvs::new(&IbvsSpec::default(), s_star, z_star);
        let check = gain_check(&ibvs);
        let sigma = ibvs.interaction_estimate(&s_star).singular_values();
        let (sigma_min, sigma_max) = (sigma.min(), sigma.max());
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-8 * a.abs().max(b.abs());
        assert!(
            close(check.k_upper, 1.0 / (sigma_min * sigma_min)),
            "{check:?}"
        );
        assert!(close(check.l_bar, check.k_upper), "{check:?}");
        assert!(
            close(check.k_lower, 1.0 / (sigma_max * sigma_max)),
            "{check:?}"
        );
        let (k_p, k_v, e1) = (ibvs.k_p, ibvs.k_v, ibvs.epsilon_1);
        let (k_lo, k_hi, l_bar) = (check.k_lower, check.k_upper, check.l_bar);
        let off = -l_bar / 2.0 - k_hi / 2.0 * (k_p + e1 * k_v / 2.0);
        let matrix = nalgebra::Matrix2::new(
            e1 * k_p * k_lo / 2.0,
            off,
            off,
            k_v * k_lo - e1 * l_bar / 2.0,
        );
        let lambda = matrix.symmetric_eigenvalues().min();
        assert!(
            close(check.lambda_v, lambda),
            "{} vs {lambda}",
            check.lambda_v
        );
        assert!(check.best_lambda_v >= check.lambda_v);
    }

    /// Asked in turn for the features of two frames, then of a third, the kept pseudo-inverses
    /// are each exactly the one computed anew at the features asked for.
    #[test]
    fn kept_pseudo_inverses_are_those_of_the_features_asked_for() {
        let (s_star, z_star) = features(&Isometry3::translation(0.0, 0.0, -0.3));
        let ibvs = Ibvs::new(&IbvsSpec::default(), s_star, z_star);
        let (tilted, _) = features(&tilted_camera());
        let (s1, s2, s3) = (tilted, tilted * 0.9, tilted * 1.1);
        let mut kept = PseudoInverses::default();
        for s in [s1, s2, s1, s2, s2, s3, s1, s3] {
            let fresh = pseudo_inverse(&ibvs.interaction_estimate(&s));
            assert_eq!(kept.at(&ibvs, &s), fresh);
        }
    }

    #[test]
    fn the_pseudo_inverse_is_the_svd_one_well_and_ill_conditioned_and_deficient() {
        let (s, z) = features(&tilted_camera());
        let full = interaction_matrix(&s, &z);
        // The four points within 1e-4 of their mean (a marker seen from afar): full rank, and
        // a condition number above 1e5, whose square in the normal equations would leave
        // fewer than the 9 digits the bound below asks for.
        let mean = |k: usize| (0..POINTS).map(|j| s[2 * j + k]).sum::<f64>() / POINTS as f64;
        let huddled = FeatureVector::from_fn(|i, _| mean(i % 2) + 1e-4 * (s[i] - mean(i % 2)));
        let ill = interaction_matrix(&huddled, &z);
        let sigma = ill.singular_values();
        assert!(sigma.max() / sigma.min() > 1e5, "{sigma}");
        // All four points at one place: rank 2.
        let one_point = FeatureVector::from_fn(|i, _| s[i % 2]);
        let deficient = interaction_matrix(&one_point, &z);
        for l in [full, ill, deficient] {
            let svd = l.pseudo_inverse(1e-12).expect("svd");
            let ours = pseudo_inverse(&l);
            assert!((ours - svd).norm() < 1e-9 * svd.norm(), "{ours} vs {svd}");
            assert!((l * ours * l - l).norm() < 1e-9 * l.norm());
        }
    }
}
