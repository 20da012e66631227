//! SVG charts of a search: best and mean fitness, and the size of the best
//! automaton, per generation. Plain SVG text, no external program.
//!
//! Rows with a value that is not a finite number of a plottable size are
//! left out (and counted under the title); a long run is thinned to at most
//! `MAX_POINTS` points a curve; the fitness axis covers the data, negative
//! rewards included.

use std::fmt::Write;

/// One generation's figures, as `fsac evolve` writes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotRow {
    pub generation: f64,
    pub best: f64,
    pub mean: f64,
    pub size: f64,
}

const WIDTH: f64 = 720.0;
const PANEL_H: f64 = 220.0;
const LEFT: f64 = 60.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const GAP: f64 = 60.0;
/// Points a curve at most: more cannot be told apart at this width.
const MAX_POINTS: usize = 1500;
/// Larger magnitudes are not plotted (their arithmetic overflows the scale).
const LARGEST: f64 = 1e150;

/// Renders the chart. `title` goes on top (e.g. the spec's name).
pub fn fitness_svg(rows: &[PlotRow], title: &str) -> String {
    let height = TOP + 2.0 * PANEL_H + GAP + 40.0;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" font-family="Helvetica, Arial, sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        WIDTH / 2.0,
        escape(title)
    );

    let plottable = |v: f64| v.is_finite() && v.abs() <= LARGEST;
    let kept: Vec<PlotRow> = rows
        .iter()
        .filter(|r| {
            [r.generation, r.best, r.mean, r.size]
                .into_iter()
                .all(plottable)
        })
        .copied()
        .collect();
    let skipped = rows.len() - kept.len();
    if skipped > 0 {
        let _ = writeln!(
            out,
            r##"<text x="{}" y="36" text-anchor="middle" fill="#c0392b">{skipped} row(s) not plotted: a value is not a finite number</text>"##,
            WIDTH / 2.0
        );
    }
    let rows = &thin(&kept);

    let g_max = rows.iter().map(|r| r.generation).fold(1.0_f64, f64::max);
    let fit_hi = rows
        .iter()
        .flat_map(|r| [r.best, r.mean])
        .fold(0.0_f64, f64::max);
    let fit_hi = if fit_hi <= 1.0 {
        1.0
    } else {
        nice_ceiling(fit_hi)
    };
    // Shaped rewards may be negative: the axis goes down to the data.
    let fit_lo = rows
        .iter()
        .flat_map(|r| [r.best, r.mean])
        .fold(0.0_f64, f64::min);
    let fit_lo = if fit_lo < 0.0 {
        -nice_ceiling(-fit_lo)
    } else {
        0.0
    };
    let fit = (fit_lo, fit_hi);
    let size_hi = nice_ceiling(rows.iter().map(|r| r.size).fold(1.0_f64, f64::max));
    let size = (0.0, size_hi);

    let top1 = TOP;
    panel(&mut out, top1, g_max, fit, "fitness");
    series(
        &mut out,
        rows,
        |r| r.mean,
        top1,
        g_max,
        fit,
        "#7f9fbf",
        "mean",
    );
    series(
        &mut out,
        rows,
        |r| r.best,
        top1,
        g_max,
        fit,
        "#c0392b",
        "best",
    );
    legend(&mut out, top1, &[("#c0392b", "best"), ("#7f9fbf", "mean")]);

    let top2 = TOP + PANEL_H + GAP;
    panel(&mut out, top2, g_max, size, "states in best");
    series(
        &mut out,
        rows,
        |r| r.size,
        top2,
        g_max,
        size,
        "#2c3e50",
        "size",
    );
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" text-anchor="middle">generation</text>"#,
        LEFT + (WIDTH - LEFT - RIGHT) / 2.0,
        top2 + PANEL_H + 34.0
    );
    out.push_str("</svg>\n");
    out
}

fn x_of(generation: f64, g_max: f64) -> f64 {
    LEFT + generation / g_max * (WIDTH - LEFT - RIGHT)
}

/// At most `MAX_POINTS` rows, evenly spaced, always with the first and the last.
fn thin(rows: &[PlotRow]) -> Vec<PlotRow> {
    if rows.len() <= MAX_POINTS {
        return rows.to_vec();
    }
    let last = rows.len() - 1;
    (0..MAX_POINTS)
        .map(|k| rows[k * last / (MAX_POINTS - 1)])
        .collect()
}

/// `range`: the axis' (low, high), low < high.
fn y_of(value: f64, top: f64, (lo, hi): (f64, f64)) -> f64 {
    top + PANEL_H - (value.clamp(lo, hi) - lo) / (hi - lo) * PANEL_H
}

