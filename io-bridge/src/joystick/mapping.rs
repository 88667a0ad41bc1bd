//! Mapping files: joystick axes -> valve channels (dead zone, expo, inversion) or the
//! engine throttle, buttons -> neutral / dead-man / throttle steps / button bits, with the
//! ISO and SAE excavator control patterns built in.
//!
//! An axis names its target as a stick position (`left_x`, `left_y`, `right_x`, `right_y`,
//! resolved through `pattern`), a machine function (`slew`, `boom`, `arm`, `bucket`), a
//! channel (`channel:N`) or `throttle`. Patterns (stick forward = -1 on evdev's Y axis):
//!
//! | pattern | left x | left y | right x | right y |
//! | --- | --- | --- | --- | --- |
//! | ISO (ISO 10968) | slew | arm (forward = out) | bucket (left = curl) | boom (forward = down) |
//! | SAE (SAE J1177) | slew | boom (forward = down) | bucket (left = curl) | arm (forward = out) |
//!
//! Functions drive the excavator's channels 0-3 (slew, boom +up, arm +in, bucket +curl)
//! unless `[functions]` says otherwise.

use super::events::{self, EV_ABS, EV_KEY, EV_SYN, InputEvent, SYN_DROPPED, SYN_REPORT};
use crate::publish::CommandSample;
use serde::Deserialize;
use sim_ipc::MAX_CHANNELS;
use std::fmt;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    name: Option<String>,
    pattern: Option<String>,
    throttle: Option<f64>,
    throttle_step: Option<f64>,
    functions: Option<FunctionsSpec>,
    device: Vec<DeviceSpec>,
    #[serde(default)]
    axis: Vec<AxisSpec>,
    #[serde(default)]
    button: Vec<ButtonSpec>,
}

#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct FunctionsSpec {
    slew: Option<usize>,
    boom: Option<usize>,
    arm: Option<usize>,
    bucket: Option<usize>,
}

/// Which device an `id` in the mapping means.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DeviceSpec {
    pub id: String,
    /// The evdev device name (as `evtest` shows it).
    pub name: Option<String>,
    /// Of several devices with that name (two identical sticks), the n-th by path.
    #[serde(default)]
    pub index: usize,
    /// A device node, instead of the name (`/dev/input/by-id/...`).
    pub path: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisSpec {
    device: String,
    code: String,
    to: String,
    min: Option<i32>,
    max: Option<i32>,
    #[serde(default)]
    dead_zone: f64,
    #[serde(default)]
    expo: f64,
    #[serde(default)]
    invert: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ButtonSpec {
    device: String,
    code: String,
    action: String,
}

/// The control pattern of the sticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pattern {
    Iso,
    Sae,
}

/// Where an axis goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisTarget {
    /// Channel and sign.
    Channel(usize, f64),
    Throttle,
}

/// One mapped axis.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisMap {
    pub device: usize,
    pub code: u16,
    pub code_name: String,
    /// Raw range; `None` until known (from the file or the live device's absinfo).
    pub range: Option<(i32, i32)>,
    pub dead_zone: f64,
    pub expo: f64,
    pub target: AxisTarget,
}

/// What a button does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ButtonAction {
    /// Neutral while held.
    Neutral,
    /// Neutral unless held.
    DeadMan,
    ThrottleUp,
    ThrottleDown,
    /// Sets bit N of the command's `buttons` while held.
    Bit(u8),
}

#[derive(Debug, Clone, PartialEq)]
pub struct ButtonMap {
    pub device: usize,
    pub code: u16,
    pub action: ButtonAction,
}

/// A loaded, checked mapping.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapping {
    pub name: String,
    pub pattern: Pattern,
    pub devices: Vec<DeviceSpec>,
    pub axes: Vec<AxisMap>,
    pub buttons: Vec<ButtonMap>,
    pub throttle: f64,
    pub throttle_step: f64,
}

/// A mapping that cannot be used, with the file and the entry.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingError {
    pub file: String,
    pub message: String,
}

