//! The study's plots, PNG and SVG (plotters, bitmap and SVG backends only):
//! - `arm_force`: arm-cylinder force over time, one line per variant of the arm-cylinder
//!   slot (the excavator paper's Fig. 9a), the other slots at their first swept variant;
//! - `fuel`: fuel used per variant (Fig. 10);
//! - `tradeoff`: productivity against collisions per variant (the trade-off of Fig. 7).
//!
//! Text needs a TrueType font: DejaVu Sans from the usual system folders, or the file
//! named by `SIM_PLOT_FONT`. Without one the plots are not written and the study says why.

use super::VariantRun;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const SIZE: (u32, u32) = (900, 560);
const FONT: &str = "sans-serif";

/// Environment variable naming a `.ttf` file for the plot text.
pub const FONT_ENV: &str = "SIM_PLOT_FONT";

fn font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let mut candidates: Vec<std::path::PathBuf> = Vec::new();
        if let Some(p) = std::env::var_os(FONT_ENV) {
            candidates.push(p.into());
        }
        for p in [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
        ] {
            candidates.push(p.into());
        }
        for p in &candidates {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(format!(
            "no TrueType font found (tried {}); set {FONT_ENV} to a .ttf file",
            candidates
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
    .clone()
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// A chart: draw it on any backend.
trait Chart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

fn write_chart<C: Chart>(dir: &Path, name: &str, chart: &C) -> Result<Vec<String>, String> {
    let svg = dir.join(format!("{name}.svg"));
    {
        let area = SVGBackend::new(&svg, SIZE).into_drawing_area();
        chart.draw(&area)?;
        area.present().map_err(err)?;
    }
    let png = dir.join(format!("{name}.png"));
    let mut buf = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let area = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        chart.draw(&area)?;
        area.present().map_err(err)?;
    }
    write_png(&png, &buf, SIZE)?;
    Ok(vec![format!("{name}.png"), format!("{name}.svg")])
}

fn write_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc
        .write_header()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    wr.write_image_data(rgb)
        .map_err(|e| format!("{}: {e}", path.display()))
}

fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 9] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

fn range(lo: f64, hi: f64) -> std::ops::Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        let pad = hi.abs().max(1.0) * 0.1;
        return lo - pad..hi + pad;
    }
    let pad = (hi - lo) * 0.05;
    lo - pad..hi + pad
}

struct ForceChart<'a> {
    /// What the other slots are held at, for the caption.
    held: String,
    lines: Vec<(String, &'a [super::metrics::SeriesRow])>,
}

impl Chart for ForceChart<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        area.fill(&WHITE).map_err(err)?;
        let (mut t1, mut lo, mut hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
        for (_, s) in &self.lines {
            for r in s.iter() {
                t1 = t1.max(r[0]);
                lo = lo.min(r[1] / 1e3);
                hi = hi.max(r[1] / 1e3);
            }
        }
        let mut chart = ChartBuilder::on(area)
            .caption(
                if self.held.is_empty() {
                    "Arm-cylinder force (pick force)".to_owned()
                } else {
                    format!("Arm-cylinder force (pick force), {}", self.held)
                },
                (FONT, 22),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..t1.max(1e-3), range(lo, hi))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("rod force (kN, + pushing)")
            .label_style((FONT, 14))
            .draw()
            .map_err(err)?;
        for (i, (name, s)) in self.lines.iter().enumerate() {
            let c = color(i);
            chart
                .draw_series(LineSeries::new(
                    s.iter().map(|r| (r[0], r[1] / 1e3)),
                    c.stroke_width(2),
                ))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)
    }
}

struct BarChart {
    title: String,
    x_desc: String,
    y_desc: String,
    bars: Vec<(String, f64)>,
}

impl Chart for BarChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        area.fill(&WHITE).map_err(err)?;
        let n = self.bars.len();
        let hi = self.bars.iter().fold(0.0f64, |m, b| m.max(b.1));
        let labels: Vec<String> = self.bars.iter().map(|b| b.0.clone()).collect();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(90)
            .y_label_area_size(64)
            .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..(hi * 1.15).max(1e-9))
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(1))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                    labels[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .x_desc(self.x_desc.as_str())
            .y_desc(self.y_desc.as_str())
            .label_style((FONT, 12))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.bars.iter().enumerate().map(|(i, (_, v))| {
                let x = i as f64;
                Rectangle::new([(x - 0.35, 0.0), (x + 0.35, *v)], color(i).filled())
            }))
            .map_err(err)?;
        Ok(())
    }
}

struct TradeoffChart {
    points: Vec<(String, f64, f64)>,
    what: &'static str,
    x_desc: &'static str,
}

impl TradeoffChart {
    fn caption(&self) -> String {
        if self.points.iter().all(|p| p.1 == 0.0 && p.2 == 0.0) {
            format!(
                "Productivity against {} (all 0: no soil or contact data published)",
                self.what
            )
        } else {
            format!("Productivity against {}", self.what)
        }
    }
}

