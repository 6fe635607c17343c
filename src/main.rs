//! The `lumatlas` command line: turns arguments into `Settings` and calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use lumatlas::chart_texture::TextureSettings;
use lumatlas::charts::{ChartMethod, ChartSettings};
use lumatlas::compress::CompressSettings;
use lumatlas::error::ErrorKind;
use lumatlas::scene::{LoadOptions, MemoryLimit, MissingIlluminance};
use lumatlas::settings::SimplifySettings;
use lumatlas::settings::{AllocationMethod, AllocationSettings, AtlasSettings, Packer};
use lumatlas::settings::{
    GltfMode, LightmapEncoding, OutputSettings, PngCompression, TextureFormat,
};
use lumatlas::shading::Quantity;
use lumatlas::tonemap::{Operator, TonemapSettings, White};
use lumatlas::Settings;

#[derive(Parser)]
#[command(
    name = "lumatlas",
    version,
    about = "Bake lighting-simulation glTF scenes into texture atlases"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct InputArgs {
    /// Name of the per-vertex illuminance attribute (lux; COLOR_0 works too).
    #[arg(long, default_value = lumatlas::scene::read::DEFAULT_ATTRIBUTE)]
    attribute: String,
    /// What to do with a triangle primitive that lacks the attribute.
    #[arg(long, value_enum, default_value_t = MissingIlluminance::Error)]
    missing_illuminance: MissingIlluminance,
    /// Most triangles the scene may hold after instancing (checked before any geometry is read).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::scene::read::DEFAULT_MAX_TRIANGLES)]
    max_triangles: u64,
    /// Lux that an illuminance of 1.0 means where the data holds 0–1 of some unit: normalized
    /// UNSIGNED_BYTE / UNSIGNED_SHORT, and a COLOR_n attribute of any type (glTF bounds a FLOAT
    /// colour to 0–1); other FLOAT data is lux as it is.
    #[arg(long, allow_negative_numbers = true, default_value = "1", value_parser = parse_positive)]
    illuminance_scale: f32,
}

