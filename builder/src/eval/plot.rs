//! PNG plots of the evaluations (issue 6), drawn with plotters: APD against ADE as the jump
//! limit J varies, the penalty-reduction curve of transition selection, and QPS against mAP
//! across code lengths. Text uses the font of [`crate::render`].

use crate::render::{register_fonts, FONT};
use anyhow::{anyhow, ensure};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Width and height of every plot, pixels.
pub const SIZE: (u32, u32) = (900, 600);

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// A new white canvas at `path`.
fn canvas(path: &Path) -> anyhow::Result<DrawingArea<BitMapBackend<'_>, Shift>> {
    register_fonts()?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    Ok(root)
}

/// `[lo, hi]` padded by `pad` of its width (a unit range around a single value).
fn padded(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let w = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
    (lo - pad * w, hi + pad * w)
}

const METHOD: RGBColor = RGBColor(31, 119, 180);
const BASELINES: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// APD against ADE of the graph search, one point per jump limit J (labelled), with
/// reference points (e.g. the baselines: name, APD, ADE). `graph` holds (J, APD, ADE).
pub fn apd_vs_ade(
    path: &Path,
    title: &str,
    graph: &[(u32, f64, f64)],
    references: &[(&str, f64, f64)],
) -> anyhow::Result<()> {
    ensure!(!graph.is_empty(), "plot: no graph points");
    let root = canvas(path)?;
    let (x0, x1) = padded(
        graph
            .iter()
            .map(|p| p.2)
            .chain(references.iter().map(|r| r.2)),
        0.15,
    );
    let (_, y1) = padded(
        graph
            .iter()
            .map(|p| p.1)
            .chain(references.iter().map(|r| r.1)),
        0.1,
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..y1.max(1e-6))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("ADE (m, lower is better)")
        .y_desc("APD (m, higher is more diverse)")
        .light_line_style(WHITE)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .draw()
        .map_err(err)?;
    let pts: Vec<(f64, f64)> = graph.iter().map(|p| (p.2, p.1)).collect();
    chart
        .draw_series(LineSeries::new(pts.clone(), METHOD.stroke_width(2)))
        .map_err(err)?
        .label("graph search, jump limit J")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], METHOD.stroke_width(2)));
    // Neighbouring J with (almost) the same point share one label: "J = 2, 4, 6".
    let mut labels: Vec<(Vec<u32>, f64, f64)> = Vec::new();
    for &(j, apd, ade) in graph {
        match labels.last_mut() {
            Some((js, y, x))
                if (ade - *x).abs() < 0.02 * (x1 - x0) && (apd - *y).abs() < 0.03 * y1 =>
            {
                js.push(j)
            }
            _ => labels.push((vec![j], apd, ade)),
        }
    }
    chart
        .draw_series(
            graph
                .iter()
                .map(|&(_, apd, ade)| Circle::new((ade, apd), 5, METHOD.filled())),
        )
        .map_err(err)?;
    chart
        .draw_series(labels.iter().map(|(js, apd, ade)| {
            let js: Vec<String> = js.iter().map(|j| j.to_string()).collect();
            EmptyElement::at((*ade, *apd))
                + Text::new(format!("J = {}", js.join(", ")), (8, -18), (FONT, 15))
        }))
        .map_err(err)?;
    for (i, &(name, apd, ade)) in references.iter().enumerate() {
        let c = BASELINES[i % BASELINES.len()];
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((ade, apd))
                    + TriangleMarker::new((0, 0), 7, c.filled())
                    + Text::new(name.to_string(), (10, 4), (FONT, 15)),
            ))
            .map_err(err)?
            .label(name.to_string())
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The penalty-reduction curve F(A_k) of the greedy transition selection (k = 1..=len),
/// normalised by its last value, with the knee and the k the build used marked.
pub fn penalty_curve(
    path: &Path,
    title: &str,
    curve: &[f64],
    knee: Option<usize>,
    chosen: Option<usize>,
) -> anyhow::Result<()> {
    let last = *curve.last().ok_or_else(|| anyhow!("plot: empty curve"))?;
    ensure!(last > 0.0, "plot: the curve never rises above 0");
    let root = canvas(path)?;
    let n = curve.len();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n as f64, 0.0..1.05)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("transition nodes selected, k (greedy order)")
        .y_desc("penalty reduction F(A_k) / F(all)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .light_line_style(WHITE)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .draw()
        .map_err(err)?;
    // At most ~2000 drawn points; the origin first.
    let step = n.div_ceil(2000).max(1);
    let pts: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
        .chain(
            (0..n)
                .filter(|i| i % step == 0 || i + 1 == n)
                .map(|i| ((i + 1) as f64, curve[i] / last)),
        )
        .collect();
    chart
        .draw_series(LineSeries::new(pts, METHOD.stroke_width(2)))
        .map_err(err)?
        .label(format!("F(A_k), lazy-greedy facility location ({n} picks)"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], METHOD.stroke_width(2)));
    let marks = [
        (knee, "knee (Kneedle)", BASELINES[0]),
        (chosen, "k used (raised to connect the graph)", BASELINES[1]),
    ];
    for (i, (k, name, c)) in marks.into_iter().enumerate() {
        let Some(k) = k.filter(|&k| k >= 1 && k <= n) else {
            continue;
        };
        if i == 1 && knee == Some(k) {
            continue; // the k used is the knee: one mark
        }
        let y = curve[k - 1] / last;
        chart
            .draw_series(LineSeries::new(
                vec![(k as f64, 0.0), (k as f64, y)],
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("{name}: k = {k}, {:.1}% of F", 100.0 * y))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((k as f64, y))
                    + Circle::new((0, 0), 5, c.filled())
                    + Text::new(format!("k = {k}"), (8, 8 + 18 * i as i32), (FONT, 15)),
            ))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One series of the QPS-mAP plot: points (label, mAP, QPS) joined in order.
