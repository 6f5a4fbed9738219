//! Integration tests of twobot-fuse, one module per feature (one test binary).

mod equivalence;
mod filter;
mod gtsam;
mod range_sigma;
mod realdata;
mod speed;
mod threads;
