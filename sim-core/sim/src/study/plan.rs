//! The study plan file (docs/study-plan.md): one XML file that says everything a study runs,
//! read by `sim study --plan FILE` and, through `sim study --plan FILE --list-jobs`, by the
//! Ray driver (`sim-core/python/`). A plan expands into a list of independent jobs (one
//! variant combination × one parameter point × one soil × one operator seed), each with a
//! stable id (`j000017`: its index in the expansion order), so that any node can run any
//! job in any order and the gathered table does not depend on who ran what.
//!
//! Read with the model loader's XML reader ([`sim_physics::load::xml::Document`]), so a bad
//! plan gets the loader's kind of error: file, line, column, element, what is wrong. Every
//! count (slots, variants, parameter levels, samples, soils, seeds) is bounded, and the job
//! count is computed with checked arithmetic and refused above [`MAX_JOBS`] before
//! anything is allocated for the jobs.

use super::cycle::CycleSource;
use super::refine::{self, AttrRef};
use sim_physics::load::xml::{Document, Element};
use sim_physics::load::{ErrorKind, LoadError, Location};
use std::path::{Path, PathBuf};

/// The most jobs one plan may expand to.
pub const MAX_JOBS: u64 = 1_000_000;
/// The most continuous parameters of a plan.
pub const MAX_PARAMETERS: usize = 16;
/// The most levels of one parameter (full factorial) and samples (Latin hypercube).
pub const MAX_LEVELS: u32 = 10_000;
pub const MAX_SAMPLES: u32 = 1_000_000;
/// The most soils and operator seeds.
pub const MAX_SOILS: usize = 64;
pub const MAX_SEEDS: u64 = 100_000;
/// The most swept slots and variants per slot.
pub const MAX_SLOTS: usize = 32;
pub const MAX_VARIANTS: usize = 1000;

/// The soil every plan may name: the model's own (its environment's `<soil>`, if any). The
/// model format has one soil per environment and no way to choose another at load time, so
/// this is the only name a plan accepts today.
pub const DEFAULT_SOIL: &str = "default";

/// How the parameter points are chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum Sampling {
    /// Every combination of every parameter's `levels` evenly spaced values.
    FullFactorial,
    /// `samples` points, each parameter's range cut into `samples` strata and each stratum
    /// used once, the pairing and the point in the stratum drawn from `seed`.
    LatinHypercube { samples: u32, seed: u64 },
}

/// Which component file a parameter edits.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// The component of the variant the job uses for this slot.
    Slot(String),
    /// A file of the machine folder (relative to it).
    File(PathBuf),
}

/// A continuous parameter: one number of one attribute, over `[min, max]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub target: Target,
    pub set: AttrRef,
    pub min: f64,
    pub max: f64,
    /// Full factorial: the count of evenly spaced values from `min` to `max`.
    pub levels: u32,
    pub line: usize,
}

/// A read and checked plan.
#[derive(Debug, Clone)]
pub struct Plan {
    pub path: PathBuf,
    pub name: String,
    /// The machine folder (relative paths in the file are relative to the plan's folder).
    pub model: PathBuf,
    pub cycle: CycleSource,
    pub repeats: u32,
    pub seconds: Option<f64>,
    /// Swept slots and their variants, in the file's order (the first varies slowest).
    pub sweep: Vec<(String, Vec<String>)>,
    pub fixed: Vec<(String, String)>,
    pub parameters: Vec<Parameter>,
    pub sampling: Sampling,
    pub soils: Vec<String>,
    /// Operator seeds; empty: the scripted operator as it is, once.
    pub seeds: Vec<u64>,
    pub series_hz: f64,
    pub plots: bool,
    pub arm_cylinder: Option<String>,
    /// The model's step (s), from its default variants.
    pub timestep: f64,
    /// The parameter points (one per row, a value per parameter).
    points: Vec<Vec<f64>>,
    combos: Vec<Vec<(String, String)>>,
    jobs: u64,
}

/// One job of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub index: u64,
    pub id: String,
    /// Swept slot choices, in the plan's order.
    pub choices: Vec<(String, String)>,
    /// `(parameter, value)` in the plan's order.
    pub parameters: Vec<(String, f64)>,
    pub soil: String,
    pub seed: Option<u64>,
}

impl Job {
    /// The table's columns of this job: slots, parameters (shortest exact decimal), soil.
    pub fn columns(&self) -> Vec<(String, String)> {
        let mut c = self.choices.clone();
        c.extend(
            self.parameters
                .iter()
                .map(|(n, v)| (n.clone(), format!("{v}"))),
        );
        c.push(("soil".to_owned(), self.soil.clone()));
        c
    }
}

