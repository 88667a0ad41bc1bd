//! The cheap first stage: bounding spheres per configured pair (the excavator paper's
//! "rough spherical boundaries", section 2.3).
//!
//! (body poses, geometry bounding spheres, pair list) => (pairs worth an exact test)
//!
//! Only pairs listed in the model are ever tested (collision filtering by configuration:
//! named pairs, or every combination of two groups, expanded into a flat list at set-up).
//! A pair goes on to the exact test of [`super::narrowphase`] when its spheres, grown by the
//! release gap of the contact state machine, overlap; otherwise it is separated and costs
//! one distance comparison. A shape on the world (terrain, hopper, pole) is bounded by its
//! world box instead, which for a terrain is much tighter than a sphere.

use nalgebra::{Matrix3, Vector3};

/// World centre of a body-frame sphere centre.
#[inline]
pub fn sphere_center(rot: &Matrix3<f64>, pos: &Vector3<f64>, local: &Vector3<f64>) -> Vector3<f64> {
    rot * local + pos
}

/// True when two spheres come within `margin` of each other.
#[inline]
pub fn spheres_overlap(
    ca: &Vector3<f64>,
    ra: f64,
    cb: &Vector3<f64>,
    rb: f64,
    margin: f64,
) -> bool {
    let r = ra + rb + margin;
    (ca - cb).norm_squared() <= r * r
}

/// True when a sphere comes within `margin` of a box (a static shape's world box).
#[inline]
pub fn sphere_box_overlap(
    c: &Vector3<f64>,
    r: f64,
    lo: &Vector3<f64>,
    hi: &Vector3<f64>,
    margin: f64,
) -> bool {
    let nearest = c.sup(lo).inf(hi);
    let reach = r + margin;
    (c - nearest).norm_squared() <= reach * reach
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_counts_the_margin() {
        let a = Vector3::zeros();
        let b = Vector3::new(2.05, 0.0, 0.0);
        assert!(!spheres_overlap(&a, 1.0, &b, 1.0, 0.0));
        assert!(spheres_overlap(&a, 1.0, &b, 1.0, 0.06));
        let (lo, hi) = (Vector3::new(-1.0, -1.0, -1.0), Vector3::new(1.0, 1.0, 0.0));
        assert!(!sphere_box_overlap(
            &Vector3::new(0.0, 0.0, 1.5),
            1.0,
            &lo,
            &hi,
            0.4
        ));
        assert!(sphere_box_overlap(
            &Vector3::new(0.0, 0.0, 1.5),
            1.0,
            &lo,
            &hi,
            0.6
        ));
    }
}
