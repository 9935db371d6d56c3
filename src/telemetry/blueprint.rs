//! The default viewer layout, made to be read at 1600×1000: the paper's figure panels (a)-(d) in
//! a 2×2 grid with the switching lane under them; the 3D scene and the camera image beside them;
//! the other signals and the event log in tabs. The time panel opens on `sim_time`, following the
//! newest data; the time, blueprint and selection panels start collapsed to leave room for the
//! plots.

use super::SIM_TIME;
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial2DView,
    Spatial3DView, StateTimelineView, Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

fn series(name: &str, contents: &[&str]) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_contents(contents.iter().map(|c| c.to_string()))
        .into()
}

/// The blueprint sent with every recording.
pub fn default_blueprint() -> Blueprint {
    let scene = Vertical::new([
        Spatial3DView::new("world").with_origin("world").into(),
        Spatial2DView::new("camera image")
            .with_origin("world/camera/image")
            .into(),
    ])
    .with_row_shares([0.5, 0.5]);
    let figures = Grid::new([
        series("(a) camera acceleration", &["signals/accel"]),
        series("(b) pose error e_p", &["signals/e_p"]),
        series("(c) image error e_i", &["signals/e_i"]),
        series("(d) Lyapunov V_d, V_v", &["signals/V_d", "signals/V_v"]),
    ]);
    let lane = StateTimelineView::new("mode σ and occluders")
        .with_contents(["events/mode".to_owned(), "events/occluders/**".to_owned()]);
    let more = Tabs::new([
        TextLogView::new("switching events")
            .with_origin("events")
            .into(),
        series("joints q", &["signals/q"]),
        series("joint rates", &["signals/qdot", "signals/qdot_command"]),
        series("twist ξ_c*", &["signals/xi"]),
        series(
            "supervisor",
            &[
                "signals/supervisor",
                "signals/compensation_left",
                "signals/usable",
                "signals/mode",
            ],
        ),
        series("panel actions", &["signals/ui/**"]),
    ]);
    let plots = Vertical::new([figures.into(), lane.into(), more.into()])
        .with_row_shares([0.64, 0.1, 0.26]);
    Blueprint::new(Horizontal::new([plots.into(), scene.into()]).with_column_shares([0.62, 0.38]))
        .with_time_panel(
            TimePanel::new()
                .with_timeline(SIM_TIME)
                .with_play_state(PlayState::Following)
                .with_state(PanelState::Collapsed),
        )
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
}
