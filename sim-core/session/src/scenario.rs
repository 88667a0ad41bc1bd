//! Training scenarios (issue 21 item 1): an XML file (`docs/instructor.md`) naming the
//! model and its variants, the start pose, the scripted trainee, the objective and time
//! limit, the scheduled malfunctions and the scoring rules; [`load`] validates it with the
//! model loader's positioned errors (`file:line:column: in <element>: what`), [`prepare`]
//! loads the model and resolves every name against it (errors at the element that names
//! it), [`run`] steps the session offline, faster than real time, and
//! [`Session::report_markdown`] writes the session report.

use crate::command::CommandGate;
use crate::fault::{FaultRequest, Faults, describe, resolve_target};
use crate::operator::Operator;
use crate::scoring::{Rule, RuleKind, Scorer, StepView};
use crate::trench::trench_command;
use crate::{LoadModelError, load_model};
use sim_ipc::{CommandMsg, MalfunctionKind, Message};
use sim_physics::load::xml::{Document, Element};
use sim_physics::load::{ErrorKind, LoadError, Location};
use sim_physics::model::Model;
use sim_physics::step::{Command, Data, step};
use std::fmt;
use std::path::{Path, PathBuf};

/// Where an element of the scenario file starts.
#[derive(Debug, Clone, PartialEq)]
pub struct At {
    pub line: usize,
    pub column: usize,
    pub element: String,
}

/// The scripted trainee.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraineeKind {
    /// The open-loop trenching lever timeline (`trench::trench_command`).
    Trench,
    /// The closed-loop scripted operator of the model's work cycle (`operator::Operator`).
    Operator,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TraineeSpec {
    pub kind: TraineeKind,
    /// After each scheduled malfunction: the levers go to neutral this long after it (s)
    /// and stay there until it is cleared; `None`: the trainee does not react.
    pub reaction: Option<f64>,
}

/// One scheduled malfunction.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSpec {
    pub at: f64,
    pub clear: Option<f64>,
    pub kind: MalfunctionKind,
    /// Element name or index (`-` or empty: none, for the engine kinds).
    pub target: String,
    pub value: f64,
    pub pos: At,
}

/// A scenario as the file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub file: PathBuf,
    pub name: String,
    /// The model tree, relative paths taken from the scenario file's folder.
    pub model: PathBuf,
    pub variants: Vec<(String, String)>,
    pub time_limit: f64,
    /// Start pose: joint name, position, where it was given.
    pub start: Vec<(String, f64, At)>,
    pub trainee: TraineeSpec,
    /// Soil to deliver into the target (the hopper), kg; `None`: run to the time limit.
    pub deliver_kg: Option<f64>,
    pub events: Vec<EventSpec>,
    pub initial_score: f64,
    pub rules: Vec<(Rule, At)>,
}

/// Why a scenario could not be run.
#[derive(Debug)]
pub enum ScenarioError {
    /// The scenario file (file, line, column, element, what).
    File(LoadError),
    /// Its model.
    Model(LoadModelError),
    /// The simulation faulted (the sentence).
    Faulted(String),
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::File(e) => write!(f, "{e}"),
            ScenarioError::Model(e) => write!(f, "the scenario's model: {e}"),
            ScenarioError::Faulted(m) => write!(f, "the simulation faulted: {m}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

impl From<LoadError> for ScenarioError {
    fn from(e: LoadError) -> Self {
        ScenarioError::File(e)
    }
}

const ROOT_ATTRS: &[&str] = &["name", "model", "time_limit"];
const CHILDREN: &[&str] = &[
    "variant",
    "start",
    "trainee",
    "objective",
    "event",
    "scoring",
];
const RULE_KINDS: &[&str] = &[
    "collision",
    "fault_reaction",
    "cycle_time",
    "productivity",
    "fuel_per_tonne",
    "lever_jerk",
    "spill",
    "time_limit",
];

struct Reader<'a> {
    doc: &'a Document,
}

impl Reader<'_> {
    fn err(&self, el: &Element, kind: ErrorKind) -> LoadError {
        self.doc.error_at_element(el, &el.name, kind)
    }

