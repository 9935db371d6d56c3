//! The default viewer layout, made to be read at 1600×1000: the paper's figure panels (a)-(d) in
//! a 2×2 grid with the switching lane under them; the 3D scene and the camera image beside them;
//! the other signals and the event log in tabs, beside χ and V̇_c of the theory check when the
//! run checks the theory (the joints' and the theory's tabs only when the recording has them:
//! [`Contents`]). The time panel opens on `sim_time`, following the newest data; the time,
//! blueprint and selection panels start collapsed to leave room for the plots.

use super::{SIM_TIME, TelemetryError};
use rerun::blueprint::components::{LinkAxis, PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal,
    SelectionPanel, Spatial2DView, Spatial3DView, StateTimelineView, Tabs, TextLogView, TimePanel,
    TimeSeriesView, Vertical,
};
use rerun::external::arrow::array::{Array as _, StringArray};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{PlotLegend, TimeAxis, ViewBlueprint};
use rerun::log::{Chunk, LogMsg, RowId};
use rerun::{RecordingStreamBuilder, StoreKind};

/// A time series view of `contents`, each with its branches (`<path>/branches/<n>`, issue 30):
/// a branch's future is drawn over the original's without another blueprint.
fn series(name: &str, contents: &[&str]) -> ContainerLike {
    TimeSeriesView::new(name)
        .with_contents(contents.iter().map(|c| with_branches(c)))
        .into()
}

/// `path` and everything under it (its branches), unless it already says so.
fn with_branches(path: &str) -> String {
    match path.ends_with("/**") {
        true => path.to_owned(),
        false => format!("{path}/**"),
    }
}

/// What a recording has that its layout depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Contents {
    /// The plant has joints (an arm): the joints' q and rates have their tabs. The free camera
    /// has none, and no joint series to plot.
    pub joints: bool,
    /// The run checks the theory: its plots (χ, V̇_c beside the tabs, the theory's tabs) are
    /// laid out. Without it (`--theory off`, a law other than the paper's) they would be empty.
    pub theory: bool,
}

/// The blueprint as messages for `RecordingStream::send_blueprint`, made the recording's
/// default and active (the web viewer otherwise keeps the layout it guessed before the
/// blueprint was ingested), with the mode lane's time axis linked to the global one. The 0.36 Rust API has no
/// setter for a state timeline's time axis; left alone, the lane keeps the range it auto-fitted
/// when first drawn (the first seconds of a live run), while linked it spans the whole timeline
/// so far, so σ at the time cursor is the σ of that step.
pub fn default_blueprint_messages(
    contents: Contents,
) -> Result<(Vec<LogMsg>, BlueprintActivationCommand), TelemetryError> {
    let (memory, storage) = RecordingStreamBuilder::new("dmp-ibvs").memory()?;
    let activation = BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    default_blueprint(contents).send(&memory, activation)?;
    memory
        .flush_blocking()
        .map_err(|e| TelemetryError::Flush(Box::new(e)))?;
    let mut command = None;
    let mut messages = Vec::new();
    for message in storage.take() {
        match message {
            LogMsg::BlueprintActivationCommand(c) => command = Some(c),
            m if m.store_id().kind() == StoreKind::Blueprint => messages.push(m),
            _ => {}
        }
    }
    let command = command.ok_or(TelemetryError::NoBlueprintActivation)?;
    let views: Vec<(String, String, String)> = messages.iter().filter_map(view_of).collect();
    let mut properties = Vec::new();
    for (path, class, name) in views {
        if class == "StateTimeline" {
            let time_axis = TimeAxis::new().with_link(LinkAxis::LinkToGlobal);
            properties.push(property(&command, &format!("{path}/TimeAxis"), &time_axis)?);
        }
        if class == "TimeSeries" && FIGURES.iter().any(|f| name.starts_with(f)) {
            let legend = PlotLegend::new().with_visible(false);
            properties.push(property(&command, &format!("{path}/PlotLegend"), &legend)?);
        }
    }
    messages.extend(properties);
    Ok((messages, command))
}

/// The views always on screen, whose legends are hidden: the figure panels (a)-(d) and the two
/// theory plots beside the tabs. At 1600×1000 each is 150-190 px tall, and a legend of two or
/// three rows (eight in (d)) covered the curves in any corner (issue 30, item 6). A curve's
/// name shows on hovering it; the view's selection panel turns the legend back on. The tabs,
/// opened to read their signals, keep theirs.
const FIGURES: [&str; 6] = [
    "(a)",
    "(b)",
    "(c)",
    "(d)",
    "χ = ",
    "corrected Theorem 1: V̇_c",
];

