//! The viewer's state between frames and the two ways it draws: the window
//! ([`run_window`], at the display's rate from the newest state) and one off-screen frame
//! ([`screenshot`]). Both draw through [`draw_frame`], so the picture of `--screenshot` is
//! the picture of the window.

use crate::ViewerError;
use crate::cli::{CameraMode, Options};
use crate::scene::{self, Scene};
use crate::ui;
use crate::viewer::Viewer;
use std::path::Path;
use std::time::{Duration, Instant};
use three_d::{
    Camera, Context, DepthTexture2D, Event, FrameOutput, GUI, Interpolation, OrbitControl,
    RenderTarget, SurfaceSettings, Texture2D, Viewport, Window, WindowSettings, Wrapping, vec3,
};

/// The GPU side: the uploaded scene and the orbit camera.
pub struct Gpu {
    pub context: Context,
    pub scene: Option<Scene>,
    pub orbit: Camera,
    pub orbit_control: OrbitControl,
}

impl Gpu {
    pub fn new(context: &Context, opts: &Options) -> Gpu {
        let (e, t) = scene::default_eye_target();
        let eye = opts.eye.unwrap_or(e);
        let target = opts.target.unwrap_or(t);
        Gpu {
            context: context.clone(),
            scene: None,
            orbit: scene::orbit_camera(Viewport::new_at_origo(1, 1), eye, target),
            orbit_control: OrbitControl::new(vec3(target[0], target[1], target[2]), 2.0, 150.0),
        }
    }
}

/// One frame into `target` (of `size` pixels): panels (unless picking), the scene in the
/// space they leave, the panels on top. `events` are the window's (empty off-screen).
pub fn draw_frame(
    viewer: &mut Viewer,
    gpu: &mut Gpu,
    gui: Option<&mut GUI>,
    target: &RenderTarget,
    size: (u32, u32),
    device_pixel_ratio: f32,
    events: &mut [Event],
) {
    viewer.tick();
    if let Some(sm) = viewer.take_new_scene() {
        gpu.scene = Some(Scene::new(&gpu.context, sm));
    }
    let full = Viewport::new_at_origo(size.0, size.1);
    let mut scene_vp = full;
    let mut gui_used = false;
    let pick = viewer.opts.pick;
    let bare = pick || viewer.opts.site_only;
    let time_ms = viewer.started.elapsed().as_secs_f64() * 1e3;
    let mut gui = gui;
    if !bare && let Some(g) = gui.as_deref_mut() {
        let mut actions = ui::Actions::default();
        g.update(events, time_ms, full, device_pixel_ratio, |ctx| {
            actions = ui::draw(ctx, viewer);
        });
        gui_used = true;
        if let Some(r) = actions.scene_rect {
            scene_vp = ui::rect_to_viewport(r, device_pixel_ratio, size.1);
        }
        if actions.apply {
            viewer.apply_variants();
        }
        if let Some(kind) = actions.control {
            viewer.send_control(kind);
        }
        if let Some(m) = actions.camera {
            viewer.camera_mode = m;
        }
    }
    if let Some(scene) = gpu.scene.as_mut() {
        let st = viewer.link.state.as_deref();
        scene.set_seat_view(viewer.camera_mode == CameraMode::Seat);
        scene.site_only = viewer.opts.site_only;
        scene.set_terrain(&viewer.link.terrain);
        gpu.orbit.set_viewport(scene_vp);
        gpu.orbit_control.handle_events(&mut gpu.orbit, events);
        let seat = match (viewer.camera_mode, st) {
            (CameraMode::Seat, Some(s)) => scene.seat_camera(s, scene_vp),
            _ => None,
        };
        let camera = seat.as_ref().unwrap_or(&gpu.orbit);
        scene.render(target, camera, st, pick);
    } else {
        target.clear(three_d::ClearState::color_and_depth(
            scene::SKY[0],
            scene::SKY[1],
            scene::SKY[2],
            1.0,
            1.0,
        ));
    }
    if gui_used && let Some(g) = gui {
        let _ = target.write(|| g.render());
    }
    viewer.count_frame();
}

/// Whether a display server is named in the environment (X11 or Wayland). Creating a window
/// or an off-screen OpenGL context panics inside winit without one, so this is checked first.
pub fn display_available() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Runs `f`, turning a panic (winit and glutin panic when the display refuses) into an error.
fn no_panic<T>(what: &'static str, f: impl FnOnce() -> T) -> Result<T, ViewerError> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    r.map_err(|p| {
        let message = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_else(|| "unknown panic".to_owned());
        ViewerError::Panicked { what, message }
    })
}

