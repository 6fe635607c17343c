//! lumatlas: bakes the per-vertex illuminance of lighting-simulation glTF scenes into texture
//! atlases on a coarse mesh, written as VRML97 and glTF.
//!
//! The pipeline, one module per stage (see `DEVELOPERS.md` for the method), run by [`bake`];
//! [`bake_dir::bake_to_dir`] is the whole job of `lumatlas bake` (a scene file into a folder):
//! - [`scene`]: the glTF reader and the scene model every stage reads;
//! - [`charts`] (stage 1), [`tonemap`] (the global operator), [`chart_texture`] (stage 2),
//!   [`compress`] (stage 3: error curves, or the paper's halving), [`allocate`], [`group`] and
//!   [`layout`] (stage 4), [`mask`], [`pack`], [`raster`] and [`fit`] (stage 5); [`output`] and
//!   [`simplify`] build the written mesh, [`metrics`] measures the error on it;
//! - shared by the stages: [`frame`] (a chart's texel frame), [`search`] (the one bisection),
//!   [`shading`] (the quantity at a surface point), [`mipmap`] (prefiltered base colour);
//! - [`settings`]: one `Settings`, a part per stage; [`report`]: the `report.json` of a bake and
//!   the stage bookkeeping ([`report::Recorder`]); [`write`](mod@write): the VRML97, glTF and HTML writers;
//! - [`inspect`]: statistics of a loaded scene;
//! - [`sample`]: deterministic lit sample scenes with the character of simulation output.
#![forbid(unsafe_code)]

pub mod allocate;
pub mod atlas_mips;
pub mod bake_dir;
pub mod chart_texture;
pub mod charts;
pub mod compress;
pub mod error;
pub mod fit;
pub mod frame;
pub mod gpu_texture;
pub mod group;
pub mod inspect;
pub mod layout;
pub mod mask;
pub mod memory;
pub mod metrics;
pub mod mipmap;
pub mod outdir;
pub mod output;
pub mod pack;
pub mod raster;
pub mod report;
#[cfg(feature = "sample")]
pub mod sample;
pub mod scene;
pub mod search;
pub mod settings;
pub mod shading;
pub mod simplify;
mod surface_index;
pub mod tonemap;
pub mod view;
pub mod write;
pub mod xatlas_charts;

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use rayon::prelude::*;

pub use error::{BakeError, ErrorKind, LoadError, SampleError};
pub use scene::Scene;
pub use settings::Settings;

/// Index into [`Baked::layout`]'s atlases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct AtlasId(pub u32);

/// What the stages produced (the atlas images themselves went to the sink, one at a time).
pub struct Baked {
    pub charts: Vec<charts::Chart>,
    pub tonemap: tonemap::ToneMap,
    /// Stage-2 resolution per chart (same order as `charts`).
    pub resolutions: Vec<frame::TexelFrame>,
    pub caps: chart_texture::CapReport,
    /// Stage-4 size per chart, before the layout's common scale (same order as `charts`).
    pub sizes: Vec<layout::ChartSize>,
    /// How the error-driven allocation went (absent for the paper's rule).
    pub allocation: Option<AllocationReport>,
    /// What the closed loop did (absent for the paper's rule).
    pub closed_loop: Option<ClosedLoopReport>,
    /// Stages 4–5: where every chart went.
    pub layout: layout::Layout,
    /// The mesh the VRML and unlit glTF writers write (parts split by double-sidedness),
    /// simplified; the error was measured on it.
    pub mesh: output::OutputMesh,
    /// How the simplification kept its bound.
    pub simplification: SimplifyReport,
    /// Per atlas: covered texels over all texels.
    pub useful: Vec<f64>,
    /// The padding the layout used, texels.
    pub layout_padding: u32,
    /// The measured error of the atlases as written.
    pub error: metrics::ErrorReport,
    /// Wall-clock seconds per stage.
    pub timings_s: BTreeMap<String, f64>,
    /// Peak resident memory per stage, bytes ("load": everything before the bake).
    pub peak_rss_bytes: BTreeMap<String, u64>,
}

/// One baked atlas, as the sink receives it.
pub struct BakedAtlas<'a> {
    /// The linear quantity.
    pub image: &'a raster::AtlasImage,
    /// The tone-mapped 8-bit sRGB image its PNG holds (and the error was measured on).
    pub display: &'a image::RgbImage,
    pub tonemap: &'a tonemap::ToneMap,
    /// Its KTX2 file, for `--texture-format ktx2-*` (the chart-aware mip chain, encoded).
    pub ktx2: Option<&'a [u8]>,
}

/// Hears about a bake as it goes.
pub trait Observer: Sync {
    /// One line per finished stage.
    fn stage(&self, _line: &str) {}
    /// A long stage starts (`"charts"`, `"chart textures"`, `"bake"`) with `total` of `unit`
    /// (`"triangles grown"`, `"charts"`; `"%"`, of 100, where only a percentage is known) to do.
    fn begin(&self, _stage: &str, _total: u64, _unit: &str) {}
    /// `n` more units of the stage begun last are done (called from any thread).
    fn advance(&self, _n: u64) {}
    /// One more unit is done.
    fn step(&self) {
        self.advance(1);
    }
    /// A warning about the input (degenerate triangles, NaN, …), one line.
    fn warning(&self, _warning: &str) {}
}

/// `n` and the noun in its number: "1 atlas", "2 atlases" (the stage lines', the errors' and
/// the command line's summary).
pub fn count(n: impl Into<u64>, one: &str, many: &str) -> String {
    let n = n.into();
    format!("{n} {}", if n == 1 { one } else { many })
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

/// Runs the method on a loaded scene. Each baked atlas goes to `sink` as soon as it is done,
/// in atlas order, so at most two atlases are held at a time (one being written while the next
/// is baked, on another thread).
pub fn bake(
    scene: &Scene,
    settings: &Settings,
    observer: &dyn Observer,
    sink: &mut (dyn FnMut(AtlasId, &BakedAtlas) -> Result<(), BakeError> + Send),
) -> Result<Baked, BakeError> {
    if settings.output.texture_format.codec().is_some()
        && settings.output.gltf_mode != settings::GltfMode::Unlit
    {
        return Err(BakeError::Settings(
            "KTX2 atlases are for the unlit glTF mode: a lightmap's shared-exponent texels do \
             not survive block compression"
                .into(),
        ));
    }
    let mut record = report::Recorder::start();
    // The mip-safe layout's gutters: every stage sees the padding the layout uses.
    let settings = &Settings {
        atlas: settings.atlas.mip_safe(),
        ..settings.clone()
    };

    // Stage 1 - charts.
    let (charts, s) = record.stage("charts", || {
        charts::build(scene, &settings.charts, observer)
    });
    observer.stage(&format!(
        "charts: {} from {} ({s:.2} s)",
        count(charts.len() as u64, "chart", "charts"),
        count(scene.triangles.len() as u64, "triangle", "triangles")
    ));

    // The global tone map, before any texel is computed.
    let (tonemap, s) = record.stage("tonemap", || {
        tonemap::compute(scene, settings.texture.quantity, &settings.tonemap)
    });
    observer.stage(&format!(
        "tonemap: {:?} {:?}, white {:.4} ({s:.2} s)",
        tonemap.operator, tonemap.quantity, tonemap.white
    ));

    // Stages 2 and 3 - chart textures and what halving them costs (they interleave, chart by
    // chart, so their times are shares of one wall time).
    let start = Instant::now();
    let (frames, caps) = chart_texture::resolutions(
        scene,
        &charts,
        &settings.texture,
        settings.allocation.finest_texel_m,
        settings.atlas.atlas_size,
        settings.atlas.atlases,
    );
    layout::check_minimum(&frames, &settings.atlas, settings.compress.min_size)?;
    let measured = measure_charts(
        scene,
        charts,
        (frames, caps),
        start,
        &tonemap,
        settings,
        observer,
    );
    record.time("chart_textures", measured.seconds.0);
    record.time("compress", measured.seconds.1);
    record.peak("chart_textures_and_compress");
    let charts = measured.charts;

    // Stages 4 and 5, closed by the meter.
    let cx = Context {
        scene,
        settings,
        tonemap: &tonemap,
        observer,
    };
    let (pass, closed_loop) = closed_loop(
        &cx,
        (&charts, &measured.frames, measured.stage3),
        sink,
        &mut record,
    )?;
    observer.stage(&pass.error.line());

    Ok(Baked {
        charts,
        tonemap,
        resolutions: measured.frames,
        caps: measured.caps,
        sizes: pass.sizes,
        allocation: pass.allocation,
        closed_loop,
        layout: pass.layout,
        mesh: pass.mesh,
        simplification: pass.simplification,
        useful: pass.useful,
        error: pass.error,
        layout_padding: settings.atlas.padding,
        timings_s: record.timings_s,
        peak_rss_bytes: record.peak_rss_bytes,
    })
}

/// What every stage after the tone map reads.
struct Context<'a> {
    scene: &'a Scene,
    settings: &'a Settings,
    tonemap: &'a tonemap::ToneMap,
    observer: &'a dyn Observer,
}

