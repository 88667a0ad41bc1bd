//! What the viewer knows between frames, [`Viewer`]: the options, the link to the solver,
//! the loaded geometry, the configurator, plots, timers, the message log. The window loop
//! ([`crate::app`]) owns one and hands it to the panel ([`crate::ui`]) each frame; this
//! module draws nothing.

use crate::ViewerError;
use crate::cli::{CameraMode, Options};
use crate::configurator::{self, Configurator};
use crate::link::{Connection, ControlWorker, Link};
use crate::plots::{PlotNames, Plots};
use crate::scene::SceneModel;
use crate::status::{CycleClock, Fields, RealTimeFactor};
use sim_physics::load::{LoadError, Loader};
use sim_physics::model::Model;
use std::collections::VecDeque;
use std::path::Path;
use std::time::Instant;

/// Lines kept in the message log of the panel.
const LOG_LINES: usize = 6;

/// Everything the viewer knows between frames, without the GPU.
pub struct Viewer {
    pub opts: Options,
    pub link: Link,
    pub control: ControlWorker,
    pub model: Option<Model>,
    /// The choices the geometry was loaded with.
    pub choices: Vec<(String, String)>,
    pub configurator: Configurator,
    pub plots: Plots,
    pub rtf: RealTimeFactor,
    pub cycle: CycleClock,
    /// The machine figures the HUD shows (from the model).
    pub fields: Fields,
    pub camera_mode: CameraMode,
    pub log: VecDeque<String>,
    /// `--select` choices not applied yet.
    pending_select: Vec<(String, String)>,
    /// A new model to upload.
    new_scene: Option<SceneModel>,
    /// Warnings about the geometry (unloadable model, shapes, a state that does not match).
    pub warnings: Vec<String>,
    pub frames: u64,
    pub(crate) started: Instant,
    /// Frames per second over the last second.
    pub fps: f64,
    fps_window: (Instant, u64),
    /// Variant answers taken (for `--screenshot --select`).
    pub outcomes: u32,
    /// Take no new samples (the off-screen frame draws the state it waited for).
    pub frozen: bool,
    /// Where the last frame drew each plot and its legend.
    pub plot_layout: Vec<crate::plots::PlotLayout>,
}

/// Loads the machine the viewer draws; the loader's error as sim-physics returns it (file,
/// line, column, element).
#[allow(clippy::result_large_err)] // set-up code, as in sim-physics
pub fn load_model(path: &Path, choices: &[(String, String)]) -> Result<Model, LoadError> {
    let mut l = Loader::new(path);
    for (s, v) in choices {
        l = l.variant(s, v);
    }
    l.load()
}

impl Viewer {
    pub fn new(opts: Options) -> Result<Viewer, ViewerError> {
        let link = Link::open(&opts.prefix)?;
        let control = ControlWorker::start(&opts.prefix);
        let mut v = Viewer {
            link,
            control,
            model: None,
            choices: opts.variants.clone(),
            configurator: Configurator::default(),
            plots: Plots::new(PlotNames::default()),
            rtf: RealTimeFactor::default(),
            cycle: CycleClock::default(),
            fields: Fields::default(),
            plot_layout: Vec::new(),
            camera_mode: opts.camera,
            log: VecDeque::new(),
            pending_select: opts.select.clone(),
            new_scene: None,
            warnings: Vec::new(),
            frames: 0,
            started: Instant::now(),
            fps: 0.0,
            fps_window: (Instant::now(), 0),
            outcomes: 0,
            frozen: false,
            opts,
        };
        let choices = v.choices.clone();
        v.reload_geometry(&choices);
        Ok(v)
    }

    /// A message for the panel's log (and the terminal unless `--quiet`).
    pub fn say(&mut self, msg: String) {
        if !self.opts.quiet {
            println!("viewer: {msg}");
        }
        self.log.push_back(msg);
        while self.log.len() > LOG_LINES {
            self.log.pop_front();
        }
    }

    /// Loads the model with `choices` for the geometry, configurator and plot names; on
    /// failure keeps what was there and says why.
    pub fn reload_geometry(&mut self, choices: &[(String, String)]) {
        match load_model(&self.opts.model, choices) {
            Ok(model) => {
                let sm = SceneModel::from_model(&model);
                self.warnings = sm.warnings.clone();
                let busy = self.configurator.busy;
                let status = std::mem::take(&mut self.configurator.status);
                self.configurator = Configurator::from_model(&model);
                self.configurator.busy = busy;
                self.configurator.status = status;
                self.plots = Plots::new(PlotNames::from_model(&model));
                self.fields = Fields::from_model(&model);
                self.choices = choices.to_vec();
                self.new_scene = Some(sm);
                self.model = Some(model);
            }
            Err(e) => {
                let msg = format!("cannot load the model {}: {e}", self.opts.model.display());
                self.warnings = vec![msg.clone()];
                self.say(msg);
            }
        }
    }