    fn check_attrs(&self, el: &Element, allowed: &'static [&'static str]) -> Result<(), LoadError> {
        for a in &el.attrs {
            if !allowed.contains(&a.name.as_str()) {
                return Err(self.doc.error_at(
                    a.offset,
                    &el.name,
                    ErrorKind::UnknownAttribute {
                        found: a.name.clone(),
                        allowed,
                    },
                ));
            }
        }
        Ok(())
    }

    fn text<'e>(&self, el: &'e Element, name: &'static str) -> Option<&'e str> {
        el.attrs
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.value.as_str())
    }

    fn required<'e>(&self, el: &'e Element, name: &'static str) -> Result<&'e str, LoadError> {
        self.text(el, name)
            .ok_or_else(|| self.err(el, ErrorKind::MissingAttribute(name)))
    }

    /// A number in `range` (`requirement` says it in words).
    fn number(
        &self,
        el: &Element,
        name: &'static str,
        ok: impl Fn(f64) -> bool,
        requirement: &'static str,
    ) -> Result<Option<f64>, LoadError> {
        let Some(a) = el.attrs.iter().find(|a| a.name == name) else {
            return Ok(None);
        };
        let at = |kind| self.doc.error_at(a.offset, &el.name, kind);
        let v: f64 = a.value.trim().parse().map_err(|_| {
            at(ErrorKind::NotANumber {
                attribute: name.to_owned(),
                value: a.value.clone(),
            })
        })?;
        if !v.is_finite() {
            return Err(at(ErrorKind::NonFinite {
                attribute: name.to_owned(),
                value: a.value.clone(),
            }));
        }
        if !ok(v) {
            return Err(at(ErrorKind::OutOfRange {
                attribute: name.to_owned(),
                value: v,
                requirement,
            }));
        }
        Ok(Some(v))
    }

    fn at(&self, el: &Element) -> At {
        At {
            line: el.line,
            column: el.column,
            element: el.name.clone(),
        }
    }
}

fn positive(v: f64) -> bool {
    v > 0.0
}
fn non_negative(v: f64) -> bool {
    v >= 0.0
}