/// A view property of the blueprint as a message: `archetype` at `path`.
fn property(
    command: &BlueprintActivationCommand,
    path: &str,
    archetype: &impl rerun::AsComponents,
) -> Result<LogMsg, TelemetryError> {
    let timepoint = [(rerun::Timeline::new_sequence("blueprint"), 0)];
    let chunk = Chunk::builder(path)
        .with_archetype(RowId::new(), timepoint, archetype)
        .build()
        .and_then(|chunk| chunk.to_arrow_msg())
        .map_err(|e| TelemetryError::Columns(Box::new(e)))?;
    Ok(LogMsg::ArrowMsg(command.blueprint_id.clone(), chunk))
}

/// The blueprint path, class and display name of the view `message` logs, if it logs one.
fn view_of(message: &LogMsg) -> Option<(String, String, String)> {
    let LogMsg::ArrowMsg(_, arrow) = message else {
        return None;
    };
    let chunk = Chunk::from_arrow_msg(arrow).ok()?;
    let text = |component| {
        let array = chunk.raw_component_array(component)?;
        let strings = array.as_any().downcast_ref::<StringArray>()?;
        (!strings.is_empty()).then(|| strings.value(0).to_owned())
    };
    let class = text(ViewBlueprint::descriptor_class_identifier().component)?;
    let name = text(ViewBlueprint::descriptor_display_name().component).unwrap_or_default();
    Some((chunk.entity_path().to_string(), class, name))
}

/// The blueprint sent with every recording of `contents`.
pub fn default_blueprint(contents: Contents) -> Blueprint {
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
        series(
            "(d) Lyapunov log10 V_d, log10 V_v, their envelopes, the corrected log10 V_c; ◆ switches",
            &[
                "signals/log10_V_d",
                "signals/log10_V_v",
                "signals/theory/log10_V_d_bound",
                "signals/theory/log10_V_v_bound",
                "signals/theory/log10_V_c",
                "signals/theory/log10_V_c_bound",
                "signals/theory/log10_V_c_tail_bound",
                "signals/log10_V_switch",
            ],
        ),
    ]);
    let lane = StateTimelineView::new("mode σ and occluders").with_contents([
        with_branches("events/mode"),
        "events/occluders/**".to_owned(),
    ]);
    let events = TextLogView::new("switching events")
        .with_origin("events")
        .into();
    let tabs = std::iter::once(events)
        .chain(joint_tabs().into_iter().filter(|_| contents.joints))
        .chain([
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
            series(
                "Lyapunov V_d, V_v (linear) and their envelopes",
                &[
                    "signals/V_d",
                    "signals/V_v",
                    "signals/theory/V_d_bound",
                    "signals/theory/V_v_bound",
                ],
            ),
        ])
        .chain(theory_tabs().into_iter().filter(|_| contents.theory))
        .chain([series("panel actions", &["signals/ui/**"])]);
    let more = Tabs::new(tabs).into();
    let bottom = match contents.theory {
        true => Horizontal::new([more, theory_beside_tabs().into()])
            .with_column_shares([0.62, 0.38])
            .into(),
        false => more,
    };
    let plots =
        Vertical::new([figures.into(), lane.into(), bottom]).with_row_shares([0.58, 0.17, 0.25]);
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

/// The joints' tabs: q, and the rates measured and commanded.
fn joint_tabs() -> [ContainerLike; 2] {
    [
        series("joints q", &["signals/q"]),
        series("joint rates", &["signals/qdot", "signals/qdot_command"]),
    ]
}

