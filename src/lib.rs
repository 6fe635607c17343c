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
    let measured: Vec<(compress::Compressed, Duration, Duration)> = charts
        .par_iter()
        .zip(&resolutions)
        .map(|(chart, resolution)| {
            let t0 = Instant::now();
            let texture =
                chart_texture::render(scene, chart, resolution, &tonemap, &settings.texture);
            let t1 = Instant::now();
            let compressed = compress::measure(&texture, &settings.compress);
            (compressed, t1 - t0, t1.elapsed())
        })
        .collect();
    // The two stages interleave; their wall time is shared in proportion to their work.
    let wall = start.elapsed().as_secs_f64();
    let render_cpu: f64 = measured.iter().map(|m| m.1.as_secs_f64()).sum();
    let compress_cpu: f64 = measured.iter().map(|m| m.2.as_secs_f64()).sum();
    let share = render_cpu / (render_cpu + compress_cpu).max(1e-12);
    timings_s.insert("chart_textures".to_string(), wall * share);
    timings_s.insert("compress".to_string(), wall * (1.0 - share));
    let compressed: Vec<compress::Compressed> = measured.into_iter().map(|m| m.0).collect();
    let full: u64 = resolutions.iter().map(|r| r.texels()).sum();
    log(&format!(
        "chart textures: {full} texels at full resolution ({:.2} s)",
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
