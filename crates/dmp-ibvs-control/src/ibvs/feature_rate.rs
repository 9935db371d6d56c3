//! ė̂_i: the estimate of `ė_i` that (eq:IBVS_control) uses. The paper only asks for a bounded
//! approximation (the Remark after Assumption 1); three are offered (`ibvs.feature_rate`):
//!
//! - `kalman` (default): a Kalman filter per coordinate whose prediction is the model
//!   `ė_i = L̂_i ξ_c` (eq:Feature-Dyn) plus a slowly varying bias `b` that absorbs what the
//!   model gets wrong (`Z ≠ Z*`, a moving marker). State `[e, b]`, `ė = L̂_i ξ_c + b`, `ḃ = w`;
//!   the estimate is `ė̂_i = L̂_i ξ_c + b̂`. Detector noise is filtered instead of differentiated.
//! - `finite_difference`: a first-order low-pass filter on the difference of successive camera
//!   frames, seeded with `L̂_i ξ_c` on the first frame after the features appear.
//! - `model`: `L̂_i ξ_c` alone.

use super::IbvsSpec;
use crate::features::FeatureVector;
use nalgebra::{Matrix2, Vector2};
use serde::Deserialize;

/// How ė̂_i of Eq. (eq:IBVS_control) is obtained (the Remark after Assumption 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureRate {
    /// Finite difference of successive camera frames, low-pass filtered.
    FiniteDifference,
    /// `L̂_i ξ_c` from the interaction matrix and the commanded camera twist.
    Model,
    /// A Kalman filter on `e_i` predicting with `L̂_i ξ_c` plus an estimated bias.
    Kalman,
}

/// The Kalman filter of the `kalman` estimator. All coordinates share one model and one noise
/// level, so they share the covariance `P` and the gain; each has its own state `[e, b]`.
#[derive(Debug, Clone)]
struct Kalman {
    /// Measurement noise variance `R` (normalised coordinates²).
    r: f64,
    /// Spectral density of the bias random walk, (1/s)²/s.
    q_b: f64,
    /// `e` per coordinate.
    e: FeatureVector,
    /// `b` per coordinate, 1/s.
    b: FeatureVector,
    /// Shared covariance of `[e, b]`.
    p: Matrix2<f64>,
    /// The model rate of the last update, used to predict to the next frame.
    model_rate: FeatureVector,
    /// Time of the last update.
    t: f64,
}

/// Variance of the bias when the filter starts (features just found), (1/s)².
const INITIAL_BIAS_VARIANCE: f64 = 0.05 * 0.05;

impl Kalman {
    fn start(&mut self, t: f64, e_i: &FeatureVector, model_rate: &FeatureVector) {
        self.e = *e_i;
        self.b = FeatureVector::zeros();
        self.p = Matrix2::new(self.r, 0.0, 0.0, INITIAL_BIAS_VARIANCE);
        self.model_rate = *model_rate;
        self.t = t;
    }

    /// Predict from the last frame to `t` with the model rate held over the interval, then
    /// correct with the measured `e_i`.
    fn update(&mut self, t: f64, e_i: &FeatureVector, model_rate: &FeatureVector) {
        let dt = t - self.t;
        let f = Matrix2::new(1.0, dt, 0.0, 1.0);
        // Continuous white noise on ḃ, discretised: q_b [[dt³/3, dt²/2], [dt²/2, dt]].
        let q = self.q_b * Matrix2::new(dt.powi(3) / 3.0, dt.powi(2) / 2.0, dt.powi(2) / 2.0, dt);
        self.e += dt * (self.model_rate + self.b);
        let p = f * self.p * f.transpose() + q;
        let innovation_variance = p[(0, 0)] + self.r;
        let gain = Vector2::new(p[(0, 0)], p[(1, 0)]) / innovation_variance;
        let innovation = e_i - self.e;
        self.e += gain[0] * innovation;
        self.b += gain[1] * innovation;
        // P = (I − K H) P⁻ with H = [1, 0].
        let gain_times_h = Matrix2::new(gain[0], 0.0, gain[1], 0.0);
        self.p = (Matrix2::identity() - gain_times_h) * p;
        self.model_rate = *model_rate;
        self.t = t;
    }

    fn rate(&self) -> FeatureVector {
        self.model_rate + self.b
    }
}

/// ė̂_i, the approximation of `ė_i` the IBVS law uses.
#[derive(Debug, Clone)]
pub struct FeatureRateEstimator {
    mode: FeatureRate,
    filter_time_constant: f64,
    last: Option<(f64, FeatureVector)>,
    rate: FeatureVector,
    kalman: Kalman,
}