impl fmt::Display for MappingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file, self.message)
    }
}

impl std::error::Error for MappingError {}

fn function_channel(f: &FunctionsSpec, name: &str) -> Option<usize> {
    match name {
        "slew" => Some(f.slew.unwrap_or(0)),
        "boom" => Some(f.boom.unwrap_or(1)),
        "arm" => Some(f.arm.unwrap_or(2)),
        "bucket" => Some(f.bucket.unwrap_or(3)),
        _ => None,
    }
}

/// (function, sign) of a stick position in a pattern.
fn stick_function(p: Pattern, stick: &str) -> Option<(&'static str, f64)> {
    Some(match (p, stick) {
        (_, "left_x") => ("slew", 1.0),
        (_, "right_x") => ("bucket", -1.0),
        (Pattern::Iso, "left_y") | (Pattern::Sae, "right_y") => ("arm", 1.0),
        (Pattern::Iso, "right_y") | (Pattern::Sae, "left_y") => ("boom", 1.0),
        _ => return None,
    })
}

impl Mapping {
    pub fn load(path: &Path) -> Result<Mapping, MappingError> {
        let text = std::fs::read_to_string(path).map_err(|e| MappingError {
            file: path.display().to_string(),
            message: format!("cannot read: {e}"),
        })?;
        Mapping::parse(&text, &path.display().to_string(), None)
    }

