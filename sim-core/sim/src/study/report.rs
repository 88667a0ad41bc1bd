//! The study's files: `metrics.csv` (a row per combination), `summary.md` (the same as a
//! Markdown table, with the run's figures), `series/<variant>.csv` (time series). Columns
//! are documented in docs/study.md; a value that does not exist for a model (no arm
//! cylinder) is an empty cell.

use super::metrics::{Metrics, SERIES_COLUMNS, SeriesRow};
use std::fmt::Write as _;
use std::path::Path;

/// The fixed columns of `metrics.csv` after `variant` and one column per swept slot;
/// `collisions_<pair>` columns follow `collisions_total`.
pub const METRIC_COLUMNS: [&str; 29] = [
    "seed",
    "sim_time_s",
    "wall_s",
    "arm_force_peak_N",
    "arm_force_mean_N",
    "pick_force_dig_N",
    "stall_force_iso6015_N",
    "fuel_l",
    "fuel_kg",
    "fuel_l_per_h",
    "fuel_l_per_t",
    "pump_energy_J",
    "pump_energy_kJ_per_t",
    "cycle_time_s",
    "fill_factor",
    "pole_clearance_min_m",
    "pole_clearance_cycle_mean_m",
    "rim_clearance_min_m",
    "rim_clearance_cycle_mean_m",
    "dumps",
    "delivered_kg",
    "productivity_kg_per_h",
    "payload_per_cycle_kg",
    "collisions_total",
    "peak_pressure_Pa",
    "arm_peak_pressure_a_Pa",
    "arm_peak_pressure_b_Pa",
    "warnings",
    "fault",
];

fn opt(x: Option<f64>) -> String {
    x.map_or_else(String::new, |v| format!("{v:.6e}"))
}

/// The collision counters' names of the run with the most (the model's
/// `contact.counters`, e.g. `bucket-hopper`), for the `collisions_<name>` columns.
pub fn pair_names(rows: &[Metrics]) -> Vec<String> {
    rows.iter()
        .max_by_key(|m| m.pair_names.len())
        .map(|m| m.pair_names.clone())
        .unwrap_or_default()
}

/// A metric of a row by its column name (numbers only).
pub fn metric_value(m: &Metrics, column: &str) -> Option<f64> {
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    Some(match column {
        "seed" => m.seed? as f64,
        "sim_time_s" => m.sim_time_s,
        "wall_s" => m.wall_s,
        "arm_force_peak_N" => m.arm_force_peak_n?,
        "arm_force_mean_N" => m.arm_force_mean_n?,
        "pick_force_dig_N" => m.pick_force_dig_n?,
        "stall_force_iso6015_N" => m.stall_force_iso6015_n?,
        "fuel_l" => m.fuel_l,
        "fuel_kg" => m.fuel_kg,
        "fuel_l_per_h" => m.fuel_per_hour_l,
        "fuel_l_per_t" => m.fuel_per_tonne_l?,
        "pump_energy_J" => m.pump_energy_j,
        "pump_energy_kJ_per_t" => m.pump_energy_per_tonne_kj?,
        "cycle_time_s" => m.cycle_time_s?,
        "fill_factor" => m.fill_factor?,
        "pole_clearance_min_m" => m.pole_clearance_min_m?,
        "pole_clearance_cycle_mean_m" => mean(&m.pole_clearance_per_cycle_m)?,
        "rim_clearance_min_m" => m.rim_clearance_min_m?,
        "rim_clearance_cycle_mean_m" => mean(&m.rim_clearance_per_cycle_m)?,
        "dumps" => f64::from(m.dumps),
        "delivered_kg" => m.delivered_kg,
        "productivity_kg_per_h" => m.productivity_kg_per_h,
        "payload_per_cycle_kg" => m.payload_per_cycle_kg,
        "collisions_total" => m.collisions_total() as f64,
        "peak_pressure_Pa" => m.peak_pressure_pa,
        "arm_peak_pressure_a_Pa" => m.arm_peak_pressure_a_pa?,
        "arm_peak_pressure_b_Pa" => m.arm_peak_pressure_b_pa?,
        _ => return None,
    })
}

/// The CSV text of the metrics (written by the `csv` crate: a label or a warning with a
/// comma or a quote is quoted).
pub fn metrics_csv(slots: &[String], rows: &[Metrics]) -> String {
    metrics_csv_jobs(slots, rows, None)
}

