//! Gains and thresholds changed while the loop runs (the workbench's sliders), and what a
//! person does to the scene: a sheet held over the marker, the marker nudged.

use super::Simulation;
use crate::demonstration::Demonstration;
use crate::dmp::{self, Gains};
use crate::scene::{self, DmpSpec, Invalid, Occluder, Scene};
use crate::state;
use crate::twist;
use nalgebra::{Isometry3, Translation3, Vector3};
use std::ops::RangeInclusive;

/// The occluder the workbench holds over the marker ("cover the marker").
pub const HAND_SHEET: &str = "hand_sheet";

/// How far above the marker's face the hand-held sheet is, metres (as Experiment 2's sheet).
const SHEET_HEIGHT: f64 = 0.05;

/// A gain or threshold that can change while the loop runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Gain {
    /// k_p of (eq:IBVS_control).
    KP,
    /// k_v of (eq:IBVS_control).
    KV,
    /// α_v of (eq:DMP_pos).
    AlphaV,
    /// β_v of (eq:DMP_pos).
    BetaV,
    /// α_ω of (eq:DMP_ori).
    AlphaW,
    /// β_ω of (eq:DMP_ori).
    BetaW,
    /// τ, the DMP's time constant, seconds.
    Tau,
    /// ῑ's x component (normalised image units), Algorithm 1's upper threshold on e_i.
    IotaUpperX,
    /// ῑ's y component.
    IotaUpperY,
    /// τ_a, the average dwell time, seconds.
    TauA,
}

impl Gain {
    /// Every gain, in the panel's order.
    pub const ALL: [Gain; 10] = [
        Gain::KP,
        Gain::KV,
        Gain::AlphaV,
        Gain::BetaV,
        Gain::AlphaW,
        Gain::BetaW,
        Gain::Tau,
        Gain::IotaUpperX,
        Gain::IotaUpperY,
        Gain::TauA,
    ];

    /// The paper's symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            Gain::KP => "k_p",
            Gain::KV => "k_v",
            Gain::AlphaV => "α_v",
            Gain::BetaV => "β_v",
            Gain::AlphaW => "α_ω",
            Gain::BetaW => "β_ω",
            Gain::Tau => "τ",
            Gain::IotaUpperX => "ῑ_x",
            Gain::IotaUpperY => "ῑ_y",
            Gain::TauA => "τ_a",
        }
    }

    /// A name fit for an entity path.
    pub fn key(self) -> &'static str {
        match self {
            Gain::KP => "k_p",
            Gain::KV => "k_v",
            Gain::AlphaV => "alpha_v",
            Gain::BetaV => "beta_v",
            Gain::AlphaW => "alpha_w",
            Gain::BetaW => "beta_w",
            Gain::Tau => "tau",
            Gain::IotaUpperX => "iota_upper_x",
            Gain::IotaUpperY => "iota_upper_y",
            Gain::TauA => "tau_a",
        }
    }

    /// Its key in a scene file (both ῑ components share `supervisor.iota_upper`).
    pub fn scene_key(self) -> &'static str {
        match self {
            Gain::KP => "ibvs.k_p",
            Gain::KV => "ibvs.k_v",
            Gain::AlphaV => "dmp.alpha_v",
            Gain::BetaV => "dmp.beta_v",
            Gain::AlphaW => "dmp.alpha_w",
            Gain::BetaW => "dmp.beta_w",
            Gain::Tau => "dmp.tau",
            Gain::IotaUpperX | Gain::IotaUpperY => "supervisor.iota_upper",
            Gain::TauA => "supervisor.tau_a",
        }
    }

    /// What scene validation demands of this value in `scene`, by the very checks it runs:
    /// every gain is positive, and ῑ stays above ι̲ when the scene sets ι̲.
    pub fn validate(self, value: f64, scene: &Scene) -> Result<(), Invalid> {
        scene::positive(value, self.scene_key())?;
        let component = match self {
            Gain::IotaUpperX => 0,
            Gain::IotaUpperY => 1,
            _ => return Ok(()),
        };
        match scene.supervisor.iota_lower {
            Some(lower) => {
                let mut upper = scene.supervisor.iota_upper;
                upper[component] = value;
                scene::iota_lower_below_upper(lower, upper)
            }
            None => Ok(()),
        }
    }

    /// The slider's range.
    pub fn range(self) -> RangeInclusive<f64> {
        match self {
            Gain::KP | Gain::KV => 0.0..=20.0,
            Gain::AlphaV | Gain::AlphaW => 0.1..=400.0,
            Gain::BetaV | Gain::BetaW => 0.1..=100.0,
            Gain::Tau => 0.5..=60.0,
            Gain::IotaUpperX | Gain::IotaUpperY => 0.01..=2.0,
            Gain::TauA => 0.0..=60.0,
        }
    }
}