impl Chart for TradeoffChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        area.fill(&WHITE).map_err(err)?;
        let (mut xl, mut xh, mut yl, mut yh) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (_, x, y) in &self.points {
            xl = xl.min(*x);
            xh = xh.max(*x);
            yl = yl.min(*y);
            yh = yh.max(*y);
        }
        let mut chart = ChartBuilder::on(area)
            .caption(self.caption(), (FONT, 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(range(xl, xh), range(yl, yh))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc)
            .y_desc("productivity (kg/h)")
            .label_style((FONT, 14))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(self.points.iter().enumerate().map(|(i, (name, x, y))| {
                EmptyElement::at((*x, *y))
                    + Circle::new((0, 0), 6, color(i).filled())
                    + Text::new(name.clone(), (8, -6), (FONT, 12))
            }))
            .map_err(err)?;
        Ok(())
    }
}

/// `large/small`: the variant names in slot order.
fn short_label(r: &VariantRun) -> String {
    let mut s = r
        .metrics
        .choices
        .iter()
        .map(|(_, v)| v.as_str())
        .collect::<Vec<_>>()
        .join("/");
    if let Some(seed) = r.metrics.seed {
        s.push_str(&format!("#{seed}"));
    }
    s
}

/// The slot that holds the arm cylinder: named `arm_cylinder`, else one with `cyl` in it.
fn force_slot(slots: &[String]) -> Option<usize> {
    slots
        .iter()
        .position(|s| s == "arm_cylinder")
        .or_else(|| slots.iter().position(|s| s.contains("cyl")))
}

/// Writes the three plots; returns their file names.
pub fn write_all(dir: &Path, slots: &[String], runs: &[VariantRun]) -> Result<Vec<String>, String> {
    font()?;
    let mut files = Vec::new();
    let has_force = runs.iter().any(|r| r.metrics.arm_force_peak_n.is_some());
    if has_force {
        let held = match force_slot(slots) {
            Some(k) => runs[0]
                .metrics
                .choices
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, (s, v))| format!("{s}={v}"))
                .collect::<Vec<_>>()
                .join(" "),
            None => String::new(),
        };
        let lines: Vec<(String, &[super::metrics::SeriesRow])> = match force_slot(slots) {
            Some(k) => {
                // Every variant of that slot, the other slots as in the first run.
                let first = &runs[0].metrics.choices;
                let seed = runs[0].metrics.seed;
                runs.iter()
                    .filter(|r| {
                        r.metrics.seed == seed
                            && r.metrics
                                .choices
                                .iter()
                                .enumerate()
                                .all(|(i, c)| i == k || c == &first[i])
                    })
                    .map(|r| (r.metrics.choices[k].1.clone(), r.series.as_slice()))
                    .collect()
            }
            None => runs
                .iter()
                .map(|r| (r.metrics.label(), r.series.as_slice()))
                .collect(),
        };
        files.extend(write_chart(dir, "arm_force", &ForceChart { held, lines })?);
    }
    let bars = BarChart {
        title: "Fuel used per variant".to_owned(),
        x_desc: slots.join(" / "),
        y_desc: "fuel (L)".to_owned(),
        bars: runs
            .iter()
            .map(|r| (short_label(r), r.metrics.fuel_l))
            .collect(),
    };
    files.extend(write_chart(dir, "fuel", &bars)?);
    if runs.iter().any(|r| r.metrics.pick_force_dig_n.is_some()) {
        let bars = BarChart {
            title: "Pick force in the digging phase (p95 of the crowd force)".to_owned(),
            x_desc: slots.join(" / "),
            y_desc: "pick force (kN)".to_owned(),
            bars: runs
                .iter()
                .map(|r| {
                    (
                        short_label(r),
                        r.metrics.pick_force_dig_n.unwrap_or(0.0) / 1e3,
                    )
                })
                .collect(),
        };
        files.extend(write_chart(dir, "pick_force", &bars)?);
    }
    if runs.iter().any(|r| r.metrics.fuel_per_tonne_l.is_some()) {
        let bars = BarChart {
            title: "Fuel per tonne delivered".to_owned(),
            x_desc: slots.join(" / "),
            y_desc: "fuel (L/t)".to_owned(),
            bars: runs
                .iter()
                .map(|r| (short_label(r), r.metrics.fuel_per_tonne_l.unwrap_or(0.0)))
                .collect(),
        };
        files.extend(write_chart(dir, "fuel_per_tonne", &bars)?);
    }
    let points: Vec<(String, f64, f64)> = runs
        .iter()
        .filter_map(|r| {
            let m = &r.metrics;
            let c = match (m.pole_clearance_min_m, m.rim_clearance_min_m) {
                (Some(a), Some(b)) => a.min(b),
                (a, b) => a.or(b)?,
            };
            Some((short_label(r), c, m.productivity_kg_per_h))
        })
        .collect();
    if !points.is_empty() {
        let chart = TradeoffChart {
            points,
            what: "minimum clearance",
            x_desc: "least clearance to the pole or the hopper rim (m)",
        };
        files.extend(write_chart(dir, "clearance", &chart)?);
    }
    let trade = TradeoffChart {
        what: "collisions",
        x_desc: "collisions (all named pairs)",
        points: runs
            .iter()
            .map(|r| {
                (
                    short_label(r),
                    r.metrics.collisions_total() as f64,
                    r.metrics.productivity_kg_per_h,
                )
            })
            .collect(),
    };
    files.extend(write_chart(dir, "tradeoff", &trade)?);
    Ok(files)
}