pub struct QpsSeries<'a> {
    /// Legend entry.
    pub name: &'a str,
    /// (point label, mAP, QPS).
    pub points: Vec<(String, f64, f64)>,
}

/// Queries per second (log scale) against mAP for each series, brute force (mAP, QPS) as
/// a reference point.
pub fn qps_vs_map(
    path: &Path,
    title: &str,
    series: &[QpsSeries],
    brute_force: (f64, f64),
) -> anyhow::Result<()> {
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| (p.1, p.2)))
        .chain(std::iter::once(brute_force))
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.1 > 0.0)
        .collect();
    ensure!(all.len() > 1, "plot: no hashed points");
    let root = canvas(path)?;
    let (x0, x1) = padded(all.iter().map(|p| p.0), 0.08);
    let (q0, q1) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0.max(0.0)..x1.min(1.05), (q0 / 2.0..q1 * 2.0).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("mAP")
        .y_desc("queries per second (one thread, log scale)")
        .light_line_style(WHITE)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(err)?;
    let colours = [METHOD, BASELINES[1], BASELINES[2]];
    for (i, s) in series.iter().enumerate() {
        let c = colours[i % colours.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (p.1, p.2)).collect();
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(err)?
            .label(s.name.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        // first series labelled above left of its points, the second below right
        let at = if i % 2 == 0 { (-70, -22) } else { (8, 6) };
        chart
            .draw_series(s.points.iter().map(|(label, map, qps)| {
                EmptyElement::at((*map, *qps))
                    + Circle::new((0, 0), 5, c.filled())
                    + Text::new(label.clone(), at, (FONT, 15))
            }))
            .map_err(err)?;
    }
    let c = BASELINES[0];
    chart
        .draw_series(std::iter::once(
            EmptyElement::at(brute_force)
                + TriangleMarker::new((0, 0), 7, c.filled())
                + Text::new("brute force", (-90, -20), (FONT, 15)),
        ))
        .map_err(err)?
        .label("brute force (exact)")
        .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, c.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Width and height from a PNG's IHDR chunk.
    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn plots_write_pngs_of_the_expected_size() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("sub/apd.png");
        apd_vs_ade(
            &a,
            "APD against ADE",
            &[
                (0, 0.0, 0.40),
                (1, 1.5, 0.25),
                (2, 2.5, 0.2),
                (6, 3.4, 0.17),
            ],
            &[
                ("zero velocity", 0.0, 0.396),
                ("nearest neighbour", 4.29, 0.196),
            ],
        )
        .unwrap();
        let b = dir.path().join("curve.png");
        let curve: Vec<f64> = (1..=300)
            .map(|k| 1.0 - (-(k as f64) / 30.0).exp())
            .collect();
        penalty_curve(&b, "penalty", &curve, Some(70), Some(120)).unwrap();
        let c = dir.path().join("qps.png");
        qps_vs_map(
            &c,
            "QPS against mAP",
            &[QpsSeries {
                name: "code length",
                points: vec![
                    ("12 bits".into(), 0.7, 9000.0),
                    ("48 bits".into(), 0.9, 5000.0),
                ],
            }],
            (1.0, 60.0),
        )
        .unwrap();
        // A blank canvas of the same size compresses to almost nothing.
        let blank = dir.path().join("blank.png");
        canvas(&blank).unwrap().present().unwrap();
        let blank = std::fs::read(&blank).unwrap();
        assert_eq!(png_size(&blank), SIZE);
        // Text alone draws ink (the bundled font is registered and rasterised).
        let text = dir.path().join("text.png");
        let t = canvas(&text).unwrap();
        t.draw(&Text::new("mograph 0123", (20, 20), (FONT, 40)))
            .unwrap();
        t.present().unwrap();
        drop(t);
        assert!(std::fs::read(&text).unwrap().len() > blank.len() + 500);
        for p in [&a, &b, &c] {
            let bytes = std::fs::read(p).unwrap();
            assert_eq!(png_size(&bytes), SIZE, "{}", p.display());
            // axes, series and text make it many times bigger
            assert!(
                bytes.len() > 4 * blank.len(),
                "{}: {} bytes, blank {}",
                p.display(),
                bytes.len(),
                blank.len()
            );
        }
        // Nothing to draw is an error, not an empty picture.
        assert!(apd_vs_ade(&dir.path().join("x.png"), "t", &[], &[]).is_err());
        assert!(penalty_curve(&dir.path().join("y.png"), "t", &[], None, None).is_err());
    }
}
