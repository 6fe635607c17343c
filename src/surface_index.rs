//! The nearest input surface to a point, over the whole scene: what the error meter matches an
//! output point to where the simplified mesh has left its own chart.
//!
//! A bounding volume hierarchy over every scene triangle (median splits on the longest axis
//! of the centroids, up to [`LEAF`] triangles per leaf), searched within a radius for the
//! nearest triangle that faces the way the output surface does. A uniform grid would be
//! simpler, but simulation meshes mix triangles of a few millimetres with walls of a few
//! metres, and a grid cell fits only one of them. The hierarchy is built the first time a
//! search needs it ([`SurfaceIndex::nearest_facing`]): a bake whose output lies on its input
//! (planar charts) never pays for it.

use std::sync::OnceLock;

use glam::{DVec3, Vec3};

use crate::metrics::closest_point_3d;
use crate::scene::Scene;

/// Triangles per leaf at most.
const LEAF: usize = 4;

/// An input triangle only matches an output point whose surface faces within 60° of its own,
/// as the independent crosscheck (`scripts/crosscheck.py`) matches: so the two sides of a thin
/// object, and a part seen from behind, are told apart.
pub const MIN_FACING: f64 = 0.5;

/// One node: the bounds of its triangles; a leaf holds `order[first..first + count]`, an inner
/// node (count 0) has its children at the next index and at `first`.
#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    first: u32,
    count: u32,
}

struct Hierarchy {
    nodes: Vec<Node>,
    /// Scene triangle indices, leaf by leaf.
    order: Vec<u32>,
}

/// The nearest triangle found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    pub triangle: u32,
    /// Barycentric weights of the closest point.
    pub weights: DVec3,
    /// Distance from the point, metres.
    pub distance: f64,
}

/// Every triangle of a scene, for nearest-surface searches, built on first use.
pub struct SurfaceIndex<'a> {
    scene: &'a Scene,
    hierarchy: OnceLock<Hierarchy>,
}

