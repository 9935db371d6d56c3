//! Where the corrected gain condition (eq:Vc_gain_cond) holds over k_p, k_v (ε_c = k_p/k_v), for
//! three regions: s* itself, Experiment 1's tail and its whole IBVS interval (projected features;
//! their a̲, d̄, ι r_e as `dmp-ibvs run` measured them, `docs/theorem1.md`). Writes an SVG to stdout:
//! `cargo run --release -p dmp-ibvs-control --example corrected_region > docs/theorem1_region.svg`.

use dmp_ibvs_control::theory::corrected::CorrectedLyapunov;
use std::fmt::Write;

/// A region's name, colour and constants (a̲, d̄, ι r_e).
const REGIONS: [(&str, &str, [f64; 3]); 3] = [
    (
        "at s* (a̲ = 1, d̄ = 0, ι r_e = 0)",
        "#c8e6f5",
        [1.0, 0.0, 0.0],
    ),
    (
        "Exp 1's tail from 18.8 s (a̲ = 0.7126, d̄ = 0.5120, ι r_e = 0.6070)",
        "#4a90c8",
        [0.7126, 0.5120, 0.60698],
    ),
    (
        "Exp 1's whole IBVS part (a̲ = 0.2260, d̄ = 1.1615, ι r_e = 9.957)",
        "#123a66",
        [0.2260, 1.1615, 9.9570],
    ),
];

/// log10 of the axes' range, both k_p (1/s²) and k_v (1/s).
const DECADES: (f64, f64) = (-1.0, 2.0);
const CELLS: usize = 120;
/// The paper's gains' marker colour.
const PAPER: &str = "#e05030";
const SIZE: f64 = 480.0;
const MARGIN: f64 = 60.0;

fn main() {
    let cell = SIZE / CELLS as f64;
    let at = |i: usize| {
        10f64.powf(DECADES.0 + (DECADES.1 - DECADES.0) * (i as f64 + 0.5) / CELLS as f64)
    };
    let mut svg = String::new();
    let (width, height) = (SIZE + 2.0 * MARGIN + 470.0, SIZE + 2.0 * MARGIN);
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="13"><rect width="100%" height="100%" fill="white"/>"#
    );
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN}" y="24" font-size="15">λ_c &gt; 0 (eq:Vc_gain_cond), ε_c = k_p/k_v</text>"#
    );
    for (_, colour, [a_lower, d_bar, iota_r]) in REGIONS {
        for i in 0..CELLS {
            for j in 0..CELLS {
                let (k_p, k_v) = (at(i), at(j));
                let l = CorrectedLyapunov {
                    k_p,
                    k_v,
                    epsilon_c: k_p / k_v,
                };
                if l.is_valid() && l.lambda_c(a_lower, d_bar, iota_r) > 0.0 {
                    let x = MARGIN + i as f64 * cell;
                    let y = MARGIN + SIZE - (j + 1) as f64 * cell;
                    let _ = writeln!(
                        svg,
                        r#"<rect x="{x:.2}" y="{y:.2}" width="{:.2}" height="{:.2}" fill="{colour}"/>"#,
                        cell + 0.05,
                        cell + 0.05
                    );
                }
            }
        }
    }
    let to_px = |v: f64| (v.log10() - DECADES.0) / (DECADES.1 - DECADES.0) * SIZE;
    let _ = writeln!(
        svg,
        r#"<rect x="{MARGIN}" y="{MARGIN}" width="{SIZE}" height="{SIZE}" fill="none" stroke="black"/>"#
    );
    for decade in [0.1, 1.0, 10.0, 100.0] {
        let p = to_px(decade);
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{decade}</text><text x="{:.1}" y="{:.1}" text-anchor="end">{decade}</text>"#,
            MARGIN + p,
            MARGIN + SIZE + 18.0,
            MARGIN - 6.0,
            MARGIN + SIZE - p + 4.0
        );
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">k_p, 1/s²</text><text x="16" y="{:.1}" transform="rotate(-90 16 {:.1})" text-anchor="middle">k_v, 1/s</text>"#,
        MARGIN + SIZE / 2.0,
        MARGIN + SIZE + 40.0,
        MARGIN + SIZE / 2.0,
        MARGIN + SIZE / 2.0
    );
    let (px, py) = (MARGIN + to_px(5.0), MARGIN + SIZE - to_px(10.0));
    let _ = writeln!(
        svg,
        r#"<circle cx="{px:.1}" cy="{py:.1}" r="5" fill="{PAPER}" stroke="black"/><text x="{:.1}" y="{:.1}">paper (5, 10)</text>"#,
        px + 8.0,
        py - 6.0
    );
    for (k, (name, colour, _)) in REGIONS.iter().enumerate() {
        let y = MARGIN + 20.0 + 26.0 * k as f64;
        let x = MARGIN + SIZE + 20.0;
        let _ = writeln!(
            svg,
            r#"<rect x="{x}" y="{:.1}" width="16" height="16" fill="{colour}" stroke="black"/><text x="{:.1}" y="{:.1}">{name}</text>"#,
            y - 12.0,
            x + 22.0,
            y
        );
    }
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}">each darker region lies inside the lighter ones (its constants are worse)</text>"#,
        MARGIN + SIZE + 20.0,
        MARGIN + 110.0
    );
    svg.push_str("</svg>\n");
    print!("{svg}");
}