/// A gain that could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum TuningError {
    /// Refused by the check scene validation makes of the same key (the same message).
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// Outside the slider's range, or not finite.
    #[error("{symbol} = {value} is outside [{lower}, {upper}]")]
    OutOfRange {
        /// The gain's symbol.
        symbol: &'static str,
        /// The value asked for.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The DMP could not be refitted with the new gains.
    #[error("refitting the DMP with {symbol} = {value}: {message}")]
    Refit {
        /// The gain's symbol.
        symbol: &'static str,
        /// The value asked for.
        value: f64,
        /// Why.
        message: String,
    },
}

/// The scene with the hand-held sheet added, absent until [`Simulation::cover_marker`]: an A4
/// sheet over the marker, as Experiment 2's.
pub fn with_hand_sheet(mut scene: Scene) -> Scene {
    let m = &scene.marker;
    scene.occluders.push(Occluder {
        name: HAND_SHEET.to_owned(),
        center: [m.position[0], m.position[1], m.position[2] + SHEET_HEIGHT],
        size: [0.21, 0.297, 0.002],
        rpy: m.rpy,
        windows: Vec::new(),
    });
    scene
}

impl Simulation {
    /// The current value of a gain.
    pub fn gain(&self, gain: Gain) -> f64 {
        let g = &self.weights.gains;
        let iota = self.scene.supervisor.iota_upper;
        match gain {
            Gain::KP => self.ibvs.k_p,
            Gain::KV => self.ibvs.k_v,
            Gain::AlphaV => g.alpha_v,
            Gain::BetaV => g.beta_v,
            Gain::AlphaW => g.alpha_w,
            Gain::BetaW => g.beta_w,
            Gain::Tau => g.tau,
            Gain::IotaUpperX => iota[0],
            Gain::IotaUpperY => iota[1],
            Gain::TauA => self.supervisor.tau_a,
        }
    }

    /// Change a gain from the next step on. A DMP gain refits the weights to the scene's
    /// demonstration (eq:Optimization depends on the gains) and recomputes P_d of
    /// (eq:DMP_Lyapunov); nothing changes when that fails. A value a scene file may not hold
    /// is refused with scene validation's message ([`Gain::validate`]), then one outside the
    /// slider's range.
    pub fn set_gain(&mut self, gain: Gain, value: f64) -> Result<(), TuningError> {
        gain.validate(value, &self.scene)?;
        let range = gain.range();
        if !range.contains(&value) {
            return Err(TuningError::OutOfRange {
                symbol: gain.symbol(),
                value,
                lower: *range.start(),
                upper: *range.end(),
            });
        }
        match gain {
            Gain::KP => {
                self.ibvs.k_p = value;
                self.scene.ibvs.k_p = value;
            }
            Gain::KV => {
                self.ibvs.k_v = value;
                self.scene.ibvs.k_v = value;
            }
            Gain::IotaUpperX => self.scene.supervisor.iota_upper[0] = value,
            Gain::IotaUpperY => self.scene.supervisor.iota_upper[1] = value,
            Gain::TauA => {
                self.supervisor.tau_a = value;
                self.scene.supervisor.tau_a = Some(value);
            }
            Gain::AlphaV => return self.refit(gain, value, |d| d.alpha_v = value),
            Gain::BetaV => return self.refit(gain, value, |d| d.beta_v = value),
            Gain::AlphaW => return self.refit(gain, value, |d| d.alpha_w = value),
            Gain::BetaW => return self.refit(gain, value, |d| d.beta_w = value),
            Gain::Tau => return self.refit(gain, value, |d| d.tau = value),
        }
        Ok(())
    }

    /// Refit the DMP with the scene's DMP section changed by `set`; the scene keeps the change
    /// only when the fit succeeds.
    fn refit(
        &mut self,
        gain: Gain,
        value: f64,
        set: impl FnOnce(&mut DmpSpec),
    ) -> Result<(), TuningError> {
        let mut spec = self.scene.dmp.clone();
        set(&mut spec);
        let gains = Gains::from(&spec);
        let refit_error = |message: String| TuningError::Refit {
            symbol: gain.symbol(),
            value,
            message,
        };
        let demonstration =
            Demonstration::read(&spec.demonstration).map_err(|e| refit_error(e.to_string()))?;
        self.weights = dmp::fit(&demonstration, gains.clone(), spec.basis_p, spec.basis_o)
            .map_err(|e| refit_error(e.to_string()))?;
        self.p_d = state::dmp_lyapunov_matrix(&gains, spec.epsilon_2);
        self.scene.dmp = spec;
        Ok(())
    }

    /// Hold the hand-held sheet over the marker where it is now, or take it away, from the next
    /// step on. Returns whether the scene has the sheet (see [`with_hand_sheet`]).
    pub fn cover_marker(&mut self, covered: bool) -> bool {
        let world_from_marker = self.marker.world_from_marker_at(self.world.time);
        let world_from_sheet =
            world_from_marker * Isometry3::from(Translation3::new(0.0, 0.0, SHEET_HEIGHT));
        self.world
            .hold_occluder(HAND_SHEET, &world_from_sheet, covered)
    }