/// [`metrics_csv`] of a plan run (`ids`: the jobs' ids, one per row): a `job` column first
/// and `wall_s` left empty, so that the table is the same bytes whichever node ran a job
/// (docs/study-plan.md).
pub fn metrics_csv_jobs(slots: &[String], rows: &[Metrics], ids: Option<&[String]>) -> String {
    let pairs = pair_names(rows);
    let mut header: Vec<String> = Vec::new();
    if ids.is_some() {
        header.push("job".to_owned());
    }
    header.push("variant".to_owned());
    header.extend(slots.iter().cloned());
    for c in METRIC_COLUMNS {
        header.push(c.to_string());
        if c == "collisions_total" {
            header.extend(pairs.iter().map(|p| format!("collisions_{p}")));
        }
    }
    let mut records = vec![header];
    for (k, m) in rows.iter().enumerate() {
        let mut r = Vec::new();
        if let Some(ids) = ids {
            r.push(ids.get(k).cloned().unwrap_or_default());
        }
        r.push(m.label());
        for sl in slots {
            let v = m
                .choices
                .iter()
                .find(|(a, _)| a == sl)
                .map_or("", |(_, v)| v.as_str());
            r.push(v.to_owned());
        }
        for c in METRIC_COLUMNS {
            match c {
                "warnings" => r.push(m.warnings.clone()),
                "fault" => r.push(m.fault.clone().unwrap_or_default()),
                "dumps" => r.push(m.dumps.to_string()),
                "seed" => r.push(m.seed.map_or_else(String::new, |s| s.to_string())),
                "wall_s" if ids.is_some() => r.push(String::new()),
                "collisions_total" => {
                    r.push(m.collisions_total().to_string());
                    for i in 0..pairs.len() {
                        r.push(m.collisions.get(i).copied().unwrap_or(0).to_string());
                    }
                }
                _ => r.push(opt(metric_value(m, c))),
            }
        }
        records.push(r);
    }
    to_csv(&records)
}

/// `records` as CSV text (`csv` crate, `\n` line ends).
fn to_csv(records: &[Vec<String>]) -> String {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .flexible(true)
        .from_writer(Vec::new());
    for r in records {
        // Writing to memory cannot fail.
        let _ = w.write_record(r);
    }
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

/// What each column of the summary's table is (docs/study.md has the same definitions).
pub const LEGEND: &str = "
## Legend

- **pick force (digging)**: the 95th percentile of the arm cylinder's |rod force| over the
  100 Hz samples at which the bucket's payload rises, i.e. while it digs;
  not the peak over the cycle (caught at relief braking and end stops).
- **stall force ISO 6015**: the arm (crowd) digging force at the cutting edge, computed
  statically at the model's initial pose: the main relief pressure on the arm cylinder's
  piston area, brought to the cutting edge by virtual work about the arm joint.
- **cycle time**: the mean time between dump onsets, dump to dump (measured; – with fewer
  than two dumps).
- **fill factor**: payload carried to a dump over the soil density times the bucket's
  heaped capacity (SAE J296).
- **payload/cycle**: mass in the bucket when a dump starts, averaged over the dumps.
- **productivity**: delivered mass over the simulated time.
- **fuel L/h**: fuel used over the simulated time; **fuel L/t**: fuel per tonne delivered.
- **pump energy kJ/t**: the hydraulic energy at the pump outlets, `∫ Δp Q dt`, per tonne
  delivered.
- **pole / rim clearance**: the least distance over the run from the bucket (pins, cutting
  edge, markers) and arm to the pole's surface, and from the bucket to the hopper's rim
  edges; metrics.csv also has the mean over cycles of each cycle's least clearance.
- **collisions**: counted contact events of the counted pairs (bucket-hopper, hopper, pole).
- **seed**: with `--seeds N`, each variant runs with N seeded operators (reaction delay,
  target scatter, lever rate); without it, the scripted operator as it is.
";

/// What the summary says about the run besides the table.
pub struct RunFacts<'a> {
    pub model: &'a str,
    pub cycle: &'a str,
    pub threads: usize,
    pub wall_s: f64,
    /// A gather of jobs run elsewhere: the hosts that ran them (`wall_s` is then the sum
    /// of the jobs' own run times, `threads` unused).
    pub hosts: Option<usize>,
    pub plots: &'a [String],
    pub notes: &'a [String],
}

fn kn(x: Option<f64>) -> String {
    x.map_or_else(|| "–".to_owned(), |v| format!("{:.1}", v / 1e3))
}