/// Options of the bake stages (defaults as in `Settings`).
#[derive(clap::Args)]
struct BakeArgs {
    /// Stage 1: who makes the charts: planar (ours, by normal angle, one plane each) or xatlas
    /// (xatlas's charts and per-chart parametrisation).
    #[arg(long, value_enum, default_value_t = ChartMethod::Planar)]
    charts: ChartMethod,
    /// Stage 1: largest angle between a triangle's normal and its chart's direction, degrees.
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::charts::DEFAULT_NORMAL_ANGLE_DEG)]
    normal_angle: f64,
    /// Stage 2: texel size, metres (never coarser than the base colour texture on a chart).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::chart_texture::DEFAULT_TEXEL_M)]
    texel: f64,
    /// Stage 2: stratified samples per texel.
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::chart_texture::DEFAULT_JITTER)]
    jitter: u32,
    /// Stage 2: what the textures hold.
    #[arg(long, value_enum, default_value_t = Quantity::Luminance)]
    quantity: Quantity,
    /// Tone-mapping operator.
    #[arg(long, value_enum, default_value_t = Operator::Linear)]
    tonemap: Operator,
    /// White point in the quantity's units (cd/m² or lux), or "auto" (99th percentile over area).
    #[arg(long, allow_negative_numbers = true, default_value = "auto", value_parser = parse_white)]
    white: White,
    /// Stage 3: "good enough", levels of 255: no chart is refined once its largest texel error
    /// is below this (the paper's rule: halve while every texel is within it of its 2×2 mean).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::compress::DEFAULT_THRESHOLD)]
    threshold: f32,
    /// How chart resolutions are chosen: error (per-chart error curves, one multiplier under
    /// the budget) or paper (isotropic 2×2 halving, then one common scale).
    #[arg(long, value_enum, default_value_t = AllocationMethod::Error)]
    allocation: AllocationMethod,
    /// The finest texel the error allocation may refine an untextured chart to, metres
    /// (textured charts: half their base colour texture's texel).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::settings::DEFAULT_FINEST_TEXEL_M)]
    finest_texel: f64,
    /// Stage 3: smallest chart texture side, texels.
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::compress::DEFAULT_MIN_SIZE)]
    min_size: u32,
    /// Most atlases the bake may use: a budget (a scene that needs fewer gets fewer).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::settings::DEFAULT_ATLASES)]
    atlases: u32,
    /// Largest atlas side, texels (a power of two).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::settings::DEFAULT_ATLAS_SIZE)]
    atlas_size: u32,
    /// How charts are placed in an atlas: shape (coverage masks interlocked), rect (MaxRects
    /// on padded rectangles) or xatlas (xatlas's packer on the charts' triangles).
    #[arg(long, value_enum, default_value_t = Packer::Shape)]
    packer: Packer,
    /// Gutter texels on each side of a chart in an atlas.
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::settings::DEFAULT_PADDING)]
    padding: u32,
    /// Mip levels that show no bleeding between charts: charts placed on a grid of 2^L
    /// texels with gutters of at least 2^L (the padding grows to it), so the box-filtered
    /// mipmaps viewers build average one chart per texel up to level L. Default: 3 (less in
    /// atlases under 256 texels: gutters of at most a 32nd of the side).
    #[arg(long, allow_negative_numbers = true)]
    mip_levels: Option<u32>,
    /// Also write atlas_NN.exr with the linear quantity (in lightmap mode also
    /// lightmap_NN.exr, illuminance in lux).
    #[arg(long)]
    hdr: bool,
    /// Write scene.glb instead of scene.gltf + scene.bin.
    #[arg(long)]
    glb: bool,
    /// Leave out report.html and its pictures (report_atlas_NN.png, report_error_NN.png).
    #[arg(long)]
    no_html: bool,
    /// glTF materials: unlit (the baked atlas shows as is) or lightmap (the input's materials
    /// and textures, times an illuminance atlas through MOZ_lightmap).
    #[arg(long, value_enum, default_value_t = GltfMode::Unlit)]
    gltf_mode: GltfMode,
    /// Lightmaps of --gltf-mode lightmap: rgbe (the 8-bit linear lightmap_NN.png every loader
    /// reads, and a shared-exponent twin lightmap_NN_rgbe.png, without banding, for loaders
    /// that know LUMATLAS_texture_rgbe) or linear (lightmap_NN.png alone; dim surfaces band).
    #[arg(long, value_enum, default_value_t = LightmapEncoding::Rgbe)]
    lightmap_encoding: LightmapEncoding,
    /// PNG compression of every image written: fast (PNG-tuned DEFLATE), default or best
    /// (zlib levels 6 and 9: up to a third smaller, 30 and 70 times slower to encode).
    #[arg(long, value_enum, default_value_t = PngCompression::Fast)]
    png_compression: PngCompression,
    /// The glTF's atlas textures: png, or also KTX2 (KHR_texture_basisu, the PNG kept as the
    /// fallback) with the chart-aware mip chain: ktx2-uastc (near-lossless) or ktx2-etc1s
    /// (smallest files). Both take a quarter of RGBA8's GPU memory. Unlit mode only.
    #[arg(long, value_enum, default_value_t = TextureFormat::Png)]
    texture_format: TextureFormat,
    /// Largest geometric deviation of the simplified output mesh, metres (0: no simplification).
    #[arg(long, allow_negative_numbers = true, default_value_t = lumatlas::settings::DEFAULT_SIMPLIFY_ERROR_M)]
    simplify_error: f64,
}

fn parse_white(s: &str) -> Result<White, String> {
    if s == "auto" {
        return Ok(White::Auto);
    }
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(White::Value(v)),
        _ => Err(format!("\"{s}\" is neither \"auto\" nor a positive number")),
    }
}

fn parse_positive(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("\"{s}\" is not a positive number")),
    }
}

fn check_range(what: &str, ok: bool, message: &str) -> Result<(), Failure> {
    if ok {
        Ok(())
    } else {
        Err(Failure::usage(format!("{what} {message}")))
    }
}