/// Where the baked atlases go.
type Sink<'a> = dyn FnMut(AtlasId, &BakedAtlas) -> Result<(), BakeError> + Send + 'a;

/// Stages 4 and 5, closed by the meter: sizes, packing, the atlases baked and measured; then
/// the charts whose measured error is far over what their curves predicted are re-allocated
/// with the measured value and everything from stage 4 runs again, [`CLOSED_LOOP_ROUNDS`]
/// times at most. Returns the pass written and what the loop did (with the error allocation).
fn closed_loop(
    cx: &Context,
    (charts, frames, mut stage3): (&[charts::Chart], &[frame::TexelFrame], Vec<Stage3>),
    sink: &mut Sink,
    record: &mut report::Recorder,
) -> Result<(Pass, Option<ClosedLoopReport>), BakeError> {
    let mut pass = pack_and_bake(cx, (charts, frames, &stage3), sink, record)?;
    let mut closed_loop = pass
        .allocation
        .as_ref()
        .map(|_| ClosedLoopReport::first(&pass.error));
    // The best measured bake so far but the last: its PSNR, its index, its stage-3 curves.
    let mut best: Option<(f64, usize, Vec<Stage3>)> = None;
    while let Some(report) = closed_loop.as_mut() {
        if report.rounds >= CLOSED_LOOP_ROUNDS {
            break;
        }
        let predicted = &pass
            .allocation
            .as_ref()
            .expect("curves, so an allocation")
            .predicted_mse;
        let under = allocate::underpredicted(predicted, &pass.error.charts);
        if under.is_empty() {
            break;
        }
        let mut corrected = stage3.clone();
        for u in &under {
            if let Stage3::Curves(curves, _) = &mut corrected[u.chart as usize] {
                *curves = curves.corrected(u.predicted, u.measured, u.max);
            }
        }
        let binding = pass.allocation.as_ref().is_some_and(|a| a.lambda > 0.0);
        if !worth_rebaking(charts, frames, (&stage3, &corrected), binding, cx.settings) {
            break;
        }
        cx.observer.stage(&format!(
            "closed loop: {} measured over {}× their prediction (+{} levels²), re-allocated",
            count(under.len() as u64, "chart", "charts"),
            allocate::CLOSED_LOOP_FACTOR,
            allocate::CLOSED_LOOP_ROUNDING
        ));
        report.reallocate(&under);
        if best
            .as_ref()
            .is_none_or(|(psnr, ..)| pass.error.psnr > *psnr)
        {
            let index = report.psnr_db.len() - 1;
            best = Some((
                pass.error.psnr,
                index,
                std::mem::replace(&mut stage3, corrected),
            ));
        } else {
            stage3 = corrected;
        }
        pass = pack_and_bake(cx, (charts, frames, &stage3), sink, record)?;
        report.measured(&pass.error);
    }
    // A re-allocation that measured worse than an earlier bake (the extra error was not the
    // texels': the probes' sampling noise, or what no resolution shows) gives way to it: the
    // earlier bake is baked again (the stages are deterministic) and written.
    if let (Some(report), Some((psnr, index, earlier))) = (closed_loop.as_mut(), best) {
        if psnr > pass.error.psnr {
            pass = pack_and_bake(cx, (charts, frames, &earlier), sink, record)?;
            report.kept = index;
        }
    }
    if let Some(report) = &closed_loop {
        if report.rounds > 0 {
            cx.observer.stage(&report.line());
        }
    }
    Ok((pass, closed_loop))
}

/// Re-allocations the closed loop runs at most.
pub const CLOSED_LOOP_ROUNDS: u32 = 2;

/// Where the budget binds, the closed loop bakes again only if the corrected curves predict
/// the re-allocation to take at least this share off the scene's squared error (0.04 dB).
pub const CLOSED_LOOP_MIN_GAIN: f64 = 0.01;

/// Whether the allocation of the `corrected` curves is worth baking instead of that of
/// `stage3`'s: it changes some size, and either the budget did not bind the bake measured
/// (`binding` false, λ = 0: the charts re-allocated were judged good enough and are not, and
/// the threshold rule owes them their texels), or the corrected curves predict it to take [`CLOSED_LOOP_MIN_GAIN`] of the error
/// off (the gallery at 1 × 2048²: 2 charts re-allocated, 45.72 → 45.71 dB, and a third bake
/// to write the first again).
fn worth_rebaking(
    charts: &[charts::Chart],
    frames: &[frame::TexelFrame],
    (stage3, corrected): (&[Stage3], &[Stage3]),
    binding: bool,
    settings: &Settings,
) -> bool {
    let budget = allocation_budget(settings);
    let (sizes, report) = chart_sizes(charts, frames, corrected, &budget);
    let (before, earlier) = chart_sizes(charts, frames, stage3, &budget);
    let (Some(report), Some(earlier)) = (report, earlier) else {
        return false;
    };
    if sizes == before {
        return false;
    }
    if !binding {
        return true;
    }
    // Both allocations' error under the corrected curves, m² · levels².
    let error = |levels: &[[f64; 2]]| -> f64 {
        (corrected.iter().zip(levels).zip(charts))
            .map(|((s, &[kx, ky]), chart)| match s {
                Stage3::Curves(curves, _) => chart.area * curves.mse(kx, ky),
                Stage3::Paper(_) => 0.0,
            })
            .sum()
    };
    let (was, will) = (error(&earlier.levels), error(&report.levels));
    was - will >= CLOSED_LOOP_MIN_GAIN * was
}

/// Stages 4 and 5 once: what one allocation bakes to.
struct Pass {
    sizes: Vec<layout::ChartSize>,
    allocation: Option<AllocationReport>,
    layout: layout::Layout,
    mesh: output::OutputMesh,
    simplification: SimplifyReport,
    useful: Vec<f64>,
    error: metrics::ErrorReport,
}

