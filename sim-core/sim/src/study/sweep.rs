//! The combinations a study runs: (model tree, `--sweep`, `--variant`) => every choice of
//! one variant per swept slot, the fixed choices added. Checked against the slots and
//! variants the machine declares before anything runs.

use sim_physics::model::Model;

/// A swept slot and the variants to try.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepSlot {
    pub slot: String,
    pub variants: Vec<String>,
}

/// `SLOT` (all its variants) or `SLOT=a,b`.
pub fn parse_sweep_arg(arg: &str) -> Result<(String, Option<Vec<String>>), String> {
    match arg.split_once('=') {
        None if !arg.trim().is_empty() => Ok((arg.trim().to_owned(), None)),
        None => Err("--sweep needs SLOT or SLOT=A,B".to_owned()),
        Some((s, list)) => {
            let v: Vec<String> = list
                .split(',')
                .map(str::trim)
                .filter(|x| !x.is_empty())
                .map(str::to_owned)
                .collect();
            if s.trim().is_empty() {
                return Err(format!("--sweep '{arg}': no slot name"));
            }
            if v.is_empty() {
                return Err(format!(
                    "empty sweep: --sweep '{arg}' lists no variant of slot '{}'",
                    s.trim()
                ));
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
) -> Result<Vec<SweepSlot>, String> {
    let find = |name: &str| {
        model.slots.iter().find(|s| s.name == name).ok_or_else(|| {
            format!(
                "unknown slot '{name}': {} declares {}",
                model.name,
                declared(model)
            )
        })
    };
    for (s, v) in fixed {
        let slot = find(s)?;
        if !slot.variants.contains(v) {
            return Err(format!(
                "unknown variant '{v}' of slot '{s}' (it has: {})",
                slot.variants.join(", ")
            ));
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
                return Err(format!("--sweep {name} is given twice"));
            }
            if fixed.iter().any(|(f, _)| f == name) {
                return Err(format!(
                    "slot '{name}' is both swept (--sweep) and fixed (--variant)"
                ));
            }
            let variants = match list {
                None => slot.variants.clone(),
                Some(v) => {
                    for x in v {
                        if !slot.variants.contains(x) {
                            return Err(format!(
                                "unknown variant '{x}' of slot '{name}' (it has: {})",
                                slot.variants.join(", ")
                            ));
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
        return Err(format!(
            "empty sweep: {} declares {} and every declared slot is fixed or none is \
             declared; a study needs a slot with variants",
            model.name,
            declared(model)
        ));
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
                .contains("empty sweep")
        );
        assert_eq!(parse_sweep_arg("bucket").unwrap(), ("bucket".into(), None));
    }
}