fn panel(out: &mut String, top: f64, g_max: f64, range: (f64, f64), label: &str) {
    let right = WIDTH - RIGHT;
    let _ = writeln!(
        out,
        r##"<rect x="{LEFT}" y="{top}" width="{}" height="{PANEL_H}" fill="none" stroke="#888"/>"##,
        right - LEFT
    );
    let (lo, hi) = range;
    for i in 0..=4 {
        let v = lo + (hi - lo) * i as f64 / 4.0;
        let y = y_of(v, top, range);
        let _ = writeln!(
            out,
            r##"<line x1="{LEFT}" y1="{y:.1}" x2="{right}" y2="{y:.1}" stroke="#eee"/>"##
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 6.0,
            y + 4.0,
            tick(v)
        );
    }
    for i in 0..=5 {
        let g = g_max * i as f64 / 5.0;
        let x = x_of(g, g_max);
        let _ = writeln!(
            out,
            r#"<text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"#,
            top + PANEL_H + 16.0,
            tick(g.round())
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="16" y="{:.1}" text-anchor="middle" transform="rotate(-90 16 {:.1})">{}</text>"#,
        top + PANEL_H / 2.0,
        top + PANEL_H / 2.0,
        escape(label)
    );
}

#[allow(clippy::too_many_arguments)]
fn series(
    out: &mut String,
    rows: &[PlotRow],
    value: impl Fn(&PlotRow) -> f64,
    top: f64,
    g_max: f64,
    range: (f64, f64),
    color: &str,
    name: &str,
) {
    if rows.is_empty() {
        return;
    }
    let mut points = String::new();
    for r in rows {
        let _ = write!(
            points,
            "{:.1},{:.1} ",
            x_of(r.generation, g_max),
            y_of(value(r), top, range)
        );
    }
    let _ = writeln!(
        out,
        r#"<polyline fill="none" stroke="{color}" stroke-width="1.6" points="{}"><title>{}</title></polyline>"#,
        points.trim_end(),
        escape(name)
    );
}

fn legend(out: &mut String, top: f64, entries: &[(&str, &str)]) {
    let mut x = WIDTH - RIGHT - 150.0;
    for (color, name) in entries {
        let y = top + PANEL_H - 14.0;
        let _ = writeln!(
            out,
            r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{color}" stroke-width="3"/>"#,
            x + 18.0
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}">{}</text>"#,
            x + 22.0,
            y + 4.0,
            escape(name)
        );
        x += 70.0;
    }
}

fn nice_ceiling(v: f64) -> f64 {
    if v <= 0.0 {
        return 1.0;
    }
    let mag = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        if m * mag >= v {
            return m * mag;
        }
    }
    10.0 * mag
}

fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.2}")
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_has_both_panels_and_a_point_per_generation() {
        let rows: Vec<PlotRow> = (0..10)
            .map(|g| PlotRow {
                generation: g as f64,
                best: g as f64 / 10.0,
                mean: g as f64 / 20.0,
                size: 5.0 + g as f64,
            })
            .collect();
        let svg = fitness_svg(&rows, "test");
        assert_eq!(svg.matches("<polyline").count(), 3);
        let best = svg
            .lines()
            .find(|l| l.contains("<title>best</title>"))
            .unwrap_or_default();
        assert_eq!(best.matches(',').count(), 10);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    }

    fn row(generation: f64, best: f64) -> PlotRow {
        PlotRow {
            generation,
            best,
            mean: best / 2.0,
            size: 3.0,
        }
    }

    #[test]
    fn non_finite_and_huge_values_are_left_out_and_said() {
        let rows = vec![
            row(0.0, 0.1),
            row(1.0, f64::NAN),
            row(2.0, f64::INFINITY),
            row(3.0, 1e308),
            row(4.0, 0.4),
        ];
        let svg = fitness_svg(&rows, "t");
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        assert!(svg.contains("3 row(s) not plotted"), "{svg}");
        let best = svg
            .lines()
            .find(|l| l.contains("<title>best</title>"))
            .unwrap_or_default();
        assert_eq!(best.matches(',').count(), 2);
    }

    #[test]
    fn a_long_run_is_thinned() {
        let rows: Vec<PlotRow> = (0..1_000_000).map(|g| row(g as f64, 0.5)).collect();
        let svg = fitness_svg(&rows, "t");
        assert!(svg.len() < 200_000, "{} bytes", svg.len());
        assert!(svg.contains("999999"), "the last generation is on the axis");
    }

    #[test]
    fn negative_fitness_is_below_the_zero_line() {
        let rows = vec![row(0.0, -3.0), row(1.0, -1.0), row(2.0, 0.5)];
        let svg = fitness_svg(&rows, "t");
        assert!(svg.contains(">-5<"), "an axis tick below zero: {svg}");
        let zero = y_of(0.0, TOP, (-5.0, 1.0));
        let first = y_of(-3.0, TOP, (-5.0, 1.0));
        assert!(first > zero + 1.0);
        assert!(svg.contains(&format!("{:.1}", first)), "{svg}");
    }

    #[test]
    fn ceilings_are_round() {
        assert_eq!(nice_ceiling(37.0), 50.0);
        assert_eq!(nice_ceiling(100.0), 100.0);
        assert_eq!(nice_ceiling(0.3), 0.5);
    }
}
