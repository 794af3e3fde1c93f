//! The ratio-against-size plot of a tournament: one panel per adversary, the cell's size
//! parameter across, the worst certified ratio up, one polyline per entrant, and the bound the
//! adversary certifies (at each size, and in the limit) as reference lines; a bound claimed in
//! the literature but not certified is drawn dotted and labelled `claimed`.

use super::{Svg, esc, num};
use crate::game::adversary::find;
use crate::game::ratio::Ratio;
use serde_json::Value;
use std::fmt::Write;

/// One cell of a tournament (an adversary with fixed parameters) as the plot needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotCell {
    /// The adversary id.
    pub adversary: String,
    /// Its parameters, defaults filled.
    pub params: Value,
    /// The bound the adversary certifies at these parameters (an exact fraction or a decimal
    /// string, as a game result's `bound` gives it), when a game of the cell has ended.
    pub bound: Option<String>,
}

/// One entrant: its worst certified ratio in every cell, in the order of the cells.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotEntrant {
    /// `name@version`.
    pub entrant: String,
    /// Per cell, the worst ratio; `None` before any game of the cell finished.
    pub worst: Vec<Option<Ratio>>,
}

/// The colours of the entrants' lines, in leaderboard order (distinct for colour-blind eyes
/// as far as eight lines allow).
const PALETTE: [&str; 8] = [
    "#1565c0", "#c62828", "#2e7d32", "#6a1b9a", "#ef6c00", "#00838f", "#ad1457", "#4e342e",
];

/// The parameters tried, in this order, as a panel's size axis when several vary.
const SIZE_KEYS: [&str; 6] = ["q", "blocks", "horizon", "rays", "cells", "delta"];

const WIDTH: f64 = 760.0;
const PANEL_HEIGHT: f64 = 300.0;
const MARGIN_LEFT: f64 = 64.0;
const MARGIN_RIGHT: f64 = 24.0;
const LEGEND_LINE: f64 = 17.0;

/// A number from a parameter: an integer, a float, or an exact rational string.
fn param_number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => Ratio::parse(s).map(|r| r.to_f64()),
        _ => None,
    }
    .filter(|x| x.is_finite())
}

/// The panel's size axis: the first parameter of [`SIZE_KEYS`] that is numeric in every cell
/// and varies, else the first that is numeric everywhere, else `None` (cells in order).
fn size_key(cells: &[&PlotCell]) -> Option<&'static str> {
    let numeric = |k: &str| cells.iter().all(|c| param_number(&c.params[k]).is_some());
    let varies = |k: &str| {
        let first = param_number(&cells[0].params[k]);
        cells.iter().any(|c| param_number(&c.params[k]) != first)
    };
    SIZE_KEYS
        .iter()
        .copied()
        .find(|k| numeric(k) && varies(k))
        .or_else(|| SIZE_KEYS.iter().copied().find(|k| numeric(k)))
}

/// A linear or base-2 logarithmic axis from `lo` to `hi` mapped onto `[a, b]` px.
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    a: f64,
    b: f64,
}

impl Axis {
    fn new(lo: f64, hi: f64, log: bool, a: f64, b: f64) -> Axis {
        let (lo, hi) = if log {
            (lo.log2(), hi.log2())
        } else {
            (lo, hi)
        };
        // A single value sits in the middle of the axis.
        let (lo, hi) = if hi - lo < 1e-12 {
            (lo - 1.0, hi + 1.0)
        } else {
            (lo, hi)
        };
        Axis { lo, hi, log, a, b }
    }

    fn at(&self, v: f64) -> f64 {
        let v = if self.log { v.log2() } else { v };
        self.a + (v - self.lo) / (self.hi - self.lo) * (self.b - self.a)
    }

    /// About `count` round tick values inside the axis.
    fn ticks(&self, count: usize) -> Vec<f64> {
        if self.log {
            let (lo, hi) = (self.lo.ceil() as i64, self.hi.floor() as i64);
            let step = ((hi - lo) as usize / count.max(1)).max(1);
            return (lo..=hi)
                .step_by(step)
                .map(|e| 2f64.powi(e as i32))
                .collect();
        }
        let raw = (self.hi - self.lo) / count.max(1) as f64;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 2.5, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| *s >= raw)
            .unwrap_or(10.0 * mag);
        let first = (self.lo / step - 1e-9).ceil() as i64;
        let last = (self.hi / step + 1e-9).floor() as i64;
        (first..=last).map(|k| k as f64 * step).collect()
    }
}

/// A tick label: integers plainly, powers of two of a log axis as `2^k` once large.
fn tick_label(v: f64, log: bool) -> String {
    if log && v >= 1024.0 {
        return format!("2^{}", v.log2().round());
    }
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round())
    } else {
        num(v)
    }
}

