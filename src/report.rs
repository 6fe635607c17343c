//! `report.json`: stable, machine-readable results of a bake. The key names are a contract
//! (README, "report.json"); later stages add keys, none is renamed.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::chart_texture::CapReport;
use crate::scene::Scene;
use crate::tonemap::ToneMap;
use crate::Baked;

/// One bucket of the chart size histogram.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct SizeBucket {
    pub max_side: u32,
    pub charts: usize,
}

/// The lightmap bake of `--gltf-mode lightmap`.
#[derive(Clone, Debug, Serialize)]
pub struct LightmapReport {
    pub files: Vec<String>,
    /// Illuminance of a texel value of 1 (255), lux (README, "Lightmap convention").
    pub scale_lux: f32,
    /// The `MOZ_lightmap` intensity written.
    pub intensity: f32,
    /// Triangles of the lightmapped glTF.
    pub triangles: usize,
    /// (width, height) per lightmap atlas.
    pub atlases: Vec<(u32, u32)>,
}

/// One atlas in the report.
#[derive(Clone, Debug, Serialize)]
pub struct AtlasReport {
    pub file: String,
    pub width: u32,
    pub height: u32,
    pub charts: usize,
    /// Texels of the padded chart rectangles over the atlas's texels.
    pub efficiency: f64,
    /// Texels covered by chart triangles over the atlas's texels.
    pub useful: f64,
    /// Effective metres per texel: the area-weighted mean over the atlas's charts.
    pub texel_size_m: f64,
    /// The factor this atlas's textures were scaled by.
    pub scale: f64,
}

/// The report of one bake.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub input: String,
    pub triangles_in: usize,
    pub vertices_in: usize,
    /// Triangles of the written scenes.
    pub triangles_out: usize,
    /// Charts after tiling (a tile counts as a chart).
    pub charts: usize,
    /// Stage-1 charts too large for an atlas, cut into tiles.
    pub charts_tiled: usize,
    /// Texels of all chart textures at stage 2.
    pub texels_full: u64,
    /// Texels after stage 3 (the paper's rule) or after the allocation (the error rule), before
    /// any common scale.
    pub texels_compressed: u64,
    /// Present with the error-driven allocation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub allocation: Option<crate::AllocationReport>,
    /// Charts by the larger side of their compressed texture: each bucket counts sides in
    /// (max_side/2, max_side], max_side a power of two; the 16 bucket also counts anything smaller.
    pub chart_sizes: Vec<SizeBucket>,
    pub resolution_cap: CapReport,
    /// The common factor chart textures were scaled by to fit the budget (1: not scaled).
    pub scale_factor: f64,
    /// The group budget A the bisection settled on, texels.
    pub group_budget: u64,
    pub atlases: Vec<AtlasReport>,
    /// The measured error of the bake (see `metrics`).
    pub error: crate::metrics::ErrorReport,
    /// Present with `--gltf-mode lightmap`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lightmap: Option<LightmapReport>,
    pub tonemap: ToneMap,
    /// Recoverable oddities of the input, by kind (only non-zero counts).
    pub warnings: BTreeMap<String, usize>,
    /// Wall-clock seconds per stage.
    pub timings_s: BTreeMap<String, f64>,
    /// Peak resident memory of the process, bytes (Linux `VmHWM`; 0 where unknown): the largest
    /// of the stages'.
    pub peak_rss_bytes: u64,
    /// Peak resident memory per stage, bytes.
    pub peak_rss_bytes_by_stage: BTreeMap<String, u64>,
    /// Every file the bake wrote into the output folder, this report included, sorted: how a
    /// re-bake recognises the folder as an earlier bake's and replaces it as a whole.
    pub files: Vec<String>,
}

