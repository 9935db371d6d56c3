//! The default viewer layout: 3D scene and camera image on the left, the paper's figure panels
//! (acceleration, e_p, e_i, V_σ) and the switching lane and log on the right.

use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial2DView, Spatial3DView, StateTimelineView, Tabs,
    TextLogView, TimeSeriesView, Vertical,
};

fn series(name: &str, contents: &[&str]) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_contents(contents.iter().map(|c| c.to_string()))
        .into()
}

/// The blueprint sent with every recording.
pub fn default_blueprint() -> Blueprint {
    let left = Vertical::new([
        Spatial3DView::new("world").with_origin("world").into(),
        Spatial2DView::new("camera image")
            .with_origin("world/camera/image")
            .into(),
    ])
    .with_row_shares([0.6, 0.4]);
    let figures = Vertical::new([
        series("(a) camera acceleration", &["signals/accel"]),
        series("(b) pose error e_p", &["signals/e_p"]),
        series("(c) image error e_i", &["signals/e_i"]),
        series("(d) Lyapunov V_d, V_v", &["signals/V_d", "signals/V_v"]),
        StateTimelineView::new("mode σ and occluders")
            .with_contents(["events/mode".to_owned(), "events/occluders/**".to_owned()])
            .into(),
    ]);
    let more = Tabs::new([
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
    ]);
    let right = Vertical::new([
        figures.into(),
        more.into(),
        TextLogView::new("switching events")
            .with_origin("events")
            .into(),
    ])
    .with_row_shares([0.65, 0.2, 0.15]);
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([0.5, 0.5]))
}