/// Stage 4 (sizes, grouping, packing) and stage 5 (every atlas baked, written to `sink` and
/// measured) for the charts' stage-3 results.
fn pack_and_bake(
    cx: &Context,
    (charts, frames, stage3): (&[charts::Chart], &[frame::TexelFrame], &[Stage3]),
    sink: &mut Sink,
    record: &mut report::Recorder,
) -> Result<Pass, BakeError> {
    let Context {
        scene,
        settings,
        tonemap,
        observer,
    } = *cx;
    // Stage 4 - every chart's resolution, then grouping by bisection, fitting, packing.
    let (stage4, s) = record.stage("group_and_pack", || {
        size_and_pack(scene, charts, frames, stage3, settings)
    });
    let (sizes, allocation, layout) = stage4?;
    observer.stage(&format!(
        "group and pack: {}, common scale {:.3}{} ({s:.2} s)",
        count(layout.atlases.len() as u64, "atlas", "atlases"),
        layout.scale_factor,
        allocation
            .as_ref()
            .map(|a| {
                let refined = count(a.refined_charts as u64, "chart", "charts");
                format!(", λ {:.3e}, {refined} refined", a.lambda)
            })
            .unwrap_or_default()
    ));
    // Stage 5 - bake each atlas from the source data, one at a time; the error's lookups follow
    // each atlas (their time is the error's, not the bake's).
    let what = settings.texture.quantity;
    let padding = settings.atlas.padding;
    let mipmaps = match what {
        shading::Quantity::Luminance => mipmap::Mipmaps::new(scene),
        shading::Quantity::Illuminance => mipmap::Mipmaps::none(),
    };
    let fit = |i: usize, progress: &(dyn Fn() + Sync)| {
        let fitted = raster::fit_atlas(
            scene,
            charts,
            &layout.atlases[i],
            raster::fit_padding(padding),
            settings.texture.jitter,
            what,
            &mipmaps,
            tonemap,
            progress,
        );
        (i, fitted)
    };
    // The output mesh the VRML and unlit glTF writers write, simplified, and the error's probes
    // on it, are built on one thread while the atlases are fitted on the others: simplification
    // is one thread's work (8 s on the 3M cabin) and only the error's lookups need it. Atlases
    // finished before it is ready keep their 8-bit display image (3 bytes a texel) until it is,
    // and are measured in atlas order either way, so the error does not depend on the timing.
    let start = Instant::now();
    let built: Mutex<Option<(metrics::ErrorMeter, Duration)>> = Mutex::new(None);
    let mut lookups = Duration::ZERO;
    // With each display image, the transcoded levels of its KTX2 file (if one is written).
    type Shown = (u32, image::RgbImage, Option<Vec<image::RgbImage>>);
    let mut waiting: Vec<Shown> = Vec::new();
    let mut measure = |shown: Shown| {
        let mut built = built.lock().expect("no panic holds the meter");
        let looking = Instant::now();
        match built.as_mut() {
            Some((meter, _)) => {
                for (j, d, t) in waiting.drain(..).chain([shown]) {
                    meter.atlas(j, &d, t.as_deref());
                }
            }
            None => waiting.push(shown),
        }
        lookups += looking.elapsed();
    };
    let mut useful = Vec::with_capacity(layout.atlases.len());
    // KTX2 encoding (the chart-aware chain, the encoder, the transcode back) has its own time.
    let mut encoding = Duration::ZERO;
    observer.begin(
        "bake",
        layout.atlases.iter().map(|a| a.charts.len() as u64).sum(),
        "charts",
    );
    let mut finish = |(i, fitted): (usize, raster::FittedAtlas)| {
        let image = raster::assemble(
            &layout.atlases[i],
            fitted,
            (padding, settings.atlas.block()),
        );
        useful.push(image.useful());
        let display = raster::display_rgb8(&image, tonemap);
        let encoding_start = Instant::now();
        let ktx2 = (settings.output.texture_format.codec())
            .map(|codec| gpu_texture::encode(&image, &display, tonemap, codec))
            .transpose()
            .map_err(|message| BakeError::Ktx2 {
                atlas: i as u32,
                message,
            })?;
        encoding += encoding_start.elapsed();
        let atlas = BakedAtlas {
            image: &image,
            display: &display,
            tonemap,
            ktx2: ktx2.as_ref().map(|k| k.file.as_slice()),
        };
        sink(AtlasId(i as u32), &atlas)?;
        drop(image);
        measure((i as u32, display, ktx2.map(|k| k.transcoded)));
        Ok::<(), BakeError>(())
    };
    // Plain threads, not rayon::join, for the work beside the fits: measured on the 3M cabin, a
    // rayon worker that had run the output mesh (or an atlas's finishing) never took part in
    // the fits' parallel loops after it, which then ran on one core (106-125 % CPU for most
    // atlases). Outside the pool, the fits keep both of its workers.
    let ((mesh, full, simplification, mesh_s), baked) = std::thread::scope(|threads| {
        let meshing = threads.spawn(|| {
            let start = Instant::now();
            let (mesh, full, simplification, meter, placing) =
                output_mesh(scene, charts, &layout, settings, tonemap);
            let s = (start.elapsed() - placing).as_secs_f64();
            record.time("output_mesh", s);
            *built.lock().expect("no panic holds the meter") = Some((meter, placing));
            (mesh, full, simplification, s)
        });
        // A pipeline two atlases deep: atlas i is assembled, written and measured on its own
        // thread (mostly serial: dilation, PNG encoding) while the charts of atlas i + 1 are
        // fitted by the pool. One atlas at a time would leave a core idle in every serial step.
        let mut pipeline = || {
            let mut pending = (!layout.atlases.is_empty()).then(|| fit(0, &|| observer.step()));
            for i in 1..=layout.atlases.len() {
                let (finished, fitted) = std::thread::scope(|step| {
                    let finishing = step.spawn(|| pending.take().map(&mut finish));
                    let fitted = (i < layout.atlases.len()).then(|| fit(i, &|| observer.step()));
                    let finished = finishing
                        .join()
                        .unwrap_or_else(|p| std::panic::resume_unwind(p));
                    (finished, fitted)
                });
                finished.transpose()?;
                pending = fitted;
            }
            Ok::<(), BakeError>(())
        };
        let baked = pipeline();
        let mesh = meshing
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        (mesh, baked)
    });
    baked?;
    let (mut meter, placing) = built
        .into_inner()
        .expect("no panic holds the meter")
        .expect("the meter is built once the join ends");
    // What finished before the meter was ready is measured now.
    let looking = Instant::now();
    for (i, display, transcoded) in waiting.drain(..) {
        meter.atlas(i, &display, transcoded.as_deref());
    }
    lookups += looking.elapsed();
    // The stages that ran beside the fits keep their own times, so the times still add up to
    // the whole run's.
    let beside = Duration::from_secs_f64(mesh_s) + placing;
    let s = (start.elapsed().saturating_sub(lookups + beside + encoding)).as_secs_f64();
    record.time("bake", s);
    if settings.output.texture_format.codec().is_some() {
        record.time("ktx2", encoding.as_secs_f64());
    }
    record.peak("bake");
    observer.stage(&format!(
        "output mesh: {} triangles, simplified from {full}, {:.2} mm off the input at most \
         ({}, {} kept unsimplified; {mesh_s:.2} s)",
        mesh.triangle_count(),
        1000.0 * simplification.measured_max_m,
        count(simplification.passes, "pass", "passes"),
        count(simplification.charts_kept as u64, "chart", "charts"),
    ));
    observer.stage(&format!(
        "bake: {} written ({s:.2} s)",
        count(layout.atlases.len() as u64, "atlas", "atlases")
    ));
    let finishing = Instant::now();
    let error = meter.finish(scene, charts);
    // The error's time also holds placing its points and the lookups done atlas by atlas.
    record.time(
        "error",
        (finishing.elapsed() + placing + lookups).as_secs_f64(),
    );
    record.peak("error");

    Ok(Pass {
        sizes,
        allocation,
        layout,
        mesh,
        simplification,
        useful,
        error,
    })
}

/// Simplifications tried before the output mesh is written unsimplified.
const SIMPLIFY_PASSES: u32 = 6;

/// How the output mesh kept `--simplify-error` (report.json key `simplification`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SimplifyReport {
    /// `--simplify-error`, metres.
    pub max_error_m: f64,
    /// The largest distance measured from the written mesh to its charts' input surface,
    /// metres (the error's probes: a sampled one-sided Hausdorff distance); at most
    /// `max_error_m`.
    pub measured_max_m: f64,
    /// Simplifications run (the last, if the others missed the bound, with none).
    pub passes: u32,
    /// Charts kept unsimplified because a simplification took them past the bound.
    pub charts_kept: usize,
    /// Per chart (by id), kept unsimplified.
    #[serde(skip)]
    pub kept: Vec<bool>,
}

