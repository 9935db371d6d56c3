//! Gains and thresholds changed while the loop runs (the workbench's sliders), and what a
//! person does to the scene: a sheet held over the marker, the marker nudged.

use super::{SetupError, Simulation};
use crate::scene::{self, DmpSpec, Invalid, Occluder, Scene};
use dmp_ibvs_control::controller::{Controller, Tuning};
use dmp_ibvs_control::demonstration::{Demonstration, DemonstrationError};
use dmp_ibvs_control::dmp::FitError;
use nalgebra::{Isometry3, Translation3, Vector3};
use std::ops::RangeInclusive;

/// The occluder the workbench holds over the marker ("cover the marker").
pub const HAND_SHEET: &str = "hand_sheet";

/// How far above the marker's face the hand-held sheet is, metres (as Experiment 2's sheet).
const SHEET_HEIGHT: f64 = 0.05;

/// A gain or threshold that can change while the loop runs.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, strum::EnumIter, strum::IntoStaticStr,
)]
#[strum(serialize_all = "snake_case")]
pub enum Gain {
    /// k_p of (eq:IBVS_control).
    #[strum(serialize = "k_p")]
    KP,
    /// k_v of (eq:IBVS_control).
    #[strum(serialize = "k_v")]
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

/// What the workbench knows of a gain: its symbol, its scene key and its slider's range.
struct GainSpec {
    symbol: &'static str,
    scene_key: &'static str,
    range: RangeInclusive<f64>,
}

impl Gain {
    /// Every gain, in the panel's order.
    pub fn all() -> impl Iterator<Item = Gain> {
        <Gain as strum::IntoEnumIterator>::iter()
    }

    /// The one table of the gains' names and ranges (both ῑ components share
    /// `supervisor.iota_upper`).
    fn spec(self) -> GainSpec {
        let (symbol, scene_key, range) = match self {
            Gain::KP => ("k_p", "ibvs.k_p", 0.0..=20.0),
            Gain::KV => ("k_v", "ibvs.k_v", 0.0..=20.0),
            Gain::AlphaV => ("α_v", "dmp.alpha_v", 0.1..=400.0),
            Gain::BetaV => ("β_v", "dmp.beta_v", 0.1..=100.0),
            Gain::AlphaW => ("α_ω", "dmp.alpha_w", 0.1..=400.0),
            Gain::BetaW => ("β_ω", "dmp.beta_w", 0.1..=100.0),
            Gain::Tau => ("τ", "dmp.tau", 0.5..=60.0),
            Gain::IotaUpperX => ("ῑ_x", "supervisor.iota_upper", 0.01..=2.0),
            Gain::IotaUpperY => ("ῑ_y", "supervisor.iota_upper", 0.01..=2.0),
            Gain::TauA => ("τ_a", "supervisor.tau_a", 0.0..=60.0),
        };
        GainSpec {
            symbol,
            scene_key,
            range,
        }
    }

    /// The paper's symbol.
    pub fn symbol(self) -> &'static str {
        self.spec().symbol
    }

    /// A name fit for an entity path (`signals/ui/<key>`).
    pub fn key(self) -> &'static str {
        self.into()
    }

    /// Its key in a scene file.
    pub fn scene_key(self) -> &'static str {
        self.spec().scene_key
    }

    /// The slider's range.
    pub fn range(self) -> RangeInclusive<f64> {
        self.spec().range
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
}

/// What a person changes in a running simulation, from the next step on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    /// A gain or threshold.
    Gain(Gain, f64),
    /// Hold the hand-held sheet over the marker where it is now (`true`), or take it away (see
    /// [`with_hand_sheet`]).
    Cover(bool),
    /// Move the marker by `(dx, dy)` metres along world x, y and turn it by `yaw` radians about
    /// its normal. The goal c* moves and turns with it; the DMP is not told.
    NudgeMarker {
        /// Along world x, metres.
        dx: f64,
        /// Along world y, metres.
        dy: f64,
        /// About the marker's normal, radians.
        yaw: f64,
    },
}

impl std::fmt::Display for Change {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Change::Gain(gain, value) => write!(f, "{} = {value}", gain.symbol()),
            Change::Cover(true) => f.write_str("sheet held over the marker"),
            Change::Cover(false) => f.write_str("sheet taken away"),
            Change::NudgeMarker { dx, dy, yaw } => write!(
                f,
                "marker moved by ({dx:+.3} m, {dy:+.3} m, {:+.1}°)",
                yaw.to_degrees()
            ),
        }
    }
}

