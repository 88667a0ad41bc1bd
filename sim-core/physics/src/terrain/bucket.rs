//! The bucket in the soil: excavation resistance on its cutting edge, fill by swept volume,
//! payload, dumping, delivery into the hopper, and the mass ledger.
//!
//! (bucket pose and twist, soil bed) => (wrench on the bucket, bed heights, payload, ledger)
//!
//! Each step:
//! 1. The cutting edge (a segment on the bucket body) and its velocity give the cutting
//!    direction (horizontal, across the edge), the rake angle of the blade against it and
//!    the depth below the undisturbed surface two bed cells ahead of the edge.
//! 2. Moving forward below the surface, the edge meets the resistance of
//!    [`super::soil::Soil::resistance`] (Reece / McKyes), applied at the edge midpoint
//!    against the motion and vertically. It is blended in over the engagement speed
//!    (`tanh(v / v_e)`) so that it is continuous when the bucket stops: a force law cannot
//!    hold a tool at rest in soil without a state, and the machine's hydraulics hold it
//!    anyway. The soil resists; it never pushes the tool back: in the step, after the
//!    dynamics solve, the resistance is cut to what stops the edge within the step if it
//!    would reverse the edge's motion along it (`sim::limit_soil`, one back-substitution with the factor
//!    of eq. 10), which keeps the MN-scale failure forces of deep cuts stable at h = 1 ms.
//!    The cut depth that loads the edge is capped at the soil's `max_depth`, and off the
//!    bed there is nothing to cut.
//! 3. Every bed sample the edge passes over (within half a cell across the edge, between
//!    its ends) is lowered to the edge height: the swept volume. Its mass `ρ ΔV` goes into
//!    the bucket up to the heaped capacity; what does not fit is counted as spilled.
//! 4. Past the dump angle (the tilt of the bucket's mouth normal from world up) the payload
//!    pours out over the edge at up to `ρ V_heaped / release_time`; it is delivered if the
//!    edge is over the hopper, spilled otherwise.
//! 5. The payload's weight acts at its centre of mass on the bucket body. Its inertia is
//!    added to the bucket's by the kinematics, as a point mass of
//!    [`SoilData::payload_mass`] at [`BucketSpec::payload_com`] (`add_payload` at the end
//!    of [`crate::mbs::kinematics::positions`]), so the dynamics see the loaded bucket.
//!
//! Mass is conserved by construction: `removed = in bucket + delivered + spilled`, and
//! `removed = ρ (V_bed,0 - V_bed)` because removal is counted from the bed's own heights.
//! Spilled material leaves the ledger's world; it is not deposited back on the bed.

use super::heightfield::HeightGrid;
use super::soil::{Resistance, Soil};
use crate::math::spatial::{Force, Motion};
use nalgebra::{Matrix3, Vector3};
use std::fmt;

/// The bucket as the soil stage sees it. Vectors in the bucket body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BucketSpec {
    /// Body index.
    pub body: usize,
    /// Ends of the cutting edge.
    pub edge_a: Vector3<f64>,
    pub edge_b: Vector3<f64>,
    /// Unit vector from the edge along the blade (the bucket floor) into the bucket.
    pub blade: Vector3<f64>,
    /// Unit normal of the bucket opening, pointing out of the bucket.
    pub mouth: Vector3<f64>,
    /// Heaped capacity, m³.
    pub heaped_capacity: f64,
    /// Centre of mass of the payload.
    pub payload_com: Vector3<f64>,
    /// Tilt of the mouth normal from world up beyond which material pours out, rad.
    pub dump_angle: f64,
    /// Time to empty a full bucket at full tilt (15° past the dump angle), s.
    pub release_time: f64,
}

/// The hopper opening: a world box. Material poured while the edge is inside its x-y
/// footprint and above `min.z` is delivered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hopper {
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

impl Hopper {
    #[inline]
    pub fn receives(&self, p: &Vector3<f64>) -> bool {
        p.x >= self.min.x
            && p.x <= self.max.x
            && p.y >= self.min.y
            && p.y <= self.max.y
            && p.z >= self.min.z
    }
}