impl FeatureRateEstimator {
    /// An estimator with no history; `focal_px` converts the Kalman filter's pixel noise to
    /// normalised coordinates.
    pub fn new(spec: &IbvsSpec, focal_px: f64) -> Self {
        let sigma = spec.kalman_measurement_px / focal_px;
        Self {
            mode: spec.feature_rate,
            filter_time_constant: spec.rate_filter,
            last: None,
            rate: FeatureVector::zeros(),
            kalman: Kalman {
                r: sigma * sigma,
                q_b: spec.kalman_rate_noise * spec.kalman_rate_noise,
                e: FeatureVector::zeros(),
                b: FeatureVector::zeros(),
                p: Matrix2::zeros(),
                model_rate: FeatureVector::zeros(),
                t: 0.0,
            },
        }
    }

    /// Feed the features of a new camera frame at time `t`; `model_rate = L̂_i ξ_c` is the
    /// prediction of the `kalman` and `model` estimators and seeds the finite difference when
    /// there is no previous frame.
    pub fn update(
        &mut self,
        t: f64,
        e_i: &FeatureVector,
        model_rate: &FeatureVector,
    ) -> FeatureVector {
        self.rate = match (self.mode, self.last) {
            (FeatureRate::Model, _) | (FeatureRate::FiniteDifference, None) => *model_rate,
            (FeatureRate::FiniteDifference, Some((t_prev, e_prev))) => {
                let dt = t - t_prev;
                let raw = (e_i - e_prev) / dt;
                let blend = dt / (self.filter_time_constant + dt);
                self.rate + blend * (raw - self.rate)
            }
            (FeatureRate::Kalman, None) => {
                self.kalman.start(t, e_i, model_rate);
                self.kalman.rate()
            }
            (FeatureRate::Kalman, Some(_)) => {
                self.kalman.update(t, e_i, model_rate);
                self.kalman.rate()
            }
        };
        self.last = Some((t, *e_i));
        self.rate
    }

    /// Forget the history (the features were lost).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The latest estimate.
    pub fn rate(&self) -> FeatureVector {
        self.rate
    }

