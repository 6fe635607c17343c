//! One `Settings` for the whole pipeline, a sub-struct per stage. `main` fills it from the
//! command line; every stage reads only its own part. Each field documents its unit and default.

use crate::scene::LoadOptions;

/// All options of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settings {
    /// Reading the input scene.
    pub input: LoadOptions,
}
