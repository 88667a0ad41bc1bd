//! `sim offline`: the model stepped in this process, as fast as possible, with the scripted
//! operator's cycle of the model (trenching for the excavator, the crane cycle for the
//! harvester; the lever timeline for a model without the cycle's joints), and a summary
//! (bodies, degrees of freedom, steps per second, energy, loop closure, warnings). No
//! iceoryx2, no real-time requests: the quick look at a model.

use super::operator::Operator;
use super::script::trench_command;
use super::solver::model_label;
use crate::mbs::constraints::mobility;
use crate::model::{Loader, Model};
use crate::sim::{Data, step};
use std::path::PathBuf;
use std::time::Instant;

/// What `sim offline` runs.
#[derive(Debug, Clone)]
pub struct OfflineConfig {
    pub model: PathBuf,
    /// `slot=variant` arguments.
    pub variants: Vec<String>,
    /// Simulated time, s.
    pub seconds: f64,
}

/// Runs and prints the summary.
pub fn run(cfg: &OfflineConfig) -> Result<(), String> {
    let mut loader = Loader::new(&cfg.model);
    for v in &cfg.variants {
        loader = loader.variant_arg(v)?;
    }
    let model: Model = loader.load().map_err(|e| e.to_string())?;
    let mut data = Data::new(&model);
    let dof = mobility(&model, &mut data);
    println!(
        "{}: {} bodies, {} joint coordinates, {} loop-closure equations, {} degrees of freedom",
        model_label(&model),
        model.body_count(),
        model.nv,
        model.loops.iter().map(|l| l.rows).sum::<usize>(),
        dof,
    );
    // The scripted operator where the model has its joints, else the lever timeline.
    let mut operator = Operator::for_model(&model).ok();
    let e0 = data.energy();
    let steps = (cfg.seconds / model.timestep).round() as u64;
    let start = Instant::now();
    let mut worst_loop: f64 = 0.0;
    for _ in 0..steps {
        let cmd = match &mut operator {
            Some(op) => op.command(data.q(), data.time),
            None => trench_command(data.time),
        };
        step(&model, &mut data, &cmd);
        worst_loop = worst_loop.max(data.loop_violation_length);
        if data.fault.is_some() {
            break;
        }
    }
    let wall = start.elapsed().as_secs_f64().max(1e-9);
    if let Some(msg) = data.fault_message(&model) {
        return Err(format!("the simulation faulted: {msg}"));
    }
    println!(
        "ran {:.2} s simulated in {:.3} s wall: {:.0} steps/s, {:.2} us/step, {:.0}x real time",
        data.time,
        wall,
        steps as f64 / wall,
        1e6 * wall / steps.max(1) as f64,
        data.time / wall
    );
    println!(
        "energy: start {:.1} J, end {:.1} J (kinetic {:.1} J); loop closure worst {:.2e} m",
        e0,
        data.energy(),
        data.kinetic_energy,
        worst_loop
    );
    let w = data.warnings;
    println!(
        "warnings: {} non-finite and {} clamped command values, {} projections not converged",
        w.command_nonfinite, w.command_clamped, w.projection_not_converged
    );
    if let Some(soil) = &data.contact.soil {
        println!(
            "soil: dug {:.0} kg, delivered {:.0} kg, spilled {:.0} kg, in the bucket {:.0} kg",
            soil.removed_mass, soil.delivered_mass, soil.spilled_mass, soil.payload_mass
        );
    }
    if !model.contact.counters.is_empty() {
        let counts: Vec<String> = model
            .contact
            .counters
            .iter()
            .zip(&data.contact.counts)
            .map(|(n, c)| format!("{n} {c}"))
            .collect();
        println!("collisions: {}", counts.join(", "));
    }
    if !model.hydraulics.is_empty() {
        let hw = data.hydraulics.warnings;
        println!(
            "hydraulics: {} cavitating steps, {} active sets not converged; fuel {:.3} kg ({:.3} L)",
            hw.cavitating_steps,
            hw.active_set_not_converged,
            data.hydraulics.engine.fuel_used_kg,
            data.hydraulics.engine.fuel_used_l
        );
    }
    if let Some(op) = &operator {
        println!(
            "operator: {} {} cycles, {} phases ended by their time limit",
            op.cycles,
            op.cycle().name,
            op.timeouts
        );
    }
    Ok(())
}
