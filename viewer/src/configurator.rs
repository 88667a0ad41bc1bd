//! The variant configurator (excavator paper, Fig. 5): one choice per variant group the
//! model declares (bucket, arm cylinder, ...), applied through the solver's control service,
//! which rebuilds the model off its real-time thread without restarting.
//!
//! The Apply button and `viewer --select SLOT=NAME` go through the same
//! [`Configurator::select`] + [`Configurator::apply`]; the solver's answer comes back through
//! [`Configurator::on_outcome`], which says what the solver now runs so the viewer can load
//! the same geometry.

use crate::link::{ControlOutcome, ControlThreadGone, ControlWorker};
use sim_ipc::ControlStatus;
use sim_physics::model::Model;
use std::fmt;

/// Why a choice was not taken or not sent.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConfiguratorError {
    /// No variant group of that name (`groups`: the model's).
    UnknownGroup {
        slot: String,
        groups: Vec<String>,
    },
    /// The group has no such variant.
    UnknownVariant {
        slot: String,
        variant: String,
        variants: Vec<String>,
    },
    /// A change is on its way already.
    Busy,
    /// The model declares no variant groups.
    NoGroups,
    Control(ControlThreadGone),
}

impl fmt::Display for ConfiguratorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfiguratorError::UnknownGroup { slot, groups } => write!(
                f,
                "the model has no variant group '{slot}' (groups: {})",
                groups.join(", ")
            ),
            ConfiguratorError::UnknownVariant {
                slot,
                variant,
                variants,
            } => write!(
                f,
                "group '{slot}' has no variant '{variant}' (variants: {})",
                variants.join(", ")
            ),
            ConfiguratorError::Busy => write!(f, "a variant change is already on its way"),
            ConfiguratorError::NoGroups => write!(f, "the model declares no variant groups"),
            ConfiguratorError::Control(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ConfiguratorError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ConfiguratorError::Control(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ControlThreadGone> for ConfiguratorError {
    fn from(e: ControlThreadGone) -> Self {
        ConfiguratorError::Control(e)
    }
}

/// One variant group.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotChoice {
    pub name: String,
    pub variants: Vec<String>,
    /// What the solver runs, as far as the viewer knows.
    pub running: String,
    /// What the user picked.
    pub selected: String,
}

/// The configurator's state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Configurator {
    pub slots: Vec<SlotChoice>,
    /// The last answer or error, for the panel.
    pub status: String,
    /// A request is on its way.
    pub busy: bool,
}

impl Configurator {
    /// The variant groups of `model`, each at its loaded choice.
    pub fn from_model(model: &Model) -> Configurator {
        Configurator {
            slots: model
                .slots
                .iter()
                .map(|s| SlotChoice {
                    name: s.name.clone(),
                    variants: s.variants.clone(),
                    running: s.chosen.clone(),
                    selected: s.chosen.clone(),
                })
                .collect(),
            status: String::new(),
            busy: false,
        }
    }

    /// Picks `variant` for `slot`; an unknown slot or variant is an error naming the choices.
    pub fn select(&mut self, slot: &str, variant: &str) -> Result<(), ConfiguratorError> {
        let names: Vec<String> = self.slots.iter().map(|s| s.name.clone()).collect();
        let Some(s) = self.slots.iter_mut().find(|s| s.name == slot) else {
            return Err(ConfiguratorError::UnknownGroup {
                slot: slot.to_owned(),
                groups: names,
            });
        };
        if !s.variants.iter().any(|v| v == variant) {
            return Err(ConfiguratorError::UnknownVariant {
                slot: slot.to_owned(),
                variant: variant.to_owned(),
                variants: s.variants.clone(),
            });
        }
        s.selected = variant.to_owned();
        Ok(())
    }

    /// Whether any selection differs from what runs.
    pub fn changed(&self) -> bool {
        self.slots.iter().any(|s| s.selected != s.running)
    }

    /// Every group's selected variant.
    pub fn selection(&self) -> Vec<(String, String)> {
        self.slots
            .iter()
            .map(|s| (s.name.clone(), s.selected.clone()))
            .collect()
    }

