//! Line plots as PNG for the command line: stacked panels of curves over frames, each with a
//! title, a value range and a legend, drawn on a small RGB canvas with a 5×7 bitmap font.

use std::path::Path;

use anyhow::{Context, Result};

/// One curve of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub values: Vec<f64>,
    /// Dashed curves are references (the controller input, the original clip).
    pub dashed: bool,
}

/// One panel: a title and its curves over the same frames.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub series: Vec<Series>,
}

const PALETTE: [[u8; 3]; 6] =
    [[31, 119, 180], [214, 39, 40], [44, 160, 44], [148, 103, 189], [255, 127, 14], [23, 190, 207]];

struct Canvas {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

impl Canvas {
    fn new(width: usize, height: usize) -> Self {
        Self { width, height, pixels: vec![255; width * height * 3] }
    }

    fn put(&mut self, x: i64, y: i64, colour: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = (y as usize * self.width + x as usize) * 3;
            self.pixels[i..i + 3].copy_from_slice(&colour);
        }
    }

    /// A 2-pixel line (Bresenham, thickened), optionally dashed.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), colour: [u8; 3], dashed: bool) {
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if dashed && ((x as i64 / 6) % 2 == 1) {
                continue;
            }
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                self.put(x as i64 + dx, y as i64 + dy, colour);
            }
        }
    }

    fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, colour: [u8; 3]) {
        for x in x0..=x1 {
            self.put(x as i64, y0 as i64, colour);
            self.put(x as i64, y1 as i64, colour);
        }
        for y in y0..=y1 {
            self.put(x0 as i64, y as i64, colour);
            self.put(x1 as i64, y as i64, colour);
        }
    }

    /// Text in the 5×7 font at `scale`, top-left at (x, y); unknown characters draw as a box.
    fn text(&mut self, x: usize, y: usize, text: &str, scale: usize, colour: [u8; 3]) {
        for (i, c) in text.chars().enumerate() {
            let rows = glyph(c);
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..5 {
                    if bits >> (4 - col) & 1 == 1 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                let px = x + (i * 6 + col) * scale + sx;
                                let py = y + r * scale + sy;
                                self.put(px as i64, py as i64, colour);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// 5×7 glyphs, one byte per row (low 5 bits). Letters are drawn upper case.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        ' ' => [0; 7],
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [28, 18, 17, 17, 17, 18, 28],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 17, 10, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '/' => [0, 1, 2, 4, 8, 16, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        '%' => [24, 25, 2, 4, 8, 19, 3],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '&' => [12, 18, 20, 8, 21, 18, 13],
        '×' => [0, 17, 10, 4, 10, 17, 0],
        '°' => [12, 18, 18, 12, 0, 0, 0],
        _ => [31, 17, 17, 17, 17, 17, 31],
    }
}

fn short(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// Draws `panels` stacked, one above the other, `frames` wide, and writes a PNG.
pub fn write_png(path: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<()> {
    let (width, panel_height, top, left, right) = (1200usize, 170usize, 40usize, 90usize, 260usize);
    let height = top + panels.len() * panel_height + 30;
    let mut canvas = Canvas::new(width, height);
    canvas.text(left, 12, title, 2, [20, 20, 20]);
    for (p, panel) in panels.iter().enumerate() {
        let y0 = top + p * panel_height + 18;
        let y1 = y0 + panel_height - 40;
        let (x0, x1) = (left, width - right);
        canvas.rect(x0, y0, x1, y1, [160, 160, 160]);
        canvas.text(x0, y0 - 12, &panel.title, 1, [40, 40, 40]);
        let values =
            panel.series.iter().flat_map(|s| s.values.iter().copied()).filter(|v| v.is_finite());
        let (mut lo, mut hi) =
            values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        if !lo.is_finite() {
            (lo, hi) = (0.0, 0.0);
        }
        if hi <= lo {
            (lo, hi) = (lo - 1.0, lo + 1.0);
        }
        let pad = 0.05 * (hi - lo);
        let (lo, hi) = (lo - pad, hi + pad);
        canvas.text(8, y0, &short(hi), 1, [90, 90, 90]);
        canvas.text(8, y1 - 7, &short(lo), 1, [90, 90, 90]);
        for (k, series) in panel.series.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let n = series.values.len().max(2) - 1;
            let point = |i: usize, v: f64| {
                let x = x0 as f64 + (x1 - x0) as f64 * i as f64 / n as f64;
                let y = y1 as f64 - (y1 - y0) as f64 * (v - lo) / (hi - lo);
                (x, y)
            };
            for (i, pair) in series.values.windows(2).enumerate() {
                if pair[0].is_finite() && pair[1].is_finite() {
                    canvas.line(point(i, pair[0]), point(i + 1, pair[1]), colour, series.dashed);
                }
            }
            let legend_y = y0 + 4 + k * 12;
            canvas.line(
                ((x1 + 12) as f64, (legend_y + 3) as f64),
                ((x1 + 32) as f64, (legend_y + 3) as f64),
                colour,
                series.dashed,
            );
            canvas.text(x1 + 38, legend_y, &series.label, 1, [40, 40, 40]);
        }
    }
    canvas.text(left, height - 18, x_label, 1, [60, 60, 60]);
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width as u32, height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().context("PNG header")?;
        writer.write_image_data(&canvas.pixels).context("PNG data")?;
        writer.finish().context("PNG end")?;
    }
    crate::convert::write_atomically(path, &bytes)
}
