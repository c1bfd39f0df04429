//! Line plots with a logarithmic y axis, written as SVG (by hand) and as
//! PNG (rasterised here, labels in a built-in 3×5 bitmap font), and the
//! small raster helpers the figure sheets share (text, rectangles).

use std::fmt::Write as _;

/// One line of a plot: `(x, y)` points in x order; points with `y ≤ 0` or
/// non-finite coordinates are left out (they have no place on a log axis).
pub struct Series {
    /// The legend's entry.
    pub name: String,
    /// RGB.
    pub colour: [u8; 3],
    /// The points, in x order.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed and without markers, in the plot and its legend (a
    /// reference line such as a noise floor).
    pub dashed: bool,
}

/// How the x axis labels its ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XTicks {
    /// The value itself (a LoD).
    Value,
    /// `×2^x` (x is log2 of a factor): `×1`, `×2`, `×4`.
    Factor,
}

/// A plot: title, axis labels and series.
pub struct Plot {
    /// Above the plot.
    pub title: String,
    /// Below the x axis.
    pub x_label: String,
    /// How the x ticks read.
    pub x_ticks: XTicks,
    /// Beside the y axis.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
}

/// Canvas size and plot-area margins, shared by the SVG and the PNG.
const W: u32 = 720;
const H: u32 = 440;
const LEFT: f64 = 78.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 52.0;

/// The axes' ranges: x over the data (padded by half a step), y over whole
/// decades that contain every finite positive value.
struct Axes {
    x0: f64,
    x1: f64,
    dec0: i32,
    dec1: i32,
    xs: Vec<f64>,
}