/// The value of a bound string (`"9/8"`, `"8.841200572"`), for drawing.
fn bound_value(s: &str) -> Option<f64> {
    Ratio::parse(s)
        .map(|r| r.to_f64())
        .filter(|v| v.is_finite())
}

/// Draws the ratio-against-size plot of a tournament named `title` (see the module doc).
/// Cells are grouped by adversary, one panel each, in the order the adversaries first appear.
pub fn tournament_plot_svg(title: &str, cells: &[PlotCell], entrants: &[PlotEntrant]) -> String {
    let mut svg = Svg::new();
    svg.text(16.0, 28.0, 18.0, r#"font-weight="bold""#, title);
    svg.text(
        16.0,
        48.0,
        12.0,
        r##"fill="#555""##,
        "worst certified ratio of each entrant per cell, against the cell's size; lower is better",
    );
    let mut adversaries: Vec<&str> = Vec::new();
    for c in cells {
        if !adversaries.contains(&c.adversary.as_str()) {
            adversaries.push(&c.adversary);
        }
    }
    let mut y = 64.0;
    if adversaries.is_empty() {
        svg.text(16.0, y + 20.0, 13.0, "", "this tournament has no cells");
        y += 40.0;
    }
    for adversary in adversaries {
        let indexed: Vec<(usize, &PlotCell)> = cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.adversary == adversary)
            .collect();
        y = panel(&mut svg, y, adversary, &indexed, entrants) + 16.0;
    }
    svg.finish(WIDTH, y, title)
}