/// Reads and validates a scenario file (names are resolved by [`prepare`]).
pub fn load(path: &Path) -> Result<Scenario, LoadError> {
    let doc = Document::load(path)?;
    let r = Reader { doc: &doc };
    let root = &doc.root;
    if root.name != "scenario" {
        return Err(r.err(
            root,
            ErrorKind::UnknownElement {
                found: root.name.clone(),
                allowed: &["scenario"],
            },
        ));
    }
    r.check_attrs(root, ROOT_ATTRS)?;
    let name = r.required(root, "name")?.to_owned();
    let model_text = r.required(root, "model")?;
    let base = path.parent().unwrap_or(Path::new("."));
    let model = base.join(model_text);
    let time_limit = r
        .number(root, "time_limit", positive, "a positive time, s")?
        .ok_or_else(|| r.err(root, ErrorKind::MissingAttribute("time_limit")))?;
    let mut s = Scenario {
        file: path.to_path_buf(),
        name,
        model,
        variants: Vec::new(),
        time_limit,
        start: Vec::new(),
        trainee: TraineeSpec {
            kind: TraineeKind::Operator,
            reaction: None,
        },
        deliver_kg: None,
        events: Vec::new(),
        initial_score: 100.0,
        rules: Vec::new(),
    };
    let mut trainee_seen = false;
    for el in &root.children {
        match el.name.as_str() {
            "variant" => {
                r.check_attrs(el, &["slot", "name"])?;
                s.variants.push((
                    r.required(el, "slot")?.to_owned(),
                    r.required(el, "name")?.to_owned(),
                ));
            }
            "start" => {
                r.check_attrs(el, &[])?;
                for j in &el.children {
                    if j.name != "joint" {
                        return Err(r.err(
                            j,
                            ErrorKind::UnknownElement {
                                found: j.name.clone(),
                                allowed: &["joint"],
                            },
                        ));
                    }
                    r.check_attrs(j, &["name", "q"])?;
                    let q = r
                        .number(j, "q", |_| true, "a joint position")?
                        .ok_or_else(|| r.err(j, ErrorKind::MissingAttribute("q")))?;
                    s.start
                        .push((r.required(j, "name")?.to_owned(), q, r.at(j)));
                }
            }
            "trainee" => {
                if trainee_seen {
                    return Err(r.err(el, ErrorKind::Invalid("a second <trainee>".into())));
                }
                trainee_seen = true;
                r.check_attrs(el, &["kind", "reaction"])?;
                s.trainee.kind = match r.required(el, "kind")? {
                    "trench" => TraineeKind::Trench,
                    "operator" => TraineeKind::Operator,
                    other => {
                        return Err(r.err(
                            el,
                            ErrorKind::UnknownName {
                                what: "trainee kind",
                                name: other.to_owned(),
                                known: vec!["trench".into(), "operator".into()],
                            },
                        ));
                    }
                };
                s.trainee.reaction = r.number(el, "reaction", non_negative, "a time ≥ 0, s")?;
            }
            "objective" => {
                r.check_attrs(el, &["kind", "tonnes"])?;
                match r.required(el, "kind")? {
                    "deliver" => {
                        let t = r
                            .number(el, "tonnes", positive, "a positive mass, t")?
                            .ok_or_else(|| r.err(el, ErrorKind::MissingAttribute("tonnes")))?;
                        s.deliver_kg = Some(t * 1000.0);
                    }
                    other => {
                        return Err(r.err(
                            el,
                            ErrorKind::UnknownName {
                                what: "objective kind",
                                name: other.to_owned(),
                                known: vec!["deliver".into()],
                            },
                        ));
                    }
                }
            }
            "event" => {
                r.check_attrs(el, &["at", "clear", "fault", "target", "value"])?;
                let at = r
                    .number(el, "at", non_negative, "a time ≥ 0, s")?
                    .ok_or_else(|| r.err(el, ErrorKind::MissingAttribute("at")))?;
                let clear = r.number(el, "clear", non_negative, "a time ≥ 0, s")?;
                if clear.is_some_and(|c| c <= at) {
                    return Err(r.err(
                        el,
                        ErrorKind::Invalid(format!("clear must come after at = {at} s")),
                    ));
                }
                let fault = r.required(el, "fault")?;
                let kind = MalfunctionKind::from_name(fault).ok_or_else(|| {
                    r.err(
                        el,
                        ErrorKind::UnknownName {
                            what: "malfunction",
                            name: fault.to_owned(),
                            known: MalfunctionKind::ALL
                                .iter()
                                .map(|k| k.name().into())
                                .collect(),
                        },
                    )
                })?;
                s.events.push(EventSpec {
                    at,
                    clear,
                    kind,
                    target: r.text(el, "target").unwrap_or("").to_owned(),
                    value: r.number(el, "value", |_| true, "")?.unwrap_or(0.0),
                    pos: r.at(el),
                });
            }
            "scoring" => {
                r.check_attrs(el, &["initial"])?;
                if let Some(i) = r.number(el, "initial", positive, "a positive score")? {
                    s.initial_score = i;
                }
                for rule in &el.children {
                    if rule.name != "rule" {
                        return Err(r.err(
                            rule,
                            ErrorKind::UnknownElement {
                                found: rule.name.clone(),
                                allowed: &["rule"],
                            },
                        ));
                    }
                    s.rules.push((read_rule(&r, rule)?, r.at(rule)));
                }
            }
            other => {
                return Err(r.err(
                    el,
                    ErrorKind::UnknownElement {
                        found: other.to_owned(),
                        allowed: CHILDREN,
                    },
                ));
            }
        }
    }
    Ok(s)
}

