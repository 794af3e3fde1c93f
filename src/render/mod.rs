//! Pictures of games: SVG written as text, and PNG through `resvg`.
//!
//! Pure like [`crate::game`]: no runtime, server or file access. The same game gives the same
//! bytes, so pictures can be snapshot-tested.
//!
//! * [`game_svg`] draws any [`Game`]: a grid game as a map of free, blocked and unknown cells
//!   with the robot's path (its order shown by a colour ramp, arrowheads and step numbers),
//!   the witness tour and the adversary's decisions; a line game as excursions over time; a
//!   rays game as a fan of excursions.
//! * [`tournament_plot_svg`] draws a tournament: each entrant's worst certified ratio against
//!   the cells' size parameter, with the adversary's bound as a reference line.
//! * [`svg_to_png`] rasterises a picture (text needs a system font such as DejaVu Sans).
//!
//! Large grid maps stay small: every row is drawn as runs of cells of one status, all runs of
//! one status go into one `<path>`, and the robot's path merges straight stretches into one
//! segment, so the file grows with the number of runs and turns, not with the cells.

mod grid;
mod line;
mod plot;

use crate::game::engine::Game;
use crate::game::grid::GridResult;
use serde_json::Value;
use std::fmt::Write;

pub use grid::grid_svg;
pub use line::{line_svg, rays_svg};
pub use plot::{PlotCell, PlotEntrant, tournament_plot_svg};

/// The font stack of every text in a picture (DejaVu Sans is what the PNG renderer finds on
/// most Linux machines).
const FONT: &str = "DejaVu Sans, Verdana, Arial, sans-serif";

/// The average advance of a character of [`FONT`] at 1px, to wrap captions.
const CHAR_EM: f64 = 0.56;

/// Draws `game` as it stands. `title` heads the picture (the adversary id, say); `result` is
/// the game's result as the protocol serves it, when the caller has it cached (a grid result
/// costs a certification to recompute; without it an ended grid game is certified here).
pub fn game_svg(game: &Game, title: &str, result: Option<&Value>) -> String {
    match game {
        Game::Grid(g) => {
            let cached: Option<GridResult> =
                result.and_then(|v| serde_json::from_value(v.clone()).ok());
            let computed = match cached {
                Some(r) => Some(r),
                None => crate::game::grid::grid_result(g),
            };
            grid_svg(g, title, computed.as_ref())
        }
        Game::Line(g) => line_svg(g, title),
        Game::Rays(g) => rays_svg(g, title),
    }
}

/// Why a picture could not be rasterised.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The SVG did not parse.
    #[error("the SVG does not parse: {0}")]
    Parse(String),
    /// The picture has no area or is too large for a pixmap.
    #[error("the picture has no area or is too large to rasterise ({0} x {1} px)")]
    Size(u32, u32),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// Rasterises an SVG picture to PNG at its own size, times `scale` (1.0 = one pixel per SVG
/// pixel). Texts are drawn with the system's fonts; on a machine without any font they are
/// left out.
pub fn svg_to_png(svg: &str, scale: f32) -> Result<Vec<u8>, PngError> {
    svg_to_png_bounded(svg, scale, u64::MAX)
}

/// The system's fonts, read once per process (reading them takes longer than drawing most
/// pictures).
fn system_fonts() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static FONTS: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut fonts = resvg::usvg::fontdb::Database::new();
            fonts.load_system_fonts();
            fonts.set_sans_serif_family("DejaVu Sans");
            std::sync::Arc::new(fonts)
        })
        .clone()
}

/// [`svg_to_png`], refusing ([`PngError::Size`]) a picture of more than `max_pixels` before
/// drawing it.
pub fn svg_to_png_bounded(svg: &str, scale: f32, max_pixels: u64) -> Result<Vec<u8>, PngError> {
    use resvg::{tiny_skia, usvg};
    let options = usvg::Options {
        fontdb: system_fonts(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| PngError::Parse(e.to_string()))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    if u64::from(w) * u64::from(h) > max_pixels {
        return Err(PngError::Size(w, h));
    }
    let mut pixmap = tiny_skia::Pixmap::new(w, h).ok_or(PngError::Size(w, h))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| PngError::Encode(e.to_string()))
}

/// A number for an SVG attribute: at most two decimals, no trailing zeros, no `-0`.
fn num(v: f64) -> String {
    let r = (v * 100.0).round() / 100.0;
    if r == 0.0 {
        return "0".into();
    }
    let s = format!("{r:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Text escaped for SVG content and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

/// The colour of a point at `t` in [0, 1] along the path: dark blue, purple, red, orange.
fn ramp(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 4] = [
        (13.0, 71.0, 161.0),
        (123.0, 31.0, 162.0),
        (211.0, 47.0, 47.0),
        (239.0, 108.0, 0.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// Splits `text` into lines of at most `width` pixels at `size` px, breaking at spaces;
/// a word longer than a line is cut.
fn wrap(text: &str, width: f64, size: f64) -> Vec<String> {
    let max = ((width / (size * CHAR_EM)).floor() as usize).max(8);
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let word: String = word.chars().take(max).collect();
        let len = line.chars().count();
        if len > 0 && len + 1 + word.chars().count() > max {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(&word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// A picture being written: the body, with the canvas size fixed at the end.
struct Svg {
    body: String,
}

impl Svg {
    fn new() -> Svg {
        Svg {
            body: String::new(),
        }
    }

    /// Appends raw SVG.
    fn raw(&mut self, s: &str) {
        self.body.push_str(s);
    }

    /// A text at (x, y) px; `attrs` are extra attributes (`font-weight="bold"`).
    fn text(&mut self, x: f64, y: f64, size: f64, attrs: &str, s: &str) {
        let _ = writeln!(
            self.body,
            r##"<text x="{}" y="{}" font-size="{}"{}{}>{}</text>"##,
            num(x),
            num(y),
            num(size),
            if attrs.is_empty() { "" } else { " " },
            attrs,
            esc(s)
        );
    }

    /// Wrapped lines from (x, y) down; returns the y below the last line.
    fn paragraph(&mut self, x: f64, y: f64, width: f64, size: f64, attrs: &str, s: &str) -> f64 {
        let mut y = y;
        for line in wrap(s, width, size) {
            self.text(x, y, size, attrs, &line);
            y += size * 1.3;
        }
        y
    }

    /// The finished document of `width` x `height` px with a white background.
    fn finish(self, width: f64, height: f64, title: &str) -> String {
        let (w, h) = (width.ceil(), height.ceil());
        let mut out = String::with_capacity(self.body.len() + 400);
        let _ = writeln!(
            out,
            r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}">"##
        );
        let _ = writeln!(out, "<title>{}</title>", esc(title));
        let _ = writeln!(out, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
        out.push_str(&self.body);
        out.push_str("</svg>\n");
        out
    }
}

/// A short form of a long exact number: itself when short, else its leading digits.
fn short_exact(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let head: String = s.chars().take(max.saturating_sub(1)).collect();
        format!("{head}…")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_stable() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-0.001), "0");
        assert_eq!(num(1.5), "1.5");
        assert_eq!(num(2.0), "2");
        assert_eq!(num(1.23456), "1.23");
    }

    #[test]
    fn text_is_escaped_and_wrapped() {
        assert_eq!(esc("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
        let lines = wrap("one two three four five six", 60.0, 10.0);
        assert!(lines.len() > 1 && lines.iter().all(|l| l.chars().count() <= 10));
        assert_eq!(ramp(0.0), "#0d47a1");
        assert_eq!(ramp(1.0), "#ef6c00");
    }
}

#[cfg(test)]
mod snapshots;