    /// The `kalman` estimator's filtered `ê_i` of the latest frame (the measured `e_i` for the
    /// others), or `None` before a frame.
    pub fn error(&self) -> Option<FeatureVector> {
        let (_, measured) = self.last?;
        Some(match self.mode {
            FeatureRate::Kalman => self.kalman.e,
            FeatureRate::FiniteDifference | FeatureRate::Model => measured,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(feature_rate: FeatureRate) -> IbvsSpec {
        IbvsSpec {
            feature_rate,
            ..IbvsSpec::default()
        }
    }

    #[test]
    fn finite_difference_rate_is_seeded_by_the_model_and_then_filtered() {
        let mut estimator = FeatureRateEstimator::new(&spec(FeatureRate::FiniteDifference), 400.0);
        let model = FeatureVector::from_element(0.5);
        let e0 = FeatureVector::zeros();
        assert_eq!(estimator.update(0.0, &e0, &model), model);
        let e1 = FeatureVector::from_element(0.01);
        let rate = estimator.update(1.0 / 30.0, &e1, &model);
        // raw = 0.3/s; the filter blends from 0.5 toward 0.3.
        assert!(rate[0] < 0.5 && rate[0] > 0.3, "{rate}");
        estimator.reset();
        assert_eq!(estimator.update(1.0, &e1, &model), model);
    }

    /// What the estimator is claimed to do, on a synthetic IBVS-like convergence: every
    /// coordinate `e(t) = e₀ exp(−t/T)` (T = 2 s, e₀ = 0.1, about 40 px) with its exact rate
    /// `ė = −e/T`, seen at 30 Hz with the detector's corner noise (`sigma_px` over a 407 px focal
    /// length), and a model rate `L̂ξ = κ ė` wrong by the factor κ = Z/Z* of a marker at
    /// `kappa` of the goal depth. Returns, over 1–8 s: the RMSE of ė̂ and of the raw finite
    /// difference against ė, and the RMSE of the bias b̂ = ė̂ − L̂ξ against the model's error
    /// `ė − L̂ξ` over that error's RMS.
    fn synthetic(spec: &IbvsSpec, sigma_px: f64, kappa: f64) -> (f64, f64, f64) {
        let (focal, dt, time_constant, e0) = (407.1, 1.0 / 30.0, 2.0, 0.1);
        let mut estimator = FeatureRateEstimator::new(spec, focal);
        let mut rng = crate::rng::Rng::new(7);
        let mut previous: Option<FeatureVector> = None;
        let (mut rate_sq, mut difference_sq, mut bias_sq, mut error_sq, mut n) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..240 {
            let t = f64::from(k) * dt;
            let truth = e0 * (-t / time_constant).exp();
            let true_rate = -truth / time_constant;
            let model = FeatureVector::from_element(kappa * true_rate);
            let e = FeatureVector::from_fn(|_, _| truth + sigma_px / focal * rng.normal());
            let rate = estimator.update(t, &e, &model);
            if let Some(before) = previous
                && t >= 1.0
            {
                let difference = (e - before) / dt;
                let model_error = true_rate - kappa * true_rate;
                for i in 0..8 {
                    rate_sq += (rate[i] - true_rate).powi(2);
                    difference_sq += (difference[i] - true_rate).powi(2);
                    bias_sq += (rate[i] - model[i] - model_error).powi(2);
                    error_sq += model_error.powi(2);
                    n += 1.0;
                }
            }
            previous = Some(e);
        }
        (
            (rate_sq / n).sqrt(),
            (difference_sq / n).sqrt(),
            (bias_sq / error_sq).sqrt(),
        )
    }

    /// What the Kalman estimator does, with the detector's measured corner noise (0.132 px,
    /// `tests/integration/estimator.rs`): ė̂_i is about six times closer to ė than the
    /// raw finite difference. With the defaults (R for 3 px, bias walk 0.0003) the bias does
    /// not absorb Z ≠ Z*: b̂ misses the model's error by ≥ 80 % of it, so ė̂_i ≈ L̂_i ξ_c. With R
    /// set to the detector's noise and a 10× faster bias walk it absorbs more than half of it.
    #[test]
    fn kalman_on_a_synthetic_convergence_filters_noise_and_absorbs_z_only_when_tuned() {
        let measured_px = 0.132;
        let tuned = IbvsSpec {
            kalman_measurement_px: measured_px,
            kalman_rate_noise: 0.003,
            ..spec(FeatureRate::Kalman)
        };
        for kappa in [0.8, 1.25] {
            let (rate, difference, bias) =
                synthetic(&spec(FeatureRate::Kalman), measured_px, kappa);
            let (_, _, tuned_bias) = synthetic(&tuned, measured_px, kappa);
            eprintln!(
                "κ {kappa}: ė̂ RMSE {rate:.5} against the finite difference's {difference:.5}; \
                 bias error {bias:.3} of the model's (tuned: {tuned_bias:.3})"
            );
            assert!(rate < difference / 4.0, "κ {kappa}: {rate} vs {difference}");
            assert!(bias > 0.8, "κ {kappa}: the default bias absorbs {bias}");
            assert!(
                tuned_bias < 0.5,
                "κ {kappa}: the tuned bias misses {tuned_bias}"
            );
        }
    }

    /// A small deterministic pseudo-random sequence in [-1, 1] (no dependency for a test).
    fn jitter(k: u64) -> f64 {
        let x = k
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Features moving at a constant true rate the model underestimates by 0.02/s, seen with
    /// ±0.5 px of jitter: the Kalman estimate learns the bias and stays far quieter than the
    /// finite difference.
    #[test]
    fn kalman_rate_learns_the_model_error_and_filters_detector_noise() {
        let focal = 400.0;
        let dt = 1.0 / 30.0;
        let true_rate = 0.05;
        let model = FeatureVector::from_element(true_rate - 0.02);
        let mut kalman = FeatureRateEstimator::new(&spec(FeatureRate::Kalman), focal);
        let mut difference = FeatureRateEstimator::new(&spec(FeatureRate::FiniteDifference), focal);
        let (mut kalman_sq, mut difference_sq, mut n) = (0.0, 0.0, 0.0);
        for k in 0..300u64 {
            let t = k as f64 * dt;
            let noise = 0.5 / focal * jitter(k);
            let e = FeatureVector::from_element(true_rate * t + noise);
            let rk = kalman.update(t, &e, &model);
            let rd = difference.update(t, &e, &model);
            if k >= 150 {
                kalman_sq += (rk[0] - true_rate).powi(2);
                difference_sq += (rd[0] - true_rate).powi(2);
                n += 1.0;
            }
        }
        let (kalman_rms, difference_rms) = ((kalman_sq / n).sqrt(), (difference_sq / n).sqrt());
        assert!(kalman_rms < 0.004, "Kalman rate error RMS {kalman_rms}");
        assert!(
            kalman_rms < difference_rms / 4.0,
            "Kalman {kalman_rms} vs finite difference {difference_rms}"
        );
    }
}
