//! lumatlas: bakes the per-vertex illuminance of lighting-simulation glTF scenes into texture
//! atlases on a coarse mesh, written as VRML97 and glTF.
//!
//! The pipeline, one module per stage (see `DEVELOPERS.md` for the method):
//! - [`scene`]: the glTF reader and the scene model every stage reads;
//! - [`charts`] (stage 1), [`tonemap`] (the global operator), [`chart_texture`] (stage 2),
//!   [`compress`] (stage 3); [`shading`] computes the quantity at a surface point for them;
//! - [`report`]: the `report.json` of a bake;
//! - [`inspect`]: statistics of a loaded scene;
//! - [`sample`]: deterministic lit sample scenes with the character of simulation output.
#![forbid(unsafe_code)]

pub mod chart_texture;
pub mod charts;
pub mod compress;
pub mod error;
pub mod inspect;
pub mod report;
pub mod sample;
pub mod scene;
pub mod settings;
pub mod shading;
pub mod tonemap;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use rayon::prelude::*;

pub use error::{ErrorKind, LoadError, SampleError};
pub use scene::Scene;
pub use settings::Settings;

/// What the stages so far produced.
pub struct Baked {
    pub charts: Vec<charts::Chart>,
    pub tonemap: tonemap::ToneMap,
    /// Stage-2 resolution per chart (same order as `charts`).
    pub resolutions: Vec<chart_texture::Resolution>,
    pub caps: chart_texture::CapReport,
    /// Stage-3 size per chart.
    pub compressed: Vec<compress::Compressed>,
    /// Wall-clock seconds per stage.
    pub timings_s: BTreeMap<String, f64>,
}

/// One chart (or tile) after stages 2 and 3, with the time each took.
struct Measured {
    chart: charts::Chart,
    resolution: chart_texture::Resolution,
    compressed: compress::Compressed,
    render: Duration,
    compress: Duration,
}

/// Stages 2 and 3 for one chart. A chart wider than an atlas (less padding) is measured whole
/// when its texture fits one atlas of texels, and kept if compression brings it within an atlas
/// side; otherwise it is cut into tiles, each measured on its own.
fn textures(
    scene: &Scene,
    chart: &charts::Chart,
    resolution: &chart_texture::Resolution,
    tonemap: &tonemap::ToneMap,
    settings: &Settings,
) -> Vec<Measured> {
    let max_side = settings.atlas.max_chart_side();
    let atlas_texels = settings.atlas.atlas_size as u64 * settings.atlas.atlas_size as u64;
    let measure = |chart: charts::Chart, resolution: chart_texture::Resolution| {
        let t0 = Instant::now();
        let texture = chart_texture::render(scene, &chart, &resolution, tonemap, &settings.texture);
        let t1 = Instant::now();
        let compressed = compress::measure(&texture, &settings.compress);
        Measured {
            chart,
            resolution,
            compressed,
            render: t1 - t0,
            compress: t1.elapsed(),
        }
    };
    let fits = |w: u32, h: u32| w <= max_side && h <= max_side;
    if resolution.texels() <= atlas_texels {
        let whole = measure(chart.clone(), *resolution);
        if fits(whole.compressed.width, whole.compressed.height) {
            return vec![whole];
        }
    }
    charts::tile(scene, chart, resolution.texel_m, max_side)
        .into_iter()
        .map(|tile| {
            let r = resolution.for_chart(&tile);
            measure(tile, r)
        })
        .collect()
}