impl<'a> SurfaceIndex<'a> {
    pub fn new(scene: &'a Scene) -> SurfaceIndex<'a> {
        SurfaceIndex {
            scene,
            hierarchy: OnceLock::new(),
        }
    }

    fn corners(&self, t: u32) -> [Vec3; 3] {
        let positions = &self.scene.vertices.position;
        self.scene.triangles[t as usize]
            .vertices
            .map(|v| positions[v as usize])
    }

    /// The nearest triangle to scene-local point `p` closer than `radius`, among those whose
    /// unit normal has a dot product of at least [`MIN_FACING`] with `facing` (a unit vector)
    /// and that `accept` accepts; `None` if there is none.
    pub fn nearest_facing(
        &self,
        p: DVec3,
        facing: DVec3,
        radius: f64,
        accept: impl Fn(u32) -> bool,
    ) -> Option<Nearest> {
        let hierarchy = self.hierarchy.get_or_init(|| self.build());
        if hierarchy.nodes.is_empty() {
            return None;
        }
        let mut best: Option<Nearest> = None;
        let mut best_d2 = radius * radius;
        let box_d2 = |n: &Node| {
            let (min, max) = (n.min.as_dvec3(), n.max.as_dvec3());
            (min - p).max(p - max).max(DVec3::ZERO).length_squared()
        };
        let mut stack = vec![0usize];
        while let Some(k) = stack.pop() {
            let node = &hierarchy.nodes[k];
            if box_d2(node) >= best_d2 {
                continue;
            }
            if node.count > 0 {
                let leaf = node.first as usize..(node.first + node.count) as usize;
                for &t in &hierarchy.order[leaf] {
                    let c = self.corners(t).map(|c| c.as_dvec3());
                    let normal = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or_zero();
                    if normal.dot(facing) < MIN_FACING || !accept(t) {
                        continue;
                    }
                    let (d2, weights) = closest_point_3d(&c, p);
                    if d2 < best_d2 {
                        best_d2 = d2;
                        best = Some(Nearest {
                            triangle: t,
                            weights,
                            distance: d2.sqrt(),
                        });
                    }
                }
                continue;
            }
            // The nearer child last, so it is searched first.
            let (a, b) = (k + 1, node.first as usize);
            let (da, db) = (box_d2(&hierarchy.nodes[a]), box_d2(&hierarchy.nodes[b]));
            if da < db {
                stack.extend([b, a]);
            } else {
                stack.extend([a, b]);
            }
        }
        best
    }

    fn build(&self) -> Hierarchy {
        let n = self.scene.triangles.len();
        let centroids: Vec<Vec3> = (0..n as u32)
            .map(|t| self.corners(t).iter().sum::<Vec3>() / 3.0)
            .collect();
        let mut hierarchy = Hierarchy {
            nodes: Vec::with_capacity(2 * n.div_ceil(LEAF)),
            order: (0..n as u32).collect(),
        };
        if n > 0 {
            self.split(&mut hierarchy, &centroids, 0, n);
        }
        hierarchy
    }

    /// Adds the node of `order[begin..end]` and its subtree; returns its index.
    fn split(&self, h: &mut Hierarchy, centroids: &[Vec3], begin: usize, end: usize) -> usize {
        let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let (mut cmin, mut cmax) = (min, max);
        for &t in &h.order[begin..end] {
            for c in self.corners(t) {
                min = min.min(c);
                max = max.max(c);
            }
            cmin = cmin.min(centroids[t as usize]);
            cmax = cmax.max(centroids[t as usize]);
        }
        // f32 bounds of f32 corners are exact; the searches compute in f64 from the same
        // corners, so no point of a triangle lies outside its node's box.
        let k = h.nodes.len();
        h.nodes.push(Node {
            min,
            max,
            first: begin as u32,
            count: (end - begin) as u32,
        });
        if end - begin <= LEAF {
            return k;
        }
        let extent = cmax - cmin;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let middle = (begin + end) / 2;
        h.order[begin..end].select_nth_unstable_by(middle - begin, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        self.split(h, centroids, begin, middle);
        let right = self.split(h, centroids, middle, end);
        h.nodes[k].first = right as u32;
        h.nodes[k].count = 0;
        k
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A brute-force search over every triangle, for comparison (also the lib's thin-layer
    /// test's independent check).
    pub(crate) fn brute(scene: &Scene, p: DVec3, facing: DVec3, radius: f64) -> Option<(u32, f64)> {
        let mut best: Option<(u32, f64)> = None;
        for (t, tri) in scene.triangles.iter().enumerate() {
            let c = tri
                .vertices
                .map(|v| scene.vertices.position[v as usize].as_dvec3());
            let normal = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or_zero();
            if normal.dot(facing) < MIN_FACING {
                continue;
            }
            let d = closest_point_3d(&c, p).0.sqrt();
            if d < radius && best.is_none_or(|(_, b)| d < b) {
                best = Some((t as u32, d));
            }
        }
        best
    }

    #[test]
    fn the_hierarchy_finds_what_a_search_of_every_triangle_finds() {
        // The room: walls of metres beside refined patches of millimetres.
        let scene = crate::tests::room();
        let index = SurfaceIndex::new(&scene);
        let bounds = scene.world_bounds();
        let (lo, hi) = (bounds.min - scene.origin, bounds.max - scene.origin);
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut random = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let facings = [
            DVec3::X,
            DVec3::NEG_X,
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::Z,
            DVec3::NEG_Z,
        ];
        let mut found = 0;
        for k in 0..120 {
            let p = lo + (hi - lo) * DVec3::new(random(), random(), random());
            let facing = facings[k % facings.len()];
            let radius = 0.1 + random();
            let ours = index.nearest_facing(p, facing, radius, |_| true);
            let theirs = brute(&scene, p, facing, radius);
            match (ours, theirs) {
                (None, None) => {}
                (Some(a), Some((_, d))) => {
                    // Ties between triangles sharing the closest point may pick either.
                    assert!((a.distance - d).abs() < 1e-9, "{k}: {a:?} against {d}");
                    found += 1;
                }
                other => panic!("{k}: {other:?}"),
            }
        }
        assert!(found > 20, "only {found} of 120 searches found a triangle");
        // `accept` excludes: with every triangle refused there is nothing.
        let p = (lo + hi) * 0.5;
        assert_eq!(index.nearest_facing(p, DVec3::Z, 100.0, |_| false), None);
    }
}
