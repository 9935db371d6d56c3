//! The control panel (egui): it draws a [`Status`] and turns what the user does into
//! [`Command`]s. It holds no simulation state of its own beyond the sliders being dragged.

use super::{Command, RunState, Speed, Status};
use crate::closed_loop::{Change, Gain};
use crate::scene::FeatureSource;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::servo::ServoLaw;
use dmp_ibvs_control::supervisor::Mode;
use egui::{Color32, RichText, Ui};
use std::path::Path;

/// One marker nudge: 1 cm, 5°.
const NUDGE_METRES: f64 = 0.01;
const NUDGE_DEGREES: f64 = 5.0;

/// The label of the press-and-hold button.
pub const COVER_LABEL: &str = "hold to cover the marker";

/// The label of the button that rewinds to the time typed beside it.
pub const REWIND_LABEL: &str = "rewind to";

/// The start of the label of the button that rewinds to the viewer's time cursor.
pub const REWIND_TO_CURSOR_LABEL: &str = "rewind to the cursor";

/// The panel's own state: slider values between the user's change and the thread's answer.
#[derive(Debug, Default)]
pub struct Panel {
    values: Vec<(Gain, f64)>,
    generation: Option<u64>,
    covering: bool,
    /// The time typed to rewind to, seconds.
    rewind_to: f64,
    /// Where the viewer's time cursor is on `sim_time`, seconds (the window tells).
    cursor: Option<f64>,
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    )
}

impl Panel {
    /// Where the viewer's time cursor is on `sim_time`, seconds: "rewind to the cursor" goes
    /// there (none: the viewer shows another timeline, or has not said).
    pub fn set_cursor(&mut self, cursor: Option<f64>) {
        self.cursor = cursor;
    }

    /// Draw the panel for `status`; every action goes to `send`.
    pub fn ui(&mut self, ui: &mut Ui, status: &Status, send: &mut dyn FnMut(Command)) {
        if self.generation != Some(status.generation) || self.values.len() != status.gains.len() {
            self.values = status.gains.clone();
            self.generation = Some(status.generation);
        }
        ui.heading("dmp-ibvs");
        self.scene_ui(ui, status, send);
        ui.separator();
        status_ui(ui, status);
        ui.separator();
        self.rewind_ui(ui, status, send);
        ui.separator();
        self.marker_ui(ui, status, send);
        ui.separator();
        self.gains_ui(ui, status, send);
    }

    fn scene_ui(&mut self, ui: &mut Ui, status: &Status, send: &mut dyn FnMut(Command)) {
        egui::ComboBox::from_label("scene")
            .selected_text(file_name(&status.scene_file))
            .show_ui(ui, |ui| {
                for scene in &status.scenes {
                    let chosen = *scene == status.scene_file;
                    if ui.selectable_label(chosen, file_name(scene)).clicked() && !chosen {
                        send(Command::Scene(scene.clone()));
                    }
                }
            });
        ui.label(RichText::new(&status.scene_name).small());
        if let Some(error) = &status.error {
            ui.colored_label(Color32::from_rgb(230, 80, 60), error);
        }
        ui.horizontal(|ui| {
            if ui.button("Run").clicked() {
                send(Command::Run);
            }
            if ui.button("Pause").clicked() {
                send(Command::Pause);
            }
            if ui
                .button("Step")
                .on_hover_text("one camera frame")
                .clicked()
            {
                send(Command::Step);
            }
            if ui.button("Reset").clicked() {
                send(Command::Reset);
            }
        });
        ui.horizontal(|ui| {
            for speed in [Speed::Slow, Speed::RealTime, Speed::Fastest] {
                if ui
                    .selectable_label(status.speed == speed, speed.label())
                    .clicked()
                {
                    send(Command::Speed(speed));
                }
            }
        });
        ui.label("at the next Reset:");
        ui.horizontal(|ui| {
            for controller in <Controller as strum::IntoEnumIterator>::iter() {
                let label: &str = controller.into();
                if ui
                    .selectable_label(status.next_controller == controller, label)
                    .clicked()
                {
                    send(Command::Controller(controller));
                }
            }
        });
        let next_features = status.next_features.or(status.features);
        ui.horizontal(|ui| {
            for (features, label) in [
                (FeatureSource::Detected, "detected"),
                (FeatureSource::Projected, "projected"),
            ] {
                if ui
                    .selectable_label(next_features == Some(features), label)
                    .clicked()
                {
                    send(Command::Features(features));
                }
            }
        });
        let next_law = status.next_law.or(status.law);
        ui.horizontal(|ui| {
            for law in <ServoLaw as strum::IntoEnumIterator>::iter() {
                let label: &str = law.into();
                if ui.selectable_label(next_law == Some(law), label).clicked() {
                    send(Command::ServoLaw(law));
                }
            }
        });
    }

    fn gains_ui(&mut self, ui: &mut Ui, status: &Status, send: &mut dyn FnMut(Command)) {
        ui.strong("gains and thresholds");
        egui::Grid::new("gains").num_columns(2).show(ui, |ui| {
            for (gain, value) in &mut self.values {
                let label = ui.label(gain.symbol());
                let changed = ui
                    .add(
                        egui::Slider::new(value, gain.range())
                            .logarithmic(true)
                            .smallest_positive(1e-3),
                    )
                    .labelled_by(label.id)
                    .changed();
                if changed {
                    send(Command::Change(Change::Gain(*gain, *value)));
                }
                ui.end_row();
            }
        });
        for (condition, holds) in &status.conditions {
            let (mark, color) = if *holds {
                ("✔", Color32::from_rgb(80, 190, 90))
            } else {
                ("❌ fails:", Color32::from_rgb(230, 80, 60))
            };
            ui.colored_label(color, format!("{mark} {condition}"));
        }
        theory_ui(ui, status);
    }