    /// Sends the selection to the solver (every group, so the solver's choices match the
    /// panel whatever it ran before). The Apply button calls this.
    pub fn apply(&mut self, worker: &mut ControlWorker) -> Result<(), ConfiguratorError> {
        if self.busy {
            return Err(ConfiguratorError::Busy);
        }
        let choices = self.selection();
        if choices.is_empty() {
            return Err(ConfiguratorError::NoGroups);
        }
        worker.send(choices.clone())?;
        self.busy = true;
        self.status = format!("asking the solver for {}", describe(&choices));
        Ok(())
    }

    /// Takes the solver's answer. `Some(choices)` when the solver now runs them (the viewer
    /// reloads its geometry); the status line says what happened either way.
    pub fn on_outcome(&mut self, o: &ControlOutcome) -> Option<Vec<(String, String)>> {
        self.busy = false;
        match &o.result {
            Ok((ControlStatus::Ok, msg)) => {
                let running = parse_loaded_label(msg).unwrap_or_else(|| o.choices.clone());
                for (slot, variant) in &running {
                    if let Some(s) = self.slots.iter_mut().find(|s| &s.name == slot) {
                        s.running = variant.clone();
                        s.selected = variant.clone();
                    }
                }
                self.status = format!("solver: {msg}");
                Some(running)
            }
            Ok((status, msg)) => {
                self.status = format!("solver refused ({status:?}): {msg}");
                None
            }
            Err(e) => {
                self.status = format!("no answer: {e}");
                None
            }
        }
    }
}

/// `slot=variant, ...`.
pub fn describe(choices: &[(String, String)]) -> String {
    choices
        .iter()
        .map(|(s, v)| format!("{s}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The choices in the solver's answer to a reload, `"loaded NAME (slot=variant, ...)"`.
pub fn parse_loaded_label(msg: &str) -> Option<Vec<(String, String)>> {
    let inner = msg.strip_prefix("loaded ")?;
    let open = inner.find('(')?;
    let close = inner.rfind(')')?;
    let list = inner.get(open + 1..close)?;
    let mut out = Vec::new();
    for part in list.split(',') {
        let (s, v) = part.trim().split_once('=')?;
        out.push((s.trim().to_owned(), v.trim().to_owned()));
    }
    (!out.is_empty()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choices_are_checked_and_the_answer_updates_what_runs() {
        let model = Model::load(sim_physics::load::default_model()).expect("model");
        let mut c = Configurator::from_model(&model);
        let bucket = c
            .slots
            .iter()
            .find(|s| s.name == "bucket")
            .expect("bucket slot");
        assert_eq!(bucket.running, "medium");
        assert!(
            c.select("bucket", "golden")
                .unwrap_err()
                .to_string()
                .contains("small")
        );
        assert!(
            c.select("wheels", "x")
                .unwrap_err()
                .to_string()
                .contains("bucket")
        );
        c.select("bucket", "large").unwrap();
        assert!(c.changed());
        let o = ControlOutcome {
            action: None,
            choices: c.selection(),
            result: Ok((
                ControlStatus::Ok,
                "loaded excavator (bucket=large)".to_owned(),
            )),
        };
        c.busy = true;
        assert_eq!(
            c.on_outcome(&o),
            Some(vec![("bucket".to_owned(), "large".to_owned())])
        );
        assert!(!c.changed() && !c.busy);
        let refused = ControlOutcome {
            action: None,
            choices: c.selection(),
            result: Ok((ControlStatus::Failed, "no variant".to_owned())),
        };
        assert_eq!(c.on_outcome(&refused), None);
        assert!(c.status.contains("refused"));
    }

    #[test]
    fn loaded_labels_parse() {
        assert_eq!(
            parse_loaded_label("loaded excavator (bucket=large, arm_cylinder=d110)"),
            Some(vec![
                ("bucket".to_owned(), "large".to_owned()),
                ("arm_cylinder".to_owned(), "d110".to_owned())
            ])
        );
        assert_eq!(parse_loaded_label("loaded excavator"), None);
        assert_eq!(parse_loaded_label("reset excavator (bucket=large)"), None);
        assert_eq!(parse_loaded_label("loaded x (junk)"), None);
    }
}