    /// Parses a mapping; `pattern` overrides the file's.
    pub fn parse(
        text: &str,
        file: &str,
        pattern: Option<Pattern>,
    ) -> Result<Mapping, MappingError> {
        let err = |message: String| MappingError {
            file: file.to_owned(),
            message,
        };
        let spec: FileSpec =
            toml::from_str(text).map_err(|e| err(e.to_string().trim().to_owned()))?;
        let pattern = match (pattern, spec.pattern.as_deref()) {
            (Some(p), _) => p,
            (None, None) | (None, Some("iso")) | (None, Some("ISO")) => Pattern::Iso,
            (None, Some("sae")) | (None, Some("SAE")) => Pattern::Sae,
            (None, Some(o)) => return Err(err(format!("pattern '{o}' is not \"iso\" or \"sae\""))),
        };
        if spec.device.is_empty() {
            return Err(err("no [[device]]".into()));
        }
        for (i, d) in spec.device.iter().enumerate() {
            if d.name.is_none() && d.path.is_none() {
                return Err(err(format!("device '{}' has neither name nor path", d.id)));
            }
            if spec.device[..i].iter().any(|o| o.id == d.id) {
                return Err(err(format!("device id '{}' given twice", d.id)));
            }
        }
        let dev = |id: &str, what: &str| {
            spec.device.iter().position(|d| d.id == id).ok_or_else(|| {
                err(format!(
                    "{what}: unknown device '{id}' (devices: {})",
                    spec.device
                        .iter()
                        .map(|d| d.id.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
        };
        let funcs = spec.functions.unwrap_or(FunctionsSpec {
            slew: None,
            boom: None,
            arm: None,
            bucket: None,
        });
        for c in [funcs.slew, funcs.boom, funcs.arm, funcs.bucket]
            .into_iter()
            .flatten()
        {
            if c >= MAX_CHANNELS {
                return Err(err(format!(
                    "[functions]: channel {c} is not 0..{MAX_CHANNELS}"
                )));
            }
        }
        let mut axes = Vec::new();
        for (i, a) in spec.axis.iter().enumerate() {
            let what = format!("axis {} ({} {})", i + 1, a.device, a.code);
            let device = dev(&a.device, &what)?;
            let code = events::abs_code(&a.code).ok_or_else(|| {
                err(format!(
                    "{what}: unknown axis code '{}'; known: {}",
                    a.code,
                    events::ABS_CODES
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            let base = if a.to == "throttle" {
                AxisTarget::Throttle
            } else if let Some(ch) = a.to.strip_prefix("channel:") {
                let ch: usize = ch
                    .parse()
                    .ok()
                    .filter(|&c| c < MAX_CHANNELS)
                    .ok_or_else(|| {
                        err(format!(
                            "{what}: '{}' is not channel:0..channel:{}",
                            a.to,
                            MAX_CHANNELS - 1
                        ))
                    })?;
                AxisTarget::Channel(ch, 1.0)
            } else if let Some(ch) = function_channel(&funcs, &a.to) {
                AxisTarget::Channel(ch, 1.0)
            } else if let Some((f, sign)) = stick_function(pattern, &a.to) {
                AxisTarget::Channel(function_channel(&funcs, f).unwrap_or(0), sign)
            } else {
                return Err(err(format!(
                    "{what}: target '{}' is not left_x, left_y, right_x, right_y, slew, boom, arm, bucket, channel:N or throttle",
                    a.to
                )));
            };
            let target = match (base, a.invert) {
                (AxisTarget::Channel(c, s), true) => AxisTarget::Channel(c, -s),
                (t, _) => t,
            };
            let range = match (a.min, a.max) {
                (Some(lo), Some(hi)) if hi > lo => Some((lo, hi)),
                (None, None) => None,
                _ => {
                    return Err(err(format!(
                        "{what}: min and max must both be given, min < max"
                    )));
                }
            };
            if !(0.0..0.9).contains(&a.dead_zone) || !(0.0..=1.0).contains(&a.expo) {
                return Err(err(format!(
                    "{what}: dead_zone must be in 0..0.9 and expo in 0..1"
                )));
            }
            if matches!(target, AxisTarget::Throttle) && a.invert {
                // Inverted throttle: raw max = idle.
                axes.push(AxisMap {
                    device,
                    code,
                    code_name: a.code.clone(),
                    range: range.map(|(l, h)| (h, l)),
                    dead_zone: 0.0,
                    expo: 0.0,
                    target,
                });
                continue;
            }
            axes.push(AxisMap {
                device,
                code,
                code_name: a.code.clone(),
                range,
                dead_zone: a.dead_zone,
                expo: a.expo,
                target,
            });
        }
        let mut buttons = Vec::new();
        for (i, b) in spec.button.iter().enumerate() {
            let what = format!("button {} ({} {})", i + 1, b.device, b.code);
            let device = dev(&b.device, &what)?;
            let code = events::key_code(&b.code).ok_or_else(|| {
                err(format!(
                    "{what}: unknown button code '{}'; known: {}",
                    b.code,
                    events::KEY_CODES
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            let action = match b.action.as_str() {
                "neutral" => ButtonAction::Neutral,
                "dead_man" => ButtonAction::DeadMan,
                "throttle_up" => ButtonAction::ThrottleUp,
                "throttle_down" => ButtonAction::ThrottleDown,
                s => match s
                    .strip_prefix("bit:")
                    .and_then(|n| n.parse::<u8>().ok())
                    .filter(|&n| n < 32)
                {
                    Some(n) => ButtonAction::Bit(n),
                    None => {
                        return Err(err(format!(
                            "{what}: action '{s}' is not neutral, dead_man, throttle_up, throttle_down or bit:0..31"
                        )));
                    }
                },
            };
            buttons.push(ButtonMap {
                device,
                code,
                action,
            });
        }
        let throttle = spec.throttle.unwrap_or(0.8);
        if !(0.0..=1.0).contains(&throttle) {
            return Err(err(format!("throttle {throttle} is not in 0..1")));
        }
        Ok(Mapping {
            name: spec.name.unwrap_or_else(|| file.to_owned()),
            pattern,
            devices: spec.device,
            axes,
            buttons,
            throttle,
            throttle_step: spec.throttle_step.unwrap_or(0.1).clamp(0.0, 1.0),
        })
    }
}

/// What the mapper did with the events.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MapperCounters {
    pub events: u64,
    pub reports: u64,
    /// Axis values outside the axis range (clamped).
    pub out_of_range: u64,
    /// Events of codes the mapping does not use.
    pub unmapped: u64,
    /// `SYN_DROPPED`: the kernel's buffer overran; events until the next report discarded.
    pub dropped: u64,
    /// Axes without a known range (their events are ignored).
    pub no_range: u64,
}

/// Events -> command samples, one per `SYN_REPORT`.
#[derive(Debug, Clone)]
pub struct Mapper {
    pub mapping: Mapping,
    raw: Vec<Option<i32>>,
    held: Vec<bool>,
    dropping: Vec<bool>,
    throttle: f64,
    pub counters: MapperCounters,
}

impl Mapper {
    pub fn new(mapping: Mapping) -> Mapper {
        Mapper {
            raw: vec![None; mapping.axes.len()],
            held: vec![false; mapping.buttons.len()],
            dropping: vec![false; mapping.devices.len()],
            throttle: mapping.throttle,
            counters: MapperCounters::default(),
            mapping,
        }
    }

    /// Forgets the device's values (it went away): its axes to centre, buttons released.
    pub fn reset_device(&mut self, device: usize) {
        for (a, r) in self.mapping.axes.iter().zip(&mut self.raw) {
            if a.device == device {
                *r = None;
            }
        }
        for (b, h) in self.mapping.buttons.iter().zip(&mut self.held) {
            if b.device == device {
                *h = false;
            }
        }
    }

    /// Takes one event of `device`; returns the sample at a `SYN_REPORT`.
    pub fn on_event(&mut self, device: usize, e: &InputEvent) -> Option<CommandSample> {
        self.counters.events += 1;
        let dropping = self.dropping.get(device).copied().unwrap_or(false);
        match e.kind {
            EV_SYN if e.code == SYN_DROPPED => {
                self.counters.dropped += 1;
                if let Some(d) = self.dropping.get_mut(device) {
                    *d = true;
                }
                None
            }
            EV_SYN if e.code == SYN_REPORT => {
                if dropping {
                    self.dropping[device] = false;
                    return None;
                }
                self.counters.reports += 1;
                Some(self.sample())
            }
            _ if dropping => None,
            EV_ABS => {
                let mut used = false;
                for (a, r) in self.mapping.axes.iter().zip(&mut self.raw) {
                    if a.device == device && a.code == e.code {
                        used = true;
                        match a.range {
                            Some((lo, hi)) => {
                                if e.value < lo.min(hi) || e.value > lo.max(hi) {
                                    self.counters.out_of_range += 1;
                                }
                                *r = Some(e.value);
                            }
                            None => self.counters.no_range += 1,
                        }
                    }
                }
                if !used {
                    self.counters.unmapped += 1;
                }
                None
            }
            EV_KEY => {
                let mut used = false;
                for i in 0..self.mapping.buttons.len() {
                    let b = &self.mapping.buttons[i];
                    if b.device == device && b.code == e.code {
                        used = true;
                        let down = e.value != 0;
                        if down && !self.held[i] {
                            match b.action {
                                ButtonAction::ThrottleUp => {
                                    self.throttle =
                                        (self.throttle + self.mapping.throttle_step).min(1.0)
                                }
                                ButtonAction::ThrottleDown => {
                                    self.throttle =
                                        (self.throttle - self.mapping.throttle_step).max(0.0)
                                }
                                _ => {}
                            }
                        }
                        self.held[i] = down;
                    }
                }
                if !used {
                    self.counters.unmapped += 1;
                }
                None
            }
            _ => None,
        }
    }

    /// The sample from the present values.
    pub fn sample(&self) -> CommandSample {
        let mut s = CommandSample {
            throttle: self.throttle,
            neutral: false,
            ..CommandSample::default()
        };
        for (a, r) in self.mapping.axes.iter().zip(&self.raw) {
            let (Some(raw), Some((lo, hi))) = (*r, a.range) else {
                continue;
            };
            let (lo, hi) = (f64::from(lo), f64::from(hi));
            match a.target {
                AxisTarget::Throttle => {
                    s.throttle = ((f64::from(raw) - lo) / (hi - lo)).clamp(0.0, 1.0);
                }
                AxisTarget::Channel(ch, sign) => {
                    let centre = 0.5 * (lo + hi);
                    let half = 0.5 * (hi - lo);
                    let x = ((f64::from(raw) - centre) / half).clamp(-1.0, 1.0);
                    s.channels[ch] = (sign * shape(x, a.dead_zone, a.expo)).clamp(-1.0, 1.0);
                }
            }
        }
        let mut dead_man_configured = false;
        let mut dead_man_held = false;
        for (b, &held) in self.mapping.buttons.iter().zip(&self.held) {
            match b.action {
                ButtonAction::Neutral if held => s.neutral = true,
                ButtonAction::DeadMan => {
                    dead_man_configured = true;
                    dead_man_held |= held;
                }
                ButtonAction::Bit(n) if held => s.buttons |= 1 << n,
                _ => {}
            }
        }
        if dead_man_configured && !dead_man_held {
            s.neutral = true;
        }
        if s.neutral {
            s.channels = [0.0; MAX_CHANNELS];
        }
        s
    }
}

/// Dead zone (rescaled so the output starts at 0 at its edge) then the expo curve
/// `(1 - e) x + e x³`.
pub fn shape(x: f64, dead_zone: f64, expo: f64) -> f64 {
    let m = x.abs();
    if m <= dead_zone {
        return 0.0;
    }
    let y = (m - dead_zone) / (1.0 - dead_zone);
    x.signum() * ((1.0 - expo) * y + expo * y * y * y)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO: &str = r#"
        pattern = "iso"
        [[device]]
        id = "left"
        name = "L"
        [[device]]
        id = "right"
        name = "R"
        [[axis]]
        device = "left"
        code = "ABS_Y"
        to = "left_y"
        min = 0
        max = 1023
        [[axis]]
        device = "right"
        code = "ABS_Y"
        to = "right_y"
        min = 0
        max = 1023
    "#;

    #[test]
    fn iso_and_sae_swap_boom_and_arm() {
        let iso = Mapping::parse(TWO, "t", None).unwrap();
        assert_eq!(iso.axes[0].target, AxisTarget::Channel(2, 1.0));
        assert_eq!(iso.axes[1].target, AxisTarget::Channel(1, 1.0));
        let sae = Mapping::parse(TWO, "t", Some(Pattern::Sae)).unwrap();
        assert_eq!(sae.axes[0].target, AxisTarget::Channel(1, 1.0));
        assert_eq!(sae.axes[1].target, AxisTarget::Channel(2, 1.0));
    }

    #[test]
    fn unknown_axes_devices_and_keys_are_named() {
        let e = Mapping::parse(
            &TWO.replace(
                "code = \"ABS_Y\"\n        to = \"right_y\"",
                "code = \"ABS_FOO\"\n        to = \"right_y\"",
            ),
            "m.toml",
            None,
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with(
                "m.toml: axis 2 (right ABS_FOO): unknown axis code 'ABS_FOO'; known: ABS_X"
            ),
            "{e}"
        );
        let e = Mapping::parse(
            &TWO.replace("device = \"right\"", "device = \"middle\""),
            "m",
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown device 'middle'"), "{e}");
        let e = Mapping::parse(&format!("{TWO}\nbogus = 1\n"), "m", None).unwrap_err();
        assert!(e.to_string().contains("unknown field"), "{e}");
    }

    #[test]
    fn dead_zone_and_expo_shape_the_stick() {
        assert_eq!(shape(0.05, 0.1, 0.5), 0.0);
        assert!((shape(1.0, 0.1, 0.5) - 1.0).abs() < 1e-12);
        assert!((shape(-0.55, 0.1, 0.0) + 0.5).abs() < 1e-12);
        assert!(shape(0.5, 0.0, 1.0) < 0.2);
    }
}