fn read_rule(r: &Reader<'_>, el: &Element) -> Result<Rule, LoadError> {
    let kind_name = r.required(el, "kind")?;
    let allowed: &'static [&'static str] = match kind_name {
        "collision" => &["name", "kind", "penalty", "counter"],
        "fault_reaction" | "cycle_time" => &["name", "kind", "penalty", "limit"],
        "productivity" => &["name", "kind", "penalty", "min"],
        "fuel_per_tonne" => &["name", "kind", "penalty", "max"],
        "lever_jerk" => &["name", "kind", "penalty", "max", "window"],
        "spill" | "time_limit" => &["name", "kind", "penalty"],
        other => {
            return Err(r.err(
                el,
                ErrorKind::UnknownName {
                    what: "rule kind",
                    name: other.to_owned(),
                    known: RULE_KINDS.iter().map(|k| (*k).to_owned()).collect(),
                },
            ));
        }
    };
    r.check_attrs(el, allowed)?;
    let need = |name: &'static str, ok: fn(f64) -> bool, req: &'static str| {
        r.number(el, name, ok, req)?
            .ok_or_else(|| r.err(el, ErrorKind::MissingAttribute(name)))
    };
    let kind = match kind_name {
        "collision" => RuleKind::Collision {
            counter: r.required(el, "counter")?.to_owned(),
        },
        "fault_reaction" => RuleKind::FaultReaction {
            limit: need("limit", non_negative, "a time ≥ 0, s")?,
        },
        "cycle_time" => RuleKind::CycleTime {
            limit: need("limit", positive, "a positive time, s")?,
        },
        "productivity" => RuleKind::Productivity {
            min: need("min", positive, "a positive rate, t/h")?,
        },
        "fuel_per_tonne" => RuleKind::FuelPerTonne {
            max: need("max", positive, "a positive L/t")?,
        },
        "lever_jerk" => RuleKind::LeverJerk {
            max: need("max", positive, "a positive jerk, 1/s³")?,
            window: r
                .number(el, "window", positive, "a positive time, s")?
                .unwrap_or(0.05),
        },
        "spill" => RuleKind::Spill,
        _ => RuleKind::TimeLimit,
    };
    Ok(Rule {
        name: r.text(el, "name").unwrap_or(kind_name).to_owned(),
        kind,
        penalty: need("penalty", non_negative, "a penalty ≥ 0")?,
    })
}

/// A scenario ready to run: its model, the malfunctions at their steps, the start pose.
pub struct Prepared {
    pub model: Model,
    /// (inject step, clear step or `u64::MAX`, request, its description).
    pub events: Vec<(u64, u64, FaultRequest, String)>,
    /// Start pose: (q index, position).
    pub start: Vec<(usize, f64)>,
    pub counter_names: Vec<String>,
}

fn error_at(s: &Scenario, at: &At, kind: ErrorKind) -> ScenarioError {
    ScenarioError::File(LoadError {
        location: Location {
            file: s.file.clone(),
            line: at.line,
            column: at.column,
        },
        element: at.element.clone(),
        kind,
    })
}

