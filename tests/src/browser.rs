//! Finding the headless browser the page tests use. Shared by file with the web app's tests
//! (`server/tests/server/browser.rs` includes it by path), so it needs nothing but std.

use std::path::PathBuf;

/// A Chromium-family browser: `BIPED_CHROMIUM`, else the first of the usual names on `PATH`.
/// Without one, `None` after saying the test skipped; but where `BIPED_REQUIRE_BROWSER` is set
/// (CI, whose `.ci/run` installs Debian's chromium) a missing browser fails the test.
pub fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("BIPED_CHROMIUM").map(PathBuf::from).or_else(|| {
        let path = std::env::var_os("PATH")?;
        std::env::split_paths(&path)
            .flat_map(|dir| ["chromium", "chromium-browser", "google-chrome"].map(|name| dir.join(name)))
            .find(|candidate| candidate.is_file())
    });
    if found.is_none() {
        assert!(std::env::var_os("BIPED_REQUIRE_BROWSER").is_none(), "BIPED_REQUIRE_BROWSER is set but no chromium was found");
        eprintln!("skipped: no chromium on PATH (set BIPED_CHROMIUM to run this test)");
    }
    found
}