    /// Rewind to the cursor or a typed time; what the next action will branch, or which branch
    /// runs.
    fn rewind_ui(&mut self, ui: &mut Ui, status: &Status, send: &mut dyn FnMut(Command)) {
        ui.strong("rewind and branch");
        ui.horizontal(|ui| {
            if ui.button(REWIND_LABEL).clicked() {
                send(Command::Rewind(self.rewind_to));
            }
            let range = status.earliest..=status.t.max(status.earliest);
            ui.add(
                egui::DragValue::new(&mut self.rewind_to)
                    .range(range)
                    .speed(0.01)
                    .fixed_decimals(3)
                    .suffix(" s"),
            );
        });
        let cursor = self.cursor.filter(|t| *t < status.t);
        let label = match cursor {
            Some(t) => format!("{REWIND_TO_CURSOR_LABEL} ({t:.3} s)"),
            None => format!("{REWIND_TO_CURSOR_LABEL} (move it back first)"),
        };
        if ui
            .add_enabled(cursor.is_some(), egui::Button::new(label))
            .clicked()
            && let Some(t) = cursor
        {
            send(Command::Rewind(t));
        }
        if let Some(t) = status.rewound {
            ui.label(format!(
                "at {t:.3} s: the next action (a change, run or step) starts a branch"
            ));
        } else if let Some(branch) = &status.branch {
            ui.label(branch.to_string());
        }
    }

    fn marker_ui(&mut self, ui: &mut Ui, status: &Status, send: &mut dyn FnMut(Command)) {
        ui.strong("marker");
        let held = ui.button(COVER_LABEL).is_pointer_button_down_on();
        if held != self.covering {
            self.covering = held;
            send(Command::Change(Change::Cover(held)));
        }
        let (m, deg) = (NUDGE_METRES, NUDGE_DEGREES.to_radians());
        ui.horizontal(|ui| {
            for (label, dx, dy, yaw) in [
                ("x −1 cm", -m, 0.0, 0.0),
                ("x +1 cm", m, 0.0, 0.0),
                ("y −1 cm", 0.0, -m, 0.0),
                ("y +1 cm", 0.0, m, 0.0),
                ("yaw −5°", 0.0, 0.0, -deg),
                ("yaw +5°", 0.0, 0.0, deg),
            ] {
                if ui.small_button(label).clicked() {
                    send(Command::Change(Change::NudgeMarker { dx, dy, yaw }));
                }
            }
        });
        let [x, y, z] = status.marker;
        ui.label(format!(
            "at ({x:.3}, {y:.3}, {z:.3}) m{}",
            if status.covered { ", covered" } else { "" }
        ));
    }
}

fn status_ui(ui: &mut Ui, status: &Status) {
    ui.strong("status");
    let state = match &status.state {
        RunState::Paused => "paused".to_owned(),
        RunState::Running => "running".to_owned(),
        RunState::Ended(why) => format!("ended: {why}"),
        RunState::Failed(why) => format!("failed: {why}"),
    };
    let mode = match status.mode {
        Some(Mode::Dmp) => "DMP",
        Some(Mode::Ibvs) => "IBVS",
        None => "—",
    };
    let v_sigma = status
        .v_sigma
        .map_or_else(|| "—".to_owned(), |v| format!("{v:.4}"));
    egui::Grid::new("status").num_columns(2).show(ui, |ui| {
        for (name, value) in [
            ("state", state),
            ("t", format!("{:.3} s", status.t)),
            ("frames", status.frames.to_string()),
            ("σ", mode.to_owned()),
            ("N_σ", status.n_sigma.to_string()),
            ("t_e", format!("{:.3} s", status.t_e)),
            ("t_c left", format!("{:.3} s", status.t_c_left)),
            ("‖e_p‖", format!("{:.4}", status.e_p)),
            ("V_σ", v_sigma),
            (
                "corners",
                format!(
                    "{} of 4 visible{}",
                    status.corners_visible,
                    if status.usable { ", usable" } else { "" }
                ),
            ),
        ] {
            ui.label(name);
            ui.label(value);
            ui.end_row();
        }
    });
    match &status.last_switch {
        Some(switch) => ui.label(format!("last switch at {:.3} s: {switch}", switch.t)),
        None => ui.label("no switch yet"),
    };
}

/// The theorems' conditions on the run so far, each with its verdict and number.
fn theory_ui(ui: &mut Ui, status: &Status) {
    use crate::theory::Verdict;
    if status.theory.is_empty() {
        return;
    }
    egui::CollapsingHeader::new("theorems on this run")
        .default_open(true)
        .show(ui, |ui| {
            for c in &status.theory {
                let (mark, color) = match c.verdict {
                    Verdict::Holds => ("✔", Color32::from_rgb(80, 190, 90)),
                    Verdict::Fails => ("❌ fails:", Color32::from_rgb(230, 80, 60)),
                    Verdict::NotApplicable => ("– n/a:", Color32::GRAY),
                };
                ui.colored_label(color, format!("{mark} ({}) {}", c.key.label(), c.detail));
            }
        });
}