/// A change that could not be applied; nothing changed.
#[derive(Debug, thiserror::Error)]
pub enum ChangeError {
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
    /// The demonstration could not be read again to refit the DMP with the new gains.
    #[error("refitting the DMP with {symbol} = {value}")]
    Demonstration {
        /// The gain's symbol.
        symbol: &'static str,
        /// The value asked for.
        value: f64,
        /// Why.
        #[source]
        source: DemonstrationError,
    },
    /// The DMP could not be refitted with the new gains.
    #[error("refitting the DMP with {symbol} = {value}")]
    Refit {
        /// The gain's symbol.
        symbol: &'static str,
        /// The value asked for.
        value: f64,
        /// Why.
        #[source]
        source: FitError,
    },
    /// The scene has no hand-held sheet to hold.
    #[error("this scene has no hand-held sheet")]
    NoSheet,
}

/// A value scene validation takes for `gain` in `scene` ([`Gain::validate`]), then one within
/// the slider's range.
fn check_gain(gain: Gain, value: f64, scene: &Scene) -> Result<(), ChangeError> {
    gain.validate(value, scene)?;
    let range = gain.range();
    if !range.contains(&value) {
        return Err(ChangeError::OutOfRange {
            symbol: gain.symbol(),
            value,
            lower: *range.start(),
            upper: *range.end(),
        });
    }
    Ok(())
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
    /// A simulation a person works in: the scene with the hand-held sheet (see
    /// [`with_hand_sheet`]) and a marker that may be nudged (its pose is logged every step).
    pub fn interactive(scene: Scene, controller: Controller) -> Result<Self, SetupError> {
        let mut sim = Self::new(with_hand_sheet(scene), controller)?;
        sim.target.marker.movable = true;
        Ok(sim)
    }

    /// The current value of a gain.
    pub fn gain(&self, gain: Gain) -> f64 {
        let c = &self.controller;
        let g = &c.weights().gains;
        let iota = c.params().supervisor.iota_upper;
        match gain {
            Gain::KP => c.ibvs().k_p,
            Gain::KV => c.ibvs().k_v,
            Gain::AlphaV => g.alpha_v,
            Gain::BetaV => g.beta_v,
            Gain::AlphaW => g.alpha_w,
            Gain::BetaW => g.beta_w,
            Gain::Tau => g.tau,
            Gain::IotaUpperX => iota[0],
            Gain::IotaUpperY => iota[1],
            Gain::TauA => c.supervisor().tau_a,
        }
    }

    /// The checks [`Simulation::apply`] makes of `change` before it changes anything (a DMP
    /// gain's refit can still fail, when the demonstration cannot be read again).
    pub fn check(&self, change: Change) -> Result<(), ChangeError> {
        match change {
            Change::Gain(gain, value) => check_gain(gain, value, &self.scene),
            Change::Cover(_) if !self.plant.world().has_occluder(HAND_SHEET) => {
                Err(ChangeError::NoSheet)
            }
            Change::Cover(_) | Change::NudgeMarker { .. } => Ok(()),
        }
    }

    /// Apply what a person changes, from the next step on; on an error nothing changed.
    pub fn apply(&mut self, change: Change) -> Result<(), ChangeError> {
        match change {
            Change::Gain(gain, value) => self.set_gain(gain, value),
            Change::Cover(covered) => self.cover_marker(covered),
            Change::NudgeMarker { dx, dy, yaw } => {
                self.nudge_marker(dx, dy, yaw);
                Ok(())
            }
        }
    }

    /// A gain changed. A DMP gain refits the weights to the scene's demonstration
    /// (eq:Optimization depends on the gains), which recomputes P_d of (eq:DMP_Lyapunov). A
    /// value a scene file may not hold is refused with scene validation's message
    /// ([`Gain::validate`]), then one outside the slider's range.
    fn set_gain(&mut self, gain: Gain, value: f64) -> Result<(), ChangeError> {
        check_gain(gain, value, &self.scene)?;
        // The scene is the record of the current values: it changes once the controller took
        // the value.
        let mut scene = self.scene.clone();
        let s = &mut scene;
        let tuning = match gain {
            Gain::KP => {
                s.ibvs.k_p = value;
                Tuning::KP(value)
            }
            Gain::KV => {
                s.ibvs.k_v = value;
                Tuning::KV(value)
            }
            Gain::IotaUpperX | Gain::IotaUpperY => {
                s.supervisor.iota_upper[usize::from(gain == Gain::IotaUpperY)] = value;
                Tuning::IotaUpper(s.supervisor.iota_upper)
            }
            Gain::TauA => {
                s.supervisor.tau_a = Some(value);
                Tuning::TauA(value)
            }
            Gain::AlphaV => return self.refit(gain, value, |d| d.alpha_v = value),
            Gain::BetaV => return self.refit(gain, value, |d| d.beta_v = value),
            Gain::AlphaW => return self.refit(gain, value, |d| d.alpha_w = value),
            Gain::BetaW => return self.refit(gain, value, |d| d.beta_w = value),
            Gain::Tau => return self.refit(gain, value, |d| d.tau = value),
        };
        self.controller.retune(tuning)?;
        self.scene = scene;
        Ok(())
    }

    /// Refit the DMP with the scene's DMP section changed by `set`; the scene keeps the change
    /// only when the fit succeeds.
    fn refit(
        &mut self,
        gain: Gain,
        value: f64,
        set: impl FnOnce(&mut DmpSpec),
    ) -> Result<(), ChangeError> {
        let mut spec = self.scene.dmp.clone();
        set(&mut spec);
        let (symbol, value) = (gain.symbol(), value);
        let demonstration = Demonstration::read(&spec.demonstration).map_err(|source| {
            ChangeError::Demonstration {
                symbol,
                value,
                source,
            }
        })?;
        let weights = spec
            .fit(&demonstration)
            .map_err(|source| ChangeError::Refit {
                symbol,
                value,
                source,
            })?;
        self.controller.retune(Tuning::Weights(Box::new(weights)))?;
        self.scene.dmp = spec;
        Ok(())
    }

    /// Hold the hand-held sheet over the marker where it is now, or take it away.
    fn cover_marker(&mut self, covered: bool) -> Result<(), ChangeError> {
        let world_from_marker = self.target.marker.world_from_marker_at(self.time());
        let world_from_sheet =
            world_from_marker * Isometry3::from(Translation3::new(0.0, 0.0, SHEET_HEIGHT));
        let held = self
            .plant
            .world_mut()
            .hold_occluder(HAND_SHEET, &world_from_sheet, covered);
        if held {
            Ok(())
        } else {
            Err(ChangeError::NoSheet)
        }
    }

    /// Move the marker by `(dx, dy)` metres along world x, y and turn it by `yaw` radians about
    /// its normal. The loop's one state kept in c*, the twist ξ_{c*} (see
    /// [`dmp_ibvs_control::twist`]), is re-expressed in the new c*, so the camera's twist in
    /// world (and in the camera frame) goes on where it was instead of turning with the marker.
    fn nudge_marker(&mut self, dx: f64, dy: f64, yaw: f64) {
        let t = self.time();
        let world_from_old_goal = self.target.world_from_goal(t);
        self.target.marker.nudge(dx, dy, yaw);
        let world_from_goal = self.target.world_from_goal(t);
        let new_goal_from_old_goal =
            world_from_goal.rotation.inverse() * world_from_old_goal.rotation;
        self.plant.turn_goal(&new_goal_from_old_goal);
    }

    /// Where the marker is now, world frame, metres.
    pub fn marker_position(&self) -> Vector3<f64> {
        self.target
            .marker
            .world_from_marker_at(self.time())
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
            .apply(Change::Gain(gain, value))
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
        let mut sim = Simulation::new(scene, Controller::Switched).expect("simulation");
        for gain in Gain::all() {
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
        let mut sim = Simulation::new(scene, Controller::Switched).expect("simulation");
        let extra = [("iota_lower", toml::Value::from(lower.to_vec()))];
        for (gain, value) in [(Gain::IotaUpperX, 0.015), (Gain::IotaUpperY, 0.03)] {
            let text = scene_text(&sim, gain, value, &extra);
            both_refuse(&mut sim, gain, value, &text);
        }
        assert!(
            sim.apply(Change::Gain(Gain::IotaUpperX, 0.05)).is_ok(),
            "above ι̲ is fine"
        );
    }
}