/// `j000017`.
pub fn job_id(index: u64) -> String {
    format!("j{index:06}")
}

/// `j000017` => 17.
pub fn parse_job_id(id: &str) -> Option<u64> {
    let d = id.strip_prefix('j')?;
    if d.len() < 6 || !d.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    d.parse().ok()
}

const ROOT_ATTRS: &[&str] = &["name", "model", "arm_cylinder"];
const CHILDREN: &[&str] = &[
    "cycle",
    "sweep",
    "fixed",
    "parameter",
    "sampling",
    "soil",
    "seeds",
    "output",
];

fn err(doc: &Document, el: &Element, path: &str, kind: ErrorKind) -> LoadError {
    LoadError {
        location: Location {
            file: doc.file.to_path_buf(),
            line: el.line,
            column: el.column,
        },
        element: path.to_owned(),
        kind,
    }
}

struct Ctx<'a> {
    doc: &'a Document,
}

impl Ctx<'_> {
    fn e(&self, el: &Element, kind: ErrorKind) -> LoadError {
        let path = if el.name == "study" {
            "study".to_owned()
        } else {
            format!("study/{}", sim_physics::load::xml::path_segment(el))
        };
        err(self.doc, el, &path, kind)
    }

    fn check_attrs(&self, el: &Element, allowed: &'static [&'static str]) -> Result<(), LoadError> {
        for a in &el.attrs {
            if !allowed.contains(&a.name.as_str()) {
                return Err(self.e(
                    el,
                    ErrorKind::UnknownAttribute {
                        found: a.name.clone(),
                        allowed,
                    },
                ));
            }
        }
        if let Some(c) = el.children.first() {
            return Err(self.e(
                c,
                ErrorKind::UnknownElement {
                    found: c.name.clone(),
                    allowed: &[],
                },
            ));
        }
        Ok(())
    }

    fn get<'e>(&self, el: &'e Element, name: &str) -> Option<&'e str> {
        el.attrs
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.value.as_str())
    }

    fn req<'e>(&self, el: &'e Element, name: &'static str) -> Result<&'e str, LoadError> {
        self.get(el, name)
            .ok_or_else(|| self.e(el, ErrorKind::MissingAttribute(name)))
    }

    fn num(&self, el: &Element, name: &'static str) -> Result<Option<f64>, LoadError> {
        let Some(v) = self.get(el, name) else {
            return Ok(None);
        };
        let x: f64 = v.trim().parse().map_err(|_| {
            self.e(
                el,
                ErrorKind::NotANumber {
                    attribute: name.to_owned(),
                    value: v.to_owned(),
                },
            )
        })?;
        if !x.is_finite() {
            return Err(self.e(
                el,
                ErrorKind::NonFinite {
                    attribute: name.to_owned(),
                    value: v.to_owned(),
                },
            ));
        }
        Ok(Some(x))
    }

    /// An integer attribute in `[lo, hi]`.
    fn int(
        &self,
        el: &Element,
        name: &'static str,
        lo: u64,
        hi: u64,
        requirement: &'static str,
    ) -> Result<Option<u64>, LoadError> {
        let Some(v) = self.get(el, name) else {
            return Ok(None);
        };
        match v.trim().parse::<u64>() {
            Ok(n) if (lo..=hi).contains(&n) => Ok(Some(n)),
            Ok(n) => Err(self.e(
                el,
                ErrorKind::OutOfRange {
                    attribute: name.to_owned(),
                    value: n as f64,
                    requirement,
                },
            )),
            Err(_) => Err(self.e(
                el,
                ErrorKind::NotANumber {
                    attribute: name.to_owned(),
                    value: v.to_owned(),
                },
            )),
        }
    }

    fn invalid(&self, el: &Element, what: String) -> LoadError {
        self.e(el, ErrorKind::Invalid(what))
    }
}

fn names(s: &str) -> Vec<String> {
    s.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|x| !x.is_empty())
        .map(str::to_owned)
        .collect()
}

/// SplitMix64: the Latin hypercube's generator (fixed here, so a seed means the same points
/// in every build and on every machine).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1) with 53 bits.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: u64) -> u64 {
        // n is at most MAX_SAMPLES: the modulo bias is below 2^-43.
        self.next() % n
    }
}

