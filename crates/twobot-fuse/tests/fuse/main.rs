//! Integration tests of twobot-fuse, one module per feature (one test binary).

mod equivalence;
mod filter;
mod gtsam;
mod realdata;
mod speed;
mod threads;