/// What [`screenshot`] rendered.
#[derive(Debug, Clone)]
pub struct Shot {
    pub seq: Option<u64>,
    pub sim_time: Option<f64>,
    pub bucket_centre: Option<[f64; 3]>,
    /// The HUD's terrain words, and the bed drawn: (generation, cells changed, digest).
    pub terrain: String,
    pub terrain_bed: Option<(u64, u64, u64)>,
    /// Whether the frame has the terrain mesh.
    pub terrain_drawn: bool,
    /// Where each plot and its legend went (points; the shot is drawn at 1 pixel a point).
    pub plots: Vec<crate::plots::PlotLayout>,
    /// The HUD's lines as drawn: (label, value).
    pub hud: Vec<(String, String)>,
    /// The run had ended (states stopped) when the frame was drawn: the last state's time.
    pub run_ended: Option<f64>,
}

/// Waits for a state (at most `--wait` s; with `--select`, also for the solver's answer
/// and the reloaded state), renders one frame off-screen and writes it to `path` as PNG.
pub fn screenshot(opts: Options, path: &Path) -> Result<Shot, ViewerError> {
    if !display_available() {
        return Err(ViewerError::NoDisplay {
            what: "--screenshot needs an OpenGL context",
        });
    }
    let wait = Duration::from_secs_f64(opts.wait_s);
    let (w, h) = opts.size;
    let mut viewer = Viewer::new(opts)?;
    let start = Instant::now();
    while viewer.link.state.is_none() && start.elapsed() < wait {
        viewer.tick();
        std::thread::sleep(Duration::from_millis(5));
    }
    if !viewer.opts.select.is_empty() && viewer.link.state.is_some() {
        // `tick` applied `--select` once the state came; a request went out unless the
        // configurator refused the choice itself.
        viewer.tick();
        let asked = Instant::now();
        while viewer.control.pending() > 0 && asked.elapsed() < crate::link::CONTROL_TIMEOUT + wait
        {
            viewer.tick();
            std::thread::sleep(Duration::from_millis(5));
        }
        // A state of the reloaded model (its step count starts over).
        if viewer.configurator.status.starts_with("solver: loaded") {
            let reloads = viewer.link.reloads + viewer.link.solver_starts;
            let t = Instant::now();
            while viewer.link.reloads + viewer.link.solver_starts == reloads && t.elapsed() < wait {
                viewer.tick();
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }
    // Some history for the real-time factor and the plots (a frame every 16 ms, as the
    // window would take them).
    let t = Instant::now();
    let history = Duration::from_secs_f64(viewer.opts.history_s);
    while viewer.link.state.is_some() && t.elapsed() < history {
        viewer.tick();
        std::thread::sleep(Duration::from_millis(16));
    }
    // The terrain comes at a low rate, its whole bed within a keyframe period (0.5 s on the
    // excavator site): wait for it as for the diagnostics, at most 2 s.
    let t = Instant::now();
    while viewer.link.state.is_some()
        && !viewer.link.terrain.complete()
        && !viewer.link.terrain.no_bed
        && t.elapsed() < Duration::from_secs(2)
    {
        viewer.tick();
        std::thread::sleep(Duration::from_millis(5));
    }
    // Diagnostics come at a low rate: give them a moment for the HUD.
    let t = Instant::now();
    while viewer.link.state.is_some()
        && viewer.link.diag.is_none()
        && t.elapsed() < Duration::from_millis(500)
    {
        viewer.tick();
        std::thread::sleep(Duration::from_millis(5));
    }
    let context = no_panic(
        "cannot create an off-screen OpenGL context",
        three_d::HeadlessContext::new,
    )?
    .map_err(ViewerError::Headless)?;
    let mut gpu = Gpu::new(&context, &viewer.opts);
    let mut gui = GUI::new(&context);
    let mut color = Texture2D::new_empty::<[u8; 4]>(
        &context,
        w,
        h,
        Interpolation::Nearest,
        Interpolation::Nearest,
        None,
        Wrapping::ClampToEdge,
        Wrapping::ClampToEdge,
    );
    let mut depth =
        DepthTexture2D::new::<f32>(&context, w, h, Wrapping::ClampToEdge, Wrapping::ClampToEdge);
    let target = RenderTarget::new(color.as_color_target(None), depth.as_depth_target());
    // The state stays as taken; three passes let egui settle its layout (the first uploads
    // the font atlas, the second sizes the panels).
    viewer.frozen = true;
    viewer.link.freeze();
    let shot_state = viewer.link.state.clone();
    for _ in 0..3 {
        draw_frame(
            &mut viewer,
            &mut gpu,
            Some(&mut gui),
            &target,
            (w, h),
            1.0,
            &mut [],
        );
    }
    let pixels: Vec<[u8; 4]> = target.read_color();
    write_png(path, w, h, &pixels)?;
    let bucket_centre = match (&gpu.scene, &shot_state) {
        (Some(sc), Some(st)) => sc.model.bucket_centre(st).map(|p| [p.x, p.y, p.z]),
        _ => None,
    };
    let tv = &viewer.link.terrain;
    let terrain_bed = tv
        .complete_once
        .then(|| (tv.generation, tv.changed_cells, tv.digest()));
    let terrain_drawn = gpu.scene.as_mut().is_some_and(|s| s.set_terrain(tv));
    Ok(Shot {
        seq: shot_state.as_ref().map(|s| s.seq),
        sim_time: shot_state.as_ref().map(|s| s.sim_time),
        bucket_centre,
        terrain: viewer.link.terrain_status().words(tv).0,
        terrain_bed,
        terrain_drawn,
        plots: viewer.plot_layout.clone(),
        run_ended: match viewer.link.connection() {
            crate::link::Connection::Lost { .. } => shot_state.as_ref().map(|s| s.sim_time),
            _ => None,
        },
        hud: viewer.hud_lines(),
    })
}

/// Writes RGBA rows (top row first) as an RGB PNG.
pub fn write_png(path: &Path, w: u32, h: u32, rgba: &[[u8; 4]]) -> Result<(), ViewerError> {
    let png = |error| ViewerError::Png {
        path: path.to_path_buf(),
        error,
    };
    if rgba.len() != (w * h) as usize {
        return Err(ViewerError::PixelCount {
            path: path.to_path_buf(),
            pixels: rgba.len(),
            size: (w, h),
        });
    }
    let file = std::fs::File::create(path).map_err(|error| ViewerError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(png)?;
    let rgb: Vec<u8> = rgba.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    writer.write_image_data(&rgb).map_err(png)?;
    writer.finish().map_err(png)
}

/// Opens the window and draws until it is closed, SIGINT/SIGTERM, or `--seconds`.
pub fn run_window(opts: Options) -> Result<(), ViewerError> {
    if !display_available() {
        return Err(ViewerError::NoDisplay {
            what: "cannot open a window",
        });
    }
    sim_ipc::signals::install()?;
    let settings = WindowSettings {
        title: format!("sim viewer - {}", opts.prefix),
        initial_size: Some(opts.size),
        surface_settings: SurfaceSettings {
            vsync: opts.vsync,
            multisamples: opts.msaa,
            ..Default::default()
        },
        ..Default::default()
    };
    let window =
        no_panic("cannot open a window", || Window::new(settings))?.map_err(ViewerError::Window)?;
    let context = window.gl();
    let max_fps = opts.max_fps;
    let seconds = opts.seconds;
    let quiet = opts.quiet;
    let mut viewer = Some(Viewer::new(opts)?);
    let mut gpu = Gpu::new(
        &context,
        viewer.as_ref().map_or(&Options::default(), |v| &v.opts),
    );
    let mut gui = Some(GUI::new(&context));
    let started = Instant::now();
    let mut last_frame = Instant::now();
    window.render_loop(move |mut frame_input| {
        let Some(v) = viewer.as_mut() else {
            return FrameOutput {
                exit: true,
                ..Default::default()
            };
        };
        let size = (frame_input.viewport.width, frame_input.viewport.height);
        let mut events = std::mem::take(&mut frame_input.events);
        let target = frame_input.screen();
        draw_frame(
            v,
            &mut gpu,
            gui.as_mut(),
            &target,
            size,
            frame_input.device_pixel_ratio,
            &mut events,
        );
        let done = sim_ipc::signals::stop_requested()
            || seconds.is_some_and(|s| started.elapsed().as_secs_f64() >= s);
        if done {
            if !quiet {
                println!(
                    "viewer: {} frames in {:.2} s ({:.1} fps)",
                    v.frames,
                    started.elapsed().as_secs_f64(),
                    v.mean_fps()
                );
            }
            // Ports and node go now: winit ends the process without unwinding.
            gui = None;
            gpu.scene = None;
            viewer = None;
            return FrameOutput {
                exit: true,
                ..Default::default()
            };
        }
        if max_fps > 0.0 {
            let period = Duration::from_secs_f64(1.0 / max_fps);
            if let Some(rest) = period.checked_sub(last_frame.elapsed()) {
                std::thread::sleep(rest);
            }
        }
        last_frame = Instant::now();
        FrameOutput::default()
    });
    Ok(())
}