impl Plot {
    fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.series.iter().flat_map(|s| s.points.iter().copied()).filter(|&(x, y)| x.is_finite() && valid_y(y))
    }

    fn axes(&self) -> Axes {
        let mut xs: Vec<f64> = self.points().map(|p| p.0).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        let (lo, hi) =
            (self.points().map(|p| p.1).fold(f64::INFINITY, f64::min), self.points().map(|p| p.1).fold(0.0, f64::max));
        let (dec0, mut dec1) =
            if lo.is_finite() && hi > 0.0 { (lo.log10().floor() as i32, hi.log10().ceil() as i32) } else { (-3, 0) };
        if dec1 <= dec0 {
            dec1 = dec0 + 1;
        }
        let (x0, x1) = match (xs.first(), xs.last()) {
            (Some(&a), Some(&b)) if b > a => (a - 0.5 * (b - a) / xs.len() as f64, b + 0.5 * (b - a) / xs.len() as f64),
            (Some(&a), _) => (a - 1.0, a + 1.0),
            _ => (0.0, 1.0),
        };
        Axes { x0, x1, dec0, dec1, xs }
    }

    /// A series' plottable points (finite x, positive finite y) in pixels.
    fn screen_points(a: &Axes, ser: &Series) -> Vec<(f64, f64)> {
        ser.points.iter().filter(|p| p.0.is_finite() && valid_y(p.1)).map(|&(x, y)| Self::map(a, x, y)).collect()
    }

    fn map(a: &Axes, x: f64, y: f64) -> (f64, f64) {
        let pw = W as f64 - LEFT - RIGHT;
        let ph = H as f64 - TOP - BOTTOM;
        let px = LEFT + (x - a.x0) / (a.x1 - a.x0) * pw;
        let py = TOP + (1.0 - (y.log10() - a.dec0 as f64) / (a.dec1 - a.dec0) as f64) * ph;
        (px, py)
    }

    /// The plot as a standalone SVG document.
    pub fn svg(&self) -> String {
        let a = self.axes();
        let (pr, pb) = (W as f64 - RIGHT, H as f64 - BOTTOM);
        let mut s = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" \
font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"22\" font-size=\"15\" text-anchor=\"middle\">{}</text>",
            W / 2,
            esc(&self.title)
        );
        for d in a.dec0..=a.dec1 {
            let (_, y) = Self::map(&a, a.x0, 10f64.powi(d));
            let _ = writeln!(
                s,
                "<line x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{pr}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{d}</text>",
                LEFT - 6.0,
                y + 4.0
            );
        }
        for &x in &a.xs {
            let (px, _) = Self::map(&a, x, 1.0);
            let _ = writeln!(
                s,
                "<line x1=\"{px:.1}\" y1=\"{TOP}\" x2=\"{px:.1}\" y2=\"{pb}\" stroke=\"#eee\"/>\
<text x=\"{px:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
                pb + 16.0,
                esc(&self.tick(x))
            );
        }
        let _ = writeln!(
            s,
            "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>",
            pr - LEFT,
            pb - TOP
        );
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            (LEFT + pr) / 2.0,
            H - 10,
            esc(&self.x_label)
        );
        let _ = writeln!(
            s,
            "<text transform=\"translate(16 {:.1}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
            (TOP + pb) / 2.0,
            esc(&self.y_label)
        );
        for (i, ser) in self.series.iter().enumerate() {
            let c = format!("#{:02x}{:02x}{:02x}", ser.colour[0], ser.colour[1], ser.colour[2]);
            let pts = Self::screen_points(&a, ser);
            let dash = if ser.dashed { " stroke-dasharray=\"6 4\"" } else { "" };
            if pts.len() > 1 {
                let d: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
                let _ = writeln!(
                    s,
                    "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"2\"{dash} points=\"{}\"/>",
                    d.join(" ")
                );
            }
            if !ser.dashed {
                for &(x, y) in &pts {
                    let _ = writeln!(s, "{}", marker_svg(i, x, y, &c));
                }
            }
            // The legend draws each entry as the plot does: dashed entries
            // dashed and without a marker.
            let ly = TOP + 10.0 + 20.0 * i as f64;
            let lx = pr + 14.0;
            let marker = if ser.dashed { String::new() } else { marker_svg(i, lx + 12.0, ly, &c) };
            let _ = writeln!(
                s,
                "<line x1=\"{lx}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"2\"{dash}/>{marker}\
<text x=\"{}\" y=\"{}\">{}</text>",
                lx + 24.0,
                lx + 30.0,
                ly + 4.0,
                esc(&ser.name)
            );
        }
        s.push_str("</svg>\n");
        s
    }

    /// The plot rasterised: `(width, height, RGB8 bytes)`.
    pub fn png(&self) -> (u32, u32, Vec<u8>) {
        let a = self.axes();
        let mut c = Canvas::new(W, H, [255; 3]);
        let (pr, pb) = (W as f64 - RIGHT, H as f64 - BOTTOM);
        c.text_centred(W as i32 / 2, 12, &self.title, 2, [0; 3]);
        for d in a.dec0..=a.dec1 {
            let (_, y) = Self::map(&a, a.x0, 10f64.powi(d));
            c.line(LEFT, y, pr, y, 1, [221; 3]);
            let label = format!("1E{d}");
            c.text(LEFT as i32 - 6 - text_width(&label, 2) as i32, y as i32 - 5, &label, 2, [0; 3]);
        }
        for &x in &a.xs {
            let (px, _) = Self::map(&a, x, 1.0);
            c.line(px, TOP, px, pb, 1, [238; 3]);
            c.text_centred(px as i32, pb as i32 + 8, &self.tick(x), 2, [0; 3]);
        }
        c.rect_outline(LEFT as i32, TOP as i32, pr as i32, pb as i32, [0; 3]);
        c.text_centred(((LEFT + pr) / 2.0) as i32, H as i32 - 20, &self.x_label, 2, [0; 3]);
        c.text_vertical(8, ((TOP + pb) / 2.0) as i32, &self.y_label, 2, [0; 3]);
        for (i, ser) in self.series.iter().enumerate() {
            let pts = Self::screen_points(&a, ser);
            for w in pts.windows(2) {
                if ser.dashed {
                    c.dashed_line(w[0], w[1], ser.colour);
                } else {
                    c.line(w[0].0, w[0].1, w[1].0, w[1].1, 2, ser.colour);
                }
            }
            if !ser.dashed {
                for &(x, y) in &pts {
                    c.marker(i, x as i32, y as i32, ser.colour);
                }
            }
            let ly = TOP + 10.0 + 20.0 * i as f64;
            let lx = pr + 14.0;
            if ser.dashed {
                c.dashed_line((lx, ly), (lx + 24.0, ly), ser.colour);
            } else {
                c.line(lx, ly, lx + 24.0, ly, 2, ser.colour);
                c.marker(i, lx as i32 + 12, ly as i32, ser.colour);
            }
            c.text(lx as i32 + 30, ly as i32 - 5, &ser.name, 2, [0; 3]);
        }
        (c.w, c.h, c.px)
    }
}

fn valid_y(y: f64) -> bool {
    y.is_finite() && y > 0.0
}

