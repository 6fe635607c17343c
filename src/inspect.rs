//! `lumatlas inspect`: what a scene holds, as the reader sees it.

use std::fmt::Write as _;

use crate::scene::{IlluminanceType, Scene, Warnings};

/// Minimum, median and maximum of one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelStats {
    pub min: f32,
    pub median: f32,
    pub max: f32,
}

/// Statistics of a loaded scene.
#[derive(Clone, Debug)]
pub struct Summary {
    pub meshes: usize,
    pub primitives: usize,
    pub mesh_instances: usize,
    pub triangles: usize,
    pub vertices: usize,
    /// (name, base colour texture size) per material used.
    pub materials: Vec<(String, Option<(u32, u32)>)>,
    pub attribute: String,
    pub illuminance_types: Vec<IlluminanceType>,
    /// Per channel R, G, B, over vertices, lux.
    pub illuminance: [ChannelStats; 3],
    /// m².
    pub surface_area: f64,
    /// World bounds, m.
    pub bounds_min: [f64; 3],
    pub bounds_max: [f64; 3],
    pub warnings: Warnings,
}

/// Computes the summary of a scene.
pub fn summarize(scene: &Scene) -> Summary {
    let channel = |c: usize| {
        let mut values: Vec<f32> = scene.vertices.illuminance.iter().map(|e| e[c]).collect();
        let mid = values.len() / 2;
        let (_, median, _) = values.select_nth_unstable_by(mid, f32::total_cmp);
        let median = *median;
        ChannelStats {
            min: values.iter().copied().fold(f32::INFINITY, f32::min),
            median,
            max: values.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        }
    };
    let bounds = scene.world_bounds();
    Summary {
        meshes: scene.source.meshes,
        primitives: scene.source.primitives,
        mesh_instances: scene.source.mesh_instances,
        triangles: scene.triangles.len(),
        vertices: scene.vertices.len(),
        materials: scene
            .materials
            .iter()
            .map(|m| {
                let name = m.name.clone().unwrap_or_else(|| match m.source_index {
                    Some(i) => format!("material {i}"),
                    None => "(default material)".to_string(),
                });
                let size = m
                    .base_color_texture
                    .map(|t| scene.textures[t.texture.0 as usize].image.dimensions());
                (name, size)
            })
            .collect(),
        attribute: scene.source.attribute.clone(),
        illuminance_types: scene.source.illuminance_types.clone(),
        illuminance: [channel(0), channel(1), channel(2)],
        surface_area: scene.surface_area(),
        bounds_min: bounds.min.to_array(),
        bounds_max: bounds.max.to_array(),
        warnings: scene.warnings.clone(),
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "meshes        {} ({} primitives, {} placements)",
            self.meshes, self.primitives, self.mesh_instances
        );
        let _ = writeln!(s, "triangles     {}", self.triangles);
        let _ = writeln!(s, "vertices      {}", self.vertices);
        let _ = writeln!(s, "materials     {}", self.materials.len());
        for (name, size) in &self.materials {
            match size {
                Some((w, h)) => {
                    let _ = writeln!(s, "  {name}: base colour texture {w}x{h}");
                }
                None => {
                    let _ = writeln!(s, "  {name}: no texture");
                }
            }
        }
        let types: Vec<String> = self
            .illuminance_types
            .iter()
            .map(|t| t.to_string())
            .collect();
        let types = if types.is_empty() {
            "absent".to_string()
        } else {
            types.join(", ")
        };
        let _ = writeln!(s, "illuminance   {} ({types}), lux", self.attribute);
        for (name, c) in ["R", "G", "B"].iter().zip(&self.illuminance) {
            let _ = writeln!(
                s,
                "  {name}: min {:.3}  median {:.3}  max {:.3}",
                c.min, c.median, c.max
            );
        }
        let _ = writeln!(s, "surface area  {:.3} m²", self.surface_area);
        let [a, b, c] = self.bounds_min;
        let [d, e, g] = self.bounds_max;
        let _ = writeln!(
            s,
            "bounds        [{a:.3}, {b:.3}, {c:.3}] .. [{d:.3}, {e:.3}, {g:.3}] m"
        );
        let w = &self.warnings;
        let _ = writeln!(
            s,
            "warnings      {} degenerate triangles, {} NaN, {} Inf, {} negative illuminance values",
            w.degenerate_triangles, w.nan_illuminance, w.inf_illuminance, w.negative_illuminance
        );
        for line in w.lines() {
            let _ = writeln!(s, "  {line}");
        }
        f.write_str(s.trim_end())
    }
}
