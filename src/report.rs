//! `report.json`: stable, machine-readable results of a bake. The key names are a contract
//! (README, "report.json"); later stages add keys, none is renamed.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::chart_texture::CapReport;
use crate::scene::Scene;
use crate::settings::LightmapEncoding;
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
    /// The 8-bit linear lightmap PNGs, one per atlas (`--hdr`'s `lightmap_NN.exr` are in the
    /// report's `files`).
    pub files: Vec<String>,
    /// "rgbe" or "linear" (`--lightmap-encoding`).
    pub encoding: LightmapEncoding,
    /// With "rgbe": the shared-exponent twins, one per atlas; else empty.
    pub rgbe_files: Vec<String>,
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
    /// What the closed loop did; present with the error-driven allocation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<crate::ClosedLoopReport>,
    /// How the output mesh kept `--simplify-error`: the bound, the distance measured.
    pub simplification: crate::SimplifyReport,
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
    /// The atlases' GPU memory, as RGBA8 and as shipped (`--texture-format`).
    pub gpu_memory: crate::gpu_texture::GpuMemory,
    /// Present with `--gltf-mode lightmap`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lightmap: Option<LightmapReport>,
    pub tonemap: ToneMap,
    /// Recoverable oddities of the input, by kind (only non-zero counts), and
    /// `ignored_extensions`, the names of the extensions the file uses that the bake ignores
    /// (when there are any).
    pub warnings: BTreeMap<String, serde_json::Value>,
    /// Wall-clock seconds per stage.
    pub timings_s: BTreeMap<String, f64>,
    /// Peak resident memory of the process, bytes (Linux `VmHWM`, never reset, so outside tools
    /// such as `time -v` see the same; 0 where unknown).
    pub peak_rss_bytes: u64,
    /// Peak resident memory per stage, bytes (see [`Recorder`]).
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
        ("illuminance_alpha_ignored", w.illuminance_alpha_ignored),
        ("non_triangle_primitives", w.non_triangle_primitives),
        ("missing_illuminance_zeroed", w.missing_illuminance_zeroed),
        ("missing_illuminance_skipped", w.missing_illuminance_skipped),
        ("missing_color_0_white", w.missing_color_white),
    ]
    .into_iter()
    .filter(|(_, n)| *n > 0)
    .map(|(k, n)| (k.to_string(), n.into()))
    .chain(w.simplified_after_lighting.map(|ratio| {
        let ratio = ratio as f64 / 100.0;
        ("simplified_after_lighting".to_string(), ratio.into())
    }))
    .chain((!w.ignored_extensions.is_empty()).then(|| {
        let names = w.ignored_extensions.clone();
        ("ignored_extensions".to_string(), names.into())
    }))
    .collect();
    Report {
        input: input.display().to_string(),
        triangles_in: scene.triangles.len(),
        vertices_in: scene.vertices.len(),
        triangles_out: 0,
        gpu_memory: crate::gpu_texture::GpuMemory::new(Default::default()),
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
        closed_loop: baked.closed_loop.clone(),
        simplification: baked.simplification.clone(),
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
/// peak resident memory while each ran (`peak_rss_bytes_by_stage`).
///
/// Memory is observed, never reset: writing the kernel's `clear_refs` to restart its high-water
/// mark per stage would also restart the mark outside tools read (GNU `time -v` reported 99 MB
/// for a room bake whose true peak was 181 MB). Instead a stage's peak is the kernel's
/// high-water mark (`VmHWM`) when the stage raised it, which is exact; otherwise the stage stayed
/// below an earlier stage's peak and its own is the largest resident set (`VmRSS`) a background
/// thread sampled every [`SAMPLE_INTERVAL`] while it ran.
pub struct Recorder {
    pub timings_s: BTreeMap<String, f64>,
    pub peak_rss_bytes: BTreeMap<String, u64>,
    /// `VmHWM` at the last mark.
    high_water: u64,
    sampler: Option<Sampler>,
}

/// How often the resident set is sampled while a bake runs: fine enough to see the buffers of
/// a stage that lasts a fraction of a second, rare enough to cost nothing measurable (reading
/// `/proc/self/status` takes some tens of microseconds).
pub const SAMPLE_INTERVAL: std::time::Duration = std::time::Duration::from_millis(5);

impl Recorder {
    /// Starts recording; what ran before (loading the scene) is the stage "load".
    pub fn start() -> Recorder {
        let mut r = Recorder {
            timings_s: BTreeMap::new(),
            peak_rss_bytes: BTreeMap::new(),
            high_water: 0,
            // Where the kernel does not tell the resident set there is nothing to sample.
            sampler: resident_bytes().map(Sampler::start),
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

    /// Records the seconds of a stage its caller timed (stages that interleave with others),
    /// added to its earlier runs' (the closed loop runs stages 4 and 5 again).
    pub fn time(&mut self, name: &str, seconds: f64) {
        *self.timings_s.entry(name.to_string()).or_default() += seconds;
    }

    /// Records the peak memory since the last mark as `name`, and starts the next stage's.
    pub fn peak(&mut self, name: &str) {
        let high_water = peak_rss_bytes();
        let now = resident_bytes().unwrap_or(0);
        let sampled = self.sampler.as_ref().map_or(0, |s| s.restart(now));
        let peak = if high_water > self.high_water {
            high_water
        } else {
            sampled.max(now)
        };
        self.high_water = high_water;
        let recorded = self.peak_rss_bytes.entry(name.to_string()).or_default();
        *recorded = (*recorded).max(peak);
    }
}

/// A thread sampling the resident set into a running maximum until it is dropped.
struct Sampler {
    max: std::sync::Arc<std::sync::atomic::AtomicU64>,
    /// Dropping it wakes the thread and ends it.
    stop: Option<std::sync::mpsc::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Sampler {
    fn start(now: u64) -> Sampler {
        use std::sync::atomic::{AtomicU64, Ordering};
        use std::sync::mpsc::RecvTimeoutError;
        let max = std::sync::Arc::new(AtomicU64::new(now));
        let (stop, stopped) = std::sync::mpsc::channel::<()>();
        let shared = max.clone();
        let thread = std::thread::Builder::new()
            .name("lumatlas-rss".to_string())
            .spawn(move || {
                while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(SAMPLE_INTERVAL) {
                    if let Some(bytes) = resident_bytes() {
                        shared.fetch_max(bytes, Ordering::Relaxed);
                    }
                }
            })
            .ok();
        Sampler {
            max,
            stop: Some(stop),
            thread,
        }
    }

    /// The largest sample since the last restart; the next maximum starts from `now`.
    fn restart(&self, now: u64) -> u64 {
        self.max.swap(now, std::sync::atomic::Ordering::Relaxed)
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The peak resident set size of this process since it started, from `/proc/self/status`
/// (`VmHWM`, what GNU `time -v` reports as its maximum; 0 where unknown).
pub fn peak_rss_bytes() -> u64 {
    status_bytes("VmHWM:").unwrap_or(0)
}

/// The resident set size of this process now (`VmRSS`), or `None` where unknown.
pub fn resident_bytes() -> Option<u64> {
    status_bytes("VmRSS:")
}

/// A `kB` field of `/proc/self/status`, in bytes.
fn status_bytes(key: &str) -> Option<u64> {
    std::fs::read_to_string("/proc/self/status")
        .ok()?
        .lines()
        .find(|l| l.starts_with(key))?
        .split_whitespace()
        .nth(1)?
        .parse::<u64>()
        .ok()
        .map(|kb| kb * 1024)
}

/// Writes `report.json` into `dir` atomically (a temporary name, then a rename).
pub fn write(dir: &Path, report: &Report) -> Result<(), crate::write::WriteError> {
    let text = serde_json::to_string_pretty(report)
        .map_err(|e| crate::write::WriteError::Encode(e.to_string()))?;
    crate::write::atomic_write(&dir.join("report.json"), |w| writeln!(w, "{text}"))
}