/// The output mesh the VRML and unlit glTF writers write, simplified within `--simplify-error`
/// as measured, with the error's meter on it. meshoptimizer's error limit bounds its own
/// metric, not the distance: the gallery's curved charts came out 3.2 mm off at 1 mm, and
/// 2.9 mm off at a limit of 1 nm, so a smaller limit does not help. The written mesh's distance
/// from its charts' input is measured at the meter's probes; the charts found past the bound
/// keep their triangles (and every vertex at one of their points, so borders stay closed; a
/// box around each triangle found too far instead of its whole chart did not converge in six
/// passes: locked vertices move the collapses next door) and
/// the mesh is simplified again from the full one, [`SIMPLIFY_PASSES`] passes at most, the last
/// with no simplification (the gallery: 142 charts kept after the first pass, 163 after the
/// fourth, whose mesh keeps the bound: 170,512 triangles at 0.97 mm against 65,766 at 3.2 mm). Returns the mesh, its triangles before simplification, the report, the meter and the
/// time the kept meter took.
fn output_mesh(
    scene: &Scene,
    charts: &[charts::Chart],
    layout: &layout::Layout,
    settings: &Settings,
    tonemap: &tonemap::ToneMap,
) -> (
    output::OutputMesh,
    usize,
    SimplifyReport,
    metrics::ErrorMeter,
    Duration,
) {
    let padding = settings.atlas.padding;
    let bound = settings.simplify.max_error_m;
    let what = settings.texture.quantity;
    let mut kept = vec![false; charts.len()];
    let mut passes = 0;
    let index = surface_index::SurfaceIndex::new(scene);
    loop {
        let asked = if passes < SIMPLIFY_PASSES { bound } else { 0.0 };
        let mut mesh = output::build(scene, charts, layout, padding, output::Split::DoubleSided);
        let full = mesh.triangle_count();
        simplify::simplify(&mut mesh, asked, Some((charts, layout, padding)), &kept);
        passes += 1;
        let placing = Instant::now();
        let meter = metrics::ErrorMeter::new(
            (scene, &index),
            charts,
            &mesh,
            (layout, padding),
            tonemap,
            what,
        );
        let measured = meter.surface_distance_max_m();
        // Within the bound and in front of its own charts, or unsimplified (the input's own
        // triangles: nothing to improve).
        let off: Vec<u32> = meter.charts_off(bound).collect();
        if off.is_empty() || asked == 0.0 {
            let report = SimplifyReport {
                max_error_m: bound,
                measured_max_m: measured,
                passes,
                charts_kept: kept.iter().filter(|&&k| k).count(),
                kept,
            };
            return (mesh, full, report, meter, placing.elapsed());
        }
        for c in off {
            kept[c as usize] = true;
        }
    }
}

/// The error-driven allocation in a bake (report.json key `allocation`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AllocationReport {
    /// The multiplier λ, m² · levels² per texel (0: every chart good enough within budget).
    pub lambda: f64,
    /// Texels charged to charts, padding included.
    pub texels: u64,
    /// The budget λ was bisected against, texels.
    pub budget_texels: u64,
    /// Charts finer than their stage-2 texture on some axis.
    pub refined_charts: usize,
    /// Charts halved on one axis more than on the other.
    pub anisotropic_charts: usize,
    /// Per chart, the mean squared displayed error its curves predict at the size chosen,
    /// display levels² per channel (not in report.json).
    #[serde(skip)]
    pub predicted_mse: Vec<f64>,
    /// Per chart, the halvings chosen along u and v (negative: refinements).
    #[serde(skip)]
    pub levels: Vec<[f64; 2]>,
}

/// What the closed loop did (report.json key `closed_loop`): the charts whose measured error
/// was far over their curves' prediction re-allocated with the measured value and the atlases
/// baked again, at most [`CLOSED_LOOP_ROUNDS`] times, the best measured bake written.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ClosedLoopReport {
    /// Re-allocations run (0: every chart measured within
    /// [`allocate::CLOSED_LOOP_FACTOR`] × its prediction + [`allocate::CLOSED_LOOP_ROUNDING`]
    /// levels²).
    pub rounds: u32,
    /// Charts re-allocated, each counted once.
    pub charts_reallocated: usize,
    /// PSNR of the first bake, then of each re-bake, dB.
    pub psnr_db: Vec<f64>,
    /// p99.9 of the same bakes, display levels.
    pub p999: Vec<f64>,
    /// The bake written (an index into `psnr_db`).
    pub kept: usize,
    #[serde(skip)]
    reallocated: std::collections::BTreeSet<u32>,
}

impl ClosedLoopReport {
    fn first(error: &metrics::ErrorReport) -> ClosedLoopReport {
        ClosedLoopReport {
            psnr_db: vec![error.psnr],
            p999: vec![error.p999],
            ..ClosedLoopReport::default()
        }
    }

    fn reallocate(&mut self, charts: &[allocate::Underpredicted]) {
        self.rounds += 1;
        self.reallocated.extend(charts.iter().map(|u| u.chart));
        self.charts_reallocated = self.reallocated.len();
    }

    fn measured(&mut self, error: &metrics::ErrorReport) {
        self.psnr_db.push(error.psnr);
        self.p999.push(error.p999);
        self.kept = self.psnr_db.len() - 1;
    }

    /// The terminal line.
    fn line(&self) -> String {
        format!("closed loop: {}", self.summary())
    }

    /// What it did, in a line (report.html's).
    pub fn summary(&self) -> String {
        let list = |v: &[f64]| {
            (v.iter().map(|x| format!("{x:.1}")))
                .collect::<Vec<_>>()
                .join(" → ")
        };
        format!(
            "{}, {} re-allocated; PSNR {} dB, p99.9 {} levels; bake {} of {} kept",
            count(self.rounds, "round", "rounds"),
            count(self.charts_reallocated as u64, "chart", "charts"),
            list(&self.psnr_db),
            list(&self.p999),
            self.kept + 1,
            self.psnr_db.len()
        )
    }
}

/// What stage 3 leaves of a chart.
#[derive(Clone)]
enum Stage3 {
    /// The paper's rule: the size it halved to.
    Paper(compress::Compressed),
    /// Error curves, and the finest texel the chart may be refined to, metres.
    Curves(compress::ErrorCurves, f64),
}

/// One chart (or tile) after stages 2 and 3, with the time each took.
struct Measured {
    chart: charts::Chart,
    frame: frame::TexelFrame,
    stage3: Stage3,
    render: Duration,
    compress: Duration,
}

struct MeasuredCharts {
    charts: Vec<charts::Chart>,
    frames: Vec<frame::TexelFrame>,
    caps: chart_texture::CapReport,
    stage3: Vec<Stage3>,
    /// Wall seconds of stage 2 and of stage 3.
    seconds: (f64, f64),
}

/// The budget and rules of the error-driven allocation.
fn allocation_budget(settings: &Settings) -> allocate::Budget {
    let a = &settings.atlas;
    allocate::Budget {
        texels: (a.atlases as f64
            * a.atlas_size as f64
            * a.atlas_size as f64
            * match a.packer {
                settings::Packer::Shape | settings::Packer::Xatlas => layout::SHAPE_PACKING_DENSITY,
                settings::Packer::Rect => layout::PACKING_DENSITY,
            }) as u64,
        max_side: a.max_chart_side(),
        padding: a.padding,
        min_size: settings.compress.min_size,
        threshold: settings.compress.threshold,
        charge_coverage: a.packer != settings::Packer::Rect,
    }
}

/// Packings the budget's return may try after the first.
const REPACKS: u32 = 5;

/// Stage 4: every chart's size, then grouping and packing; with the error allocation, the
/// texels a binding budget's packing left free given back. The allocation targets
/// [`allocation_budget`]'s texels before packing knows what the shapes need; where λ > 0 (the
/// charts wanted more) and everything packed at full size, the target is raised by what the
/// atlases left free and packed again, bisected over at most [`REPACKS`] packings, and the
/// packing of the largest target that still fits N atlases without a common scale is kept
/// (room at 2 × 512²: the second atlas was 0.72 efficient).
fn size_and_pack(
    scene: &Scene,
    charts: &[charts::Chart],
    frames: &[frame::TexelFrame],
    stage3: &[Stage3],
    settings: &Settings,
) -> Result<
    (
        Vec<layout::ChartSize>,
        Option<AllocationReport>,
        layout::Layout,
    ),
    BakeError,
