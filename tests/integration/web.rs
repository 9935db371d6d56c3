//! The browser view of a live run: `run --serve-web` serves Rerun's web viewer and the stream on
//! loopback, and Debian's headless chromium (driven by playwright-core from npm, software WebGL)
//! draws them. `make test` installs chromium and playwright-core.

use crate::common::{Watched, free_port};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// Screenshot `url` once the page has settled (tests/browser/screenshot.mjs).
fn screenshot(url: &str, file: &Path) {
    let output = Command::new("node")
        .arg("tests/browser/screenshot.mjs")
        .arg(url)
        .arg(file)
        .arg("120")
        .output()
        .expect("node (make test installs Node's playwright-core and Debian's chromium)");
    assert!(
        output.status.success(),
        "no screenshot of {url}: {}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// The pixels of a PNG, as RGB bytes.
fn pixels(file: &Path) -> (i32, i32, Vec<u8>) {
    let image = image::open(file).expect("readable PNG").to_rgb8();
    let (width, height) = image.dimensions();
    (width as i32, height as i32, image.into_raw())
}

/// How many of the pixels differ (by more than 24 in some channel) between two images.
fn changed_fraction(a: &[u8], b: &[u8]) -> f64 {
    let changed = a
        .chunks(3)
        .zip(b.chunks(3))
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 24))
        .count();
    changed as f64 / (a.len() / 3) as f64
}

#[test]
fn the_browser_view_draws_the_live_run() {
    let scratch = tempfile::tempdir().expect("temp dir");
    let dir = scratch.path();
    let (web_port, grpc_port) = (free_port(), free_port());
    let mut run = Watched::spawn(
        Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
            .args(["run", "scenes/exp1.toml", "--serve-web"])
            .args(["--web-port", &web_port.to_string()])
            .args(["--grpc-port", &grpc_port.to_string()]),
    );
    let served = run.wait_for_line("serving the web viewer: open ", Duration::from_secs(60));
    let url = served
        .split("open ")
        .nth(1)
        .expect("the URL after `open`")
        .trim()
        .to_owned();
    assert!(
        url.starts_with(&format!("http://127.0.0.1:{web_port}/?url=")),
        "served on loopback: {url}"
    );
    assert!(url.contains(&grpc_port.to_string()), "{url}");
    run.wait_for_line(
        "serves its recording until Ctrl-C",
        Duration::from_secs(120),
    );
    let (with_data, empty) = (dir.join("web.png"), dir.join("empty.png"));
    screenshot(&format!("{url}&renderer=webgl"), &with_data);
    screenshot(
        &format!("http://127.0.0.1:{web_port}/?renderer=webgl"),
        &empty,
    );
    run.interrupt();
    let (status, stdout, stderr) = run.finish(Duration::from_secs(60));
    assert!(
        status.success(),
        "Ctrl-C ends a served run that converged cleanly: {stdout}\n{stderr}"
    );
    assert!(stdout.contains("converged"), "{stdout}");

    let (width, height, data) = pixels(&with_data);
    assert_eq!((width, height), (1600, 1000));
    let distinct: std::collections::BTreeSet<&[u8]> = data.chunks(3).step_by(37).collect();
    assert!(
        distinct.len() > 200,
        "the page is nearly blank: {} colours",
        distinct.len()
    );
    let (_, _, nothing) = pixels(&empty);
    let changed = changed_fraction(&data, &nothing);
    assert!(
        changed > 0.2,
        "the page with the run looks like the empty viewer: {:.1} % of the pixels differ",
        100.0 * changed
    );
}
