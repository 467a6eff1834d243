//! `bedding::BUILD` names the commit the library was compiled from (what RESULTS.md and results.json report).

use std::process::Command;

#[test]
fn the_build_names_the_checked_out_commit() {
    let head = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output();
    match head {
        Ok(out) if out.status.success() => {
            let commit = String::from_utf8_lossy(&out.stdout).trim().to_string();
            assert_eq!(commit.len(), 12, "{commit}");
            assert!(
                bedding::BUILD == commit || bedding::BUILD == format!("{commit}-dirty"),
                "BUILD {} is not HEAD {commit}",
                bedding::BUILD
            );
        }
        // Not a git checkout (a source archive): the build says so.
        _ => assert_eq!(bedding::BUILD, "unknown"),
    }
}
