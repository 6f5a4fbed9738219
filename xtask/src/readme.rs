//! `cargo xtask readme [--check]`: runs every `$T …` command of the README's shell blocks with
//! the freshly built `twobot` binary, in order, in a scratch folder (with `fixtures/` linked in),
//! and regenerates each output block the README marks with a comment on the line before it:
//!
//! - `<!-- output: stderr -->`: what the commands of the shell block above printed on stderr;
//! - `<!-- output: tail N FILE [COL,COL,…] -->`: the last N rows of a CSV a command wrote, the
//!   named columns only.
//!
//! Without `--check` the README is rewritten; with it, the check fails when a command fails or a
//! block differs from what the commands print now. Durations and the thread count vary from run
//! to run and machine to machine and are compared as `…`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

/// One command of a shell block: its text after `$T ` (continuations joined).
struct Cmd {
    args: String,
    line: usize,
}

/// Splits a command line into words (no quoting is used in the README), expanding a `*` in the
/// last path component as a shell would (sorted), relative to `dir`.
fn words(s: &str, dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for w in s.split_whitespace() {
        let (folder, name) = w.rsplit_once('/').unwrap_or((".", w));
        let Some((pre, post)) = name.split_once('*') else {
            out.push(w.to_owned());
            continue;
        };
        let mut found: Vec<String> = std::fs::read_dir(dir.join(folder))
            .map(|rd| {
                rd.flatten()
                    .filter_map(|e| e.file_name().into_string().ok())
                    .filter(|n| {
                        n.starts_with(pre) && n.ends_with(post) && n.len() >= pre.len() + post.len()
                    })
                    .map(|n| format!("{folder}/{n}"))
                    .collect()
            })
            .unwrap_or_default();
        found.sort();
        if found.is_empty() {
            out.push(w.to_owned());
        }
        out.extend(found);
    }
    out
}

/// The commands of the shell block that starts at line `start` (the ```sh line) and its end.
fn shell_block(lines: &[&str], start: usize) -> (Vec<Cmd>, usize) {
    let mut cmds = Vec::new();
    let mut i = start + 1;
    while i < lines.len() && !lines[i].starts_with("```") {
        let l = lines[i].trim_start();
        if let Some(rest) = l.strip_prefix("$T ") {
            let line = i + 1;
            let mut text = rest.trim_end().to_owned();
            while text.ends_with('\\') && i + 1 < lines.len() {
                text.pop();
                i += 1;
                text.push(' ');
                text.push_str(lines[i].trim());
            }
            // A trailing comment is not part of the command.
            let args = text.split(" #").next().unwrap_or("").trim().to_owned();
            cmds.push(Cmd { args, line });
        }
        i += 1;
    }
    (cmds, i)
}

/// Masks what varies between runs and machines: durations (`… ms`, `in … s`) and the thread
/// count (`on … threads`).
fn masked(s: &str) -> String {
    s.lines().map(masked_line).collect::<Vec<_>>().join("\n")
}

fn masked_line(s: &str) -> String {
    let words: Vec<&str> = s.split(' ').collect();
    let mut out: Vec<&str> = Vec::with_capacity(words.len());
    for (k, w) in words.iter().enumerate() {
        let next = words.get(k + 1).copied().unwrap_or("");
        let prev = if k > 0 { words[k - 1] } else { "" };
        let volatile = w.parse::<f64>().is_ok()
            && (next.trim_end_matches([',', ')', ';']) == "ms"
                || (prev == "in" && next == "s")
                || next.starts_with("thread"));
        out.push(if volatile { "…" } else { w });
    }
    out.join(" ")
}

/// The last `n` rows of a CSV, the columns `cols` (all when empty).
fn tail(file: &Path, n: usize, cols: &[&str]) -> Result<String> {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(file)
        .with_context(|| format!("{}", file.display()))?;
    let headers = r.headers()?.clone();
    let idx: Vec<usize> = if cols.is_empty() {
        (0..headers.len()).collect()
    } else {
        cols.iter()
            .map(|c| {
                headers
                    .iter()
                    .position(|h| h == *c)
                    .with_context(|| format!("{}: no column '{c}'", file.display()))
            })
            .collect::<Result<_>>()?
    };
    let rows: Vec<csv::StringRecord> = r.records().collect::<Result<_, _>>()?;
    let mut out = String::new();
    for row in rows.iter().skip(rows.len().saturating_sub(n)) {
        let cells: Vec<&str> = idx.iter().map(|&i| row.get(i).unwrap_or("")).collect();
        let _ = writeln!(out, "{}", cells.join(","));
    }
    Ok(out)
}

