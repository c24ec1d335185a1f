//! What made an output: the project's version and the commit it was built from, stamped into
//! every summary and JSON ofuav writes (their `provenance` block).

/// The package version (`Cargo.toml`).
pub const PACKAGE: &str = env!("CARGO_PKG_VERSION");

/// `git describe --always --tags` of the commit built ("unknown" outside a git checkout).
/// Taken when the build script last ran: a new commit or index change reruns it; edits not
/// yet added to git do not show here.
pub const GIT: &str = env!("OFUAV_GIT_DESCRIBE");

/// `PACKAGE (git GIT)`, e.g. `0.1.0 (git a95c118)`.
pub fn version() -> String {
    format!("{PACKAGE} (git {GIT})")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_version_names_the_package_and_a_commit() {
        let v = super::version();
        assert!(v.starts_with(env!("CARGO_PKG_VERSION")), "{v}");
        assert!(v.contains("(git ") && !super::GIT.is_empty(), "{v}");
    }
}