/// The parameter points of a plan.
fn points(params: &[Parameter], sampling: &Sampling) -> Vec<Vec<f64>> {
    if params.is_empty() {
        return vec![Vec::new()];
    }
    match sampling {
        Sampling::FullFactorial => {
            let mut out: Vec<Vec<f64>> = vec![Vec::new()];
            for p in params {
                let vals: Vec<f64> = (0..p.levels)
                    .map(|k| {
                        if p.levels == 1 {
                            p.min
                        } else if k + 1 == p.levels {
                            p.max
                        } else {
                            // Rounded to 12 significant digits: 0.17, not 0.16999999999999998
                            // (exact and the same on every machine: Rust's formatting and
                            // parsing are correctly rounded).
                            let x =
                                p.min + (p.max - p.min) * f64::from(k) / f64::from(p.levels - 1);
                            format!("{x:.11e}").parse().unwrap_or(x)
                        }
                    })
                    .collect();
                let mut next = Vec::with_capacity(out.len() * vals.len());
                for prefix in &out {
                    for v in &vals {
                        let mut q = prefix.clone();
                        q.push(*v);
                        next.push(q);
                    }
                }
                out = next;
            }
            out
        }
        Sampling::LatinHypercube { samples, seed } => {
            let n = u64::from(*samples);
            let mut rng = SplitMix(*seed);
            let mut cols: Vec<Vec<f64>> = Vec::with_capacity(params.len());
            for p in params {
                let mut perm: Vec<u64> = (0..n).collect();
                for i in (1..perm.len()).rev() {
                    let j = rng.below(i as u64 + 1) as usize;
                    perm.swap(i, j);
                }
                cols.push(
                    perm.iter()
                        .map(|&k| {
                            let u = (k as f64 + rng.unit()) / n as f64;
                            p.min + (p.max - p.min) * u
                        })
                        .collect(),
                );
            }
            (0..n as usize)
                .map(|i| cols.iter().map(|c| c[i]).collect())
                .collect()
        }
    }
}

/// The variant a job uses for `slot`: swept, fixed, or `None`.
fn chosen<'a>(
    slot: &str,
    choices: &'a [(String, String)],
    fixed: &'a [(String, String)],
) -> Option<&'a str> {
    choices
        .iter()
        .chain(fixed.iter())
        .find(|(s, _)| s == slot)
        .map(|(_, v)| v.as_str())
}

/// The file a parameter edits for these choices, relative to the machine folder.
fn target_file(
    model: &Path,
    p: &Parameter,
    choices: &[(String, String)],
    fixed: &[(String, String)],
) -> Result<PathBuf, String> {
    match &p.target {
        Target::File(f) => Ok(f.clone()),
        Target::Slot(slot) => {
            let variant = chosen(slot, choices, fixed).ok_or_else(|| {
                format!(
                    "parameter '{}' edits slot '{slot}': sweep or fix that slot in the plan",
                    p.name
                )
            })?;
            let machine = model.join("machine.xml");
            let xml = std::fs::read_to_string(&machine)
                .map_err(|e| format!("{}: {e}", machine.display()))?;
            let rel = refine::slot_variant_path(&xml, slot, variant).map_err(|_| {
                format!(
                    "slot '{slot}' has no variant '{variant}' in {}",
                    machine.display()
                )
            })?;
            let rel = PathBuf::from(rel);
            if model.join(&rel).is_dir() {
                Ok(rel.join("component.xml"))
            } else {
                Ok(rel)
            }
        }
    }
}

/// A job's machine with its parameters set: the machine folder copied into `scratch` and
/// the parameters' attributes rewritten there. `Ok(None)` when the job has no parameter.
pub fn edited_model(plan: &Plan, job: &Job, scratch: &Path) -> Result<Option<PathBuf>, String> {
    if job.parameters.is_empty() {
        return Ok(None);
    }
    let _ = std::fs::remove_dir_all(scratch);
    copy_dir(&plan.model, scratch, 0)?;
    for (p, (_, value)) in plan.parameters.iter().zip(&job.parameters) {
        let rel = target_file(&plan.model, p, &job.choices, &plan.fixed)?;
        let file = scratch.join(&rel);
        let text =
            std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        let edited = refine::edit_component(&text, std::slice::from_ref(&p.set), &[], *value, 1.0)
            .map_err(|e| format!("parameter '{}' in {}: {e}", p.name, rel.display()))?;
        std::fs::write(&file, edited).map_err(|e| format!("{}: {e}", file.display()))?;
    }
    Ok(Some(scratch.to_path_buf()))
}

/// The most files and the deepest folder a machine copy may have.
const MAX_COPY_FILES: usize = 10_000;
const MAX_COPY_DEPTH: usize = 16;