/// Builds the binary and returns its path.
fn binary(root: &Path) -> Result<PathBuf> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "-q", "-p", "twobot-cli"])
        .current_dir(root)
        .status()?;
    if !status.success() {
        bail!("cargo build -p twobot-cli failed");
    }
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    Ok(target.join("debug").join("twobot"))
}

/// Runs the README's commands and regenerates (or checks) its marked output blocks.
pub fn run(root: &Path, check: bool) -> Result<()> {
    let path = root.join("README.md");
    let text = std::fs::read_to_string(&path)?;
    let lines: Vec<&str> = text.lines().collect();
    let bin = binary(root)?;
    let scratch = tempfile::tempdir()?;
    let work = scratch.path();
    symlink_dir(&root.join("fixtures"), &work.join("fixtures"))?;
    let mut out: Vec<String> = Vec::with_capacity(lines.len());
    let mut stderr_of_block = String::new();
    let mut stale = Vec::new();
    let mut commands = 0;
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        if l.starts_with("```sh") {
            let (cmds, end) = shell_block(&lines, i);
            stderr_of_block.clear();
            for c in &cmds {
                let o = Command::new(&bin)
                    .args(words(&c.args, work))
                    .current_dir(work)
                    .output()
                    .with_context(|| format!("README.md:{}: cannot run twobot", c.line))?;
                if !o.status.success() {
                    bail!(
                        "README.md:{}: `twobot {}` failed: {}",
                        c.line,
                        c.args,
                        String::from_utf8_lossy(&o.stderr)
                    );
                }
                stderr_of_block.push_str(&String::from_utf8_lossy(&o.stderr));
                commands += 1;
            }
            out.extend(
                lines[i..=end.min(lines.len() - 1)]
                    .iter()
                    .map(|s| (*s).to_owned()),
            );
            i = end + 1;
            continue;
        }
        let marker = l
            .trim()
            .strip_prefix("<!-- output:")
            .and_then(|r| r.strip_suffix("-->"));
        if let (Some(spec), Some(next)) = (marker, lines.get(i + 1))
            && next.starts_with("```text")
        {
            let spec: Vec<&str> = spec.split_whitespace().collect();
            let fresh = match spec.as_slice() {
                ["stderr"] => stderr_of_block.clone(),
                ["tail", n, file, rest @ ..] => {
                    let n: usize = n.parse().context("README.md: tail N")?;
                    let cols: Vec<&str> = rest
                        .first()
                        .map_or_else(Vec::new, |c| c.split(',').collect());
                    tail(&work.join(file), n, &cols)?
                }
                other => bail!("README.md:{}: unknown output marker {other:?}", i + 1),
            };
            let mut end = i + 2;
            while end < lines.len() && !lines[end].starts_with("```") {
                end += 1;
            }
            let old = lines[i + 2..end].join("\n");
            let new = fresh.trim_end().to_owned();
            if masked(&old) != masked(&new) {
                stale.push(format!(
                    "README.md:{}:\n  shown: {old}\n  now:   {new}",
                    i + 3
                ));
            }
            out.push(l.to_owned());
            out.push(next.to_string());
            out.extend(new.lines().map(str::to_owned));
            out.push("```".to_owned());
            i = end + 1;
            continue;
        }
        out.push(l.to_owned());
        i += 1;
    }
    if check {
        if !stale.is_empty() {
            bail!(
                "the README shows output the commands no longer print (`cargo xtask readme` rewrites it):\n{}",
                stale.join("\n")
            );
        }
        eprintln!("readme: {commands} commands ran, every output block is current");
        return Ok(());
    }
    let mut new_text = out.join("\n");
    new_text.push('\n');
    std::fs::write(&path, new_text)?;
    eprintln!(
        "readme: {commands} commands ran, {} output block(s) rewritten",
        stale.len()
    );
    Ok(())
}

#[cfg(unix)]
fn symlink_dir(from: &Path, to: &Path) -> Result<()> {
    std::os::unix::fs::symlink(from, to).with_context(|| format!("link {}", to.display()))
}

#[cfg(not(unix))]
fn symlink_dir(from: &Path, to: &Path) -> Result<()> {
    bail!(
        "readme: needs symbolic links ({} → {})",
        to.display(),
        from.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_and_thread_counts_are_masked_nothing_else() {
        assert_eq!(masked("solve 43 ms, t_f 3.7 s"), "solve … ms, t_f 3.7 s");
        assert_eq!(
            masked("1000 samples in 0.220 s on 2 threads"),
            "1000 samples in … s on … threads"
        );
        assert_eq!(masked("a 4342.2 °/s peak"), "a 4342.2 °/s peak");
        assert_eq!(masked("took 43 ms\nthen 1 ms"), "took … ms\nthen … ms");
    }
}
