//! End-to-end tests of the `twobot` binary, one module per subcommand or promise (one test
//! binary, linked once): the documented file contracts, bad input (exit 2, file/line/field
//! named, no output file left), output safety, resource limits, determinism across thread
//! counts.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod arguments;
mod evaluate;
mod explore;
mod figures;
mod follow;
mod fuse;
mod limits;
mod localize;
mod parsers;
mod plan;
mod safety;
mod simulate;
mod vision;

fn twobot(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_twobot"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run twobot")
}

fn tmpdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(p)
        .expect("csv");
    let h = r
        .headers()
        .expect("headers")
        .iter()
        .map(str::to_owned)
        .collect();
    let rows = r
        .records()
        .map(|x| x.expect("record").iter().map(str::to_owned).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter().position(|x| x == name).expect(name)
}

fn num(s: &str) -> f64 {
    s.parse().expect("number")
}

struct BadCase {
    name: &'static str,
    file: &'static str,
    /// Substrings the message must contain.
    expect: &'static [&'static str],
}
