// Records the git commit of the build (provenance for the `runs` table), when known.
fn main() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=WETFOAM_GIT_COMMIT={commit}");
    // whether the tree had uncommitted changes to tracked files when built
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| !o.stdout.is_empty());
    println!(
        "cargo:rustc-env=WETFOAM_GIT_DIRTY={}",
        dirty.map_or("", |d| if d { "true" } else { "false" })
    );
    // `wetfoam --version`: the package version with the commit it was built from
    let short = if commit.len() >= 12 { &commit[..12] } else { "unknown" };
    let mark = if dirty == Some(true) {
        ", with uncommitted changes"
    } else {
        ""
    };
    println!(
        "cargo:rustc-env=WETFOAM_VERSION={} (commit {short}{mark})",
        std::env::var("CARGO_PKG_VERSION").unwrap_or_default()
    );
    println!("cargo:rerun-if-changed=.git/index");
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
}
