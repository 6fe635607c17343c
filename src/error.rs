//! Errors at the crate's boundaries, sorted by whose fault they are.
//!
//! Every variant carries enough context (file, mesh, primitive, accessor, expected against found)
//! for the user to find the problem without a debugger. [`ErrorKind`] gives each family its own
//! process exit code (see `README.md`, "Exit codes").

use std::path::PathBuf;

/// Whose fault an error is; decides the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The caller asked for something impossible: a missing file, an unwritable output.
    Caller,
    /// The input file is malformed or breaks the input convention.
    InvalidInput,
    /// The input is valid glTF but uses something lumatlas does not support.
    Unsupported,
    /// A bug in lumatlas.
    Internal,
}

impl ErrorKind {
    /// Process exit code for this kind (2 is clap's code for a bad command line).
    pub fn exit_code(self) -> i32 {
        match self {
            ErrorKind::Caller => 3,
            ErrorKind::InvalidInput => 4,
            ErrorKind::Unsupported => 5,
            ErrorKind::Internal => 70,
        }
    }
}

/// Names a mesh the way users see it in their modelling tool: index and, if present, name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshName {
    pub index: usize,
    pub name: Option<String>,
}

impl std::fmt::Display for MeshName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.name {
            Some(name) => write!(f, "mesh {} \"{}\"", self.index, name),
            None => write!(f, "mesh {}", self.index),
        }
    }
}

/// What is wrong with one primitive.
#[derive(Debug, thiserror::Error)]
pub enum PrimitiveProblem {
    #[error(
        "attribute {attribute} must be FLOAT or normalized UNSIGNED_BYTE / UNSIGNED_SHORT, SCALAR, VEC3 or VEC4, found {found}"
    )]
    IlluminanceType { attribute: String, found: String },
    #[error(
        "has no {attribute} attribute ({})",
        if *gltfpack {
            "gltfpack, which wrote this file, removes custom vertex attributes, -kv included: bake the file from before gltfpack"
        } else {
            "use --missing-illuminance zero|skip to accept such primitives"
        }
    )]
    IlluminanceMissing { attribute: String, gltfpack: bool },
    #[error("has no POSITION attribute")]
    NoPositions,
    #[error("KHR_draco_mesh_compression: {reason}")]
    Draco { reason: String },
    #[error("index {index} is out of range: the primitive has {vertices} vertices")]
    IndexOutOfRange { index: u32, vertices: usize },
    #[error("a vertex is weighted to joint {joint}, but the node's skin has {joints} joints")]
    JointOutOfRange { joint: usize, joints: usize },
    #[error("accessor {accessor} ({semantic}) lies outside its buffer data")]
    AccessorOutOfBounds { accessor: usize, semantic: String },
    #[error("accessor {accessor} ({semantic}) has no elements (count 0)")]
    AccessorEmpty { accessor: usize, semantic: String },
    #[error(
        "accessor {accessor} ({semantic}): bufferView {view} has byteStride {stride}, less than its {element}-byte element"
    )]
    StrideTooShort {
        accessor: usize,
        semantic: String,
        // Small: the stride is below the element, which is at most 64 bytes (a MAT4 of f32);
        // the error enum stays within clippy's size bound.
        view: u32,
        stride: u8,
        element: u8,
    },
    #[error("accessor {accessor} ({semantic}) has {found} elements, POSITION has {expected}")]
    AttributeCount {
        accessor: usize,
        semantic: String,
        expected: usize,
        found: usize,
    },
    #[error("{semantic} accessor {accessor} has an unsupported layout: {found}")]
    AttributeLayout {
        accessor: usize,
        semantic: String,
        found: String,
    },
}

/// Errors while reading a glTF scene.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a valid glTF 2.0 file: {source}")]
    Parse { path: PathBuf, source: gltf::Error },
    #[error(
        "{path}: not a valid glTF 2.0 file: its GLB header declares a length of {length} bytes, less than the 12-byte header"
    )]
    GlbLength { path: PathBuf, length: u32 },
    #[error("{path}: {what} uri \"{uri}\" refused: {reason}")]
    UriRefused {
        path: PathBuf,
        what: String,
        uri: String,
        reason: &'static str,
    },
    #[error("{path}: {what} uri \"{uri}\": cannot read {resolved}: {source}")]
    UriRead {
        path: PathBuf,
        what: String,
        uri: String,
        resolved: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {what}: malformed data: URI ({reason})")]
    DataUri {
        path: PathBuf,
        what: String,
        reason: String,
    },
    #[error("{path}: buffer {buffer} holds {actual} bytes but declares byteLength {expected}")]
    BufferLength {
        path: PathBuf,
        buffer: usize,
        expected: usize,
        actual: usize,
    },
    #[error("{path}: buffer {buffer} refers to the GLB binary chunk, but the file has none")]
    MissingBinChunk { path: PathBuf, buffer: usize },
    #[error("{path}: {mesh} primitive {primitive}: {problem}")]
    Primitive {
        path: PathBuf,
        mesh: MeshName,
        primitive: usize,
        problem: PrimitiveProblem,
    },
    #[error("{path}: image {image}: cannot decode: {source}")]
    ImageDecode {
        path: PathBuf,
        image: usize,
        source: image::ImageError,
    },
    #[error("{path}: image {image}: {reason}")]
    ImageSource {
        path: PathBuf,
        image: usize,
        reason: &'static str,
    },
    #[error(
        "{path}: image {image}: unsupported image type {found} (PNG, JPEG, WebP and KTX2 / Basis Universal are supported)"
    )]
    ImageType {
        path: PathBuf,
        image: usize,
        found: String,
    },
    #[error("{path}: texture {texture} has no image (no source, and no extension lumatlas reads gives one)")]
    TextureWithoutImage { path: PathBuf, texture: usize },
    #[error("{path}: {pointer} is {found}, but the file has {count} {}", if pointer.contains("/textures/") { "images" } else { "accessors" })]
    DanglingReference {
        path: PathBuf,
        pointer: String,
        found: String,
        count: usize,
    },
    #[error("{path}: node {node} has an invalid transform ({reason})")]
    NodeTransform {
        path: PathBuf,
        node: usize,
        reason: &'static str,
    },
    #[error("{path}: the scene holds no triangles")]
    NoTriangles { path: PathBuf },
    #[error(
        "{path}: the scene holds {count} triangles after instancing, more than the limit of {max} (raise it with --max-triangles)"
    )]
    TooManyTriangles { path: PathBuf, count: u64, max: u64 },
    #[error(
        "{path}: a bake of {triangles} triangles, {vertices} vertices and {texture_pixels} texture pixels needs about {}, more than the {} available (fewer triangles, smaller textures or atlases need less)",
        crate::memory::human(*needed),
        crate::memory::human(*available)
    )]
    TooLarge {
        path: PathBuf,
        triangles: u64,
        vertices: u64,
        texture_pixels: u64,
        needed: u64,
        available: u64,
    },
    #[error(
        "{path}: requires the glTF extension {name}, which lumatlas does not support{}",
        extension_hint(name)
    )]
    RequiredExtension { path: PathBuf, name: String },
    #[error("{path}: {}EXT_meshopt_compression: {reason}", view.map_or(String::new(), |v| format!("bufferView {v} ")))]
    Meshopt {
        path: PathBuf,
        view: Option<usize>,
        reason: String,
    },
}