/// The theory's tabs: the Lyapunov functions at x, μ, N_σ, the forcing term and λ_v, and the
/// corrected Theorem 1's V_c.
fn theory_tabs() -> [ContainerLike; 5] {
    [
        series(
            "theory: V_d(x), V_v(x)",
            &["signals/theory/V_d", "signals/theory/V_v"],
        ),
        series(
            "theory: μ measured, Algorithm 1's μ (eq:Multiple_Lyapunov_Functions)",
            &["signals/theory/mu", "signals/theory/mu_bound"],
        ),
        series(
            "theory: N_σ and N_0 + t/τ_a (eq:Dwell_time_condition)",
            &["signals/theory/N_sigma", "signals/theory/N_sigma_bound"],
        ),
        series(
            "theory: forcing ‖ΘᵀΨ‖ (Assumption 4), λ_v",
            &["signals/theory/forcing", "signals/theory/lambda_v"],
        ),
        series(
            "corrected Theorem 1: V_c, its envelope, λ_c",
            &[
                "signals/theory/V_c",
                "signals/theory/V_c_bound",
                "signals/theory/V_c_tail_bound",
                "signals/theory/lambda_c",
            ],
        ),
    ]
}

/// The two theory plots always on screen beside the tabs: χ and χ̄, V̇_c and its bound.
fn theory_beside_tabs() -> Vertical {
    Vertical::new([
        series(
            "χ = ė_i − ė̂_i and χ̄ (Assumption 1)",
            &["signals/theory/chi", "signals/theory/chi_bar"],
        ),
        series(
            "corrected Theorem 1: V̇_c measured and its bound (eq:Vc_dot_ub)",
            &["signals/theory/V_c_dot", "signals/theory/V_c_dot_bound"],
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The entity paths of the blueprint's messages.
    fn paths(messages: &[LogMsg]) -> Vec<String> {
        messages
            .iter()
            .filter_map(|message| match message {
                LogMsg::ArrowMsg(_, arrow) => Chunk::from_arrow_msg(arrow)
                    .ok()
                    .map(|c| c.entity_path().to_string()),
                _ => None,
            })
            .collect()
    }

    /// The paths of the views of `class` whose name starts with one of `names` (all if empty).
    fn views(messages: &[LogMsg], class: &str, names: &[&str]) -> Vec<String> {
        messages
            .iter()
            .filter_map(view_of)
            .filter(|(_, c, n)| {
                c == class && (names.is_empty() || names.iter().any(|f| n.starts_with(f)))
            })
            .map(|(path, _, _)| path)
            .collect()
    }

    const ARM: Contents = Contents {
        joints: true,
        theory: true,
    };

    /// The joints' tabs are there for an arm, and not for a plant without joints (the free
    /// camera), whose recording has no joint series; every other view is in both.
    #[test]
    fn only_a_plant_with_joints_gets_the_joints_tabs() {
        let all = |contents| {
            let (messages, _) = default_blueprint_messages(contents).expect("blueprint");
            let mut names: Vec<String> = messages
                .iter()
                .filter_map(view_of)
                .map(|(_, _, name)| name)
                .collect();
            names.sort();
            names
        };
        let (arm, free) = (
            all(ARM),
            all(Contents {
                joints: false,
                ..ARM
            }),
        );
        let joints = ["joint rates".to_owned(), "joints q".to_owned()];
        let only_arm: Vec<String> = arm.iter().filter(|n| !free.contains(n)).cloned().collect();
        assert_eq!(only_arm, joints);
        assert!(free.iter().all(|n| arm.contains(n)), "{free:?}");
    }

    #[test]
    fn the_blueprint_links_the_mode_lane_to_the_global_time_axis() {
        let (messages, activation) = default_blueprint_messages(ARM).expect("blueprint");
        assert!(activation.make_active && activation.make_default);
        let lanes = views(&messages, "StateTimeline", &[]);
        assert_eq!(lanes.len(), 1, "one state timeline view");
        let paths = paths(&messages);
        assert!(
            paths.contains(&format!("{}/TimeAxis", lanes[0])),
            "the lane {} has its TimeAxis property",
            lanes[0]
        );
    }

    #[test]
    fn the_views_always_on_screen_and_only_they_hide_their_legends() {
        let (messages, _) = default_blueprint_messages(ARM).expect("blueprint");
        let figures = views(&messages, "TimeSeries", &FIGURES);
        assert_eq!(figures.len(), 6, "(a)-(d), χ and V̇_c");
        assert!(
            views(&messages, "TimeSeries", &[]).len() > 6,
            "the tabs keep theirs"
        );
        let legends: Vec<String> = paths(&messages)
            .into_iter()
            .filter_map(|p| p.strip_suffix("/PlotLegend").map(str::to_owned))
            .collect();
        let mut expected = figures;
        expected.sort();
        let mut legends = legends;
        legends.sort();
        assert_eq!(legends, expected);
    }
}