    /// Move the marker by `(dx, dy)` metres along world x, y and turn it by `yaw` radians about
    /// its normal, from the next step on. The goal c* moves and turns with it; the DMP is not
    /// told. The loop's one state kept in c*, the integrated twist ξ_{c*} (see [`crate::twist`]),
    /// is re-expressed in the new c*, so the camera's twist in world (and in the camera frame)
    /// goes on where it was instead of turning with the marker.
    pub fn nudge_marker(&mut self, dx: f64, dy: f64, yaw: f64) {
        let world_from_old_goal = self.world_from_goal;
        self.marker.nudge(dx, dy, yaw);
        self.world_from_goal =
            self.marker.world_from_marker_at(self.world.time) * self.marker_from_goal;
        let new_goal_from_old_goal =
            self.world_from_goal.rotation.inverse() * world_from_old_goal.rotation;
        self.integrator.xi_goal =
            twist::rotate_twist(&new_goal_from_old_goal, &self.integrator.xi_goal);
    }

    /// Where the marker is now, world frame, metres.
    pub fn marker_position(&self) -> Vector3<f64> {
        self.marker
            .world_from_marker_at(self.world.time)
            .translation
            .vector
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const EXP1: &str = "scenes/exp1.toml";

    /// Experiment 1's scene text with `gain` set to `value` (the other ῑ component as `sim`
    /// has it), and `extra` keys of `[supervisor]`.
    fn scene_text(
        sim: &Simulation,
        gain: Gain,
        value: f64,
        extra: &[(&str, toml::Value)],
    ) -> String {
        let text = std::fs::read_to_string(EXP1).expect("exp1.toml");
        let mut doc: toml::Table = text.parse().expect("exp1.toml is TOML");
        let (section, key) = gain.scene_key().split_once('.').expect("section.key");
        let entry = match gain {
            Gain::IotaUpperX => toml::Value::from(vec![value, sim.gain(Gain::IotaUpperY)]),
            Gain::IotaUpperY => toml::Value::from(vec![sim.gain(Gain::IotaUpperX), value]),
            _ => toml::Value::from(value),
        };
        let table = doc
            .entry(section)
            .or_insert_with(|| toml::Table::new().into())
            .as_table_mut()
            .expect("a table");
        table.insert(key.to_owned(), entry);
        let supervisor = doc
            .entry("supervisor")
            .or_insert_with(|| toml::Table::new().into())
            .as_table_mut()
            .expect("a table");
        for (k, v) in extra {
            supervisor.insert((*k).to_owned(), v.clone());
        }
        toml::to_string(&doc).expect("serialisable")
    }

    /// The loader's message for `text`, and `set_gain`'s for the same value; they must agree.
    fn both_refuse(sim: &mut Simulation, gain: Gain, value: f64, text: &str) {
        let loaded = scene::parse(text, Path::new(EXP1))
            .err()
            .unwrap_or_else(|| panic!("{} = {value}: the scene loader accepts it", gain.symbol()));
        let before = sim.gain(gain);
        let refused = sim
            .set_gain(gain, value)
            .err()
            .unwrap_or_else(|| panic!("{} = {value}: set_gain accepts it", gain.symbol()));
        let (loaded, refused) = (loaded.to_string(), refused.to_string());
        assert!(
            loaded.ends_with(&format!(": {refused}")),
            "{}: the loader says {loaded:?}, set_gain says {refused:?}",
            gain.symbol()
        );
        assert_eq!(
            sim.gain(gain).to_bits(),
            before.to_bits(),
            "nothing changed"
        );
    }

    #[test]
    fn set_gain_refuses_what_scene_validation_refuses_with_the_same_message() {
        let scene = scene::load(Path::new(EXP1)).expect("exp1.toml");
        let mut sim = Simulation::new(scene).expect("simulation");
        for gain in Gain::ALL {
            for value in [0.0, -1.0, f64::NAN] {
                let text = scene_text(&sim, gain, value, &[]);
                both_refuse(&mut sim, gain, value, &text);
            }
        }
    }

    #[test]
    fn set_gain_keeps_the_upper_threshold_above_a_lower_one_as_validation_does() {
        let lower = [0.02, 0.03];
        let mut scene = scene::load(Path::new(EXP1)).expect("exp1.toml");
        scene.supervisor.iota_lower = Some(lower);
        let mut sim = Simulation::new(scene).expect("simulation");
        let extra = [("iota_lower", toml::Value::from(lower.to_vec()))];
        for (gain, value) in [(Gain::IotaUpperX, 0.015), (Gain::IotaUpperY, 0.03)] {
            let text = scene_text(&sim, gain, value, &extra);
            both_refuse(&mut sim, gain, value, &text);
        }
        assert!(
            sim.set_gain(Gain::IotaUpperX, 0.05).is_ok(),
            "above ι̲ is fine"
        );
    }
}