/// One adversary's panel from `top` px down; returns its bottom.
fn panel(
    svg: &mut Svg,
    top: f64,
    adversary: &str,
    cells: &[(usize, &PlotCell)],
    entrants: &[PlotEntrant],
) -> f64 {
    let plain: Vec<&PlotCell> = cells.iter().map(|(_, c)| *c).collect();
    let key = size_key(&plain);
    // x of each cell: its size parameter, or its position among the panel's cells.
    let xs: Vec<f64> = cells
        .iter()
        .enumerate()
        .map(|(i, (_, c))| {
            key.and_then(|k| param_number(&c.params[k]))
                .unwrap_or(i as f64 + 1.0)
        })
        .collect();
    let info = find(adversary);
    let limit = info.and_then(|a| bound_value(&a.bound.value));
    let claimed = info
        .and_then(|a| a.bound.claimed.as_ref())
        .and_then(|c| bound_value(&c.value).map(|v| (v, c.value.clone())));
    let at_size: Vec<Option<f64>> = cells
        .iter()
        .map(|(_, c)| c.bound.as_deref().and_then(bound_value))
        .collect();

    // The axis covers every point and every reference line, and no more: ratios near 9 would
    // be squashed flat by an axis from 1.
    let mut y_hi: f64 = f64::NEG_INFINITY;
    let mut y_lo: f64 = f64::INFINITY;
    let mut consider = |v: f64| {
        y_hi = y_hi.max(v);
        y_lo = y_lo.min(v);
    };
    for e in entrants {
        for (i, _) in cells {
            if let Some(Some(r)) = e.worst.get(*i) {
                consider(r.to_f64());
            }
        }
    }
    for v in at_size.iter().flatten().chain(limit.iter()) {
        consider(*v);
    }
    if let Some((v, _)) = &claimed {
        consider(*v);
    }
    let (y_lo, y_hi) = if y_lo.is_finite() {
        (y_lo, y_hi)
    } else {
        (1.0, 1.0)
    };
    let pad = ((y_hi - y_lo) * 0.08).max(0.02);

    svg.text(
        16.0,
        top + 18.0,
        14.0,
        r#"font-weight="bold""#,
        &format!(
            "{adversary}{}",
            info.map(|a| format!(" · {}", a.title)).unwrap_or_default()
        ),
    );
    let plot_top = top + 30.0;
    let plot_bottom = plot_top + PANEL_HEIGHT - 80.0;
    let (left, right) = (MARGIN_LEFT, WIDTH - MARGIN_RIGHT);
    let x_lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let x_hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let log_x = x_lo > 0.0 && x_hi / x_lo > 32.0;
    let inset = 24.0;
    let x_axis = Axis::new(x_lo, x_hi, log_x, left + inset, right - inset);
    let y_axis = Axis::new(y_lo - pad, y_hi + pad, false, plot_bottom, plot_top);

    // Frame, grid lines and ticks.
    let _ = writeln!(
        svg.body,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#fafafa" stroke="#bbb"/>"##,
        num(left),
        num(plot_top),
        num(right - left),
        num(plot_bottom - plot_top)
    );
    for t in y_axis.ticks(5) {
        let py = y_axis.at(t);
        let _ = writeln!(
            svg.body,
            r##"<path d="M{} {}H{}" stroke="#e3e3e3"/>"##,
            num(left),
            num(py),
            num(right)
        );
        svg.text(
            left - 6.0,
            py + 4.0,
            11.0,
            r#"text-anchor="end""#,
            &tick_label(t, false),
        );
    }
    let tick_xs: Vec<f64> = if key.is_some() {
        let mut t: Vec<f64> = xs.clone();
        t.sort_by(f64::total_cmp);
        t.dedup();
        if t.len() > 8 { x_axis.ticks(6) } else { t }
    } else {
        xs.clone()
    };
    for t in tick_xs {
        let px = x_axis.at(t);
        let _ = writeln!(
            svg.body,
            r##"<path d="M{} {}V{}" stroke="#bbb"/>"##,
            num(px),
            num(plot_bottom),
            num(plot_bottom + 4.0)
        );
        svg.text(
            px,
            plot_bottom + 16.0,
            11.0,
            r#"text-anchor="middle""#,
            &tick_label(t, log_x),
        );
    }
    let x_title = match key {
        Some(k) if log_x => format!("{k} (logarithmic)"),
        Some(k) => k.to_string(),
        None => "cell".to_string(),
    };
    svg.text(
        (left + right) / 2.0,
        plot_bottom + 32.0,
        12.0,
        r#"text-anchor="middle""#,
        &x_title,
    );
    let _ = writeln!(
        svg.body,
        r#"<text x="16" y="{}" font-size="12" transform="rotate(-90 16 {})" text-anchor="middle">worst ratio</text>"#,
        num((plot_top + plot_bottom) / 2.0),
        num((plot_top + plot_bottom) / 2.0)
    );

    // Reference lines: the limit (horizontal), the claim (dotted), the bound at each size.
    if let Some(v) = limit {
        let py = y_axis.at(v);
        let _ = writeln!(
            svg.body,
            r##"<path class="limit" d="M{} {}H{}" stroke="#222" stroke-width="1.5" stroke-dasharray="8 4"/>"##,
            num(left),
            num(py),
            num(right)
        );
    }
    if let Some((v, _)) = &claimed {
        let py = y_axis.at(*v);
        let _ = writeln!(
            svg.body,
            r##"<path class="claimed" d="M{} {}H{}" stroke="#ef6c00" stroke-width="1.5" stroke-dasharray="2 3"/>"##,
            num(left),
            num(py),
            num(right)
        );
    }
    let mut bound_points: Vec<(f64, f64)> = xs
        .iter()
        .zip(&at_size)
        .filter_map(|(x, b)| b.map(|b| (*x, b)))
        .collect();
    bound_points.sort_by(|a, b| a.0.total_cmp(&b.0));
    bound_points.dedup_by(|a, b| a.0 == b.0);
    if !bound_points.is_empty() {
        let d = polyline(&bound_points, &x_axis, &y_axis);
        let _ = writeln!(
            svg.body,
            r##"<path class="bound" d="{d}" fill="none" stroke="#222" stroke-width="2.5" stroke-opacity="0.35"/>"##
        );
        // A tick at every size, so a bound known at one size only still shows.
        for (x, v) in &bound_points {
            let _ = writeln!(
                svg.body,
                r##"<path d="M{} {}h12" stroke="#222" stroke-width="3" stroke-opacity="0.35"/>"##,
                num(x_axis.at(*x) - 6.0),
                num(y_axis.at(*v))
            );
        }
    }

    // One polyline with points per entrant.
    for (n, e) in entrants.iter().enumerate() {
        let colour = PALETTE[n % PALETTE.len()];
        let mut points: Vec<(f64, f64, String, String)> = cells
            .iter()
            .zip(&xs)
            .filter_map(|((i, c), x)| {
                let r = e.worst.get(*i)?.as_ref()?;
                Some((*x, r.to_f64(), r.to_string(), c.params.to_string()))
            })
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        if points.len() > 1 {
            let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.0, p.1)).collect();
            let d = polyline(&xy, &x_axis, &y_axis);
            let _ = writeln!(
                svg.body,
                r#"<path class="entrant" d="{d}" fill="none" stroke="{colour}" stroke-width="2"/>"#
            );
        }
        for (x, v, exact, params) in &points {
            let _ = writeln!(
                svg.body,
                r#"<circle cx="{}" cy="{}" r="4" fill="{colour}"><title>{} {}: {}</title></circle>"#,
                num(x_axis.at(*x)),
                num(y_axis.at(*v)),
                esc(&e.entrant),
                esc(params),
                esc(exact)
            );
        }
    }

    // The legend: entrants, then the reference lines.
    let mut ly = plot_bottom + 52.0;
    let mut lx = left;
    let mut item = |svg: &mut Svg, swatch: &str, label: &str| {
        let width = 34.0 + label.chars().count() as f64 * 12.0 * 0.56 + 18.0;
        if lx + width > right {
            lx = left;
            ly += LEGEND_LINE;
        }
        let _ = writeln!(
            svg.body,
            r#"<path d="M{} {}h24" {swatch}/>"#,
            num(lx),
            num(ly - 4.0)
        );
        svg.text(lx + 30.0, ly, 12.0, "", label);
        lx += width;
    };
    for (n, e) in entrants.iter().enumerate() {
        let swatch = format!(
            r#"stroke="{}" stroke-width="2""#,
            PALETTE[n % PALETTE.len()]
        );
        item(svg, &swatch, &e.entrant);
    }
    if !bound_points.is_empty() {
        item(
            svg,
            r##"stroke="#222" stroke-width="2.5" stroke-opacity="0.35""##,
            "certified bound at this size",
        );
    }
    if let (Some(info), Some(_)) = (info, limit) {
        item(
            svg,
            r##"stroke="#222" stroke-width="1.5" stroke-dasharray="8 4""##,
            &format!("certified limit {}", info.bound.value),
        );
    }
    if let Some((_, text)) = &claimed {
        item(
            svg,
            r##"stroke="#ef6c00" stroke-width="1.5" stroke-dasharray="2 3""##,
            &format!("claimed {text} (not certified)"),
        );
    }
    ly + 8.0
}