impl BakeArgs {
    fn settings(&self, input: LoadOptions) -> Result<Settings, Failure> {
        check_range(
            "--normal-angle",
            self.normal_angle > 0.0 && self.normal_angle < 90.0,
            "must be more than 0 and less than 90 degrees",
        )?;
        check_range(
            "--texel",
            self.texel > 0.0 && self.texel.is_finite(),
            "must be a positive number of metres",
        )?;
        check_range(
            "--jitter",
            (1..=256).contains(&self.jitter),
            "must be 1 to 256",
        )?;
        check_range("--threshold", self.threshold > 0.0, "must be positive")?;
        check_range(
            "--finest-texel",
            self.finest_texel > 0.0 && self.finest_texel.is_finite(),
            "must be a positive number of metres",
        )?;
        check_range(
            "--simplify-error",
            self.simplify_error >= 0.0 && self.simplify_error.is_finite(),
            "must be a non-negative number of metres",
        )?;
        check_range("--min-size", self.min_size >= 1, "must be at least 1")?;
        check_range(
            "--texture-format",
            self.texture_format == TextureFormat::Png || self.gltf_mode == GltfMode::Unlit,
            "ktx2-* is for --gltf-mode unlit: a lightmap's shared-exponent texels do not survive \
             block compression",
        )?;
        check_range("--atlases", self.atlases >= 1, "must be at least 1")?;
        check_range(
            "--atlas-size",
            self.atlas_size.is_power_of_two() && (16..=16384).contains(&self.atlas_size),
            "must be a power of two from 16 to 16384",
        )?;
        check_range(
            "--padding",
            4 * self.padding < self.atlas_size,
            "must leave at least half the atlas side for charts",
        )?;
        let mip_levels = match self.mip_levels {
            Some(levels) => {
                check_range(
                    "--mip-levels",
                    levels <= 15 && 4 * (1u64 << levels.min(15)) < self.atlas_size as u64,
                    "must leave at least half the atlas side for charts (gutters of 2^L texels)",
                )?;
                levels
            }
            None => AtlasSettings::default_mip_levels(self.atlas_size),
        };
        let mut input = input;
        if let Some(limit) = &mut input.memory {
            limit.reserved = lumatlas::memory::bake_bytes(self.atlases, self.atlas_size);
        }
        Ok(Settings {
            input,
            charts: ChartSettings {
                normal_angle_deg: self.normal_angle,
                method: self.charts,
            },
            tonemap: TonemapSettings {
                operator: self.tonemap,
                white: self.white,
            },
            texture: TextureSettings {
                texel_m: self.texel,
                jitter: self.jitter,
                quantity: self.quantity,
            },
            compress: CompressSettings {
                threshold: self.threshold,
                min_size: self.min_size,
            },
            allocation: AllocationSettings {
                method: self.allocation,
                finest_texel_m: self.finest_texel,
            },
            atlas: AtlasSettings {
                atlases: self.atlases,
                atlas_size: self.atlas_size,
                padding: self.padding,
                mip_levels,
                packer: self.packer,
            },
            simplify: SimplifySettings {
                max_error_m: self.simplify_error,
            },
            output: OutputSettings {
                hdr: self.hdr,
                glb: self.glb,
                gltf_mode: self.gltf_mode,
                lightmap_encoding: self.lightmap_encoding,
                png_compression: self.png_compression,
                texture_format: self.texture_format,
                no_html: self.no_html,
            },
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Bake a scene into texture atlases: atlas_NN.png, scene.wrl (VRML97), scene.gltf + .bin (or
    /// scene.glb) and report.json.
    Bake {
        /// Input .gltf or .glb file.
        input: PathBuf,
        /// Output folder (created if missing) for the atlases, scenes and report.json; replaced as
        /// a whole once the bake is written.
        #[arg(short, long)]
        output: PathBuf,
        /// Print a line per stage.
        #[arg(short, long, conflicts_with = "quiet")]
        verbose: bool,
        /// Print nothing but errors: no progress, warnings or summary.
        #[arg(short, long)]
        quiet: bool,
        /// Bake into a folder that holds files other than an earlier bake's: replace only
        /// lumatlas's outputs there and keep everything else.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        input_args: InputArgs,
        #[command(flatten)]
        bake_args: BakeArgs,
    },
    /// Serve a bake's folder on 127.0.0.1 and print the URL of its report.html (until Ctrl-C).
    View {
        /// A bake's output folder (it holds report.json).
        folder: PathBuf,
        /// Port to listen on (0: any free one).
        #[arg(long, default_value_t = 0)]
        port: u16,
    },
    /// Print what a scene holds: counts, materials, illuminance statistics, bounds, warnings.
    Inspect {
        /// Input .gltf or .glb file.
        input: PathBuf,
        #[command(flatten)]
        input_args: InputArgs,
    },
    /// Write a deterministic lit sample scene: GLB, or .gltf + .bin for a .gltf output.
    #[cfg(feature = "sample")]
    Sample {
        /// cornell, room, cabin, gallery or classroom.
        name: String,
        /// Output .glb file (or .gltf, with its buffer as NAME.bin beside it).
        #[arg(short, long)]
        output: PathBuf,
        /// Target triangle count (cabin only; default 1,000,000).
        #[arg(long, allow_negative_numbers = true)]
        triangles: Option<usize>,
    },
}

/// An error as the user sees it: one line (none for a closed pipe), and its exit code.
struct Failure {
    code: u8,
    message: String,
}

/// Exit code of a bad command line: an unknown option, a malformed value or one out of its
/// range (clap's and ours alike).
const USAGE: u8 = 2;

impl Failure {
    fn usage(message: String) -> Failure {
        Failure {
            code: USAGE,
            message,
        }
    }

    /// Standard output was closed early (`lumatlas inspect … | head -1`): stop quietly.
    fn closed_pipe() -> Failure {
        Failure {
            code: 0,
            message: String::new(),
        }
    }
}

impl<E: std::fmt::Display> From<(ErrorKind, E)> for Failure {
    fn from((kind, e): (ErrorKind, E)) -> Self {
        Failure {
            code: kind.exit_code() as u8,
            message: e.to_string(),
        }
    }
}

/// Prints `text` and a newline on standard output; a closed pipe ends the run quietly.
fn print(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")
        .and_then(|()| out.flush())
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::BrokenPipe => Failure::closed_pipe(),
            _ => Failure::from((
                ErrorKind::Caller,
                format!("cannot write to standard output: {e}"),
            )),
        })
}

impl InputArgs {
    fn options(&self) -> LoadOptions {
        LoadOptions {
            attribute: self.attribute.clone(),
            missing_illuminance: self.missing_illuminance,
            max_triangles: self.max_triangles,
            illuminance_scale: self.illuminance_scale,
            // The scene alone; a bake adds its own share (`BakeArgs::settings`).
            memory: lumatlas::memory::available().map(|available| MemoryLimit {
                available,
                reserved: 0,
            }),
        }
    }
}

/// What a bake shows on standard error: a line per stage with `-v`; progress through each long
/// stage (a bar on a terminal, else a plain line every few seconds) and warnings unless `-q`.
struct Console {
    verbose: bool,
    quiet: bool,
    terminal: bool,
    /// Seconds between plain progress lines.
    interval_s: f64,
    progress: std::sync::Mutex<Option<Progress>>,
}

/// The long stage under way.
struct Progress {
    stage: String,
    done: u64,
    total: u64,
    unit: String,
    started: Instant,
    /// When the last plain line was printed (off a terminal).
    printed: Instant,
    bar: Option<indicatif::ProgressBar>,
}

/// Seconds between plain progress lines when standard error is not a terminal (environment
/// `LUMATLAS_PROGRESS_S` overrides it, for logs that want more or fewer).
const PLAIN_PROGRESS_S: f64 = 5.0;

impl Console {
    fn new(verbose: bool, quiet: bool) -> Console {
        use std::io::IsTerminal;
        Console {
            verbose,
            quiet,
            terminal: std::io::stderr().is_terminal(),
            interval_s: std::env::var("LUMATLAS_PROGRESS_S")
                .ok()
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|s| *s >= 0.0)
                .unwrap_or(PLAIN_PROGRESS_S),
            progress: std::sync::Mutex::new(None),
        }
    }

    /// Prints above the bar, if one is showing.
    fn eprint(&self, line: &str) {
        let progress = self.progress.lock().unwrap_or_else(|e| e.into_inner());
        match progress.as_ref().and_then(|p| p.bar.as_ref()) {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    /// A stage line (`-v`).
    fn line(&self, line: &str) {
        if self.verbose {
            self.eprint(line);
        }
    }

    fn warning(&self, warning: &str) {
        if !self.quiet {
            self.eprint(&format!("lumatlas: warning: {warning}"));
        }
    }

    fn warnings(&self, warnings: &lumatlas::scene::Warnings) {
        for warning in warnings.lines() {
            self.warning(&warning);
        }
    }

    /// Ends the bar of the stage under way.
    fn end_progress(&self) {
        let mut progress = self.progress.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(bar) = progress.take().and_then(|p| p.bar) {
            bar.finish_and_clear();
        }
    }
}

impl lumatlas::Observer for Console {
    fn stage(&self, line: &str) {
        self.end_progress();
        self.line(line);
    }

    fn warning(&self, warning: &str) {
        Console::warning(self, warning);
    }

    fn begin(&self, stage: &str, total: u64, unit: &str) {
        self.end_progress();
        if self.quiet {
            return;
        }
        // The estimate is our own message, shown once a twentieth is done: indicatif's rate
        // at the first charts said "6m left" for a 9 s stage.
        let bar = self.terminal.then(|| {
            let template = if unit == "%" {
                "{prefix}: {bar:40} {pos} % {msg}".to_string()
            } else {
                format!("{{prefix}}: {{bar:40}} {{pos}}/{{len}} {unit} {{msg}}")
            };
            let style =
                indicatif::ProgressStyle::with_template(&template).expect("a valid template");
            let bar = indicatif::ProgressBar::new(total).with_style(style);
            bar.set_prefix(stage.to_string());
            bar
        });
        let now = Instant::now();
        *self.progress.lock().unwrap_or_else(|e| e.into_inner()) = Some(Progress {
            stage: stage.to_string(),
            done: 0,
            total,
            unit: unit.to_string(),
            started: now,
            printed: now,
            bar,
        });
    }

    fn advance(&self, n: u64) {
        let mut progress = self.progress.lock().unwrap_or_else(|e| e.into_inner());
        let Some(p) = progress.as_mut() else {
            return;
        };
        p.done += n;
        let elapsed = p.started.elapsed().as_secs_f64();
        let left = (p.done * 20 >= p.total && elapsed >= 1.0)
            .then(|| elapsed * (p.total - p.done.min(p.total)) as f64 / p.done as f64);
        match &p.bar {
            Some(bar) => {
                bar.inc(n);
                if let Some(left) = left {
                    bar.set_message(format!("(about {left:.0} s left)"));
                }
            }
            None => {
                if p.printed.elapsed().as_secs_f64() >= self.interval_s {
                    p.printed = Instant::now();
                    let left = left
                        .map(|s| format!(", about {s:.0} s left"))
                        .unwrap_or_default();
                    let percent = 100.0 * p.done as f64 / p.total.max(1) as f64;
                    if p.unit == "%" {
                        eprintln!("{}: {percent:.0} % ({elapsed:.0} s{left})", p.stage);
                    } else {
                        eprintln!(
                            "{}: {} of {} {} ({percent:.0} %, {elapsed:.0} s{left})",
                            p.stage, p.done, p.total, p.unit
                        );
                    }
                }
            }
        }
    }
}

/// Loads the scene; on failure the warnings counted before it come first (a file of lines only
/// fails with "no triangles", and the skipped lines say why).
fn load(
    input: &Path,
    options: &LoadOptions,
    console: &Console,
) -> Result<lumatlas::Scene, Failure> {
    lumatlas::scene::read::load_counting(input, options).map_err(|failed| {
        console.warnings(&failed.warnings);
        Failure::from((failed.error.kind(), failed.error))
    })
}

/// Bakes `input` into `target` ([`lumatlas::bake_dir::bake_to_dir`]), then says how it went:
/// a poor bake's warnings and the summary line.
fn bake(
    input: &Path,
    target: &Path,
    console: &Console,
    force: bool,
    settings: &Settings,
) -> Result<(), Failure> {
    let start = Instant::now();
    let report = lumatlas::bake_dir::bake_to_dir(input, target, settings, force, console)
        .map_err(|e| (e.kind(), e))?;
    for warning in poor_bake(&report) {
        console.warning(&warning);
    }
    if !console.quiet {
        print(&summary(target, &report, start.elapsed().as_secs_f64()))?;
    }
    Ok(())
}

/// Below this PSNR a bake is poor: errors of several levels are common and visible.
const POOR_PSNR_DB: f64 = 30.0;
/// Texels coarser than this in every atlas (each atlas's mean) blur every shadow edge a room
/// has.
const POOR_TEXEL_M: f64 = 0.1;

/// Warnings for a bake that succeeded but shows badly.
fn poor_bake(report: &lumatlas::report::Report) -> Vec<String> {
    let mut warnings = Vec::new();
    if report.error.psnr < POOR_PSNR_DB {
        warnings.push(format!(
            "poor bake: PSNR {:.1} dB is below {POOR_PSNR_DB:.0} dB (use more atlases, a larger \
             --atlas-size or a finer --texel)",
            report.error.psnr
        ));
    }
    // Every atlas coarse: the error allocation leaves smooth surfaces coarse on purpose (the
    // gallery's first atlas averages 22 cm at 49 dB), so one coarse atlas says nothing.
    if let Some(finest) = report
        .atlases
        .iter()
        .min_by(|a, b| a.texel_size_m.total_cmp(&b.texel_size_m))
        .filter(|a| a.texel_size_m > POOR_TEXEL_M)
    {
        let size = match finest.texel_size_m {
            m if m >= 1.0 => format!("{m:.1} m"),
            m => format!("{:.0} cm", 100.0 * m),
        };
        warnings.push(format!(
            "poor bake: the texels of every atlas average coarser than {:.0} cm (the finest, {}, \
             {size})",
            100.0 * POOR_TEXEL_M,
            finest.file
        ));
    }
    warnings
}

/// The one line a successful bake prints.
fn summary(target: &Path, report: &lumatlas::report::Report, seconds: f64) -> String {
    let sizes: std::collections::BTreeSet<String> = report
        .atlases
        .iter()
        .map(|a| format!("{}×{}", a.width, a.height))
        .collect();
    // The scene and report files the bake wrote (report.json records them), in this order.
    let named = [
        "scene.wrl",
        "scene.gltf",
        "scene.bin",
        "scene.glb",
        lumatlas::outdir::REPORT,
        lumatlas::write::html::REPORT_HTML,
    ];
    let files: Vec<&str> = named
        .into_iter()
        .filter(|name| report.files.iter().any(|f| f == name))
        .collect();
    format!(
        "{}: {} ({}), {}; PSNR {:.1} dB ({seconds:.1} s)",
        target.display(),
        lumatlas::count(report.atlases.len() as u64, "atlas", "atlases"),
        sizes.into_iter().collect::<Vec<_>>().join(", "),
        files.join(", "),
        report.error.psnr
    )
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Bake {
            input,
            output,
            verbose,
            quiet,
            force,
            input_args,
            bake_args,
        } => {
            let settings = bake_args.settings(input_args.options())?;
            bake(
                &input,
                &output,
                &Console::new(verbose, quiet),
                force,
                &settings,
            )
        }
        Command::View { folder, port } => {
            let mut printed = Ok(());
            lumatlas::view::serve(&folder, port, |url| {
                printed = print(&format!("{}: {url} (Ctrl-C to stop)", folder.display()));
            })
            .map_err(|e| (e.kind(), e))?;
            printed
        }
        Command::Inspect { input, input_args } => {
            let settings = Settings {
                input: input_args.options(),
                ..Settings::default()
            };
            let scene = load(&input, &settings.input, &Console::new(false, false))?;
            print(&input.display().to_string())?;
            print(&lumatlas::inspect::summarize(&scene).to_string())
        }
        #[cfg(feature = "sample")]
        Command::Sample {
            name,
            output,
            triangles,
        } => {
            // A name or size the sample does not take is a bad command line.
            let sample = lumatlas::sample::SampleName::parse(&name, triangles)
                .map_err(|e| Failure::usage(e.to_string()))?;
            let stats = lumatlas::sample::write(&sample, &output).map_err(|e| (e.kind(), e))?;
            let curved = if stats.curved > 0 {
                format!(", {} curved surfaces", stats.curved)
            } else {
                String::new()
            };
            print(&format!(
                "{}: {} triangles, {} vertices, {} materials, {} planar surfaces{curved}",
                output.display(),
                stats.triangles,
                stats.vertices,
                stats.materials,
                stats.surfaces
            ))
        }
    }
}

/// Help and version as clap prints them; every other clap error as one line, like ours.
fn parse_failure(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind as Clap;
    match e.kind() {
        Clap::DisplayHelp | Clap::DisplayVersion => {
            let _ = e.print();
            ExitCode::SUCCESS
        }
        Clap::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            ExitCode::from(USAGE)
        }
        _ => {
            eprintln!("lumatlas: error: {}", one_line(&e.render().to_string()));
            ExitCode::from(USAGE)
        }
    }
}

/// Clap's message on one line: its lines up to the usage hint, "error: " dropped, joined.
fn one_line(message: &str) -> String {
    let mut line = String::new();
    for part in message
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        // "to pass '-x' as a value, use '-- -x'": not how lumatlas takes values.
        .filter(|l| !(l.starts_with("tip:") && l.contains("use '-- ")))
    {
        let part = part.strip_prefix("error: ").unwrap_or(part);
        if !line.is_empty() {
            line.push_str(if line.ends_with(':') { " " } else { "; " });
        }
        line.push_str(part);
    }
    line
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return parse_failure(e),
    };
    // A panic is a bug in lumatlas: report it in one line with its own exit code, never a trace.
    std::panic::set_hook(Box::new(|info| {
        let location = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let payload = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("lumatlas: internal error: {payload}{location} (please report this with the input file)");
    }));
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(failure)) => {
            if !failure.message.is_empty() {
                eprintln!("lumatlas: error: {}", failure.message);
            }
            ExitCode::from(failure.code)
        }
        Err(_) => ExitCode::from(ErrorKind::Internal.exit_code() as u8),
    }
}
