// Records the commit the binaries were built from, for `drivetrain --version`
// and the FMU's generationTool, without making git a build requirement.
use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    let rev = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=DRIVETRAIN_GIT_REV={rev}");
    // Rebuild when this checkout's HEAD moves, not when any branch does:
    // watching all of .git/refs rebuilt every worktree on every commit anywhere.
    // (Only files that exist: Cargo reruns for a missing one every build.)
    for path in head_files().into_iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}

/// HEAD and the ref it names (in a worktree `.git` is a file naming the git dir).
fn head_files() -> Vec<PathBuf> {
    let dot_git = Path::new(".git");
    let git_dir = if dot_git.is_file() {
        match std::fs::read_to_string(dot_git) {
            Ok(s) => match s.trim().strip_prefix("gitdir: ") {
                Some(d) => PathBuf::from(d),
                None => return vec![dot_git.to_path_buf()],
            },
            Err(_) => return vec![dot_git.to_path_buf()],
        }
    } else {
        dot_git.to_path_buf()
    };
    let head = git_dir.join("HEAD");
    let mut out = vec![head.clone()];
    if let Ok(h) = std::fs::read_to_string(&head) {
        if let Some(r) = h.trim().strip_prefix("ref: ") {
            // A worktree's branch refs live in the common git dir.
            let common =
                std::fs::read_to_string(git_dir.join("commondir")).map(|c| git_dir.join(c.trim())).unwrap_or_else(|_| git_dir.clone());
            out.push(common.join(r));
            out.push(common.join("packed-refs"));
        }
    }
    out
}
