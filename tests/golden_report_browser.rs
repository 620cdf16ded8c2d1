//! The golden report opens in a real headless Chromium and shows its images (every embedded
//! image decodes with a non-zero size). Needs Debian's `chromium`; `.ci/run` installs it.

mod common;

use std::process::Command;

use yanimoji::golden::{self, Manifest};

fn chromium() -> Option<&'static str> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| std::path::Path::new(p).exists())
}

#[test]
fn the_report_shows_its_images_in_chromium() {
    let Some(browser) = chromium() else {
        assert!(std::env::var_os("CI").is_none(), "chromium is required under CI (.ci/run installs it)");
        eprintln!("chromium not installed: skipping the browser check (apt-get install chromium)");
        return;
    };
    let root = common::temp_dir("browser");
    let (goldens, out) = (root.path().join("golden"), root.path().join("out"));
    std::fs::create_dir_all(&goldens).unwrap();
    let manifest: Manifest = toml::from_str("[[case]]\nname = \"disc\"\nsize = [32, 32]\n").unwrap();
    let cases = manifest.select(&[]).unwrap();
    // The golden is written directly (not blessed), so this test also runs under CI.
    common::disc_producer(1.0)(cases[0], &goldens.join("disc.png")).unwrap();
    let report = golden::check(&manifest, &cases, &goldens, &out, &common::disc_producer(0.8)).unwrap();
    assert_eq!(report.exit_code(), 1);

    let page = out.join("report.html");
    let dom = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", root.path().join("profile").display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("run chromium");
    let dom = String::from_utf8_lossy(&dom.stdout);
    let attr = |name: &str| -> Option<usize> {
        let at = dom.find(&format!("{name}=\""))? + name.len() + 2;
        dom[at..].split('"').next()?.parse().ok()
    };
    let (loaded, total) = (attr("data-images-loaded"), attr("data-images-total"));
    assert!(total.unwrap_or(0) >= 4, "report has its images: {total:?}\n{}", &dom[..dom.len().min(400)]);
    assert_eq!(loaded, total, "every image decoded in the browser");
    assert!(dom.contains("different"), "the verdict is shown");
}
