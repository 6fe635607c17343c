//! lumatlas: bakes the per-vertex illuminance of lighting-simulation glTF scenes into a few
//! texture atlases on a coarse mesh, written as VRML97 and glTF.
//!
//! The pipeline, one module per stage (see `DEVELOPERS.md` for the method):
//! - [`scene`]: the glTF reader and the scene model every stage reads;
//! - [`inspect`]: statistics of a loaded scene;
//! - [`sample`]: deterministic lit sample scenes with the character of simulation output.
#![forbid(unsafe_code)]

pub mod error;
pub mod inspect;
pub mod sample;
pub mod scene;
pub mod settings;

pub use error::{ErrorKind, LoadError, SampleError};
pub use scene::Scene;
pub use settings::Settings;