impl Plot {
    /// The label of the x tick at `x`.
    fn tick(&self, x: f64) -> String {
        match self.x_ticks {
            XTicks::Value => fmt_x(x),
            XTicks::Factor => format!("×{}", fmt_x(x.exp2())),
        }
    }
}

fn fmt_x(x: f64) -> String {
    if x.fract() == 0.0 {
        format!("{x:.0}")
    } else {
        format!("{x:.2}")
    }
}

/// Text for SVG/HTML character data and attribute values.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn marker_svg(i: usize, x: f64, y: f64, c: &str) -> String {
    match i % 5 {
        0 => format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{c}\"/>"),
        1 => format!("<rect x=\"{:.1}\" y=\"{:.1}\" width=\"8\" height=\"8\" fill=\"{c}\"/>", x - 4.0, y - 4.0),
        2 => format!(
            "<path d=\"M{x:.1} {:.1}L{:.1} {:.1}L{:.1} {:.1}Z\" fill=\"{c}\"/>",
            y - 5.0,
            x + 5.0,
            y + 4.0,
            x - 5.0,
            y + 4.0
        ),
        3 => format!(
            "<path d=\"M{x:.1} {:.1}L{:.1} {y:.1}L{x:.1} {:.1}L{:.1} {y:.1}Z\" fill=\"{c}\"/>",
            y - 5.0,
            x + 5.0,
            y + 5.0,
            x - 5.0
        ),
        _ => format!(
            "<path d=\"M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}\" stroke=\"{c}\" stroke-width=\"2.5\"/>",
            x - 4.0,
            y - 4.0,
            x + 4.0,
            y + 4.0,
            x - 4.0,
            y + 4.0,
            x + 4.0,
            y - 4.0
        ),
    }
}

/// A 3×5 bitmap font: each glyph is five rows of three bits (MSB left).
/// Lowercase is drawn as uppercase; unknown characters as '?'.
fn glyph(ch: char) -> [u8; 5] {
    let rows = |s: &str| {
        let mut g = [0u8; 5];
        for (i, r) in s.split(' ').enumerate() {
            g[i] = r.bytes().fold(0, |acc, b| (acc << 1) | u8::from(b == b'#'));
        }
        g
    };
    let s = match ch.to_ascii_uppercase() {
        '0' => "### #.# #.# #.# ###",
        '1' => ".#. ##. .#. .#. ###",
        '2' => "### ..# ### #.. ###",
        '3' => "### ..# .## ..# ###",
        '4' => "#.# #.# ### ..# ..#",
        '5' => "### #.. ### ..# ###",
        '6' => "### #.. ### #.# ###",
        '7' => "### ..# ..# .#. .#.",
        '8' => "### #.# ### #.# ###",
        '9' => "### #.# ### ..# ###",
        'A' => ".#. #.# ### #.# #.#",
        'B' => "##. #.# ##. #.# ##.",
        'C' => ".## #.. #.. #.. .##",
        'D' => "##. #.# #.# #.# ##.",
        'E' => "### #.. ##. #.. ###",
        'F' | 'ꟻ' => "### #.. ##. #.. #..",
        'G' => ".## #.. #.# #.# .##",
        'H' => "#.# #.# ### #.# #.#",
        'I' => "### .#. .#. .#. ###",
        'J' => "..# ..# ..# #.# .#.",
        'K' => "#.# #.# ##. #.# #.#",
        'L' => "#.. #.. #.. #.. ###",
        'M' => "#.# ### ### #.# #.#",
        'N' => "##. #.# #.# #.# #.#",
        'O' => ".#. #.# #.# #.# .#.",
        'P' => "##. #.# ##. #.. #..",
        'Q' => ".#. #.# #.# ##. .##",
        'R' => "##. #.# ##. #.# #.#",
        'S' => ".## #.. .#. ..# ##.",
        'T' => "### .#. .#. .#. .#.",
        'U' => "#.# #.# #.# #.# ###",
        'V' => "#.# #.# #.# #.# .#.",
        'W' => "#.# #.# ### ### #.#",
        'X' => "#.# #.# .#. #.# #.#",
        'Y' => "#.# #.# .#. .#. .#.",
        'Z' => "### ..# .#. #.. ###",
        '-' | '−' => "... ... ### ... ...",
        '.' => "... ... ... ... .#.",
        '+' => "... .#. ### .#. ...",
        '/' => "..# ..# .#. #.. #..",
        '(' => ".#. #.. #.. #.. .#.",
        ')' => ".#. ..# ..# ..# .#.",
        '=' => "... ### ... ### ...",
        ':' => "... .#. ... .#. ...",
        ',' => "... ... ... .#. #..",
        '%' => "#.# ..# .#. #.. #.#",
        '_' => "... ... ... ... ###",
        '×' => "... #.# .#. #.# ...",
        '²' => "##. .#. ##. ... ...",
        ' ' => "... ... ... ... ...",
        _ => "### ..# .#. ... .#.",
    };
    rows(s)
}