/// The Markdown summary.
pub fn summary_md(rows: &[Metrics], f: &RunFacts<'_>) -> String {
    let sim: f64 = rows.iter().map(|m| m.sim_time_s).sum();
    if let Some(hosts) = f.hosts {
        let mut s = format!(
            "# Design study: {}\n\nCycle: {}. {} jobs, {:.1} s simulated in total; the jobs' own \
             run times add up to {:.2} s on {} host(s): {:.0}x real time per job on average.\n\n",
            f.model,
            f.cycle,
            rows.len(),
            sim,
            f.wall_s,
            hosts,
            if f.wall_s > 0.0 { sim / f.wall_s } else { 0.0 }
        );
        s.push_str(&summary_body(rows, f));
        return s;
    }
    let mut s = format!(
        "# Design study: {}\n\nCycle: {}. {} variants, {:.1} s simulated in total in {:.2} s wall \
         on {} threads: {:.0}x real time in aggregate.\n\n",
        f.model,
        f.cycle,
        rows.len(),
        sim,
        f.wall_s,
        f.threads,
        if f.wall_s > 0.0 { sim / f.wall_s } else { 0.0 }
    );
    s.push_str(&summary_body(rows, f));
    s
}

/// The summary's table, legend, plots and notes.
fn summary_body(rows: &[Metrics], f: &RunFacts<'_>) -> String {
    let mut s = String::new();
    s.push_str(
        "| variant | pick force (digging) kN | stall force ISO 6015 kN | cycle time s | \
         fill factor | payload/cycle kg | delivered kg | productivity t/h | fuel L/h | \
         fuel L/t | pump energy kJ/t | pole clearance min m | rim clearance min m | \
         collisions | peak pressure MPa | warnings |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    let f2 = |x: Option<f64>, scale: f64, digits: usize| {
        x.map_or_else(|| "–".to_owned(), |v| format!("{:.*}", digits, v / scale))
    };
    for m in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.0} | {:.0} | {:.1} | {:.1} | {} | {} | {} | {} | {} | {:.1} | {} |",
            m.label(),
            kn(m.pick_force_dig_n),
            kn(m.stall_force_iso6015_n),
            f2(m.cycle_time_s, 1.0, 2),
            f2(m.fill_factor, 1.0, 2),
            m.payload_per_cycle_kg,
            m.delivered_kg,
            m.productivity_kg_per_h / 1e3,
            m.fuel_per_hour_l,
            f2(m.fuel_per_tonne_l, 1.0, 3),
            f2(m.pump_energy_per_tonne_kj, 1.0, 0),
            f2(m.pole_clearance_min_m, 1.0, 2),
            f2(m.rim_clearance_min_m, 1.0, 2),
            m.collisions_total(),
            m.peak_pressure_pa / 1e6,
            match (&m.fault, m.warnings.is_empty()) {
                (Some(f), _) => format!("FAULT: {f}"),
                (None, true) => "none".to_owned(),
                (None, false) => m.warnings.clone(),
            }
        );
    }
    s.push_str(LEGEND);
    if !f.plots.is_empty() {
        s.push_str("\n## Plots\n\n");
        for p in f.plots {
            let _ = writeln!(s, "![{p}]({p})\n");
        }
    }
    if !f.notes.is_empty() {
        s.push_str("\n## Notes\n\n");
        for n in f.notes {
            let _ = writeln!(s, "- {n}");
        }
    }
    s
}

/// The file name of a variant's series: `arm_cylinder-large_bucket-small.csv`.
pub fn series_file_name(m: &Metrics) -> String {
    let mut n: String = m
        .choices
        .iter()
        .map(|(a, b)| format!("{a}-{b}"))
        .collect::<Vec<_>>()
        .join("_");
    if let Some(seed) = m.seed {
        n.push_str(&format!("_seed-{seed}"));
    }
    n.retain(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    format!("{n}.csv")
}

/// Writes one series CSV.
pub fn write_series(path: &Path, rows: &[SeriesRow]) -> Result<(), super::FileError> {
    let mut records = vec![
        SERIES_COLUMNS
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>(),
    ];
    for r in rows {
        records.push(
            r.iter()
                .map(|x| {
                    if x.is_finite() {
                        format!("{x}")
                    } else {
                        String::new()
                    }
                })
                .collect(),
        );
    }
    let s = to_csv(&records);
    std::fs::write(path, s).map_err(|error| super::FileError {
        path: path.to_path_buf(),
        error,
    })
}