impl LoadError {
    /// Whose fault this is.
    pub fn kind(&self) -> ErrorKind {
        match self {
            LoadError::Io { .. } | LoadError::TooManyTriangles { .. } => ErrorKind::Caller,
            LoadError::ImageType { .. }
            | LoadError::RequiredExtension { .. }
            | LoadError::TooLarge { .. } => ErrorKind::Unsupported,
            LoadError::Primitive {
                problem: PrimitiveProblem::AttributeLayout { .. },
                ..
            } => ErrorKind::Unsupported,
            LoadError::Parse { source, .. } if is_unsupported_extension(source) => {
                ErrorKind::Unsupported
            }
            _ => ErrorKind::InvalidInput,
        }
    }
}

/// What to do about an extension lumatlas cannot read, where there is something to do.
fn extension_hint(name: &str) -> &'static str {
    match name {
        "EXT_texture_avif" => {
            " (no AVIF decoder builds here: convert the textures to PNG, JPEG or WebP first, e.g. `gltf-transform png IN OUT`)"
        }
        _ => "",
    }
}

fn is_unsupported_extension(error: &gltf::Error) -> bool {
    matches!(error, gltf::Error::Validation(list)
        if list.iter().any(|(_, e)| matches!(e, gltf::json::validation::Error::Unsupported)))
}

/// Errors while generating and writing a sample scene.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    #[error("unknown sample \"{0}\" (known: cornell, room, cabin, gallery, classroom)")]
    UnknownSample(String),
    #[error("--triangles {0} is out of range ({1})")]
    TriangleCount(usize, &'static str),
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("internal error while encoding the sample: {0}")]
    Encode(String),
}

impl SampleError {
    /// Whose fault this is.
    pub fn kind(&self) -> ErrorKind {
        match self {
            SampleError::UnknownSample(_) | SampleError::TriangleCount(..) => ErrorKind::Caller,
            SampleError::Write { .. } => ErrorKind::Caller,
            SampleError::Encode(_) => ErrorKind::Internal,
        }
    }
}

/// Errors of a bake after loading.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    #[error(transparent)]
    Budget(#[from] crate::layout::LayoutError),
    #[error("cannot write {path}: {message}")]
    Write { path: PathBuf, message: String },
    /// Settings that contradict each other (the command line checks them first).
    #[error("{0}")]
    Settings(String),
    /// An atlas could not be encoded as KTX2.
    #[error("cannot encode atlas {atlas} as KTX2: {message}")]
    Ktx2 { atlas: u32, message: String },
}

impl BakeError {
    /// Whose fault this is: the budget is the caller's choice, and so is the output folder.
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Caller
    }
}

/// Errors of [`crate::bake_dir::bake_to_dir`]: the whole job of `lumatlas bake`.
#[derive(Debug, thiserror::Error)]
pub enum BakeDirError {
    /// The input is missing, unreadable, malformed or unsupported.
    #[error(transparent)]
    Input(#[from] LoadError),
    /// The output folder cannot be used (or replaced) as asked.
    #[error(transparent)]
    Output(#[from] crate::outdir::OutdirError),
    #[error(transparent)]
    Bake(#[from] BakeError),
    /// A scene, texture or report file could not be written.
    #[error(transparent)]
    Write(#[from] crate::write::WriteError),
}

impl BakeDirError {
    /// Whose fault this is (the exit code's kind).
    pub fn kind(&self) -> ErrorKind {
        match self {
            BakeDirError::Input(e) => e.kind(),
            BakeDirError::Output(e) => e.kind(),
            BakeDirError::Bake(e) => e.kind(),
            BakeDirError::Write(_) => ErrorKind::Caller,
        }
    }
}

/// Errors of [`crate::view::serve`].
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("{0} is not a bake's folder (it holds no report.json)")]
    NotABake(PathBuf),
    #[error("cannot listen on 127.0.0.1:{port}: {message}")]
    Listen { port: u16, message: String },
}

impl ViewError {
    /// Whose fault this is: the folder and the port are the caller's.
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Caller
    }
}
