//! The vision pipeline's errors.

use std::path::PathBuf;

use twobot_geom::GeomError;

/// Errors of the vision pipeline.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// A configuration value is out of range.
    #[error("invalid configuration: {field} {reason}")]
    Config {
        /// The key at fault (`camera.fov_x_deg`, `color.hue_deg`, `scene.range_m`).
        field: &'static str,
        /// What is wrong with it, with the value.
        reason: String,
    },
    /// A labelled set's `truth.csv` could not be read.
    #[error("{}: line {line}: {field}: {reason}", path.display())]
    Labels {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the file could not be opened).
        line: u64,
        /// The column at fault (`-` for the whole line or file).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A configuration file could not be read as TOML of the expected shape.
    #[error("invalid configuration: {message}")]
    Parse {
        /// The TOML parser's message (it names the line, column and key).
        message: String,
    },
    /// The frame could not be decoded.
    #[error("cannot decode image: {reason}")]
    Decode {
        /// The decoder's message.
        reason: String,
    },
    /// A frame could not be encoded (synthetic frames).
    #[error("cannot encode {format}: {reason}")]
    Encode {
        /// `"png"` or `"jpeg"`.
        format: &'static str,
        /// The encoder's message.
        reason: String,
    },
    /// The frame's size differs from the camera's.
    #[error("frame is {got_w} x {got_h} px but the camera is {want_w} x {want_h} px")]
    FrameSize {
        /// Frame width.
        got_w: u32,
        /// Frame height.
        got_h: u32,
        /// Camera width.
        want_w: u32,
        /// Camera height.
        want_h: u32,
    },
    /// No target in the frame.
    #[error("target not found: {}", if reasons.is_empty() { "no green blob".to_owned() } else { reasons.join("; ") })]
    NotFound {
        /// Why each candidate blob was rejected (at most twelve; none: no green blob at all).
        reasons: Vec<String>,
    },
    /// The feature's length gives no range (eq. 48-49: the angle it spans must be in (0, π/2)).
    #[error("no range from the detected features: N_L = {n_l_px:.2} px gives no range")]
    FeatureLength {
        /// The feature's length, px.
        n_l_px: f64,
    },
    /// The ball's rows give no range in the pinhole inversion.
    #[error(
        "no range from the detected features: ball centre row {center_v_px:.2} and surface row {surface_v_px:.2} give no range"
    )]
    Rows {
        /// The ball centre's row, px.
        center_v_px: f64,
        /// The body top's row, px.
        surface_v_px: f64,
    },
    /// The measured range and bearings are not a valid step measurement.
    #[error("no step measurement: {0}")]
    Geom(#[from] GeomError),
    /// A frame folder could not be read.
    #[error("cannot read frame folder {}: {reason}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// The system's message.
        reason: String,
    },
    /// Several files hold the same frame.
    #[error("several frames for {stem} in {}: {}", dir.display(), files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))]
    AmbiguousFrame {
        /// The frame's file stem (`step_003_robot_1`).
        stem: String,
        /// The folder.
        dir: PathBuf,
        /// The files.
        files: Vec<PathBuf>,
    },
    /// A backend's own failure (OpenCV).
    #[error("backend error: {reason}")]
    Backend {
        /// The backend's message.
        reason: String,
    },
}