/// Builds the report of a bake; `files` names the atlas images, in atlas order.
pub fn build(
    input: &Path,
    scene: &Scene,
    baked: &Baked,
    files: &[String],
    mut timings_s: BTreeMap<String, f64>,
) -> Report {
    timings_s.extend(baked.timings_s.iter().map(|(k, v)| (k.clone(), *v)));
    let mut buckets: BTreeMap<u32, usize> = BTreeMap::new();
    for c in &baked.sizes {
        *buckets
            .entry(c.width.max(c.height).max(16).next_power_of_two())
            .or_insert(0) += 1;
    }
    let chart_sizes = buckets
        .into_iter()
        .map(|(max_side, charts)| SizeBucket { max_side, charts })
        .collect();
    let w = &scene.warnings;
    let warnings = [
        ("degenerate_triangles", w.degenerate_triangles),
        ("non_finite_positions", w.non_finite_positions),
        ("outlier_positions", w.outlier_positions),
        ("outlier_uvs", w.outlier_uvs),
        ("nan_illuminance", w.nan_illuminance),
        ("inf_illuminance", w.inf_illuminance),
        ("negative_illuminance", w.negative_illuminance),
        ("clamped_illuminance", w.clamped_illuminance),
        ("computed_normals", w.computed_normals),
        ("non_triangle_primitives", w.non_triangle_primitives),
        ("missing_illuminance_zeroed", w.missing_illuminance_zeroed),
        ("missing_illuminance_skipped", w.missing_illuminance_skipped),
    ]
    .into_iter()
    .filter(|(_, n)| *n > 0)
    .map(|(k, n)| (k.to_string(), n))
    .collect();
    Report {
        input: input.display().to_string(),
        triangles_in: scene.triangles.len(),
        vertices_in: scene.vertices.len(),
        triangles_out: 0,
        lightmap: None,
        error: baked.error.clone(),
        charts: baked.charts.len(),
        charts_tiled: crate::charts::tiled_count(&baked.charts),
        texels_full: baked.resolutions.iter().map(|r| r.texels()).sum(),
        texels_compressed: baked
            .sizes
            .iter()
            .map(|c| c.width as u64 * c.height as u64)
            .sum(),
        allocation: baked.allocation.clone(),
        chart_sizes,
        resolution_cap: baked.caps,
        scale_factor: baked.layout.scale_factor,
        group_budget: baked.layout.group_budget,
        atlases: baked
            .layout
            .atlases
            .iter()
            .zip(files)
            .zip(&baked.useful)
            .map(|((a, file), &useful)| {
                let area: f64 = a.charts.iter().map(|c| baked.charts[c.chart].area).sum();
                let texel: f64 = a
                    .charts
                    .iter()
                    .map(|c| baked.charts[c.chart].area * c.frame().mean_texel_m())
                    .sum();
                AtlasReport {
                    file: file.clone(),
                    width: a.width,
                    height: a.height,
                    charts: a.charts.len(),
                    efficiency: a.efficiency(baked.layout_padding),
                    useful,
                    texel_size_m: texel / area.max(f64::MIN_POSITIVE),
                    scale: a.scale,
                }
            })
            .collect(),
        tonemap: baked.tonemap,
        warnings,
        timings_s,
        peak_rss_bytes: baked
            .peak_rss_bytes
            .values()
            .copied()
            .chain([peak_rss_bytes()])
            .max()
            .unwrap_or(0),
        peak_rss_bytes_by_stage: baked.peak_rss_bytes.clone(),
        files: Vec::new(),
    }
}

/// The bookkeeping of a bake's stages: wall seconds per stage (report key `timings_s`) and the
/// kernel's high-water mark of resident memory while each ran (`peak_rss_bytes_by_stage`; the
/// mark is reset as each stage starts, so each figure is that stage's own peak).
pub struct Recorder {
    pub timings_s: BTreeMap<String, f64>,
    pub peak_rss_bytes: BTreeMap<String, u64>,
}

impl Recorder {
    /// Starts recording; what ran before (loading the scene) is the stage "load".
    pub fn start() -> Recorder {
        let mut r = Recorder {
            timings_s: BTreeMap::new(),
            peak_rss_bytes: BTreeMap::new(),
        };
        r.peak("load");
        r
    }

    /// Runs one stage, recording its wall time and peak memory as `name`; returns its result
    /// and its seconds.
    pub fn stage<T>(&mut self, name: &str, run: impl FnOnce() -> T) -> (T, f64) {
        let start = std::time::Instant::now();
        let out = run();
        let seconds = start.elapsed().as_secs_f64();
        self.time(name, seconds);
        self.peak(name);
        (out, seconds)
    }

    /// Records the seconds of a stage its caller timed (stages that interleave with others).
    pub fn time(&mut self, name: &str, seconds: f64) {
        self.timings_s.insert(name.to_string(), seconds);
    }

    /// Records the peak memory since the last mark as `name`, and resets the mark.
    pub fn peak(&mut self, name: &str) {
        self.peak_rss_bytes
            .insert(name.to_string(), peak_rss_bytes());
        reset_peak_rss();
    }
}

/// Resets the kernel's peak resident set size of this process (Linux `clear_refs` 5), so the next
/// [`peak_rss_bytes`] covers only what runs after; does nothing where that is unavailable.
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Peak resident set size since the start or the last [`reset_peak_rss`], from
/// `/proc/self/status`.
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// Writes `report.json` into `dir` atomically (a temporary name, then a rename).
pub fn write(dir: &Path, report: &Report) -> Result<(), crate::write::WriteError> {
    let text = serde_json::to_string_pretty(report)
        .map_err(|e| crate::write::WriteError::Encode(e.to_string()))?;
    crate::write::atomic_write(&dir.join("report.json"), |w| writeln!(w, "{text}"))
}