/// A bucket description that cannot work.
#[derive(Debug, Clone, PartialEq)]
pub struct BucketError(pub String);

impl fmt::Display for BucketError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "bucket: {}", self.0)
    }
}

impl std::error::Error for BucketError {}

/// Soil, bed and bucket: the compiled soil stage.
#[derive(Debug, Clone)]
pub struct SoilModel {
    pub soil: Soil,
    /// The bed at the start.
    pub bed: HeightGrid,
    pub bucket: BucketSpec,
    pub hopper: Option<Hopper>,
    /// v_e, the cutting speed over which the resistance is blended in, m/s.
    pub engage_speed: f64,
}

impl SoilModel {
    /// Checks the bucket and normalizes its directions.
    pub fn new(
        soil: Soil,
        bed: HeightGrid,
        mut bucket: BucketSpec,
        hopper: Option<Hopper>,
    ) -> Result<SoilModel, BucketError> {
        let e = |s: String| Err(BucketError(s));
        let w = (bucket.edge_b - bucket.edge_a).norm();
        if !(w.is_finite() && w > 1e-6) {
            return e(format!(
                "the cutting edge has length {w}; its ends must differ"
            ));
        }
        for (name, v) in [("blade", &mut bucket.blade), ("mouth", &mut bucket.mouth)] {
            let n = v.norm();
            if !(n.is_finite() && n > 1e-9) {
                return e(format!("the {name} direction has zero length"));
            }
            *v /= n;
        }
        if !(bucket.heaped_capacity.is_finite() && bucket.heaped_capacity > 0.0) {
            return e(format!(
                "heaped capacity = {} m³ must be > 0",
                bucket.heaped_capacity
            ));
        }
        if !(bucket.dump_angle.is_finite()
            && bucket.dump_angle > 0.0
            && bucket.dump_angle < std::f64::consts::PI)
        {
            return e(format!(
                "dump angle = {} rad must lie in (0, π)",
                bucket.dump_angle
            ));
        }
        if !(bucket.release_time.is_finite() && bucket.release_time > 0.0) {
            return e(format!(
                "release time = {} s must be > 0",
                bucket.release_time
            ));
        }
        Ok(SoilModel {
            soil,
            bed,
            bucket,
            hopper,
            engage_speed: 0.02,
        })
    }
}

/// Mutable soil state and the ledger.
#[derive(Debug, Clone)]
pub struct SoilData {
    /// The bed now (its heights are lowered by digging).
    pub bed: HeightGrid,
    /// Mass in the bucket, kg.
    pub payload_mass: f64,
    /// Its centre of mass, world.
    pub payload_com: Vector3<f64>,
    /// Mass taken out of the bed, kg.
    pub removed_mass: f64,
    /// Mass poured into the hopper, kg.
    pub delivered_mass: f64,
    /// Mass that did not fit, or was poured outside the hopper, kg.
    pub spilled_mass: f64,
    /// The last cut: depth (m), rake (rad), resistance.
    pub cut_depth: f64,
    pub rake: f64,
    pub resistance: Resistance,
    /// Soil force on the bucket this step (resistance only), world, N.
    pub force: Vector3<f64>,
    /// Tilt of the mouth normal from world up, rad.
    pub tilt: f64,
}

impl SoilData {
    pub fn new(model: &SoilModel) -> SoilData {
        SoilData {
            bed: model.bed.clone(),
            payload_mass: 0.0,
            payload_com: Vector3::zeros(),
            removed_mass: 0.0,
            delivered_mass: 0.0,
            spilled_mass: 0.0,
            cut_depth: 0.0,
            rake: 0.0,
            resistance: Resistance::default(),
            force: Vector3::zeros(),
            tilt: 0.0,
        }
    }

