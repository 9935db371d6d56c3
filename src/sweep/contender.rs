//! What a sweep compares: a controller with the visual-servo law it runs.

use crate::scene::Scene;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::servo::ServoLaw;
use std::fmt;

/// A controller and the visual-servo law it runs: a row key of `runs.csv`, a row of the
/// summary. The DMP alone runs no law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Contender {
    /// The controller.
    pub controller: Controller,
    /// The servo law of `switched` and of the law alone (`ibvs`); none for `dmp`.
    pub law: Option<ServoLaw>,
}

impl Contender {
    /// Every controller with every law, in the sweep file's order: the DMP alone once.
    pub fn all(controllers: &[Controller], laws: &[ServoLaw]) -> Vec<Contender> {
        controllers
            .iter()
            .flat_map(|&controller| {
                let laws: Vec<Option<ServoLaw>> = match controller {
                    Controller::Dmp => vec![None],
                    Controller::Switched | Controller::Ibvs => {
                        laws.iter().copied().map(Some).collect()
                    }
                };
                laws.into_iter()
                    .map(move |law| Contender { controller, law })
            })
            .collect()
    }

    /// The contender's name in file names and entity paths: `switched_pbvs`, `pbvs_alone`,
    /// `dmp_alone`.
    pub fn slug(&self) -> String {
        match (self.controller, self.law) {
            (Controller::Switched, Some(law)) => format!("switched_{law}"),
            (_, Some(law)) => format!("{law}_alone"),
            (controller, None) => format!("{controller}_alone"),
        }
    }

    /// Set the contender's law in `scene` (as the report's `Variant::apply` sets a variant).
    pub fn apply(&self, scene: &mut Scene) {
        if let Some(law) = self.law {
            scene.servo.law = law;
        }
    }
}

/// `switched (pbvs)`, `pbvs alone` (the `ibvs` controller with that law), `dmp alone`.
impl fmt::Display for Contender {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.controller, self.law) {
            (Controller::Switched, Some(law)) => write!(f, "switched ({law})"),
            (_, Some(law)) => write!(f, "{law} alone"),
            (controller, None) => write!(f, "{controller} alone"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each controller runs each law, the DMP alone once, in the order the sweep file names
    /// them.
    #[test]
    fn every_controller_runs_every_law_and_the_dmp_once() {
        let all = Contender::all(
            &[Controller::Ibvs, Controller::Dmp, Controller::Switched],
            &[ServoLaw::Pbvs, ServoLaw::Ibvs],
        );
        let names: Vec<String> = all.iter().map(Contender::slug).collect();
        assert_eq!(
            names,
            [
                "pbvs_alone",
                "ibvs_alone",
                "dmp_alone",
                "switched_pbvs",
                "switched_ibvs"
            ]
        );
        assert_eq!(all[3].to_string(), "switched (pbvs)");
        assert_eq!(all[0].to_string(), "pbvs alone");
    }
}