fn copy_dir(from: &Path, to: &Path, depth: usize) -> Result<usize, String> {
    if depth > MAX_COPY_DEPTH {
        return Err(format!("{}: folders nested too deep", from.display()));
    }
    std::fs::create_dir_all(to).map_err(|e| format!("{}: {e}", to.display()))?;
    let mut n = 0;
    let rd = std::fs::read_dir(from).map_err(|e| format!("{}: {e}", from.display()))?;
    for e in rd {
        let e = e.map_err(|e| format!("{}: {e}", from.display()))?;
        let (p, q) = (e.path(), to.join(e.file_name()));
        let ft = e.file_type().map_err(|e| format!("{}: {e}", p.display()))?;
        if ft.is_dir() {
            n += copy_dir(&p, &q, depth + 1)?;
        } else {
            std::fs::copy(&p, &q).map_err(|e| format!("{}: {e}", p.display()))?;
            n += 1;
        }
        if n > MAX_COPY_FILES {
            return Err(format!(
                "{}: more than {MAX_COPY_FILES} files",
                from.display()
            ));
        }
    }
    Ok(n)
}

impl Plan {
    /// Reads and checks a plan file (the model's slots and variants included).
    pub fn load(path: &Path) -> Result<Plan, LoadError> {
        let doc = Document::load(path)?;
        let cx = Ctx { doc: &doc };
        let root = &doc.root;
        if root.name != "study" {
            return Err(cx.e(
                root,
                ErrorKind::UnknownElement {
                    found: root.name.clone(),
                    allowed: &["study"],
                },
            ));
        }
        for a in &root.attrs {
            if !ROOT_ATTRS.contains(&a.name.as_str()) {
                return Err(cx.e(
                    root,
                    ErrorKind::UnknownAttribute {
                        found: a.name.clone(),
                        allowed: ROOT_ATTRS,
                    },
                ));
            }
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let name = cx.get(root, "name").unwrap_or("study").to_owned();
        let model = base.join(cx.req(root, "model")?);
        let loaded = sim_physics::model::Model::load(&model).map_err(|e| {
            cx.invalid(
                root,
                format!("the model {} does not load: {e}", model.display()),
            )
        })?;
        let mut plan = Plan {
            path: path.to_path_buf(),
            name,
            model,
            cycle: CycleSource::Operator,
            repeats: 1,
            seconds: None,
            sweep: Vec::new(),
            fixed: Vec::new(),
            parameters: Vec::new(),
            sampling: Sampling::FullFactorial,
            soils: Vec::new(),
            seeds: Vec::new(),
            series_hz: 100.0,
            plots: true,
            arm_cylinder: cx.get(root, "arm_cylinder").map(str::to_owned),
            timestep: loaded.timestep,
            points: Vec::new(),
            combos: Vec::new(),
            jobs: 0,
        };
        let mut seen_cycle = None;
        let mut seen_sampling: Option<&Element> = None;
        let mut seen_seeds = false;
        let mut seen_output = false;
        for el in &root.children {
            match el.name.as_str() {
                "cycle" => {
                    cx.check_attrs(el, &["source", "repeats", "seconds"])?;
                    if seen_cycle.is_some() {
                        return Err(cx.invalid(el, "a second <cycle>: a plan has one".into()));
                    }
                    seen_cycle = Some(el);
                    let src = cx.get(el, "source").unwrap_or("operator");
                    plan.cycle = match src {
                        "operator" => CycleSource::Operator,
                        "trench" => CycleSource::Trench,
                        other => {
                            let rel = base.join(other);
                            CycleSource::parse(&rel.to_string_lossy())
                                .map_err(|e| cx.invalid(el, format!("source: {e}")))?
                        }
                    };
                    plan.repeats =
                        cx.int(el, "repeats", 1, 10_000, "1 to 10000")?.unwrap_or(1) as u32;
                    if let Some(s) = cx.num(el, "seconds")? {
                        if !(1e-3..=1e7).contains(&s) {
                            return Err(cx.e(
                                el,
                                ErrorKind::OutOfRange {
                                    attribute: "seconds".into(),
                                    value: s,
                                    requirement: "0.001 to 1e7 s",
                                },
                            ));
                        }
                        plan.seconds = Some(s);
                    }
                }
                "sweep" => {
                    cx.check_attrs(el, &["slot", "variants"])?;
                    let slot = cx.req(el, "slot")?;
                    let Some(decl) = loaded.slots.iter().find(|s| s.name == slot) else {
                        return Err(cx.e(
                            el,
                            ErrorKind::UnknownName {
                                what: "slot",
                                name: slot.to_owned(),
                                known: loaded.slots.iter().map(|s| s.name.clone()).collect(),
                            },
                        ));
                    };
                    if plan.sweep.iter().any(|(s, _)| s == slot)
                        || plan.fixed.iter().any(|(s, _)| s == slot)
                    {
                        return Err(cx.invalid(el, format!("slot '{slot}' is named twice")));
                    }
                    if plan.sweep.len() >= MAX_SLOTS {
                        return Err(cx.invalid(el, format!("more than {MAX_SLOTS} swept slots")));
                    }
                    let variants = match cx.get(el, "variants") {
                        None => decl.variants.clone(),
                        Some(v) => {
                            let v = names(v);
                            if v.is_empty() {
                                return Err(cx.invalid(
                                    el,
                                    format!("empty sweep: variants lists no variant of '{slot}'"),
                                ));
                            }
                            if v.len() > MAX_VARIANTS {
                                return Err(
                                    cx.invalid(el, format!("more than {MAX_VARIANTS} variants"))
                                );
                            }
                            for x in &v {
                                if !decl.variants.contains(x) {
                                    return Err(cx.e(
                                        el,
                                        ErrorKind::UnknownVariant {
                                            slot: slot.to_owned(),
                                            variant: x.clone(),
                                            known: decl.variants.clone(),
                                        },
                                    ));
                                }
                            }
                            v
                        }
                    };
                    plan.sweep.push((slot.to_owned(), variants));
                }
                "fixed" => {
                    cx.check_attrs(el, &["slot", "variant"])?;
                    let slot = cx.req(el, "slot")?;
                    let variant = cx.req(el, "variant")?;
                    let Some(decl) = loaded.slots.iter().find(|s| s.name == slot) else {
                        return Err(cx.e(
                            el,
                            ErrorKind::UnknownName {
                                what: "slot",
                                name: slot.to_owned(),
                                known: loaded.slots.iter().map(|s| s.name.clone()).collect(),
                            },
                        ));
                    };
                    if !decl.variants.iter().any(|v| v == variant) {
                        return Err(cx.e(
                            el,
                            ErrorKind::UnknownVariant {
                                slot: slot.to_owned(),
                                variant: variant.to_owned(),
                                known: decl.variants.clone(),
                            },
                        ));
                    }
                    if plan.sweep.iter().any(|(s, _)| s == slot)
                        || plan.fixed.iter().any(|(s, _)| s == slot)
                    {
                        return Err(cx.invalid(el, format!("slot '{slot}' is named twice")));
                    }
                    plan.fixed.push((slot.to_owned(), variant.to_owned()));
                }
                "parameter" => {
                    cx.check_attrs(el, &["name", "slot", "file", "set", "min", "max", "levels"])?;
                    if plan.parameters.len() >= MAX_PARAMETERS {
                        return Err(
                            cx.invalid(el, format!("more than {MAX_PARAMETERS} parameters"))
                        );
                    }
                    let pname = cx.req(el, "name")?;
                    if !sim_physics::load::xml::is_safe_name(pname) || pname == "soil" {
                        return Err(cx.invalid(
                            el,
                            "name: letters, digits, '_', '-' (and not 'soil')".into(),
                        ));
                    }
                    if plan.parameters.iter().any(|p| p.name == pname)
                        || loaded.slots.iter().any(|s| s.name == pname)
                    {
                        return Err(cx.invalid(
                            el,
                            format!("parameter name '{pname}' is taken (a slot or a parameter)"),
                        ));
                    }
                    let target = match (cx.get(el, "slot"), cx.get(el, "file")) {
                        (Some(s), None) => {
                            if !loaded.slots.iter().any(|d| d.name == s) {
                                return Err(cx.e(
                                    el,
                                    ErrorKind::UnknownName {
                                        what: "slot",
                                        name: s.to_owned(),
                                        known: loaded
                                            .slots
                                            .iter()
                                            .map(|d| d.name.clone())
                                            .collect(),
                                    },
                                ));
                            }
                            Target::Slot(s.to_owned())
                        }
                        (None, Some(f)) => {
                            let p = PathBuf::from(f);
                            if p.is_absolute()
                                || p.components()
                                    .any(|c| matches!(c, std::path::Component::ParentDir))
                            {
                                return Err(
                                    cx.invalid(el, "file: a path inside the machine folder".into())
                                );
                            }
                            Target::File(p)
                        }
                        _ => {
                            return Err(cx.invalid(
                                el,
                                "give one of 'slot' (the chosen variant's component) or 'file'"
                                    .into(),
                            ));
                        }
                    };
                    let set = AttrRef::parse(cx.req(el, "set")?, true)
                        .map_err(|e| cx.invalid(el, format!("set: {e}")))?;
                    let min = cx
                        .num(el, "min")?
                        .ok_or_else(|| cx.e(el, ErrorKind::MissingAttribute("min")))?;
                    let max = cx
                        .num(el, "max")?
                        .ok_or_else(|| cx.e(el, ErrorKind::MissingAttribute("max")))?;
                    let levels = cx
                        .int(el, "levels", 1, u64::from(MAX_LEVELS), "1 to 10000")?
                        .unwrap_or(3) as u32;
                    if min > max || (min == max && levels > 1) {
                        return Err(cx.invalid(
                            el,
                            format!("empty range: min {min} must be below max {max}"),
                        ));
                    }
                    plan.parameters.push(Parameter {
                        name: pname.to_owned(),
                        target,
                        set,
                        min,
                        max,
                        levels,
                        line: el.line,
                    });
                }
                "sampling" => {
                    cx.check_attrs(el, &["kind", "samples", "seed"])?;
                    if seen_sampling.is_some() {
                        return Err(cx.invalid(el, "a second <sampling>".into()));
                    }
                    seen_sampling = Some(el);
                    plan.sampling = match cx.req(el, "kind")? {
                        "full_factorial" => Sampling::FullFactorial,
                        "latin_hypercube" => Sampling::LatinHypercube {
                            samples: cx
                                .int(el, "samples", 1, u64::from(MAX_SAMPLES), "1 to 1000000")?
                                .ok_or_else(|| cx.e(el, ErrorKind::MissingAttribute("samples")))?
                                as u32,
                            seed: cx
                                .int(el, "seed", 0, u64::MAX, "an unsigned integer")?
                                .ok_or_else(|| cx.e(el, ErrorKind::MissingAttribute("seed")))?,
                        },
                        other => {
                            return Err(cx.invalid(
                                el,
                                format!(
                                    "unknown sampling kind '{}': full_factorial or latin_hypercube",
                                    sim_physics::load::error::shown(other)
                                ),
                            ));
                        }
                    };
                }
                "soil" => {
                    cx.check_attrs(el, &["name"])?;
                    let s = cx.req(el, "name")?;
                    if s != DEFAULT_SOIL {
                        return Err(cx.e(
                            el,
                            ErrorKind::UnknownName {
                                what: "soil",
                                name: s.to_owned(),
                                known: vec![DEFAULT_SOIL.to_owned()],
                            },
                        ));
                    }
                    if plan.soils.iter().any(|x| x == s) {
                        return Err(cx.invalid(el, format!("soil '{s}' is named twice")));
                    }
                    if plan.soils.len() >= MAX_SOILS {
                        return Err(cx.invalid(el, format!("more than {MAX_SOILS} soils")));
                    }
                    plan.soils.push(s.to_owned());
                }
                "seeds" => {
                    cx.check_attrs(el, &["from", "count", "list"])?;
                    if seen_seeds {
                        return Err(cx.invalid(el, "a second <seeds>".into()));
                    }
                    seen_seeds = true;
                    match cx.get(el, "list") {
                        Some(l) => {
                            if cx.get(el, "from").is_some() || cx.get(el, "count").is_some() {
                                return Err(cx.invalid(el, "give 'list' or 'from'/'count'".into()));
                            }
                            for x in names(l) {
                                let s: u64 = x.parse().map_err(|_| {
                                    cx.e(
                                        el,
                                        ErrorKind::NotANumber {
                                            attribute: "list".into(),
                                            value: x.clone(),
                                        },
                                    )
                                })?;
                                if plan.seeds.contains(&s) {
                                    return Err(cx.invalid(el, format!("seed {s} twice")));
                                }
                                if plan.seeds.len() as u64 >= MAX_SEEDS {
                                    return Err(
                                        cx.invalid(el, format!("more than {MAX_SEEDS} seeds"))
                                    );
                                }
                                plan.seeds.push(s);
                            }
                            if plan.seeds.is_empty() {
                                return Err(cx.invalid(el, "list: no seed".into()));
                            }
                        }
                        None => {
                            let from = cx
                                .int(el, "from", 0, u64::MAX / 2, "0 to 2^63")?
                                .unwrap_or(1);
                            let count = cx
                                .int(el, "count", 1, MAX_SEEDS, "1 to 100000")?
                                .ok_or_else(|| cx.e(el, ErrorKind::MissingAttribute("count")))?;
                            plan.seeds = (from..from + count).collect();
                        }
                    }
                }
                "output" => {
                    cx.check_attrs(el, &["series_hz", "plots"])?;
                    if seen_output {
                        return Err(cx.invalid(el, "a second <output>".into()));
                    }
                    seen_output = true;
                    if let Some(hz) = cx.num(el, "series_hz")? {
                        if !(1e-3..=1e6).contains(&hz) {
                            return Err(cx.e(
                                el,
                                ErrorKind::OutOfRange {
                                    attribute: "series_hz".into(),
                                    value: hz,
                                    requirement: "0.001 to 1e6 Hz",
                                },
                            ));
                        }
                        plan.series_hz = hz;
                    }
                    plan.plots = match cx.get(el, "plots") {
                        None | Some("true") => true,
                        Some("false") => false,
                        Some(_) => {
                            return Err(cx.invalid(el, "plots: true or false".into()));
                        }
                    };
                }
                other => {
                    return Err(cx.e(
                        el,
                        ErrorKind::UnknownElement {
                            found: other.to_owned(),
                            allowed: CHILDREN,
                        },
                    ));
                }
            }
        }
        if plan.sweep.is_empty() && plan.parameters.is_empty() {
            return Err(cx.invalid(
                root,
                "nothing to study: the plan has no <sweep> and no <parameter>".into(),
            ));
        }
        if !plan.seeds.is_empty() && plan.cycle != CycleSource::Operator {
            let el = root
                .children
                .iter()
                .find(|c| c.name == "seeds")
                .unwrap_or(root);
            return Err(cx.invalid(
                el,
                "seeds vary the scripted operator only: the cycle's source must be 'operator'"
                    .into(),
            ));
        }
        if plan.soils.is_empty() {
            plan.soils.push(DEFAULT_SOIL.to_owned());
        }
        // The job count, checked before anything is allocated for the jobs.
        let mut n: u64 = 1;
        let mul = |n: u64, k: u64| n.checked_mul(k).filter(|&x| x <= MAX_JOBS);
        let too_many = |cx: &Ctx<'_>| {
            cx.invalid(
                root,
                format!("the plan expands to more than {MAX_JOBS} jobs: cut a range or a count"),
            )
        };
        for (_, v) in &plan.sweep {
            n = mul(n, v.len() as u64).ok_or_else(|| too_many(&cx))?;
        }
        if !plan.parameters.is_empty() {
            match plan.sampling {
                Sampling::FullFactorial => {
                    for p in &plan.parameters {
                        n = mul(n, u64::from(p.levels)).ok_or_else(|| too_many(&cx))?;
                    }
                }
                Sampling::LatinHypercube { samples, .. } => {
                    n = mul(n, u64::from(samples)).ok_or_else(|| too_many(&cx))?;
                }
            }
        }
        n = mul(n, plan.soils.len() as u64).ok_or_else(|| too_many(&cx))?;
        n = mul(n, plan.seeds.len().max(1) as u64).ok_or_else(|| too_many(&cx))?;
        plan.jobs = n;
        let slots: Vec<super::sweep::SweepSlot> = plan
            .sweep
            .iter()
            .map(|(s, v)| super::sweep::SweepSlot {
                slot: s.clone(),
                variants: v.clone(),
            })
            .collect();
        plan.combos = if slots.is_empty() {
            vec![Vec::new()]
        } else {
            super::sweep::combinations(&slots)
        };
        plan.points = points(&plan.parameters, &plan.sampling);
        // Every parameter edits an attribute that is there, for every variant it meets.
        for p in &plan.parameters {
            let pel = root
                .children
                .iter()
                .find(|c| c.name == "parameter" && c.line == p.line)
                .unwrap_or(root);
            for c in &plan.combos {
                let rel =
                    target_file(&plan.model, p, c, &plan.fixed).map_err(|e| cx.invalid(pel, e))?;
                let file = plan.model.join(&rel);
                let text = std::fs::read_to_string(&file)
                    .map_err(|e| cx.invalid(pel, format!("{}: {e}", file.display())))?;
                refine::edit_component(&text, std::slice::from_ref(&p.set), &[], p.min, 1.0)
                    .map_err(|e| cx.invalid(pel, format!("{}: {e}", rel.display())))?;
            }
        }
        Ok(plan)
    }