/// Runs the method on a loaded scene. `log` receives one line per finished stage.
pub fn bake(scene: &Scene, settings: &Settings, log: &(dyn Fn(&str) + Sync)) -> Baked {
    let mut timings_s = BTreeMap::new();
    let mut timed = |name: &str, start: Instant| {
        let seconds = start.elapsed().as_secs_f64();
        timings_s.insert(name.to_string(), seconds);
        seconds
    };

    // Stage 1 - charts.
    let start = Instant::now();
    let charts = charts::build(scene, &settings.charts);
    let s = timed("charts", start);
    log(&format!(
        "charts: {} charts from {} triangles ({s:.2} s)",
        charts.len(),
        scene.triangles.len()
    ));

    // The global tone map, before any texel is computed.
    let start = Instant::now();
    let tonemap = tonemap::compute(scene, settings.texture.quantity, &settings.tonemap);
    let s = timed("tonemap", start);
    log(&format!(
        "tonemap: {:?} {:?}, white {:.4} ({s:.2} s)",
        tonemap.operator, tonemap.quantity, tonemap.white
    ));

    // Stages 2 and 3 - chart textures and their compression, chart by chart in parallel: only
    // the charts in flight hold a full-resolution texture; each leaves only its size behind.
    let start = Instant::now();
    let (resolutions, caps) = chart_texture::resolutions(
        scene,
        &charts,
        &settings.texture,
        settings.atlas.atlas_size,
        settings.atlas.atlases,
    );
    let measured: Vec<Measured> = charts
        .par_iter()
        .zip(&resolutions)
        .flat_map_iter(|(chart, resolution)| textures(scene, chart, resolution, &tonemap, settings))
        .collect();
    // The two stages interleave; their wall time is shared in proportion to their work.
    let wall = start.elapsed().as_secs_f64();
    let render_cpu: f64 = measured.iter().map(|m| m.render.as_secs_f64()).sum();
    let compress_cpu: f64 = measured.iter().map(|m| m.compress.as_secs_f64()).sum();
    let share = render_cpu / (render_cpu + compress_cpu).max(1e-12);
    timings_s.insert("chart_textures".to_string(), wall * share);
    timings_s.insert("compress".to_string(), wall * (1.0 - share));
    let (mut charts, mut resolutions, mut compressed) = (Vec::new(), Vec::new(), Vec::new());
    for (i, m) in measured.into_iter().enumerate() {
        charts.push(charts::Chart {
            id: charts::ChartId(i as u32),
            ..m.chart
        });
        resolutions.push(m.resolution);
        compressed.push(m.compressed);
    }
    let full: u64 = resolutions.iter().map(|r| r.texels()).sum();
    let tiles = charts.iter().filter(|c| c.tile.is_some()).count();
    let mut sources: Vec<u32> = charts
        .iter()
        .filter(|c| c.tile.is_some())
        .map(|c| c.source.0)
        .collect();
    sources.dedup();
    let tiled = sources.len();
    log(&format!(
        "chart textures: {full} texels at full resolution; {tiled} charts cut into {tiles} tiles ({:.2} s)",
        wall * share
    ));
    let small: u64 = compressed
        .iter()
        .map(|c| c.width as u64 * c.height as u64)
        .sum();
    log(&format!(
        "compress: {small} texels ({:.1}× smaller, {:.2} s)",
        full as f64 / small.max(1) as f64,
        wall * (1.0 - share)
    ));

    Baked {
        charts,
        tonemap,
        resolutions,
        caps,
        compressed,
        timings_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec3, Vec3};

    /// A 30 m × 0.5 m strip along x, vertices every `step` metres, illuminance from `light`.
    fn strip(step: f64, light: impl Fn(usize) -> f32) -> Scene {
        let n = (30.0 / step).round() as usize;
        let mut positions = Vec::new();
        let mut illuminance = Vec::new();
        for i in 0..=n {
            for z in [0.0, -0.5] {
                positions.push(DVec3::new(i as f64 * step, 0.0, z));
                illuminance.push(Vec3::splat(light(i)));
            }
        }
        let triangles: Vec<[u32; 3]> = (0..n as u32)
            .flat_map(|i| [[2 * i, 2 * i + 2, 2 * i + 3], [2 * i, 2 * i + 3, 2 * i + 1]])
            .collect();
        Scene::from_triangles(&positions, &triangles, &illuminance)
    }

    fn settings() -> Settings {
        let mut s = Settings::default();
        s.tonemap.white = tonemap::White::Value(1000.0);
        s.texture.quantity = shading::Quantity::Illuminance;
        s
    }

    #[test]
    fn a_long_chart_that_compresses_into_an_atlas_stays_whole() {
        let scene = strip(1.0, |_| 300.0);
        let baked = bake(&scene, &settings(), &|_| {});
        assert_eq!(baked.charts.len(), 1);
        assert_eq!(baked.charts[0].tile, None);
        let r = baked.resolutions[0];
        assert_eq!((r.width.max(r.height), r.width.min(r.height)), (3000, 50));
        // Constant: halved while both sides stay at least 16.
        let c = baked.compressed[0];
        assert_eq!((c.width.max(c.height), c.width.min(c.height)), (1500, 25));
    }

    #[test]
    fn a_long_chart_that_cannot_compress_is_tiled() {
        // Vertices every 2 cm alternating dark and bright: 1 cm texels alternate 250 and 750 lux.
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &|_| {});
        assert_eq!(
            baked.charts.len(),
            2,
            "3000 texels in tiles of at most 2044"
        );
        for (c, r) in baked.charts.iter().zip(&baked.resolutions) {
            assert!(c.tile.is_some());
            assert!(r.width <= 2044 && r.height <= 2044);
        }
        let area: f64 = baked.charts.iter().map(|c| c.area).sum();
        assert!((area - 15.0).abs() < 1e-6, "{area}");
    }
}
