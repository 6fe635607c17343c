//! Whether a lit mesh looks simplified after it was lit. A lighting simulation refines its mesh
//! where the illuminance changes, so the edges across which it jumps are shorter than the
//! typical edge; a simplifier that ignores the illuminance (`gltf-transform optimize` with its
//! default `--simplify`, `gltfpack -si`) collapses exactly those, leaving the jumps on long
//! edges, and the bake then shows the coarse mesh's interpolation, whatever its own error.
//!
//! Measured on the samples and `gltf-transform optimize` (4.5.1, defaults) of each: the share
//! of edge length on edges whose illuminance changes by half or more, over their share of the
//! edges, is 0.49–0.93 on the lit meshes (cornell, room, gallery, classroom, a 300k cabin) and
//! 2.4–5.5 on the simplified ones.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

/// A relative change of the illuminance along an edge at which it counts as a jump: by half.
const JUMP: f32 = 0.5;
/// Jumps sitting on edges this much longer than the typical edge mean the mesh was simplified.
pub const LENGTH_RATIO: f64 = 1.5;
/// Below this share of edge length on jumps the mesh is smooth enough not to tell.
const MIN_LENGTH_SHARE: f64 = 0.02;

/// The jump edges' share of the edge length over their share of the edges, where it says the
/// mesh was simplified after lighting; `None` otherwise. Edges are welded by position (to
/// 10 µm), so material and seam splits are not edges of their own.
pub(super) fn simplified_after_lighting(
    world: &[DVec3],
    illuminance: &[Vec3],
    triangles: impl Iterator<Item = [u32; 3]>,
) -> Option<f64> {
    let grey: Vec<f32> = illuminance.iter().map(|e| e.element_sum() / 3.0).collect();
    let mut sorted = grey.clone();
    sorted.sort_by(f32::total_cmp);
    // Changes among the darkest values are noise: the floor is 5 % of the median.
    let floor = 0.05 * sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let mut ids: HashMap<[i64; 3], u32> = HashMap::new();
    let welded: Vec<u32> = (world.iter())
        .map(|p| {
            let key = (*p * 1e5).round().as_i64vec3().to_array();
            let next = ids.len() as u32;
            *ids.entry(key).or_insert(next)
        })
        .collect();
    let mut edges: HashMap<(u32, u32), (f64, bool)> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let key = (welded[a].min(welded[b]), welded[a].max(welded[b]));
            let jump = (grey[a] - grey[b]).abs() > JUMP * (grey[a].max(grey[b]) + floor);
            edges.insert(key, (world[a].distance(world[b]), jump));
        }
    }
    let (mut length, mut jump_length, mut jumps) = (0.0, 0.0, 0usize);
    for &(l, jump) in edges.values() {
        length += l;
        if jump {
            jump_length += l;
            jumps += 1;
        }
    }
    if jumps == 0 || length <= 0.0 {
        return None;
    }
    let length_share = jump_length / length;
    let ratio = length_share / (jumps as f64 / edges.len() as f64);
    (length_share >= MIN_LENGTH_SHARE && ratio > LENGTH_RATIO).then_some(ratio)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two rows of vertices along x, 1 m apart, the illuminance stepping from 10 to 1000 lux
    /// at x = 5 m; triangles between the rows. `xs`: the columns' positions.
    fn strip(xs: &[f64]) -> Option<f64> {
        let world: Vec<DVec3> = (xs.iter())
            .flat_map(|&x| [DVec3::new(x, 0.0, 0.0), DVec3::new(x, 1.0, 0.0)])
            .collect();
        let illuminance: Vec<Vec3> = (world.iter())
            .map(|p| Vec3::splat(if p.x < 5.0 { 10.0 } else { 1000.0 }))
            .collect();
        let triangles = (0..xs.len() as u32 - 1).flat_map(|i| {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            [[a, c, b], [b, c, d]]
        });
        simplified_after_lighting(&world, &illuminance, triangles)
    }

    #[test]
    fn jumps_on_refined_edges_pass_and_on_long_edges_are_found() {
        // Lit: 1 m columns, refined to 1 cm across the step.
        let mut lit: Vec<f64> = (0..5).map(f64::from).collect();
        lit.extend([4.99, 5.0]);
        lit.extend((6..11).map(f64::from));
        assert_eq!(strip(&lit), None);
        // Simplified: the refinement gone, the step spans a 4 m edge among 1 m ones.
        let simplified: Vec<f64> = [0.0, 1.0, 2.0, 3.0, 7.0, 8.0, 9.0, 10.0].to_vec();
        let ratio = strip(&simplified).expect("the step on a long edge");
        assert!(ratio > LENGTH_RATIO, "{ratio}");
    }
}