/// Width in pixels of `text` at `scale` (4 columns per glyph, the last gap dropped).
pub fn text_width(text: &str, scale: u32) -> u32 {
    (text.chars().count() as u32 * 4).saturating_sub(1) * scale
}

/// An RGB8 drawing surface.
pub struct Canvas {
    pub w: u32,
    pub h: u32,
    pub px: Vec<u8>,
}

impl Canvas {
    pub fn new(w: u32, h: u32, fill: [u8; 3]) -> Canvas {
        Canvas { w, h, px: fill.iter().copied().cycle().take((w * h * 3) as usize).collect() }
    }

    pub fn set(&mut self, x: i32, y: i32, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.w && (y as u32) < self.h {
            let i = ((y as u32 * self.w + x as u32) * 3) as usize;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    pub fn fill_rect(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, c: [u8; 3]) {
        for y in y0..y1 {
            for x in x0..x1 {
                self.set(x, y, c);
            }
        }
    }

    /// A one-pixel outline of the box with corners (x0, y0) and (x1, y1), inclusive.
    pub fn rect_outline(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, c: [u8; 3]) {
        for x in x0..=x1 {
            self.set(x, y0, c);
            self.set(x, y1, c);
        }
        for y in y0..=y1 {
            self.set(x0, y, c);
            self.set(x1, y, c);
        }
    }

    /// Copies an RGB8 image with its top-left corner at (x0, y0), clipped to the canvas.
    pub fn blit(&mut self, x0: i32, y0: i32, w: u32, h: u32, rgb: &[u8]) {
        for y in 0..h as i32 {
            for x in 0..w as i32 {
                let i = ((y as u32 * w + x as u32) * 3) as usize;
                self.set(x0 + x, y0 + y, [rgb[i], rgb[i + 1], rgb[i + 2]]);
            }
        }
    }

    /// A line of the given thickness, stamped at half-pixel steps.
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, thick: i32, c: [u8; 3]) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()) * 2.0).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = ((x0 + t * (x1 - x0)).round() as i32, (y0 + t * (y1 - y0)).round() as i32);
            self.fill_rect(x - (thick - 1) / 2, y - (thick - 1) / 2, x + thick / 2 + 1, y + thick / 2 + 1, c);
        }
    }

    /// A two-pixel line of 6-pixel dashes and 4-pixel gaps.
    fn dashed_line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3]) {
        let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        let mut t = 0.0;
        while t < len {
            let (a, b) = (t / len, ((t + 6.0) / len).min(1.0));
            self.line(x0 + a * (x1 - x0), y0 + a * (y1 - y0), x0 + b * (x1 - x0), y0 + b * (y1 - y0), 2, c);
            t += 10.0;
        }
    }

    fn marker(&mut self, i: usize, x: i32, y: i32, c: [u8; 3]) {
        for dy in -4i32..=4 {
            for dx in -4i32..=4 {
                let on = match i % 5 {
                    0 => dx * dx + dy * dy <= 16,
                    1 => true,
                    2 => dy >= -4 && dx.abs() * 2 <= dy + 4,
                    3 => dx.abs() + dy.abs() <= 4,
                    _ => (dx - dy).abs() <= 1 || (dx + dy).abs() <= 1,
                };
                if on {
                    self.set(x + dx, y + dy, c);
                }
            }
        }
    }

    /// `text` with its top-left corner at (x, y), each font pixel `scale` pixels wide.
    pub fn text(&mut self, x: i32, y: i32, text: &str, scale: u32, c: [u8; 3]) {
        let s = scale as i32;
        for (k, ch) in text.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        let (gx, gy) = (x + (k as i32 * 4 + col) * s, y + row as i32 * s);
                        self.fill_rect(gx, gy, gx + s, gy + s, c);
                    }
                }
            }
        }
    }

    pub fn text_centred(&mut self, cx: i32, y: i32, text: &str, scale: u32, c: [u8; 3]) {
        self.text(cx - text_width(text, scale) as i32 / 2, y, text, scale, c);
    }

    /// `text` read bottom to top, centred on `cy`, its left edge at `x`.
    fn text_vertical(&mut self, x: i32, cy: i32, text: &str, scale: u32, c: [u8; 3]) {
        let s = scale as i32;
        let y0 = cy + text_width(text, scale) as i32 / 2;
        for (k, ch) in text.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        let (gx, gy) = (x + row as i32 * s, y0 - (k as i32 * 4 + col) * s);
                        self.fill_rect(gx, gy - s, gx + s, gy, c);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plot() -> Plot {
        Plot {
            title: "knit <front>".into(),
            x_label: "LoD".into(),
            x_ticks: XTicks::Value,
            y_label: "relative MSE".into(),
            series: vec![
                Series {
                    dashed: false,
                    name: "toksvig".into(),
                    colour: [230, 120, 0],
                    points: vec![(0.0, 1e-2), (1.0, 3e-1), (2.0, 0.0)],
                },
                Series {
                    name: "vmf".into(),
                    colour: [200, 0, 0],
                    points: vec![(0.0, 1e-6), (1.0, 2e-5), (2.0, 4e-5)],
                    dashed: false,
                },
                Series {
                    name: "floor".into(),
                    colour: [90, 90, 90],
                    points: vec![(0.0, 1e-7), (2.0, 1e-7)],
                    dashed: true,
                },
            ],
        }
    }

    /// The y axis spans whole decades around the data, zero is left out,
    /// and the SVG escapes its text and draws one polyline per series.
    #[test]
    fn svg_axes_and_escaping() {
        let p = plot();
        let a = p.axes();
        assert_eq!((a.dec0, a.dec1), (-7, 0));
        assert_eq!(a.xs, vec![0.0, 1.0, 2.0]);
        let s = p.svg();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("knit &lt;front&gt;") && !s.contains("<front>"));
        assert_eq!(s.matches("<polyline").count(), 3);
        // The dashed series, and its legend entry, dashed too and without a
        // marker (the two solid series have one marker per point and one in
        // the legend).
        assert_eq!(s.matches("stroke-dasharray").count(), 2);
        // (Series 2, the dashed one, would draw its markers as triangles.)
        assert!(p.series[2].dashed && !s.contains("<path"), "a dashed series or its legend has markers");
        // Distance factors read as ×1, ×2, ×4.
        let f = Plot { x_ticks: XTicks::Factor, ..plot() };
        let sf = f.svg();
        assert!(sf.contains(">×1<") && sf.contains(">×2<") && sf.contains(">×4<"), "{sf}");
        assert!(s.contains(">1e-7<") && s.contains(">1e0<"));
        // A higher value sits higher on the page (smaller y).
        let (_, y_hi) = Plot::map(&a, 1.0, 1e-1);
        let (_, y_lo) = Plot::map(&a, 1.0, 1e-5);
        assert!(y_hi < y_lo);
    }

    /// The PNG has the canvas size, draws every series' colour, and the
    /// labels put dark pixels in the title band.
    #[test]
    fn png_draws_lines_and_text() {
        let (w, h, px) = plot().png();
        assert_eq!((w, h, px.len()), (W, H, (W * H * 3) as usize));
        let has = |c: [u8; 3]| px.chunks_exact(3).any(|p| p == c);
        assert!(has([230, 120, 0]) && has([200, 0, 0]));
        let title_dark = (12..22).flat_map(|y| (0..w).map(move |x| (x, y))).any(|(x, y)| {
            let i = ((y * w + x) * 3) as usize;
            px[i] == 0 && px[i + 1] == 0
        });
        assert!(title_dark);
    }

    #[test]
    fn glyphs_are_distinct_and_text_measures() {
        let chars = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ-.+/()=:,%_";
        let gs: Vec<[u8; 5]> = chars.chars().map(glyph).collect();
        for i in 0..gs.len() {
            for j in i + 1..gs.len() {
                assert_ne!(gs[i], gs[j], "{} and {}", chars.as_bytes()[i] as char, chars.as_bytes()[j] as char);
            }
        }
        assert_eq!(glyph('a'), glyph('A'));
        assert_eq!(text_width("vmf", 2), 22);
    }
}
