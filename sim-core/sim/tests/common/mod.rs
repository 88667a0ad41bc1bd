#![allow(dead_code)]
use sim_physics::model::Model;
use sim_physics::sim::{Command, Data, step};

/// Compiles a single-file machine written inline in a test.
pub fn model(xml: &str) -> Model {
    match Model::from_xml_str("inline-test.xml", xml) {
        Ok(m) => m,
        Err(e) => panic!("test model does not load: {e}"),
    }
}

/// Steps for `seconds` with a neutral command, calling `each` after every step.
pub fn run(model: &Model, data: &mut Data, seconds: f64, mut each: impl FnMut(&Model, &Data)) {
    let n = (seconds / model.timestep).round() as usize;
    let cmd = Command::default();
    for _ in 0..n {
        step(model, data, &cmd);
        assert!(data.fault.is_none(), "{:?}", data.fault_message(model));
        each(model, data);
    }
}

/// Counts step-to-step zigzags of chosen velocity coordinates: a change that reverses on
/// the next step, both changes larger than `threshold` (m/s or rad/s), the mark of an
/// explicitly coupled force at its stability limit. Feed it `data.v()` after every step.
pub struct Zigzags {
    coords: Vec<usize>,
    threshold: f64,
    prev: Vec<[f64; 2]>,
    /// Per coordinate, in the order given.
    pub counts: Vec<u32>,
}

impl Zigzags {
    pub fn new(coords: Vec<usize>, threshold: f64) -> Zigzags {
        let n = coords.len();
        Zigzags {
            coords,
            threshold,
            prev: vec![[0.0; 2]; n],
            counts: vec![0; n],
        }
    }

    /// Records one step's velocities; counts only when `count` (e.g. after settling).
    pub fn record(&mut self, v: &[f64], count: bool) {
        for (k, &i) in self.coords.iter().enumerate() {
            let [p0, p1] = self.prev[k];
            let (a, b) = (p1 - p0, v[i] - p1);
            if count && a * b < 0.0 && a.abs().min(b.abs()) > self.threshold {
                self.counts[k] += 1;
            }
            self.prev[k] = [p1, v[i]];
        }
    }

    pub fn total(&self) -> u32 {
        self.counts.iter().sum()
    }
}
