//! The `lumatlas` command line: turns arguments into `Settings` and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use lumatlas::error::ErrorKind;
use lumatlas::scene::{LoadOptions, MissingIlluminance};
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
    /// Name of the per-vertex illuminance attribute (FLOAT VEC3 or SCALAR, lux).
    #[arg(long, default_value = lumatlas::scene::read::DEFAULT_ATTRIBUTE)]
    attribute: String,
    /// What to do with a triangle primitive that lacks the attribute.
    #[arg(long, value_enum, default_value_t = MissingIlluminance::Error)]
    missing_illuminance: MissingIlluminance,
}

#[derive(Subcommand)]
enum Command {
    /// Print what a scene holds: counts, materials, illuminance statistics, bounds, warnings.
    Inspect {
        /// Input .gltf or .glb file.
        input: PathBuf,
        #[command(flatten)]
        input_args: InputArgs,
    },
    /// Write a deterministic lit sample scene as GLB.
    Sample {
        /// cornell, room or cabin.
        name: String,
        /// Output .glb file.
        #[arg(short, long)]
        output: PathBuf,
        /// Target triangle count (cabin only; default 1,000,000).
        #[arg(long)]
        triangles: Option<usize>,
    },
}

/// An error as the user sees it: one line, and the exit code of its kind.
struct Failure {
    kind: ErrorKind,
    message: String,
}

impl<E: std::fmt::Display> From<(ErrorKind, E)> for Failure {
    fn from((kind, e): (ErrorKind, E)) -> Self {
        Failure {
            kind,
            message: e.to_string(),
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Inspect { input, input_args } => {
            let settings = Settings {
                input: LoadOptions {
                    attribute: input_args.attribute,
                    missing_illuminance: input_args.missing_illuminance,
                },
            };
            let scene =
                lumatlas::scene::load(&input, &settings.input).map_err(|e| (e.kind(), e))?;
            println!("{}", input.display());
            println!("{}", lumatlas::inspect::summarize(&scene));
            Ok(())
        }
        Command::Sample {
            name,
            output,
            triangles,
        } => {
            let sample =
                lumatlas::sample::SampleName::parse(&name, triangles).map_err(|e| (e.kind(), e))?;
            let stats = lumatlas::sample::write(&sample, &output).map_err(|e| (e.kind(), e))?;
            println!(
                "{}: {} triangles, {} vertices, {} materials, {} planar surfaces",
                output.display(),
                stats.triangles,
                stats.vertices,
                stats.materials,
                stats.surfaces
            );
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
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
            eprintln!("lumatlas: error: {}", failure.message);
            ExitCode::from(failure.kind.exit_code() as u8)
        }
        Err(_) => ExitCode::from(ErrorKind::Internal.exit_code() as u8),
    }
}