/// Loads the scenario's model and resolves every name in the scenario against it.
pub fn prepare(s: &Scenario) -> Result<Prepared, ScenarioError> {
    let model = load_model(&s.model, &s.variants).map_err(ScenarioError::Model)?;
    let h = model.timestep;
    let steps = |t: f64| (t / h).round() as u64;
    let mut events = Vec::new();
    for e in &s.events {
        let target = match e.target.as_str() {
            "" | "-" => Ok(0),
            name => resolve_target(&model, e.kind, name),
        }
        .map_err(|msg| error_at(s, &e.pos, ErrorKind::Invalid(msg)))?;
        let req = FaultRequest {
            kind: e.kind,
            target,
            value: e.value,
        };
        // Check it applies (range, value) on a scratch copy, so a bad event fails here.
        let mut data = Data::new(&model);
        let mut gate = CommandGate::new(u64::MAX);
        Faults::default()
            .apply(&model, &mut data, &mut gate, &req, false)
            .map_err(|err| {
                error_at(
                    s,
                    &e.pos,
                    ErrorKind::Invalid(format!("{}: {err}", e.kind.name())),
                )
            })?;
        events.push((
            steps(e.at),
            e.clear.map_or(u64::MAX, steps),
            req,
            describe(&model, &req),
        ));
    }
    let mut start = Vec::new();
    for (name, q, at) in &s.start {
        let Some(b) = model.bodies[1..].iter().find(|b| b.joint.name == *name) else {
            let known = model.bodies[1..]
                .iter()
                .map(|b| b.joint.name.clone())
                .collect();
            return Err(error_at(
                s,
                at,
                ErrorKind::UnknownName {
                    what: "joint",
                    name: name.clone(),
                    known,
                },
            ));
        };
        if b.joint.kind.nq() != 1 {
            return Err(error_at(
                s,
                at,
                ErrorKind::Invalid(format!(
                    "joint '{name}' has {} coordinates; a start pose sets one-coordinate joints",
                    b.joint.kind.nq()
                )),
            ));
        }
        start.push((b.joint.q_adr, *q));
    }
    let counters = &model.contact.counters;
    for (rule, at) in &s.rules {
        if let RuleKind::Collision { counter } = &rule.kind
            && !counters.contains(counter)
        {
            return Err(error_at(
                s,
                at,
                ErrorKind::UnknownName {
                    what: "collision counter",
                    name: counter.clone(),
                    known: counters.clone(),
                },
            ));
        }
    }
    if s.trainee.kind == TraineeKind::Operator {
        Operator::for_model(&model).map_err(|e| {
            error_at(
                s,
                &At {
                    line: 0,
                    column: 0,
                    element: "trainee".into(),
                },
                ErrorKind::Invalid(format!("the model has no scripted operator: {e}")),
            )
        })?;
    }
    let counter_names = counters.clone();
    Ok(Prepared {
        model,
        events,
        start,
        counter_names,
    })
}

/// One line of the session's event log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    pub time: f64,
    pub text: String,
}

/// A finished session: what the report says.
#[derive(Debug, Clone)]
pub struct Session {
    pub scenario: String,
    pub model: String,
    pub trainee: String,
    pub time: f64,
    pub steps: u64,
    pub objective: Option<f64>,
    /// Time the objective was met, s.
    pub met_at: Option<f64>,
    pub delivered_kg: f64,
    pub spilled_kg: f64,
    pub fuel_l: f64,
    pub collisions: Vec<(String, u64)>,
    pub scorer: Scorer,
    pub log: Vec<LogLine>,
    /// The score every second (time, score), for the report's table.
    pub score_trace: Vec<(f64, f64)>,
}

/// The trainee's levers at step `n` (before any channel malfunction).
struct Trainee {
    spec: TraineeSpec,
    operator: Option<Operator>,
    /// Steps from a malfunction to the trainee's neutral.
    reaction_steps: Option<u64>,
    /// The trainee holds neutral from this step while a malfunction is in force.
    neutral_from: u64,
    faulted: bool,
}

impl Trainee {
    fn command(&mut self, n: u64, data: &Data) -> Command {
        let mut c = match (&mut self.operator, self.spec.kind) {
            (Some(op), _) => {
                op.sense(data);
                op.command(data.q(), data.time)
            }
            (None, _) => trench_command(data.time),
        };
        if self.faulted && n >= self.neutral_from {
            c.channels = [0.0; sim_physics::data::MAX_CHANNELS];
        }
        c
    }
}