    /// Back to the initial bed and an empty bucket, without allocating.
    pub fn reset(&mut self, model: &SoilModel) {
        self.bed.heights.copy_from_slice(&model.bed.heights);
        self.payload_mass = 0.0;
        self.removed_mass = 0.0;
        self.delivered_mass = 0.0;
        self.spilled_mass = 0.0;
        self.force = Vector3::zeros();
    }

    /// `removed - (in bucket + delivered + spilled)`, kg: zero up to rounding.
    pub fn ledger_error(&self) -> f64 {
        self.removed_mass - (self.payload_mass + self.delivered_mass + self.spilled_mass)
    }
}

/// Lowers the bed under the edge `a`-`b` towards the edge; returns the volume removed, m³.
///
/// A sample stands for a `dx x dy` column. The columns the edge passes over (within half a
/// cell across it) are lowered to the edge height. A column at an end of the edge, only
/// partly between its ends, is lowered by that fraction of the cut below the undisturbed
/// `surface` (so passing it again does not take more), which makes the swept volume
/// `d w L` without a one-cell error in the width. The removed volume is exactly the bed's
/// loss either way.
fn sweep(bed: &mut HeightGrid, a: &Vector3<f64>, b: &Vector3<f64>, surface: f64) -> f64 {
    let reach = 0.5 * bed.dx.max(bed.dy);
    let (ex, ey) = (b.x - a.x, b.y - a.y);
    let len = (ex * ex + ey * ey).sqrt();
    if len < 1e-9 {
        return 0.0;
    }
    let (ux, uy) = (ex / len, ey / len);
    // Width of a column measured along the edge.
    let cell = bed.dx * ux.abs() + bed.dy * uy.abs();
    let lo = |v: f64, o: f64, d: f64| ((v - o) / d).ceil().max(0.0) as usize;
    let hi = |v: f64, o: f64, d: f64, n: usize| {
        (((v - o) / d).floor().max(-1.0) as isize).min(n as isize - 1)
    };
    let pad = reach + cell;
    let i0 = lo(a.x.min(b.x) - pad, bed.origin[0], bed.dx);
    let i1 = hi(a.x.max(b.x) + pad, bed.origin[0], bed.dx, bed.nx);
    let j0 = lo(a.y.min(b.y) - pad, bed.origin[1], bed.dy);
    let j1 = hi(a.y.max(b.y) + pad, bed.origin[1], bed.dy, bed.ny);
    if i1 < 0 || j1 < 0 {
        return 0.0;
    }
    let mut removed = 0.0;
    for j in j0..=(j1 as usize) {
        for i in i0..=(i1 as usize) {
            let [x, y] = bed.sample_xy(i, j);
            let (qx, qy) = (x - a.x, y - a.y);
            let s = qx * ux + qy * uy;
            let across = qx * uy - qy * ux;
            if across.abs() > reach {
                continue;
            }
            let covered = ((s + 0.5 * cell).min(len) - (s - 0.5 * cell).max(0.0)) / cell;
            if covered <= 0.0 {
                continue;
            }
            let t = (s / len).clamp(0.0, 1.0);
            let z_edge = a.z + t * (b.z - a.z);
            let target = if covered >= 1.0 {
                z_edge
            } else {
                z_edge + (1.0 - covered) * (surface - z_edge).max(0.0)
            };
            let h = &mut bed.heights[j * bed.nx + i];
            if *h > target {
                removed += *h - target;
                *h = target;
            }
        }
    }
    removed * bed.dx * bed.dy
}