> {
    let shapes = |i: usize, frame: &frame::TexelFrame| mask::chart_mask(scene, &charts[i], frame);
    let triangles =
        |i: usize, frame: &frame::TexelFrame| mask::chart_triangles(scene, &charts[i], frame);
    let packer = settings.atlas.packer;
    let shapes = (packer != settings::Packer::Rect).then_some(&shapes as layout::Shapes);
    let triangles = (packer == settings::Packer::Xatlas).then_some(&triangles as layout::Triangles);
    let min_size = settings.compress.min_size;
    let budget = allocation_budget(settings);
    let (sizes, allocation) = chart_sizes(charts, frames, stage3, &budget);
    let layout = layout::layout(&sizes, &settings.atlas, min_size, shapes, triangles)?;
    let first = (sizes, allocation, layout);
    let binding = first.1.as_ref().is_some_and(|a| a.lambda > 0.0);
    if !binding || first.2.scale_factor < 1.0 {
        return Ok(first);
    }
    // Step 1 - the target the free texels suggest: the budget times what N atlases hold over
    // what the packing used of them (padded rectangles), or, where shapes interlocked past
    // their rectangles (curved charts), the whole of the N atlases.
    let a = &settings.atlas;
    let capacity = a.atlases as f64 * a.atlas_size as f64 * a.atlas_size as f64;
    let used: f64 = (first.2.atlases.iter())
        .map(|atlas| atlas.efficiency(a.padding) * (atlas.width as f64 * atlas.height as f64))
        .sum::<f64>()
        .min(budget.texels as f64);
    let fits = |t: f64| {
        let raised = allocate::Budget {
            texels: t as u64,
            ..budget
        };
        let (sizes, allocation) = chart_sizes(charts, frames, stage3, &raised);
        let layout =
            layout::layout_at_full_size(&sizes, &settings.atlas, min_size, shapes, triangles)?;
        Some((sizes, allocation, layout))
    };
    // At least the N atlases' capacity: `used` is at most the budget, a share of it.
    let hi = budget.texels as f64 * capacity / used.max(1.0);
    if let Some(all) = fits(hi) {
        return Ok(all);
    }
    // Step 2 - between the budget (packed) and that target (not), the largest that packs.
    let found = search::bisect(
        hi,
        (budget.texels as f64, first),
        search::Split::Linear,
        REPACKS - 1,
        search::relative(0.01),
        fits,
    );
    Ok(found.value)
}

/// Stage 4's first step: each chart's size, by the paper's rule or by the error allocation.
fn chart_sizes(
    charts: &[charts::Chart],
    frames: &[frame::TexelFrame],
    stage3: &[Stage3],
    budget: &allocate::Budget,
) -> (Vec<layout::ChartSize>, Option<AllocationReport>) {
    let candidates: Option<Vec<allocate::Candidate>> = stage3
        .iter()
        .zip(frames)
        .zip(charts)
        .map(|((s, frame), chart)| match s {
            Stage3::Curves(curves, finest_m) => Some(allocate::Candidate {
                frame: *frame,
                curves,
                area: chart.area,
                finest_m: *finest_m,
            }),
            Stage3::Paper(_) => None,
        })
        .collect();
    let Some(candidates) = candidates else {
        let sizes = charts
            .iter()
            .zip(frames)
            .zip(stage3)
            .map(|((chart, frame), s)| {
                let Stage3::Paper(c) = s else {
                    unreachable!("one method per bake")
                };
                layout::ChartSize {
                    width: c.width,
                    height: c.height,
                    texel: frame.texel * (1u64 << c.halvings) as f64,
                    area: chart.area,
                }
            })
            .collect();
        return (sizes, None);
    };
    let allocation = allocate::allocate(&candidates, budget);
    let report = AllocationReport {
        lambda: allocation.lambda,
        texels: allocation.cost as u64,
        budget_texels: budget.texels,
        refined_charts: allocation
            .levels
            .iter()
            .filter(|l| l.kx < 0.0 || l.ky < 0.0)
            .count(),
        anisotropic_charts: allocation.levels.iter().filter(|l| l.kx != l.ky).count(),
        predicted_mse: (allocation.levels.iter().zip(&candidates))
            .map(|(l, c)| c.curves.mse(l.kx, l.ky))
            .collect(),
        levels: allocation.levels.iter().map(|l| [l.kx, l.ky]).collect(),
    };
    (allocation.sizes(&candidates), Some(report))
}

/// Stages 2 and 3, chart by chart in parallel, at the stage-2 `frames` (found since `start`):
/// only the charts in flight hold a full-resolution texture; each leaves only its size or its
/// error curves behind. Tiles become charts of their own (renumbered).
fn measure_charts(
    scene: &Scene,
    charts: Vec<charts::Chart>,
    (frames, caps): (Vec<frame::TexelFrame>, chart_texture::CapReport),
    start: Instant,
    tonemap: &tonemap::ToneMap,
    settings: &Settings,
    observer: &dyn Observer,
) -> MeasuredCharts {
    observer.begin("chart textures", charts.len() as u64, "charts");
    let measured: Vec<Measured> = charts
        .par_iter()
        .zip(&frames)
        .flat_map_iter(|(chart, frame)| {
            let measured = textures(scene, chart, frame, tonemap, settings);
            observer.step();
            measured
        })
        .collect();
    // The two stages interleave; their wall time is shared in proportion to their work.
    let wall = start.elapsed().as_secs_f64();
    let render_cpu: f64 = measured.iter().map(|m| m.render.as_secs_f64()).sum();
    let compress_cpu: f64 = measured.iter().map(|m| m.compress.as_secs_f64()).sum();
    let share = render_cpu / (render_cpu + compress_cpu).max(1e-12);
    let mut out = MeasuredCharts {
        charts: Vec::new(),
        frames: Vec::new(),
        caps,
        stage3: Vec::new(),
        seconds: (wall * share, wall * (1.0 - share)),
    };
    for (i, m) in measured.into_iter().enumerate() {
        out.charts.push(charts::Chart {
            id: charts::ChartId(i as u32),
            ..m.chart
        });
        out.frames.push(m.frame);
        out.stage3.push(m.stage3);
    }
    let full: u64 = out.frames.iter().map(|r| r.texels()).sum();
    let tiles = out.charts.iter().filter(|c| c.tile.is_some()).count();
    observer.stage(&format!(
        "chart textures: {full} texels at full resolution; {} cut into {} ({:.2} s)",
        count(charts::tiled_count(&out.charts) as u64, "chart", "charts"),
        count(tiles as u64, "tile", "tiles"),
        wall * share
    ));
    let compressed: Vec<u64> = out
        .stage3
        .iter()
        .filter_map(|s| match s {
            Stage3::Paper(c) => Some(c.width as u64 * c.height as u64),
            Stage3::Curves(..) => None,
        })
        .collect();
    if compressed.len() == out.stage3.len() {
        let small: u64 = compressed.iter().sum();
        observer.stage(&format!(
            "compress: {small} texels ({:.1}× smaller, {:.2} s)",
            full as f64 / small.max(1) as f64,
            wall * (1.0 - share)
        ));
    } else {
        observer.stage(&format!(
            "compress: error curves of {} charts ({:.2} s)",
            out.stage3.len(),
            wall * (1.0 - share)
        ));
    }
    out
}