/// Runs the scenario offline (as fast as the machine steps), the scripted trainee at the
/// levers, the malfunctions at their times; stops when the objective is met or at the time
/// limit.
pub fn run(s: &Scenario, p: &Prepared) -> Result<Session, ScenarioError> {
    let model = &p.model;
    let h = model.timestep;
    let mut data = Data::new(model);
    if !p.start.is_empty() {
        let mut q = data.q().to_vec();
        for &(i, x) in &p.start {
            q[i] = x;
        }
        let v = vec![0.0; data.v().len()];
        data.set_state(model, &q, &v);
    }
    let mut gate = CommandGate::new(u64::MAX);
    let mut faults = Faults::default();
    let counters = &p.counter_names;
    let rules: Vec<Rule> = s.rules.iter().map(|(r, _)| r.clone()).collect();
    let mut scorer = Scorer::new(s.initial_score, rules, h, |n| {
        counters.iter().position(|c| c == n)
    });
    let mut trainee = Trainee {
        spec: s.trainee.clone(),
        operator: match s.trainee.kind {
            TraineeKind::Operator => Operator::for_model(model).ok(),
            TraineeKind::Trench => None,
        },
        reaction_steps: s.trainee.reaction.map(|r| (r / h).round() as u64),
        neutral_from: u64::MAX,
        faulted: false,
    };
    let mut log = Vec::new();
    let mut score_trace = vec![(0.0, scorer.score())];
    let last_step = (s.time_limit / h).round() as u64;
    let mut met_at = None;
    let mut msg = CommandMsg::new();
    let mut in_force = 0usize;
    let mut n = 0u64;
    let mut levers = Command::default();
    while n < last_step {
        // Malfunctions due before this step.
        for (at, clear, req, what) in &p.events {
            for (due, is_clear) in [(*at, false), (*clear, true)] {
                if due != n {
                    continue;
                }
                faults
                    .apply(model, &mut data, &mut gate, req, is_clear)
                    .map_err(|e| ScenarioError::Faulted(format!("{what}: {e}")))?;
                let verb = if is_clear { "cleared" } else { "injected" };
                log.push(LogLine {
                    time: n as f64 * h,
                    text: format!("{verb} {what}"),
                });
                if is_clear {
                    in_force = in_force.saturating_sub(1);
                    trainee.faulted = in_force > 0;
                } else {
                    in_force += 1;
                    scorer.fault_injected(n);
                    if let Some(r) = trainee.reaction_steps {
                        trainee.faulted = true;
                        trainee.neutral_from = trainee.neutral_from.min(n + r);
                    }
                }
                if in_force == 0 {
                    trainee.neutral_from = u64::MAX;
                }
            }
        }
        levers = trainee.command(n, &data);
        msg.seq = n + 1;
        msg.channels = levers.channels;
        msg.throttle = levers.throttle;
        gate.take(&msg, n);
        let (cmd, _) = gate.effective(n);
        step(model, &mut data, &cmd);
        if data.fault.is_some() {
            return Err(ScenarioError::Faulted(
                data.fault_message(model).unwrap_or_default(),
            ));
        }
        n += 1;
        let view = step_view(n, &levers, &data);
        scorer.update(&view);
        if n.is_multiple_of((1.0 / h).round() as u64) {
            score_trace.push((n as f64 * h, scorer.score()));
        }
        if let Some(goal) = s.deliver_kg
            && view.delivered_kg >= goal
        {
            met_at = Some(n as f64 * h);
            log.push(LogLine {
                time: n as f64 * h,
                text: format!("objective met: {:.0} kg delivered", view.delivered_kg),
            });
            break;
        }
    }
    let view = step_view(n, &levers, &data);
    let met = s.deliver_kg.is_none() || met_at.is_some();
    scorer.finish(&view, met);
    if !met {
        log.push(LogLine {
            time: n as f64 * h,
            text: "time limit reached, objective not met".into(),
        });
    }
    score_trace.push((n as f64 * h, scorer.score()));
    let collisions = counters
        .iter()
        .zip(&data.contact.counts)
        .map(|(c, &k)| (c.clone(), k))
        .collect();
    let label = crate::loading::model_label(model);
    Ok(Session {
        scenario: s.name.clone(),
        model: label,
        trainee: match (s.trainee.kind, s.trainee.reaction) {
            (TraineeKind::Trench, r) => format!("scripted trench lever timeline{}", reaction(r)),
            (TraineeKind::Operator, r) => format!("scripted operator (closed loop){}", reaction(r)),
        },
        time: n as f64 * h,
        steps: n,
        objective: s.deliver_kg,
        met_at,
        delivered_kg: view.delivered_kg,
        spilled_kg: view.spilled_kg,
        fuel_l: view.fuel_l,
        collisions,
        scorer,
        log,
        score_trace,
    })
}

fn reaction(r: Option<f64>) -> String {
    match r {
        Some(r) => format!(", levers to neutral {r} s after a malfunction"),
        None => ", does not react to malfunctions".into(),
    }
}