/// One step of the soil stage; adds the soil and payload wrenches to `bucket_force`.
#[allow(clippy::too_many_arguments)]
pub fn step(
    model: &SoilModel,
    data: &mut SoilData,
    rot: &Matrix3<f64>,
    pos: &Vector3<f64>,
    twist: &Motion,
    gravity: &Vector3<f64>,
    h: f64,
    bucket_force: &mut Force,
) {
    let bk = &model.bucket;
    let rho = model.soil.params.density;
    let a = rot * bk.edge_a + pos;
    let b = rot * bk.edge_b + pos;
    let m = (a + b) * 0.5;
    let width = (b - a).norm();
    let edge = (b - a) / width;
    let up = Vector3::z();
    let blade = rot * bk.blade;

    // 1. Cutting direction, rake, depth.
    let v = twist.point_velocity(&m);
    let mut across = v - edge * edge.dot(&v);
    across -= up * up.dot(&across);
    let speed = across.norm();
    let forward = if speed > 1e-9 {
        across / speed
    } else {
        let mut f = -blade;
        f -= up * up.dot(&f);
        let n = f.norm();
        if n > 1e-9 { f / n } else { Vector3::x() }
    };
    let cut_speed = v.dot(&forward).max(0.0);
    let rake = blade.dot(&up).atan2(-blade.dot(&forward));
    // Two cells ahead: the samples the bilinear surface uses there are not swept yet.
    let probe = m + forward * (2.0 * data.bed.dx.max(data.bed.dy));
    let surface = data.bed.height_at(probe.x, probe.y);
    // Off the bed there is no soil to cut (the bed's heights are clamped at its border).
    let depth = if data.bed.contains(m.x, m.y) {
        surface - m.z
    } else {
        0.0
    };
    data.cut_depth = depth.max(0.0);
    data.rake = rake;

    // 2. Resistance.
    data.force = Vector3::zeros();
    data.resistance = Resistance::default();
    if depth > 0.0 && rake > 0.0 && rake < 150f64.to_radians() && cut_speed > 0.0 {
        // The edge is loaded by at most `max_depth` of soil: deeper, the material above the
        // bucket flows over it instead of failing in front of the blade.
        let r = model
            .soil
            .resistance(rake, depth.min(model.soil.max_depth), width);
        let blend = (cut_speed / model.engage_speed).tanh();
        let f = (-forward * r.draft - up * r.vertical) * blend;
        bucket_force.add(&Force::at_point(f, &m));
        data.force = f;
        data.resistance = r;
    }

    // 3. Swept volume into the bucket.
    let removed = rho * sweep(&mut data.bed, &a, &b, surface);
    if removed > 0.0 {
        let space = (rho * bk.heaped_capacity - data.payload_mass).max(0.0);
        let taken = removed.min(space);
        data.payload_mass += taken;
        data.spilled_mass += removed - taken;
        data.removed_mass += removed;
    }

    // 4. Dumping.
    let mouth = rot * bk.mouth;
    data.tilt = mouth.dot(&up).clamp(-1.0, 1.0).acos();
    let mut poured = 0.0;
    if data.tilt > bk.dump_angle && data.payload_mass > 0.0 {
        let full_tilt = 15f64.to_radians();
        let rate = rho * bk.heaped_capacity / bk.release_time
            * ((data.tilt - bk.dump_angle) / full_tilt).min(1.0);
        poured = (rate * h).min(data.payload_mass);
        data.payload_mass -= poured;
        if data.payload_mass < 1e-12 * rho * bk.heaped_capacity {
            // The rounding residue goes too, so that an empty bucket is exactly empty.
            poured += data.payload_mass;
            data.payload_mass = 0.0;
        }
    }
    finish(model, data, rot, pos, gravity, bucket_force, poured, &m);
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn finish(
    model: &SoilModel,
    data: &mut SoilData,
    rot: &Matrix3<f64>,
    pos: &Vector3<f64>,
    gravity: &Vector3<f64>,
    bucket_force: &mut Force,
    poured: f64,
    lip: &Vector3<f64>,
) {
    if poured > 0.0 {
        match &model.hopper {
            Some(hp) if hp.receives(lip) => data.delivered_mass += poured,
            _ => data.spilled_mass += poured,
        }
    }
    // 5. Payload weight.
    data.payload_com = rot * model.bucket.payload_com + pos;
    if data.payload_mass > 0.0 {
        bucket_force.add(&Force::at_point(
            gravity * data.payload_mass,
            &data.payload_com,
        ));
    }
}
