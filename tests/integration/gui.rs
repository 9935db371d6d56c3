//! The window itself (feature `gui`): it starts under Xvfb, draws the viewer and the panel, and
//! writes its screenshot; without a display it says so.
#![cfg(feature = "gui")]

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dmp_ibvs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
}

/// Width, height, and how many distinct sampled bytes the PNG's pixels hold (few: blank).
fn png_facts(file: &Path) -> (u32, u32, usize) {
    let image = image::open(file).expect("readable PNG").to_rgb8();
    let distinct: std::collections::BTreeSet<u8> =
        image.as_raw().iter().step_by(97).copied().collect();
    (image.width(), image.height(), distinct.len())
}

/// Left edge of the viewer's part of the 1600 px window, px: the panel is 330 points wide by
/// default, and a point is one pixel under Xvfb (with room for the panel's resize margin).
const VIEWER_LEFT: u32 = 600;

/// The fraction of the viewer's part of the window (right of [`VIEWER_LEFT`]) in colour: a pixel
/// whose channels differ by more than 60. The viewer's own chrome is grey; the plot lines, the
/// camera image's marker outline and the 3D scene (floor, table, arm) are colour.
fn viewer_colour_fraction(file: &Path) -> f64 {
    let image = image::open(file).expect("readable PNG").to_rgb8();
    let (mut colour, mut total) = (0usize, 0usize);
    for (col, _, pixel) in image.enumerate_pixels() {
        if col < VIEWER_LEFT {
            continue;
        }
        let (low, high) = (pixel.0.iter().min(), pixel.0.iter().max());
        if let (Some(low), Some(high)) = (low, high)
            && high - low > 60
        {
            colour += 1;
        }
        total += 1;
    }
    colour as f64 / total.max(1) as f64
}

/// A scratch folder of the test's own.
/// A scratch folder of its own, removed when the test ends (passed or failed).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("dmp-ibvs-{name}-"))
        .tempdir()
        .expect("scratch dir")
}

/// `dmp-ibvs gui SCENE --after AFTER --screenshot-to PNG --save RRD` under Xvfb.
fn screenshot(dir: &Path, scene: &Path, after: &str) -> (Output, PathBuf, PathBuf) {
    let (png, rrd) = (dir.join("window.png"), dir.join("window.rrd"));
    let runtime = dir.join("xdg");
    private_dir(&runtime);
    let output = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1600x1000x24"])
        .arg(env!("CARGO_BIN_EXE_dmp-ibvs"))
        .arg("gui")
        .arg(scene)
        .args(["--after", after, "--screenshot-to"])
        .arg(&png)
        .arg("--save")
        .arg(&rrd)
        .env("XDG_RUNTIME_DIR", &runtime)
        .output()
        .expect("xvfb-run (make test installs it)");
    (output, png, rrd)
}

#[test]
fn the_window_starts_draws_and_writes_its_screenshot() {
    let dir = scratch("gui");
    let (output, png, rrd) = screenshot(dir.path(), Path::new("scenes/exp1.toml"), "2");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let (width, height, distinct) = png_facts(&png);
    assert_eq!((width, height), (1600, 1000), "the whole window");
    assert!(
        distinct > 20,
        "the screenshot looks blank: {distinct} distinct values"
    );
    // The viewer's part, not the panel beside it, shows the run (an empty viewer is grey).
    let colour = viewer_colour_fraction(&png);
    assert!(
        colour > 0.02,
        "the viewer's part of the window shows no scene: {:.2} % of its pixels in colour",
        100.0 * colour
    );
    let rows = common::rows_per_entity(&rrd);
    assert!(rows.contains_key("world/camera"), "{rows:#?}");
    assert!(
        rows.contains_key("events/summary"),
        "closing the window finished the recording"
    );
}

#[test]
fn a_run_that_ends_before_the_screenshot_time_writes_it_and_says_why() {
    // Experiment 1 with a divergence limit below its initial pose error: it ends at once.
    let dir = scratch("gui-ended");
    let scenes = dir.path().join("scenes");
    std::fs::create_dir_all(&scenes).expect("scenes dir");
    let assets = dir.path().join("assets");
    if !assets.exists() {
        let shipped = std::fs::canonicalize("assets").expect("assets");
        std::os::unix::fs::symlink(shipped, &assets).expect("link assets");
    }
    let exp1 = std::fs::read_to_string("scenes/exp1.toml").expect("exp1.toml");
    let scene = scenes.join("ends_at_once.toml");
    std::fs::write(&scene, format!("{exp1}\n[limits]\nmax_pose_error = 0.01\n")).expect("write");
    let (output, png, rrd) = screenshot(dir.path(), &scene, "20");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "an early end is an error: {stderr}"
    );
    assert!(
        stderr.contains("the run ended at t = ")
            && stderr.contains(" s before --after 20: diverged: ‖e_p‖ = "),
        "{stderr}"
    );
    let (width, height, distinct) = png_facts(&png);
    assert_eq!((width, height), (1600, 1000), "the whole window");
    assert!(distinct > 20, "blank: {distinct} distinct values");
    let rows = common::rows_per_entity(&rrd);
    assert!(rows.contains_key("events/summary"), "{rows:#?}");
}

/// A folder only its owner may enter (what XDG_RUNTIME_DIR must be).
fn private_dir(path: &Path) {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::create_dir_all(path).expect("runtime dir");
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o700)).expect("chmod");
}

#[test]
fn without_a_display_the_window_says_so() {
    let output = dmp_ibvs()
        .args(["gui", "scenes/exp1.toml"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("dmp-ibvs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("gui needs a display"), "{stderr}");
}