/// One panel of [`ParameterChart`]: `(group, x, y)` points.
struct Panel {
    y_desc: String,
    points: Vec<(String, f64, f64)>,
}

/// A continuous parameter against the metrics (a study plan's `<parameter>`): pick force
/// above, fuel below; one colour per combination of the other columns (seeds pooled), a
/// line through each group's mean at each value.
struct ParameterChart {
    name: String,
    panels: Vec<Panel>,
}

impl Chart for ParameterChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        area.fill(&WHITE).map_err(err)?;
        let parts = area.split_evenly((self.panels.len().max(1), 1));
        for (panel, part) in self.panels.iter().zip(parts.iter()) {
            let (mut xl, mut xh, mut yl, mut yh) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for (_, x, y) in &panel.points {
                xl = xl.min(*x);
                xh = xh.max(*x);
                yl = yl.min(*y);
                yh = yh.max(*y);
            }
            let mut chart = ChartBuilder::on(part)
                .caption(
                    format!("{} against {}", panel.y_desc, self.name),
                    (FONT, 18),
                )
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .build_cartesian_2d(range(xl, xh), range(yl, yh))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(self.name.as_str())
                .y_desc(panel.y_desc.as_str())
                .label_style((FONT, 13))
                .draw()
                .map_err(err)?;
            let mut groups: Vec<&str> = Vec::new();
            for (g, _, _) in &panel.points {
                if !groups.contains(&g.as_str()) {
                    groups.push(g);
                }
            }
            for (gi, g) in groups.iter().enumerate() {
                let pts: Vec<(f64, f64)> = panel
                    .points
                    .iter()
                    .filter(|(h, _, _)| h == g)
                    .map(|(_, x, y)| (*x, *y))
                    .collect();
                let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
                xs.sort_by(f64::total_cmp);
                xs.dedup();
                let means: Vec<(f64, f64)> = xs
                    .iter()
                    .map(|x| {
                        let ys: Vec<f64> = pts.iter().filter(|p| p.0 == *x).map(|p| p.1).collect();
                        (*x, ys.iter().sum::<f64>() / ys.len() as f64)
                    })
                    .collect();
                let c = color(gi);
                chart
                    .draw_series(LineSeries::new(means, c.stroke_width(2)))
                    .map_err(err)?
                    .label(g.to_string())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                    .map_err(err)?;
            }
            if groups.len() > 1 || !groups.first().is_some_and(|g| g.is_empty()) {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font((FONT, 12))
                    .draw()
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}

/// `parameter_<name>.png/.svg`: the parameter (column `k` of the choices) against the pick
/// force and the fuel per tonne (fuel per hour when nothing was delivered).
pub fn write_parameter(
    dir: &Path,
    name: &str,
    k: usize,
    runs: &[VariantRun],
) -> Result<Vec<String>, String> {
    font()?;
    let x = |r: &VariantRun| {
        r.metrics
            .choices
            .get(k)
            .and_then(|c| c.1.parse::<f64>().ok())
    };
    let group = |r: &VariantRun| {
        r.metrics
            .choices
            .iter()
            .enumerate()
            .filter(|(i, (s, _))| *i != k && s != "soil")
            .map(|(_, (s, v))| format!("{s}={v}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let panel = |y_desc: &str, f: &dyn Fn(&VariantRun) -> Option<f64>| Panel {
        y_desc: y_desc.to_owned(),
        points: runs
            .iter()
            .filter_map(|r| Some((group(r), x(r)?, f(r)?)))
            .collect(),
    };
    let mut panels = vec![panel("pick force (kN)", &|r| {
        r.metrics.pick_force_dig_n.map(|v| v / 1e3)
    })];
    if runs.iter().any(|r| r.metrics.fuel_per_tonne_l.is_some()) {
        panels.push(panel("fuel (L/t)", &|r| r.metrics.fuel_per_tonne_l));
    } else {
        panels.push(panel("fuel (L/h)", &|r| Some(r.metrics.fuel_per_hour_l)));
    }
    panels.retain(|p| !p.points.is_empty());
    if panels.is_empty() {
        return Ok(Vec::new());
    }
    let safe: String = name
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || "-_".contains(*c))
        .collect();
    write_chart(
        dir,
        &format!("parameter_{safe}"),
        &ParameterChart {
            name: name.to_owned(),
            panels,
        },
    )
}
