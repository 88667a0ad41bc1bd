//! The study's files: `metrics.csv` (a row per combination), `summary.md` (the same as a
//! Markdown table, with the run's figures), `series/<variant>.csv` (time series). Columns
//! are documented in docs/study.md; a value that does not exist for a model (no arm
//! cylinder) is an empty cell.

use super::metrics::{Metrics, SERIES_COLUMNS, SeriesRow};
use std::fmt::Write as _;
use std::path::Path;

/// The fixed columns of `metrics.csv` after `variant` and one column per swept slot;
/// `collisions_<pair>` columns follow `collisions_total`.
pub const METRIC_COLUMNS: [&str; 17] = [
    "sim_time_s",
    "wall_s",
    "arm_force_peak_N",
    "arm_force_mean_N",
    "fuel_l",
    "fuel_kg",
    "cycle_time_s",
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

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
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
    Some(match column {
        "sim_time_s" => m.sim_time_s,
        "wall_s" => m.wall_s,
        "arm_force_peak_N" => m.arm_force_peak_n?,
        "arm_force_mean_N" => m.arm_force_mean_n?,
        "fuel_l" => m.fuel_l,
        "fuel_kg" => m.fuel_kg,
        "cycle_time_s" => m.cycle_time_s,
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

/// The CSV text of the metrics.
pub fn metrics_csv(slots: &[String], rows: &[Metrics]) -> String {
    let pairs = pair_names(rows);
    let mut s = String::from("variant");
    for sl in slots {
        s.push(',');
        s.push_str(sl);
    }
    for c in METRIC_COLUMNS {
        s.push(',');
        s.push_str(c);
        if c == "collisions_total" {
            for p in &pairs {
                let _ = write!(s, ",collisions_{p}");
            }
        }
    }
    s.push('\n');
    for m in rows {
        s.push_str(&quote(&m.label()));
        for sl in slots {
            let v = m
                .choices
                .iter()
                .find(|(a, _)| a == sl)
                .map_or("", |(_, v)| v.as_str());
            s.push(',');
            s.push_str(&quote(v));
        }
        for c in METRIC_COLUMNS {
            s.push(',');
            match c {
                "warnings" => s.push_str(&quote(&m.warnings)),
                "fault" => s.push_str(&quote(m.fault.as_deref().unwrap_or(""))),
                "dumps" => {
                    let _ = write!(s, "{}", m.dumps);
                }
                "collisions_total" => {
                    let _ = write!(s, "{}", m.collisions_total());
                    for i in 0..pairs.len() {
                        let _ = write!(s, ",{}", m.collisions.get(i).copied().unwrap_or(0));
                    }
                }
                _ => s.push_str(&opt(metric_value(m, c))),
            }
        }
        s.push('\n');
    }
    s
}

/// What the summary says about the run besides the table.
pub struct RunFacts<'a> {
    pub model: &'a str,
    pub cycle: &'a str,
    pub threads: usize,
    pub wall_s: f64,
    pub plots: &'a [String],
    pub notes: &'a [String],
}

fn kn(x: Option<f64>) -> String {
    x.map_or_else(|| "–".to_owned(), |v| format!("{:.1}", v / 1e3))
}

/// The Markdown summary.
pub fn summary_md(rows: &[Metrics], f: &RunFacts<'_>) -> String {
    let sim: f64 = rows.iter().map(|m| m.sim_time_s).sum();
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
    s.push_str(
        "| variant | pick force peak kN | pick force mean kN | fuel L | cycle time s | \
         delivered kg | productivity kg/h | payload/cycle kg | collisions | peak pressure MPa \
         | warnings |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for m in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} | {:.2} | {:.0} | {:.0} | {:.0} | {} | {:.1} | {} |",
            m.label(),
            kn(m.arm_force_peak_n),
            kn(m.arm_force_mean_n),
            m.fuel_l,
            m.cycle_time_s,
            m.delivered_kg,
            m.productivity_kg_per_h,
            m.payload_per_cycle_kg,
            m.collisions_total(),
            m.peak_pressure_pa / 1e6,
            match (&m.fault, m.warnings.is_empty()) {
                (Some(f), _) => format!("FAULT: {f}"),
                (None, true) => "none".to_owned(),
                (None, false) => m.warnings.clone(),
            }
        );
    }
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
    n.retain(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    format!("{n}.csv")
}

/// Writes one series CSV.
pub fn write_series(path: &Path, rows: &[SeriesRow]) -> Result<(), super::FileError> {
    let mut s = SERIES_COLUMNS.join(",");
    s.push('\n');
    for r in rows {
        let cells: Vec<String> = r
            .iter()
            .map(|x| {
                if x.is_finite() {
                    format!("{x}")
                } else {
                    String::new()
                }
            })
            .collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).map_err(|error| super::FileError {
        path: path.to_path_buf(),
        error,
    })
}
