//! Shadow rays against the coarse sample geometry, through the `bvh` crate's hierarchy.

use bvh::aabb::{Aabb, Bounded, IntersectsAabb};
use bvh::bounding_hierarchy::BHShape;
use bvh::bvh::Bvh;
use glam::Vec3;
use nalgebra::Point3;

struct Shape {
    a: Vec3,
    b: Vec3,
    c: Vec3,
    node: usize,
}

impl Bounded<f32, 3> for Shape {
    fn aabb(&self) -> Aabb<f32, 3> {
        let p = |v: Vec3| Point3::new(v.x, v.y, v.z);
        Aabb::empty()
            .grow(&p(self.a))
            .grow(&p(self.b))
            .grow(&p(self.c))
    }
}

impl BHShape<f32, 3> for Shape {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

/// A ray segment `origin + t·direction`, `0 < t < length`: only boxes it reaches matter.
struct Segment {
    origin: Vec3,
    inv_direction: Vec3,
    length: f32,
}

impl IntersectsAabb<f32, 3> for Segment {
    /// Slab test clipped to the segment (the crate's own ray test has no far limit).
    fn intersects_aabb(&self, aabb: &Aabb<f32, 3>) -> bool {
        let lo = Vec3::new(aabb.min.x, aabb.min.y, aabb.min.z);
        let hi = Vec3::new(aabb.max.x, aabb.max.y, aabb.max.z);
        let t0 = (lo - self.origin) * self.inv_direction;
        let t1 = (hi - self.origin) * self.inv_direction;
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element().min(self.length);
        // NaN (a ray in a slab's plane) is treated as a hit, which is safe.
        near.partial_cmp(&far) != Some(std::cmp::Ordering::Greater)
    }
}

/// Triangles that cast shadows.
pub struct Occluders {
    shapes: Vec<Shape>,
    bvh: Bvh<f32, 3>,
}

impl Occluders {
    pub fn new(triangles: &[[Vec3; 3]]) -> Occluders {
        let mut shapes: Vec<Shape> = triangles
            .iter()
            .map(|&[a, b, c]| Shape { a, b, c, node: 0 })
            .collect();
        let bvh = Bvh::build(&mut shapes);
        Occluders { shapes, bvh }
    }

    /// Whether anything blocks the open segment from `from` to `to` (both faces of triangles
    /// block; the last 0.1 % of the segment is ignored so that a target on a surface is visible).
    pub fn blocked(&self, from: Vec3, to: Vec3) -> bool {
        let d = to - from;
        let length = d.length();
        if length <= 0.0 {
            return false;
        }
        let dir = d / length;
        let segment = Segment {
            origin: from,
            inv_direction: dir.recip(),
            length,
        };
        let limit = length * 0.999;
        self.bvh
            .traverse_iterator(&segment, &self.shapes)
            .any(|s| hit_distance(from, dir, s).is_some_and(|t| t > 1e-5 && t < limit))
    }
}

/// Two-sided Möller–Trumbore: distance along `dir` to the triangle, if hit.
fn hit_distance(origin: Vec3, dir: Vec3, s: &Shape) -> Option<f32> {
    let e1 = s.b - s.a;
    let e2 = s.c - s.a;
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let o = origin - s.a;
    let u = o.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = o.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(q) * inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_blocks_segments_through_it_from_both_sides() {
        let quad = [
            [
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, 1.0),
            ],
            [
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(-1.0, 0.0, 1.0),
            ],
        ];
        let occ = Occluders::new(&quad);
        assert!(occ.blocked(Vec3::new(0.2, 1.0, 0.1), Vec3::new(0.2, -1.0, 0.1)));
        assert!(occ.blocked(Vec3::new(0.2, -1.0, 0.1), Vec3::new(0.2, 1.0, 0.1)));
        assert!(!occ.blocked(Vec3::new(2.0, 1.0, 0.0), Vec3::new(2.0, -1.0, 0.0)));
        assert!(!occ.blocked(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.5, 0.0)));
        // A target lying on the quad is visible.
        assert!(!occ.blocked(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 0.0)));
    }
}