impl Session {
    /// The session report, Markdown.
    pub fn report_markdown(&self) -> String {
        use std::fmt::Write;
        let mut o = String::new();
        let sc = &self.scorer;
        let _ = writeln!(o, "# Session report: {}\n", self.scenario);
        let _ = writeln!(o, "| | |\n| --- | --- |");
        let _ = writeln!(o, "| model | {} |", self.model);
        let _ = writeln!(o, "| trainee | {} |", self.trainee);
        let _ = writeln!(
            o,
            "| objective | {} |",
            match (self.objective, self.met_at) {
                (Some(g), Some(t)) => format!("deliver {:.1} t: met at {t:.3} s", g / 1000.0),
                (Some(g), None) => format!("deliver {:.1} t: not met", g / 1000.0),
                (None, _) => "none (run to the time limit)".into(),
            }
        );
        let _ = writeln!(
            o,
            "| session time | {:.3} s ({} steps) |",
            self.time, self.steps
        );
        let _ = writeln!(o, "| delivered | {:.1} kg |", self.delivered_kg);
        let _ = writeln!(
            o,
            "| spilled outside the hopper | {:.1} kg |",
            self.spilled_kg
        );
        let _ = writeln!(o, "| fuel | {:.3} L |", self.fuel_l);
        let coll: Vec<String> = self
            .collisions
            .iter()
            .map(|(c, k)| format!("{c} {k}"))
            .collect();
        let _ = writeln!(o, "| collisions | {} |", coll.join(", "));
        let _ = writeln!(
            o,
            "| **score** | **{:.2}** of {} |\n",
            sc.score(),
            sc.initial
        );
        let _ = writeln!(o, "## Rules\n");
        let _ = writeln!(o, "| rule | kind | measured | events | penalty |");
        let _ = writeln!(o, "| --- | --- | --- | ---: | ---: |");
        for (i, r) in sc.rules.iter().enumerate() {
            let m: Vec<String> = sc
                .measured(i)
                .iter()
                .take(20)
                .map(|x| format!("{x:.3}"))
                .collect();
            let unit = match r.kind {
                RuleKind::FaultReaction { .. } | RuleKind::CycleTime { .. } => " s",
                RuleKind::Productivity { .. } => " t/h",
                RuleKind::FuelPerTonne { .. } => " L/t",
                _ => "",
            };
            let (events, steps) = sc.counts(i);
            let measured = match r.kind {
                RuleKind::LeverJerk { .. } => format!(
                    "{:.3} s above the limit",
                    steps as f64 * (self.time / self.steps.max(1) as f64)
                ),
                RuleKind::Spill => format!("{:.1} kg", self.spilled_kg),
                _ if m.is_empty() => "-".into(),
                _ => format!("{}{unit}", m.join(", ")),
            };
            let _ = writeln!(
                o,
                "| {} | {} | {measured} | {events} | {:.3} |",
                r.name,
                r.kind.name(),
                sc.penalty(i)
            );
        }
        let _ = writeln!(o, "\n## Event log\n");
        for l in &self.log {
            let _ = writeln!(o, "- {:8.3} s: {}", l.time, l.text);
        }
        let _ = writeln!(o, "\n## Score over time\n");
        let _ = writeln!(o, "| t, s | score |\n| ---: | ---: |");
        let every = (self.score_trace.len() / 30).max(1);
        for (k, (t, v)) in self.score_trace.iter().enumerate() {
            if k % every == 0 || k + 1 == self.score_trace.len() {
                let _ = writeln!(o, "| {t:.1} | {v:.2} |");
            }
        }
        o
    }
}
/// What the scorer sees after step `n`: the trainee's levers, the collision counts, the
/// soil delivered and poured outside the hopper, the fuel.
fn step_view<'a>(n: u64, levers: &'a Command, data: &'a Data) -> StepView<'a> {
    let soil = data.contact.soil.as_ref();
    StepView {
        step: n,
        levers,
        counts: &data.contact.counts,
        delivered_kg: soil.map_or(0.0, |s| s.delivered_mass),
        spilled_kg: soil.map_or(0.0, |s| s.poured_outside_mass),
        fuel_l: data.hydraulics.engine.fuel_used_l,
    }
}
