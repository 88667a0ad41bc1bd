//! The panels, drawn with egui: the HUD and the configurator on the left, the scrolling
//! plots at the bottom, a waiting notice over the scene while no solver publishes, and a red
//! frame around the scene while a counted contact pair touches.

use crate::cli::CameraMode;
use crate::link::Connection;
use crate::plots::{Plot, PlotLayout};
use crate::status;
use crate::viewer::Viewer;
use three_d::Viewport;
use three_d::egui::{self, Color32, RichText};

/// What the user asked for this frame.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct Actions {
    /// The Apply button.
    pub apply: bool,
    /// The pause, resume or reset button.
    pub control: Option<sim_ipc::ControlKind>,
    /// A camera choice (radio buttons or the C key).
    pub camera: Option<CameraMode>,
    /// The space the panels leave for the scene, points.
    pub scene_rect: Option<egui::Rect>,
}

/// The fill of the "run ended" band over the top of the scene, and its height (points).
pub const RUN_ENDED_FILL: Color32 = Color32::from_rgb(120, 24, 24);
pub const RUN_ENDED_H: f32 = 28.0;

/// Width of the left panel and height of the plots, points.
const SIDE_W: f32 = 300.0;
const PLOTS_H: f32 = 230.0;

/// An egui rectangle (points, y down) as a GL viewport (pixels, y up) in a target of
/// `height_px` pixels.
pub fn rect_to_viewport(r: egui::Rect, ppp: f32, height_px: u32) -> Viewport {
    let x = (r.min.x * ppp).round().max(0.0) as i32;
    let w = (r.width() * ppp).round().max(1.0) as u32;
    let h = (r.height() * ppp).round().max(1.0) as u32;
    let y = (height_px as f32 - r.max.y * ppp).round().max(0.0) as i32;
    Viewport {
        x,
        y,
        width: w,
        height: h,
    }
}

/// Line colours, in series order (repeating past the last).
pub const PALETTE: [Color32; 8] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
    Color32::from_rgb(188, 189, 34),
];

/// Side of a legend entry's colour swatch, points.
pub const SWATCH: f32 = 9.0;

/// Widths of the legend entries for `names` (swatch, gap, name, gap) and the height of a
/// row, points.
fn legend_entries(ui: &egui::Ui, names: &[String]) -> (Vec<f32>, f32) {
    let font = egui::TextStyle::Small.resolve(ui.style());
    let gap = ui.spacing().item_spacing.x;
    let mut row_h = SWATCH;
    let widths = names
        .iter()
        .map(|n| {
            let g = ui.fonts(|f| f.layout_no_wrap(n.clone(), font.clone(), Color32::WHITE));
            row_h = row_h.max(g.size().y);
            SWATCH + gap + g.size().x + 2.0 * gap
        })
        .collect();
    // A horizontal row is at least the interaction height.
    let row_h = row_h.max(ui.spacing().interact_size.y);
    (widths, row_h + ui.spacing().item_spacing.y)
}

/// The rows of entries of `widths` in `width` points, packed left to right as they fit
/// (an entry wider than the row gets a row of its own).
fn legend_rows(widths: &[f32], width: f32) -> Vec<std::ops::Range<usize>> {
    let mut rows = Vec::new();
    let (mut start, mut x) = (0, 0.0);
    for (i, &w) in widths.iter().enumerate() {
        if i > start && x + w > width {
            rows.push(start..i);
            (start, x) = (i, 0.0);
        }
        x += w;
    }
    if start < widths.len() {
        rows.push(start..widths.len());
    }
    rows
}

/// A plot with its legend below it (outside the frame: issue 19 found the in-frame legend
/// covering ~40 % of each plot), in `height` points.
fn plot(ui: &mut egui::Ui, p: &Plot, height: f32) -> Option<PlotLayout> {
    ui.label(RichText::new(format!("{} [{}]", p.title, p.unit)).strong());
    if p.series.is_empty() {
        let why = if p.title == "spool references" {
            "no command seen yet"
        } else {
            "not in this model's state"
        };
        ui.label(RichText::new(why).weak());
        return None;
    }
    let names: Vec<String> = p.series.iter().map(|s| s.name.clone()).collect();
    let (widths, row_h) = legend_entries(ui, &names);
    let width = ui.available_width();
    let rows = legend_rows(&widths, width);
    let legend_h = rows.len() as f32 * row_h;
    let resp = egui_plot::Plot::new(p.title)
        .height((height - legend_h).max(40.0))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .show(ui, |pui| {
            for (i, s) in p.series.iter().enumerate() {
                let pts: egui_plot::PlotPoints = s.points.iter().copied().collect();
                pui.line(
                    egui_plot::Line::new(pts)
                        .name(&s.name)
                        .color(PALETTE[i % PALETTE.len()]),
                );
            }
        });
    let legend = ui
        .vertical(|ui| {
            ui.set_max_width(width);
            // Each swatch with its name, in the rows the plot's height left room for.
            for r in rows {
                ui.horizontal(|ui| {
                    for i in r {
                        let c = PALETTE[i % PALETTE.len()];
                        let (sq, _) = ui
                            .allocate_exact_size(egui::vec2(SWATCH, SWATCH), egui::Sense::hover());
                        ui.painter().rect_filled(sq, 0.0, c);
                        ui.label(RichText::new(&names[i]).small());
                        ui.add_space(ui.spacing().item_spacing.x);
                    }
                });
            }
        })
        .response
        .rect;
    Some(PlotLayout {
        title: p.title,
        plot: resp.response.rect,
        legend,
        names,
    })
}