/// An SVG path through `points` (data coordinates).
fn polyline(points: &[(f64, f64)], x: &Axis, y: &Axis) -> String {
    let mut d = String::new();
    for (i, (px, py)) in points.iter().enumerate() {
        let _ = write!(
            d,
            "{}{} {}",
            if i == 0 { "M" } else { "L" },
            num(x.at(*px)),
            num(y.at(*py))
        );
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_size_axis_is_the_parameter_that_varies() {
        let a = PlotCell {
            adversary: "rays/star@1".into(),
            params: json!({"rays": 3, "horizon": "65536"}),
            bound: None,
        };
        let mut b = a.clone();
        b.params = json!({"rays": 3, "horizon": "1048576"});
        assert_eq!(size_key(&[&a, &b]), Some("horizon"));
        b.params = json!({"rays": 4, "horizon": "65536"});
        assert_eq!(size_key(&[&a, &b]), Some("rays"));
        let map = PlotCell {
            adversary: "grid/map@1".into(),
            params: json!({"map": "empty-8-8"}),
            bound: None,
        };
        assert_eq!(size_key(&[&map]), None);
    }

    #[test]
    fn horizons_spread_over_powers_of_two_get_a_logarithmic_axis() {
        let cells: Vec<PlotCell> = [("1024", "8.497203878"), ("65536", "8.765832697"), ("1048576", "8.841200572")]
            .iter()
            .map(|(d, w)| PlotCell {
                adversary: "line/door@1".into(),
                params: json!({"horizon": d, "delta": "0", "model": "none", "rule": "dynamic", "max_commands": 10000}),
                bound: Some(w.to_string()),
            })
            .collect();
        let doubling = PlotEntrant {
            entrant: "doubling@1".into(),
            worst: ["1024", "65536", "1048576"]
                .iter()
                .map(|_| Ratio::parse("8.99"))
                .collect(),
        };
        let svg = tournament_plot_svg("line", &cells, &[doubling]);
        assert!(svg.contains("horizon (logarithmic)"));
        for tick in ["2^10", "2^16", "2^20"] {
            assert!(svg.contains(&format!(">{tick}</text>")), "{tick}");
        }
        assert!(svg.contains("certified limit 9"));
        assert!(!svg.contains(r#"class="claimed""#));
        if let Some(dir) = std::env::var_os("LOWERBOUND_PICTURES") {
            std::fs::write(std::path::Path::new(&dir).join("line-plot.svg"), &svg).unwrap();
        }
    }

    #[test]
    fn axes_map_their_ends_and_ticks_are_round() {
        let lin = Axis::new(1.0, 2.0, false, 0.0, 100.0);
        assert_eq!((lin.at(1.0), lin.at(2.0)), (0.0, 100.0));
        let ticks: Vec<String> = lin.ticks(5).into_iter().map(num).collect();
        assert_eq!(ticks, ["1", "1.2", "1.4", "1.6", "1.8", "2"]);
        let log = Axis::new(1024.0, 1048576.0, true, 0.0, 100.0);
        assert_eq!(log.at(32768.0), 50.0);
        assert_eq!(tick_label(1048576.0, true), "2^20");
        assert_eq!(tick_label(4.0, false), "4");
    }
}