    /// The count of jobs.
    pub fn job_count(&self) -> u64 {
        self.jobs
    }

    /// The slot, parameter and soil columns of the table.
    pub fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = self.sweep.iter().map(|(s, _)| s.clone()).collect();
        c.extend(self.parameters.iter().map(|p| p.name.clone()));
        c.push("soil".to_owned());
        c
    }

    /// Job `index` (`None` past the end). Order: combinations (first slot slowest), then
    /// parameter points, soils, seeds (fastest).
    pub fn job(&self, index: u64) -> Option<Job> {
        if index >= self.jobs {
            return None;
        }
        let ns = self.seeds.len().max(1) as u64;
        let nsoil = self.soils.len() as u64;
        let np = self.points.len() as u64;
        let seed_i = index % ns;
        let soil_i = (index / ns) % nsoil;
        let point_i = (index / ns / nsoil) % np;
        let combo_i = index / ns / nsoil / np;
        Some(Job {
            index,
            id: job_id(index),
            choices: self.combos.get(combo_i as usize)?.clone(),
            parameters: self
                .parameters
                .iter()
                .zip(self.points.get(point_i as usize)?)
                .map(|(p, v)| (p.name.clone(), *v))
                .collect(),
            soil: self.soils.get(soil_i as usize)?.clone(),
            seed: self.seeds.get(seed_i as usize).copied(),
        })
    }

    /// Every job (at most [`MAX_JOBS`]).
    pub fn jobs(&self) -> impl Iterator<Item = Job> + '_ {
        (0..self.jobs).filter_map(|i| self.job(i))
    }

    /// A digest of what the jobs are (FNV-1a 64 over the expanded plan), written into each
    /// job's record: a gather refuses records of another plan.
    pub fn digest(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |s: &str| {
            for b in s.bytes().chain(std::iter::once(0u8)) {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(&self.model.to_string_lossy());
        eat(&format!("{:?}", self.cycle));
        eat(&format!(
            "{} {:?}",
            self.repeats,
            self.seconds.map(f64::to_bits)
        ));
        eat(&format!("{:?} {:?}", self.fixed, self.sweep));
        for p in &self.parameters {
            eat(&format!(
                "{} {:?} {:?} {:?} {:?}",
                p.name,
                p.target,
                p.set,
                p.min.to_bits(),
                p.max.to_bits()
            ));
        }
        for pt in &self.points {
            for v in pt {
                eat(&v.to_bits().to_string());
            }
        }
        eat(&format!(
            "{:?} {:?} {:?}",
            self.soils, self.seeds, self.arm_cylinder
        ));
        eat(&self.series_hz.to_bits().to_string());
        format!("{h:016x}")
    }
}

/// `K/N` (`0 <= K < N`, `N` at most 100000).
pub fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("--shard '{s}': K/N expected (shard K of N, from 0)"))?;
    let k: u64 = k
        .trim()
        .parse()
        .map_err(|_| format!("--shard '{s}': K is not a number"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| format!("--shard '{s}': N is not a number"))?;
    if n == 0 || n > 100_000 || k >= n {
        return Err(format!("--shard '{s}': needs 0 <= K < N <= 100000"));
    }
    Ok((k, n))
}