    /// The HUD's (label, value) lines for the newest state, as the panel draws them.
    pub fn hud_lines(&self) -> Vec<(String, String)> {
        let Some(st) = self.link.state.as_deref() else {
            return Vec::new();
        };
        crate::status::hud_lines(
            st,
            self.link.diag.as_ref(),
            self.rtf.value(),
            &self.cycle,
            &self.fields,
            &self.pair_names(),
        )
        .into_iter()
        .map(|l| (l.label.to_owned(), l.value))
        .collect()
    }

    /// Names of the counted contact pairs (the state's `pair_*` order).
    pub fn pair_names(&self) -> Vec<String> {
        self.model
            .as_ref()
            .map(|m| m.contact.counters.clone())
            .unwrap_or_default()
    }

    /// The new geometry to upload, once.
    pub fn take_new_scene(&mut self) -> Option<SceneModel> {
        self.new_scene.take()
    }

    /// Sends a pause, resume or reset request: what those buttons do.
    pub fn send_control(&mut self, kind: sim_ipc::ControlKind) {
        if let Err(e) = self.control.send_action(kind) {
            self.say(format!("{kind:?}: {e}"));
        }
    }

    /// Sends the configurator's selection to the solver: what the Apply button does.
    pub fn apply_variants(&mut self) {
        match self.configurator.apply(&mut self.control) {
            Ok(()) => {
                let msg = self.configurator.status.clone();
                self.say(msg);
            }
            Err(e) => {
                self.configurator.status = e.to_string();
                self.say(format!("configurator: {e}"));
            }
        }
    }

    /// Everything between two frames: the newest samples, control answers, the `--select`
    /// choices once a solver answers. Never blocks.
    pub fn tick(&mut self) {
        if self.frozen {
            return;
        }
        if self.link.poll()
            && let Some(st) = self.link.state.as_deref()
        {
            self.rtf.push(st.stamp_ns, st.sim_time);
            self.cycle
                .push(st.sim_time, st.step_count, st.delivered_mass);
            self.plots.push(st, self.link.command.as_ref());
        }
        while let Some(o) = self.control.poll() {
            self.outcomes += 1;
            if let Some(kind) = o.action {
                let msg = match &o.result {
                    Ok((status, m)) => format!("{kind:?}: {status:?} {m}"),
                    Err(e) => format!("{kind:?}: {e}"),
                };
                self.say(msg);
                continue;
            }
            let running = self.configurator.on_outcome(&o);
            let msg = format!(
                "configurator: {} -> {}",
                configurator::describe(&o.choices),
                self.configurator.status
            );
            self.say(msg);
            if let Some(choices) = running {
                self.reload_geometry(&choices);
            }
        }
        if !self.pending_select.is_empty() && self.link.connection() == Connection::Live {
            let wanted = std::mem::take(&mut self.pending_select);
            let mut ok = true;
            for (s, v) in &wanted {
                if let Err(e) = self.configurator.select(s, v) {
                    self.say(format!("--select {s}={v}: {e}"));
                    ok = false;
                }
            }
            if ok {
                self.apply_variants();
            }
        }
        if let (Some(st), Some(m)) = (self.link.state.as_deref(), &self.model)
            && st.body_count as usize != m.bodies.len()
        {
            let w = format!(
                "the solver's state has {} bodies, the model {} has {}: pass the solver's \
                 --model/--variant to the viewer",
                st.body_count,
                m.name,
                m.bodies.len()
            );
            if !self.warnings.contains(&w) {
                self.warnings.push(w);
            }
        }
    }

    pub(crate) fn count_frame(&mut self) {
        self.frames += 1;
        let (t0, n0) = self.fps_window;
        let dt = t0.elapsed().as_secs_f64();
        if dt >= 1.0 {
            self.fps = (self.frames - n0) as f64 / dt;
            self.fps_window = (Instant::now(), self.frames);
        }
    }

    /// Frames per second since start.
    pub fn mean_fps(&self) -> f64 {
        self.frames as f64 / self.started.elapsed().as_secs_f64().max(1e-9)
    }
}
