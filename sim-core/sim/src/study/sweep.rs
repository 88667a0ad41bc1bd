//! The combinations a study runs: (model tree, `--sweep`, `--variant`) => every choice of
//! one variant per swept slot, the fixed choices added. Checked against the slots and
//! variants the machine declares before anything runs.

use sim_physics::model::Model;
use std::fmt;

/// A `--sweep` argument that is not `SLOT` or `SLOT=A,B`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SweepArgError {
    /// Nothing given.
    Empty,
    /// `=A,B` without a slot.
    NoSlot { arg: String },
    /// `SLOT=` without a variant.
    NoVariants { arg: String, slot: String },
}

impl fmt::Display for SweepArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepArgError::Empty => write!(f, "--sweep needs SLOT or SLOT=A,B"),
            SweepArgError::NoSlot { arg } => write!(f, "--sweep '{arg}': no slot name"),
            SweepArgError::NoVariants { arg, slot } => write!(
                f,
                "empty sweep: --sweep '{arg}' lists no variant of slot '{slot}'"
            ),
        }
    }
}

impl std::error::Error for SweepArgError {}

/// The swept and fixed slots do not match the ones the machine declares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SweepError {
    /// `declared`: the machine's slots and their variants, for the message.
    UnknownSlot {
        slot: String,
        model: String,
        declared: String,
    },
    UnknownVariant {
        variant: String,
        slot: String,
        known: Vec<String>,
    },
    /// `--sweep SLOT` twice.
    Twice {
        slot: String,
    },
    SweptAndFixed {
        slot: String,
    },
    /// Nothing left to sweep.
    Empty {
        model: String,
        declared: String,
    },
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepError::UnknownSlot {
                slot,
                model,
                declared,
            } => write!(f, "unknown slot '{slot}': {model} declares {declared}"),
            SweepError::UnknownVariant {
                variant,
                slot,
                known,
            } => write!(
                f,
                "unknown variant '{variant}' of slot '{slot}' (it has: {})",
                known.join(", ")
            ),
            SweepError::Twice { slot } => write!(f, "--sweep {slot} is given twice"),
            SweepError::SweptAndFixed { slot } => write!(
                f,
                "slot '{slot}' is both swept (--sweep) and fixed (--variant)"
            ),
            SweepError::Empty { model, declared } => write!(
                f,
                "empty sweep: {model} declares {declared} and every declared slot is fixed or \
                 none is declared; a study needs a slot with variants"
            ),
        }
    }
}

impl std::error::Error for SweepError {}

/// A swept slot and the variants to try.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepSlot {
    pub slot: String,
    pub variants: Vec<String>,
}

/// `SLOT` (all its variants) or `SLOT=a,b`.
pub fn parse_sweep_arg(arg: &str) -> Result<(String, Option<Vec<String>>), SweepArgError> {
    match arg.split_once('=') {
        None if !arg.trim().is_empty() => Ok((arg.trim().to_owned(), None)),
        None => Err(SweepArgError::Empty),
        Some((s, list)) => {
            let v: Vec<String> = list
                .split(',')
                .map(str::trim)
                .filter(|x| !x.is_empty())
                .map(str::to_owned)
                .collect();
            if s.trim().is_empty() {
                return Err(SweepArgError::NoSlot {
                    arg: arg.to_owned(),
                });
            }
            if v.is_empty() {
                return Err(SweepArgError::NoVariants {
                    arg: arg.to_owned(),
                    slot: s.trim().to_owned(),
                });
            }
            Ok((s.trim().to_owned(), Some(v)))
        }
    }
}

fn declared(model: &Model) -> String {
    if model.slots.is_empty() {
        return "none".to_owned();
    }
    model
        .slots
        .iter()
        .map(|s| format!("{} ({})", s.name, s.variants.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The swept slots: the `--sweep` arguments, or every slot the model declares.
pub fn resolve(
    model: &Model,
    sweep: &[(String, Option<Vec<String>>)],
    fixed: &[(String, String)],
) -> Result<Vec<SweepSlot>, SweepError> {
    let find = |name: &str| {
        model
            .slots
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| SweepError::UnknownSlot {
                slot: name.to_owned(),
                model: model.name.clone(),
                declared: declared(model),
            })
    };
    for (s, v) in fixed {
        let slot = find(s)?;
        if !slot.variants.contains(v) {
            return Err(SweepError::UnknownVariant {
                variant: v.clone(),
                slot: s.clone(),
                known: slot.variants.clone(),
            });
        }
    }
    let mut out: Vec<SweepSlot> = Vec::new();
    if sweep.is_empty() {
        for s in &model.slots {
            if !fixed.iter().any(|(f, _)| *f == s.name) {
                out.push(SweepSlot {
                    slot: s.name.clone(),
                    variants: s.variants.clone(),
                });
            }
        }
    } else {
        for (name, list) in sweep {
            let slot = find(name)?;
            if out.iter().any(|o| o.slot == *name) {
                return Err(SweepError::Twice { slot: name.clone() });
            }
            if fixed.iter().any(|(f, _)| f == name) {
                return Err(SweepError::SweptAndFixed { slot: name.clone() });
            }
            let variants = match list {
                None => slot.variants.clone(),
                Some(v) => {
                    for x in v {
                        if !slot.variants.contains(x) {
                            return Err(SweepError::UnknownVariant {
                                variant: x.clone(),
                                slot: name.clone(),
                                known: slot.variants.clone(),
                            });
                        }
                    }
                    v.clone()
                }
            };
            out.push(SweepSlot {
                slot: name.clone(),
                variants,
            });
        }
    }
    if out.is_empty() {
        return Err(SweepError::Empty {
            model: model.name.clone(),
            declared: declared(model),
        });
    }
    Ok(out)
}

/// Every combination, the first slot varying slowest.
pub fn combinations(slots: &[SweepSlot]) -> Vec<Vec<(String, String)>> {
    let mut out = vec![Vec::new()];
    for s in slots {
        let mut next = Vec::with_capacity(out.len() * s.variants.len());
        for prefix in &out {
            for v in &s.variants {
                let mut c: Vec<(String, String)> = prefix.clone();
                c.push((s.slot.clone(), v.clone()));
                next.push(c);
            }
        }
        out = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combinations_cover_every_choice_once() {
        let s = [
            SweepSlot {
                slot: "a".into(),
                variants: vec!["1".into(), "2".into()],
            },
            SweepSlot {
                slot: "b".into(),
                variants: vec!["x".into(), "y".into(), "z".into()],
            },
        ];
        let c = combinations(&s);
        assert_eq!(c.len(), 6);
        assert_eq!(
            c[0],
            vec![("a".into(), "1".into()), ("b".into(), "x".into())]
        );
        assert_eq!(
            c[5],
            vec![("a".into(), "2".into()), ("b".into(), "z".into())]
        );
        assert!(
            parse_sweep_arg("bucket=")
                .unwrap_err()
                .to_string()
                .contains("empty sweep")
        );
        assert_eq!(parse_sweep_arg("bucket").unwrap(), ("bucket".into(), None));
    }
}