/// `s` as a JSON string.
pub fn json_str(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\r' => o.push_str("\\r"),
            '\t' => o.push_str("\\t"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// One line of `--list-jobs`: `{"id":"j000003","index":3,"label":"…","columns":{…},"seed":2}`.
pub fn job_json(job: &Job) -> String {
    let cols = job
        .columns()
        .iter()
        .map(|(k, v)| format!("{}:{}", json_str(k), json_str(v)))
        .collect::<Vec<_>>()
        .join(",");
    let label = job
        .columns()
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .chain(job.seed.map(|s| format!("seed={s}")))
        .collect::<Vec<_>>()
        .join(" ");
    format!(
        "{{\"id\":{},\"index\":{},\"label\":{},\"columns\":{{{cols}}},\"seed\":{}}}",
        json_str(&job.id),
        job.index,
        json_str(&label),
        job.seed
            .map_or_else(|| "null".to_owned(), |s| s.to_string())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_uses_each_stratum_once() {
        let p = |n: &str| Parameter {
            name: n.into(),
            target: Target::File("a.xml".into()),
            set: AttrRef {
                tag: "t".into(),
                attr: "a".into(),
                index: Some(0),
            },
            min: 1.0,
            max: 3.0,
            levels: 3,
            line: 1,
        };
        let ps = [p("a"), p("b")];
        let pts = points(
            &ps,
            &Sampling::LatinHypercube {
                samples: 10,
                seed: 7,
            },
        );
        assert_eq!(pts.len(), 10);
        for k in 0..2 {
            let mut strata: Vec<usize> =
                pts.iter().map(|q| ((q[k] - 1.0) / 0.2) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(
            pts,
            points(
                &ps,
                &Sampling::LatinHypercube {
                    samples: 10,
                    seed: 7
                }
            )
        );
        assert_ne!(
            pts,
            points(
                &ps,
                &Sampling::LatinHypercube {
                    samples: 10,
                    seed: 8
                }
            )
        );
        let ff = points(&ps, &Sampling::FullFactorial);
        assert_eq!(ff.len(), 9);
        assert_eq!(ff[0], vec![1.0, 1.0]);
        assert_eq!(ff[8], vec![3.0, 3.0]);
        assert_eq!(ff[4], vec![2.0, 2.0]);
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        assert!(parse_shard("3/3").is_err());
        assert_eq!(parse_job_id("j000017"), Some(17));
        assert_eq!(parse_job_id("17"), None);
    }
}