/// Draws the panels of `v`; returns what the user asked for.
pub fn draw(ctx: &egui::Context, v: &mut Viewer) -> Actions {
    let mut a = Actions::default();
    if ctx.input(|i| i.key_pressed(egui::Key::C)) {
        a.camera = Some(match v.camera_mode {
            CameraMode::Orbit => CameraMode::Seat,
            CameraMode::Seat => CameraMode::Orbit,
        });
    }
    let connection = v.link.connection();
    egui::SidePanel::left("hud")
        .resizable(false)
        .exact_width(SIDE_W)
        .show(ctx, |ui| {
            let title = v.model.as_ref().map_or("no model", |m| m.name.as_str());
            ui.heading(format!("{title} on '{}'", v.link.prefix));
            match connection {
                Connection::Live => ui.colored_label(Color32::from_rgb(40, 160, 60), "solver live"),
                Connection::Waiting => ui.colored_label(Color32::YELLOW, "waiting for the solver"),
                Connection::Lost { since_s } => ui.colored_label(
                    Color32::RED,
                    format!("no state for {since_s:.1} s (solver stopped?)"),
                ),
            };
            ui.separator();
            if let Some(st) = v.link.state.as_deref() {
                let names = v.pair_names();
                let lines = status::hud_lines(
                    st,
                    v.link.diag.as_ref(),
                    v.rtf.value(),
                    &v.cycle,
                    &v.fields,
                    &names,
                );
                egui::Grid::new("hud_grid")
                    .num_columns(2)
                    .striped(true)
                    .show(ui, |ui| {
                        for l in &lines {
                            ui.label(l.label);
                            if l.alarm {
                                ui.colored_label(Color32::RED, &l.value);
                            } else {
                                ui.label(&l.value);
                            }
                            ui.end_row();
                        }
                        let (words, alarm) = v.link.terrain_status().words(&v.link.terrain);
                        ui.label("terrain");
                        if alarm {
                            ui.colored_label(Color32::RED, words);
                        } else {
                            ui.label(words);
                        }
                        ui.end_row();
                        if v.frames > 30 {
                            ui.label("viewer");
                            ui.label(format!("{:.0} fps", v.fps));
                            ui.end_row();
                        }
                    });
            } else {
                ui.label("no state yet");
            }
            ui.separator();
            ui.horizontal(|ui| {
                ui.label("camera");
                let mut m = v.camera_mode;
                ui.radio_value(&mut m, CameraMode::Orbit, "orbit");
                ui.radio_value(&mut m, CameraMode::Seat, "seat (C)");
                if m != v.camera_mode {
                    a.camera = Some(m);
                }
            });
            ui.horizontal(|ui| {
                use sim_ipc::ControlKind;
                let live = connection == Connection::Live;
                for (label, kind) in [
                    ("Pause", ControlKind::Pause),
                    ("Resume", ControlKind::Resume),
                    ("Reset", ControlKind::Reset),
                ] {
                    if ui.add_enabled(live, egui::Button::new(label)).clicked() {
                        a.control = Some(kind);
                    }
                }
            });
            ui.separator();
            ui.label(RichText::new("configurator").strong());
            if v.configurator.slots.is_empty() {
                ui.label("the model declares no variant groups");
            }
            for slot in &mut v.configurator.slots {
                egui::ComboBox::from_label(&slot.name)
                    .selected_text(&slot.selected)
                    .show_ui(ui, |ui| {
                        for var in &slot.variants {
                            ui.selectable_value(&mut slot.selected, var.clone(), var);
                        }
                    });
            }
            let can_apply =
                !v.configurator.busy && v.configurator.changed() && connection == Connection::Live;
            if ui
                .add_enabled(can_apply, egui::Button::new("Apply (reloads the solver)"))
                .clicked()
            {
                a.apply = true;
            }
            if !v.configurator.status.is_empty() {
                ui.label(RichText::new(&v.configurator.status).small());
            }
            for w in &v.warnings {
                ui.colored_label(Color32::from_rgb(220, 120, 0), w);
            }
            if let Some(n) = &v.link.command_note {
                ui.label(RichText::new(n).small().weak());
            }
            for line in &v.log {
                ui.label(RichText::new(line).small().weak());
            }
        });
    egui::TopBottomPanel::bottom("plots")
        .resizable(false)
        .exact_height(PLOTS_H)
        .show(ctx, |ui| {
            let h = PLOTS_H - 40.0;
            let mut layout = Vec::new();
            ui.columns(4, |cols| {
                let plots = [
                    &v.plots.forces,
                    &v.plots.pressures,
                    &v.plots.spools,
                    &v.plots.engine,
                ];
                for (col, p) in cols.iter_mut().zip(plots) {
                    layout.extend(plot(col, p, h));
                }
            });
            v.plot_layout = layout;
        });
    let rect = ctx.available_rect();
    a.scene_rect = Some(rect);
    match (connection, v.link.state.as_deref()) {
        (Connection::Live, _) => {}
        // The run ended: its last frame stays, marked by a band along the top of the scene.
        (Connection::Lost { .. }, Some(st)) => {
            let band =
                egui::Rect::from_min_size(rect.left_top(), egui::vec2(rect.width(), RUN_ENDED_H));
            let p = ctx.layer_painter(egui::LayerId::new(
                egui::Order::Foreground,
                egui::Id::new("run_ended"),
            ));
            p.rect_filled(band, 0.0, RUN_ENDED_FILL);
            p.text(
                band.left_center() + egui::vec2(10.0, 0.0),
                egui::Align2::LEFT_CENTER,
                format!(
                    "RUN ENDED at t = {:.1} s: the last frame stays until the window is closed",
                    st.sim_time
                ),
                egui::FontId::proportional(15.0),
                Color32::WHITE,
            );
        }
        _ => {
            egui::Area::new(egui::Id::new("waiting"))
                .fixed_pos(rect.center() - egui::vec2(170.0, 40.0))
                .show(ctx, |ui| {
                    egui::Frame::popup(ui.style()).show(ui, |ui| {
                        ui.set_width(340.0);
                        ui.heading("Waiting for the solver");
                        ui.label(format!(
                            "no state on '{}/state'; the view follows as soon as `sim solver \
                             --prefix {}` (or `cargo run --release`) publishes",
                            v.link.prefix, v.link.prefix
                        ));
                    });
                });
        }
    }
    if let Some(st) = v.link.state.as_deref() {
        let n = (st.pair_count as usize).min(st.pair_in_contact.len());
        let names = v.pair_names();
        let touching: Vec<String> = (0..n)
            .filter(|&i| st.pair_in_contact[i] != 0)
            .map(|i| names.get(i).cloned().unwrap_or_else(|| format!("pair {i}")))
            .collect();
        if !touching.is_empty() {
            let p = ctx.layer_painter(egui::LayerId::new(
                egui::Order::Foreground,
                egui::Id::new("contact"),
            ));
            p.rect_stroke(rect.shrink(3.0), 0.0, egui::Stroke::new(5.0, Color32::RED));
            p.text(
                rect.left_top() + egui::vec2(12.0, 10.0),
                egui::Align2::LEFT_TOP,
                format!("CONTACT: {}", touching.join(", ")),
                egui::FontId::proportional(18.0),
                Color32::RED,
            );
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_entries_pack_into_rows() {
        assert_eq!(legend_rows(&[40.0, 40.0, 40.0], 100.0), vec![0..2, 2..3]);
        assert_eq!(legend_rows(&[150.0, 40.0], 100.0), vec![0..1, 1..2]);
        assert_eq!(
            legend_rows(&[], 100.0),
            Vec::<std::ops::Range<usize>>::new()
        );
    }

    #[test]
    fn egui_rects_map_to_gl_viewports() {
        let r = egui::Rect::from_min_max(egui::pos2(300.0, 0.0), egui::pos2(1280.0, 530.0));
        let v = rect_to_viewport(r, 1.0, 720);
        assert_eq!((v.x, v.y, v.width, v.height), (300, 190, 980, 530));
        let v = rect_to_viewport(r, 2.0, 1440);
        assert_eq!((v.x, v.y, v.width, v.height), (600, 380, 1960, 1060));
    }
}