/// Stages 2 and 3 for one chart. A chart wider than an atlas (less padding) is measured whole
/// when its texture fits one atlas of texels, and kept if stage 3 brings it within an atlas
/// side (the paper's halving, or a level within an atlas side whose error bound is under the
/// threshold); otherwise it is cut into tiles, each measured on its own.
fn textures(
    scene: &Scene,
    chart: &charts::Chart,
    frame: &frame::TexelFrame,
    tonemap: &tonemap::ToneMap,
    settings: &Settings,
) -> Vec<Measured> {
    let max_side = settings.atlas.max_chart_side();
    let atlas_texels = settings.atlas.atlas_size as u64 * settings.atlas.atlas_size as u64;
    let budget = allocation_budget(settings);
    // A textured chart may be refined to half its base colour texture's texel, whatever
    // --finest-texel says (which bounds untextured charts): the reference (and a viewer of the
    // input) reconstructs the texture bilinearly, and twice its density follows that
    // reconstruction (room at the default budget: 51.0 dB at the texture's own density,
    // 55.4 dB at half of it, the same at a quarter with one more atlas); a 1 mm finest texel
    // held a 1.6 mm albedo's charts at 1.1 mm. No finer than stage 2's density floor, so a
    // texture repeated thousands of times a metre asks nothing absurd.
    let finest_m = {
        let texture = match settings.texture.quantity {
            shading::Quantity::Luminance => chart_texture::texture_texel(scene, chart),
            shading::Quantity::Illuminance => None,
        };
        let finest = settings.allocation.finest_texel_m;
        match texture {
            Some(t) => (0.5 * t).max(chart_texture::DENSITY_FLOOR * finest),
            None => finest,
        }
    };
    let measure = |chart: charts::Chart, frame: frame::TexelFrame| {
        let t0 = Instant::now();
        let texture = chart_texture::render(scene, &chart, &frame, tonemap, &settings.texture);
        let t1 = Instant::now();
        let stage3 = match settings.allocation.method {
            settings::AllocationMethod::Paper => {
                Stage3::Paper(compress::measure(&texture, &settings.compress))
            }
            settings::AllocationMethod::Error => {
                Stage3::Curves(compress::curves(&texture), finest_m)
            }
        };
        Measured {
            chart,
            frame,
            stage3,
            render: t1 - t0,
            compress: t1.elapsed(),
        }
    };
    let fits = |m: &Measured| match &m.stage3 {
        Stage3::Paper(c) => c.width <= max_side && c.height <= max_side,
        Stage3::Curves(curves, finest_m) => allocate::levels(
            &allocate::Candidate {
                frame: m.frame,
                curves,
                area: m.chart.area,
                finest_m: *finest_m,
            },
            &budget,
        )
        .iter()
        .any(|l| l.max_error < budget.threshold as f64),
    };
    if frame.width <= max_side && frame.height <= max_side {
        return vec![measure(chart.clone(), *frame)];
    }
    if frame.texels() <= atlas_texels {
        let whole = measure(chart.clone(), *frame);
        if fits(&whole) {
            return vec![whole];
        }
    }
    // Stage-2 frames are square: one texel size cuts the tiles.
    charts::tile(scene, chart, frame.texel.x, max_side)
        .into_iter()
        .map(|tile| {
            let r = frame.for_chart(&tile);
            measure(tile, r)
        })
        .collect()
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
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        assert_eq!(baked.charts.len(), 1);
        assert_eq!(baked.charts[0].tile, None);
        let r = baked.resolutions[0];
        assert_eq!((r.width.max(r.height), r.width.min(r.height)), (3000, 50));
        // Constant: each axis falls on its own to the minimum side, 16 × 16 (the paper's
        // unlit charts), the long side 3000 → 16 and the short one 50 → 16.
        let c = baked.sizes[0];
        assert_eq!((c.width, c.height), (16, 16));
        let a = baked.allocation.unwrap();
        assert_eq!((a.lambda, a.anisotropic_charts), (0.0, 1));
        // The paper's rule halves both sides together: it stops when the short side would.
        let mut paper = settings();
        paper.allocation.method = settings::AllocationMethod::Paper;
        let baked = bake(&scene, &paper, &Quiet, &mut |_, _| Ok(())).unwrap();
        let c = baked.sizes[0];
        assert_eq!((c.width.max(c.height), c.width.min(c.height)), (1500, 25));
    }

    #[test]
    fn a_long_chart_that_cannot_compress_is_tiled() {
        // Vertices every 2 cm alternating dark and bright: 1 cm texels alternate 250 and 750 lux.
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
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

    /// A 1 × 1 m quad facing +Y with illuminance `light(x)` at its corners (x = 0 or 1).
    pub(crate) fn quad(light: impl Fn(f64) -> f32) -> Scene {
        let p = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, -1.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        let e: Vec<Vec3> = p.iter().map(|q| Vec3::splat(light(q.x))).collect();
        Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &e)
    }

    /// `samples/room.glb`, loaded with the default options.
    pub(crate) fn room() -> Scene {
        crate::scene::load(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/samples/room.glb")),
            &Default::default(),
        )
        .unwrap()
    }

    fn bake_images(scene: &Scene, settings: &Settings) -> (Baked, Vec<raster::AtlasImage>) {
        let mut images = Vec::new();
        let baked = bake(scene, settings, &Quiet, &mut |_, atlas| {
            let image = atlas.image;
            images.push(raster::AtlasImage {
                width: image.width,
                height: image.height,
                linear: image.linear.clone(),
                covered: image.covered.clone(),
                chart: image.chart.clone(),
            });
            Ok(())
        })
        .unwrap();
        (baked, images)
    }

    #[test]
    fn a_constant_chart_bakes_to_its_value_in_every_texel_and_its_gutter() {
        let (baked, images) = bake_images(&quad(|_| 400.0), &settings());
        assert_eq!(images.len(), 1);
        let atlas = &baked.layout.atlases[0];
        assert_eq!(atlas.charts.len(), 1);
        assert!(images[0].covered.iter().any(|&c| c));
        // Covered texels, the gutter and every unused texel: exactly 400 lux.
        assert!(images[0].linear.iter().all(|v| *v == Vec3::splat(400.0)));
    }

    #[test]
    fn a_linear_ramp_is_reproduced_within_half_a_level_at_texel_centres() {
        // From 100 lux: the texels are fitted for the bilinear lookup in display values, so at
        // sRGB's steep, curved start (0 to 25 levels across the first texel of a ramp from 0)
        // a texel's value is not its centre's; from 100 lux the curve is straight to 0.03 level
        // over a texel. (raster's tests check lookups anywhere in a chart.)
        let mut s = settings();
        s.compress.threshold = 0.01; // keep the full resolution
        let scene = quad(|x| (100.0 + 900.0 * x) as f32);
        let (baked, images) = bake_images(&scene, &s);
        let (atlas, image) = (&baked.layout.atlases[0], &images[0]);
        let placed = &atlas.charts[0];
        let chart = &baked.charts[placed.chart];
        let pad = baked.layout_padding;
        let mut checked = 0;
        for y in 1..placed.height - 1 {
            for x in 1..placed.width - 1 {
                // The plane point at the texel's centre, and the exact value there.
                let plane = placed
                    .frame()
                    .plane_of(chart, glam::DVec2::new(x as f64, y as f64) + 0.5);
                let world = chart.projection.origin
                    + chart.projection.u * plane.x
                    + chart.projection.v * plane.y;
                let exact = baked.tonemap.display(Vec3::splat(
                    (100.0 + 900.0 * (world.x + scene.origin.x)) as f32,
                ));
                let (col, row) = if placed.placement.rotated {
                    (placed.placement.x + pad + y, placed.placement.y + pad + x)
                } else {
                    (placed.placement.x + pad + x, placed.placement.y + pad + y)
                };
                let written = baked
                    .tonemap
                    .display(image.linear[(row * image.width + col) as usize])
                    .round();
                assert!(
                    (written.x - exact.x).abs() <= 0.5 + 1e-3,
                    "texel ({x}, {y}): {} vs {}",
                    written.x,
                    exact.x
                );
                checked += 1;
            }
        }
        // A ramp is what a bilinear lookup reproduces at any resolution, so the allocation may
        // coarsen it; it must still leave enough texels for the check to mean something.
        assert!(placed.width >= 16 && placed.height >= 16, "{checked}");
    }

    #[test]
    fn atlas_uvs_lie_inside_their_charts_rectangle_less_the_padding() {
        let scene = room();
        for packer in [
            settings::Packer::Shape,
            settings::Packer::Rect,
            settings::Packer::Xatlas,
        ] {
            let mut s = Settings::default();
            s.atlas.atlases = 2;
            s.atlas.atlas_size = 512;
            s.atlas.packer = packer;
            uvs_inside_rectangles(&scene, &s);
        }
    }

    #[test]
    fn xatlas_charts_and_packer_bake_the_room_about_as_well_as_ours() {
        let scene = room();
        let mut s = Settings::default();
        s.atlas.atlases = 1;
        s.atlas.atlas_size = 1024;
        let ours = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        s.charts.method = charts::ChartMethod::Xatlas;
        s.atlas.packer = settings::Packer::Xatlas;
        let theirs = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        assert!(theirs.charts.iter().all(|c| c.uvs.is_some()));
        assert_eq!(theirs.layout.atlases.len(), 1);
        // Every triangle in one xatlas chart (a tile may share a border triangle with the
        // next tile of its chart).
        let mut owner = vec![None; scene.triangles.len()];
        for c in &theirs.charts {
            for &t in &c.triangles {
                assert!(
                    owner[t as usize].is_none_or(|o| o == c.source),
                    "triangle {t}"
                );
                owner[t as usize] = Some(c.source);
            }
        }
        assert!(owner.iter().all(|o| o.is_some()));
        // The dilated coverage masks, as placed, do not overlap.
        let atlas = &theirs.layout.atlases[0];
        let masks: Vec<mask::Mask> = atlas
            .charts
            .iter()
            .map(|p| mask::chart_mask(&scene, &theirs.charts[p.chart], &p.frame()).dilate(2))
            .collect();
        let placed: Vec<(usize, pack::Placement)> =
            atlas.charts.iter().map(|p| (0, p.placement)).collect();
        assert!(pack::fits_without_overlap(&masks, &placed, 1, 1024));
        // The measured error is close to ours (planar charts, shape packer).
        let (a, b) = (ours.error.psnr, theirs.error.psnr);
        assert!(b > a - 1.5, "xatlas {b:.2} dB against ours {a:.2} dB");
    }

    fn uvs_inside_rectangles(scene: &Scene, s: &Settings) {
        let baked = bake(scene, s, &Quiet, &mut |_, _| Ok(())).unwrap();
        assert!(baked.layout.atlases.len() <= 2);
        let pad = baked.layout_padding as f64;
        for atlas in &baked.layout.atlases {
            assert!(atlas.width <= 512 && atlas.height <= 512);
            // MaxRects fills padded rectangles densely; masks interlock instead.
            if s.atlas.packer == settings::Packer::Rect {
                assert!(
                    atlas.efficiency(baked.layout_padding) >= 0.85,
                    "{}",
                    atlas.efficiency(baked.layout_padding)
                );
            }
            for placed in &atlas.charts {
                let chart = &baked.charts[placed.chart];
                if chart.tile.is_some() {
                    continue; // border-crossing triangles are clipped by the writers
                }
                let (w, h) = if placed.placement.rotated {
                    (placed.height, placed.width)
                } else {
                    (placed.width, placed.height)
                };
                let (x0, y0) = (
                    placed.placement.x as f64 + pad,
                    placed.placement.y as f64 + pad,
                );
                for &t in &chart.triangles {
                    for v in scene.triangles[t as usize].vertices {
                        let plane = chart
                            .projection
                            .plane(scene.vertices.position[v as usize].as_dvec3());
                        let uv = raster::atlas_uv(
                            placed,
                            chart,
                            baked.layout_padding,
                            (atlas.width, atlas.height),
                            plane,
                        );
                        let (col, row) = (
                            uv.x as f64 * atlas.width as f64,
                            uv.y as f64 * atlas.height as f64,
                        );
                        assert!(
                            col >= x0 - 1e-3 && col <= x0 + w as f64 + 1e-3,
                            "column {col} outside [{x0}, {}]",
                            x0 + w as f64
                        );
                        assert!(
                            row >= y0 - 1e-3 && row <= y0 + h as f64 + 1e-3,
                            "row {row} outside [{y0}, {}]",
                            y0 + h as f64
                        );
                    }
                }
            }
        }
    }

    /// A 10 × 10 m floor at 100 lux and, standing on it, a 1 cm × 3 m strip facing +Z at
    /// 1000 lux: one 128² atlas for both.
    #[test]
    fn a_thin_strip_keeps_its_light() {
        let p = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(10.0, 0.0, -10.0),
            DVec3::new(0.0, 0.0, -10.0),
            DVec3::new(2.0, 0.0, -5.0),
            DVec3::new(5.0, 0.0, -5.0),
            DVec3::new(5.0, 0.01, -5.0),
            DVec3::new(2.0, 0.01, -5.0),
        ];
        let e = [100.0, 100.0, 100.0, 100.0, 1000.0, 1000.0, 1000.0, 1000.0].map(Vec3::splat);
        let scene = Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]], &e);
        let mut s = settings();
        s.atlas.atlases = 1;
        s.atlas.atlas_size = 128;
        let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        // The strip is a chart of its own, placed, and no measured point — the strip's ~300
        // of a million included — is more than 10 levels off (it was 103 levels RMSE when a
        // chart thinner than a texel got no covered texel).
        let strip = baked
            .charts
            .iter()
            .position(|c| (c.area - 0.03).abs() < 1e-6)
            .unwrap();
        assert!(baked
            .layout
            .atlases
            .iter()
            .any(|a| a.charts.iter().any(|p| p.chart == strip)));
        assert!(baked.error.max <= 10.0, "{:?}", baked.error);
    }

    /// A 3 × 3 m floor at 100 lux and, 1 m above it, a lamp housing's inner face as issue 21
    /// found it: 8 cm across, 1.4 m long, vertices every 5 mm across, and a ridge along its
    /// centre line, 20,000 lux there, 630 lux 15 mm off and 60 lux 20 mm off (white is
    /// 1,000 lux: the display falls from 255 to 70 levels within 7 mm on each side).
    fn lamp_housing() -> Scene {
        let mut p = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(3.0, 0.0, 0.0),
            DVec3::new(3.0, 0.0, -3.0),
            DVec3::new(0.0, 0.0, -3.0),
        ];
        let mut e = vec![Vec3::splat(100.0); 4];
        let mut t = vec![[0, 1, 2], [0, 2, 3]];
        let (columns, rows) = (15u32, 17u32);
        for i in 0..columns {
            for j in 0..rows {
                let z = 0.005 * j as f64;
                p.push(DVec3::new(0.8 + 0.1 * i as f64, 1.0, -1.0 - z));
                let u = (z - 0.04) / 0.008;
                e.push(Vec3::splat(20.0 + 20_000.0 * (-u * u).exp() as f32));
            }
        }
        t.extend(grid_triangles(4, columns, rows));
        Scene::from_triangles(&p, &t, &e)
    }

    /// The two triangles of every cell of a grid of `columns` × `rows` vertices, numbered
    /// from `base` column by column.
    fn grid_triangles(base: u32, columns: u32, rows: u32) -> impl Iterator<Item = [u32; 3]> {
        let at = move |i: u32, j: u32| base + i * rows + j;
        (0..columns - 1).flat_map(move |i| {
            (0..rows - 1).flat_map(move |j| {
                [
                    [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                    [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
                ]
            })
        })
    }

    #[test]
    fn a_sharp_ridge_across_a_thin_chart_is_resolved() {
        let scene = lamp_housing();
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        let strip = baked
            .charts
            .iter()
            .position(|c| (c.area - 0.08 * 1.4).abs() < 1e-6)
            .unwrap();
        // At stage 2's 1 cm the face was 9 texels across: too few to halve down to 16, which
        // left its short axis unmeasured and taken for exact (9 texels across, RMSE 16
        // levels). Its mesh spacing, 5 mm across, now sets stage 2's texel (the unmeasured axis
        // itself: compress's a_thin_axis_is_measured_and_never_taken_for_exact).
        let r = baked.resolutions[strip];
        assert!(r.width.min(r.height) >= 16, "{r:?}");
        let size = baked.sizes[strip];
        let across = if r.width < r.height {
            size.width
        } else {
            size.height
        };
        let measured = baked.error.charts[strip];
        assert!(measured.points > 500, "{measured:?}");
        assert!(
            measured.mse.sqrt() < settings().compress.threshold as f64,
            "{across} texels across: {measured:?}"
        );
    }

    /// A 4 m × 0.3 m constant strip at 1 cm: 400 × 30 texels at stage 2.
    #[test]
    fn a_long_thin_constant_chart_halves_along_its_length() {
        let p = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, -0.3),
            DVec3::new(0.0, 0.0, -0.3),
        ];
        let scene = Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &[Vec3::splat(400.0); 4]);
        let mut s = settings();
        s.texture.texel_m = 0.01;
        let size = |method| {
            let mut s = s.clone();
            s.allocation.method = method;
            let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
            let (r, z) = (baked.resolutions[0], &baked.sizes[0]);
            let (long, short) = if r.width > r.height {
                (z.width, z.height)
            } else {
                (z.height, z.width)
            };
            assert_eq!(r.width.max(r.height), 400);
            (long, short)
        };
        // The paper's isotropic rule stops once the short side is at --min-size (30 -> 16);
        // the error curves halve the long axis on its own, down to the minimum.
        let (paper_long, _) = size(settings::AllocationMethod::Paper);
        assert!(paper_long >= 200, "{paper_long}");
        let (long, short) = size(settings::AllocationMethod::Error);
        assert_eq!(long, s.compress.min_size, "{long} x {short}");
        assert!(short >= s.compress.min_size && short <= 30);
    }

    #[test]
    fn a_binding_budget_is_used_in_every_atlas() {
        // Before the free texels went back to the allocation, the room at 2 × 512² filled its
        // first atlas to 0.996 and its second to 0.72 while λ > 0 (the charts wanted more).
        let scene = room();
        let mut s = Settings::default();
        s.atlas.atlases = 2;
        s.atlas.atlas_size = 512;
        let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        assert!(baked.allocation.unwrap().lambda > 0.0);
        assert_eq!(baked.layout.atlases.len(), 2);
        for atlas in &baked.layout.atlases {
            let e = atlas.efficiency(baked.layout_padding);
            assert!(e >= 0.85, "{e}");
        }
    }

    #[test]
    fn the_error_allocation_never_exceeds_n_atlases() {
        let scene = room();
        for (n, size) in [(1, 512), (3, 256), (2, 1024)] {
            let mut s = Settings::default();
            s.atlas.atlases = n;
            s.atlas.atlas_size = size;
            let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
            let a = baked.allocation.unwrap();
            assert!(a.lambda > 0.0 && a.texels <= a.budget_texels, "{a:?}");
            assert!(baked.layout.atlases.len() <= n as usize);
            assert!(baked
                .layout
                .atlases
                .iter()
                .all(|a| a.width <= size && a.height <= size));
        }
    }

    /// Two concentric cylinder sections of radius 0.5 m, 0.8 mm apart, 90° of arc by 1 m,
    /// meshed every 2° and 10 cm: the outer at 900 lux, the inner at 100.
    fn layered_shells() -> Scene {
        let (mut p, mut e, mut t) = (Vec::new(), Vec::new(), Vec::new());
        for (radius, lux) in [(0.5, 100.0), (0.5008, 900.0)] {
            let base = p.len() as u32;
            let (arcs, rows) = (46u32, 11u32);
            for i in 0..arcs {
                let a = (i as f64 * 2.0).to_radians();
                for j in 0..rows {
                    p.push(DVec3::new(
                        radius * a.cos(),
                        radius * a.sin(),
                        0.1 * j as f64,
                    ));
                    e.push(Vec3::splat(lux));
                }
            }
            t.extend(grid_triangles(base, arcs, rows));
        }
        Scene::from_triangles(&p, &t, &e)
    }

    #[test]
    fn simplification_keeps_its_bound_and_each_layer_in_front_of_itself() {
        // The shells are 0.8 mm apart: a chord of the outer one that sags 1 mm passes through
        // the inner one, and there the output would show 900 lux on the 100 lux shell.
        let scene = layered_shells();
        let shell_of = |t: u32| (t as usize) < scene.triangles.len() / 2;
        for bound in [0.001, 0.0005] {
            let mut s = settings();
            s.simplify.max_error_m = bound;
            let baked = bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
            let simplification = &baked.simplification;
            assert!(simplification.measured_max_m <= bound, "{simplification:?}");
            assert_eq!(
                baked.error.surface_distance_max_m, simplification.measured_max_m,
                "the report's distance is the one the bound was held to"
            );
            assert_eq!(
                baked.error.geometric.points, 0,
                "{:?}",
                baked.error.geometric
            );
            // Independently of the meter: at points across every output triangle, the nearest
            // input triangle facing the same way (a search of all of them) is on the shell
            // the output triangle's chart comes from.
            let mut points = 0;
            for part in &baked.mesh.parts {
                for (t, chart) in part.triangles.iter().zip(&part.triangle_charts) {
                    let [a, b, c] = t.map(|i| part.positions[i as usize].as_dvec3());
                    let facing = (b - a).cross(c - a).normalize();
                    let own = shell_of(baked.charts[chart.0 as usize].triangles[0]);
                    for w in [
                        [2.0, 2.0, 2.0],
                        [4.0, 1.0, 1.0],
                        [1.0, 4.0, 1.0],
                        [1.0, 1.0, 4.0],
                    ] {
                        let w = DVec3::from(w) / 6.0;
                        let p = a * w.x + b * w.y + c * w.z;
                        let nearest = surface_index::tests::brute(&scene, p, facing, f64::INFINITY)
                            .expect("a shell faces every output triangle");
                        assert_eq!(
                            shell_of(nearest.0),
                            own,
                            "at {p:?}, bound {bound}: {nearest:?}, {simplification:?}"
                        );
                        points += 1;
                    }
                }
            }
            assert!(points >= 4 * 20, "{points}");
            println!(
                "{bound}: {simplification:?} {} triangles",
                baked.mesh.triangle_count()
            );
        }
    }

    #[test]
    fn the_output_mesh_clips_tiles_and_keeps_the_surface() {
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        assert!(baked.charts.iter().all(|c| c.tile.is_some()));
        let split = output::Split::DoubleSided;
        let mesh = output::build(&scene, &baked.charts, &baked.layout, 2, split);
        let mut area = 0.0f64;
        for part in &mesh.parts {
            for t in &part.triangles {
                let [a, b, c] = t.map(|i| part.positions[i as usize].as_dvec3());
                let n = (b - a).cross(c - a);
                assert!(n.y > 0.0, "winding kept: {n:?} {a:?} {b:?} {c:?}");
                area += 0.5 * n.length();
            }
            assert!(part
                .uvs
                .iter()
                .all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)));
        }
        assert!((area - 15.0).abs() < 1e-3, "{area}");
    }

    #[test]
    fn tiled_charts_share_vertices_so_they_simplify() {
        let scene = strip(0.02, |i| if i % 2 == 0 { 0.0 } else { 1000.0 });
        let baked = bake(&scene, &settings(), &Quiet, &mut |_, _| Ok(())).unwrap();
        let split = output::Split::DoubleSided;
        let before = output::build(&scene, &baked.charts, &baked.layout, 2, split).triangle_count();
        let mesh = &baked.mesh; // simplified at the default 1 mm
        assert!(
            mesh.triangle_count() * 50 < before,
            "{} of {before}",
            mesh.triangle_count()
        );
        let area: f64 = mesh
            .parts
            .iter()
            .flat_map(|p| {
                p.triangles.iter().map(move |t| {
                    let [a, b, c] = t.map(|i| p.positions[i as usize].as_dvec3());
                    0.5 * (b - a).cross(c - a).length()
                })
            })
            .sum();
        assert!((area - 15.0).abs() < 1e-3, "{area}");
    }

    #[test]
    fn the_measured_error_is_rounding_for_a_constant_and_small_for_a_ramp() {
        let (baked, _) = bake_images(&quad(|_| 400.0), &settings());
        let e = &baked.error;
        assert!(e.samples > 190_000, "{}", e.samples);
        // Only the 8-bit rounding remains: at most half a level.
        assert!(e.max <= 0.5 + 1e-3 && e.rmse <= 0.5, "{e:?}");
        // A ramp away from black (where sRGB is steepest): compression keeps it within the
        // threshold and the bilinear lookup follows it.
        let (baked, _) = bake_images(&quad(|x| (200.0 + 800.0 * x) as f32), &settings());
        assert!(
            baked.error.psnr > 45.0 && baked.error.p999 < 4.0,
            "{:?}",
            baked.error
        );
    }
}
