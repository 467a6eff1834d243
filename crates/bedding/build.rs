//! Names the build: sets `BEDDING_BUILD` to the git commit the library is compiled from (12 hex digits, with
//! `-dirty` when the sources (crates/, Cargo.toml, Cargo.lock, assets/) differed from that commit when this script
//! ran), or `unknown` outside a git
//! checkout (a source archive), so reports can say which build produced them (`crate::BUILD`,
//! docs/results/RESULTS.md).

use std::process::Command;

/// The trimmed standard output of a successful `git` command.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "--short=12", "HEAD"]);
    // Dirty: the sources the binary is built from (not, say, the committed results) differ from the commit.
    let sources = [":/crates", ":/Cargo.toml", ":/Cargo.lock", ":/assets"];
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    status.extend(sources);
    let dirty = git(&status).is_some_and(|s| !s.is_empty());
    let build = match commit {
        Some(c) if dirty => format!("{c}-dirty"),
        Some(c) => c,
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=BEDDING_BUILD={build}");
    // Run again when HEAD moves: a checkout changes HEAD, a commit the branch's ref (or packed-refs).
    if let Some(head) = git(&["rev-parse", "--git-path", "HEAD"]) {
        println!("cargo:rerun-if-changed={head}");
    }
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"])
        && let Some(path) = git(&["rev-parse", "--git-path", &branch])
    {
        println!("cargo:rerun-if-changed={path}");
    }
    if let Some(packed) = git(&["rev-parse", "--git-path", "packed-refs"]) {
        println!("cargo:rerun-if-changed={packed}");
    }
    // And when the library's own sources change (the dirty flag); changes elsewhere keep the last flag.
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=build.rs");
}
