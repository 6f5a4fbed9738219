//! Library part of the `twobot` command-line tool: its SVG figures, shared with
//! `cargo xtask reproduce-tables`. The binary's subcommands live in `main.rs`.
//!
//! ```
//! use twobot_cli::plot::{Series, render_lines};
//! let svg = render_lines("demo", &[("σ vs step".into(), "step".into(), "σ [m]".into(),
//!     vec![Series { name: "σ".into(), points: vec![(1.0, 0.2), (2.0, 0.5)] }])]).unwrap();
//! assert!(svg.starts_with("<svg"));
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod plot;
