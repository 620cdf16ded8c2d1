//! The animated previews in a real browser: headless Chromium's `ImageDecoder` finds every frame
//! of the APNG and of the GIF that `render --sequence --animation` writes. Needs Debian's
//! `chromium`; `.ci/run` installs it (skipped, loudly, only outside CI).

use std::path::Path;
use std::process::Command;

fn chromium() -> Option<&'static str> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"].into_iter().find(|p| Path::new(p).exists())
}

/// A scratch folder, removed with everything in it when the guard is dropped.
fn temp_dir(name: &str) -> tempfile::TempDir {
    let prefix = format!("yanimoji-animation-browser-{}-{name}-", std::process::id());
    tempfile::Builder::new().prefix(&prefix).tempdir().unwrap()
}

/// A page that decodes each file with `ImageDecoder` and writes `NAME frames=N animated=B` lines.
const PAGE: &str = r#"<html><body><pre id="out">pending</pre><script>
let done = false;
// Virtual time runs ahead of the decoder's real work (a bare page left "pending" 1 run in 3):
// each 100 ms tick burns some real time, so decoding finishes inside the budget (5 runs in 5).
const spin = () => { if (done) return; let x = 0; for (let i = 0; i < 3e7; i++) x += i; setTimeout(spin, 100); };
spin();
(async () => {
  const lines = [];
  for (const [file, type] of [['preview.png', 'image/png'], ['preview.gif', 'image/gif']]) {
    try {
      const decoder = new ImageDecoder({ data: await (await fetch(file)).arrayBuffer(), type });
      await decoder.tracks.ready;
      await decoder.completed;
      const track = decoder.tracks.selectedTrack;
      lines.push(`${file} frames=${track.frameCount} animated=${track.animated}`);
    } catch (e) { lines.push(`${file} error ${e}`); }
  }
  document.getElementById('out').textContent = lines.join('\n');
  done = true;
})();
</script></body></html>"#;

#[test]
fn chromium_sees_every_frame_of_the_apng_and_the_gif() {
    let Some(browser) = chromium() else {
        assert!(std::env::var_os("CI").is_none(), "chromium is required under CI (.ci/run installs it)");
        eprintln!("chromium not installed: skipping the browser check (apt-get install chromium)");
        return;
    };
    let dir = temp_dir("frames");
    let seq = dir.path().join("seq.jsonl");
    let lines: Vec<String> = (0..5)
        .map(|i| {
            format!(
                "{{\"t\":{},\"weights\":{{\"JawOpen\":{}}},\"pose\":{{\"yaw\":{},\"pitch\":0,\"roll\":0}}}}",
                f64::from(i) * 0.04,
                f64::from(i) * 0.2,
                i * 5
            )
        })
        .collect();
    std::fs::write(&seq, lines.join("\n") + "\n").unwrap();
    for name in ["preview.png", "preview.gif"] {
        let out = Command::new(env!("CARGO_BIN_EXE_yanimoji"))
            .args(["render", "--sequence", seq.to_str().unwrap(), "--size", "40x32", "--spp", "1"])
            .arg("--animation")
            .arg(dir.path().join(name))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let page = dir.path().join("check.html");
    std::fs::write(&page, PAGE).unwrap();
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
            "--allow-file-access-from-files",
            "--virtual-time-budget=10000",
        ])
        .arg(format!("--user-data-dir={}", dir.path().join("profile").display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("run chromium");
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("preview.png frames=5 animated=true"),
        "APNG in Chromium: {}",
        &dom[..dom.len().min(300)]
    );
    assert!(
        dom.contains("preview.gif frames=5 animated=true"),
        "GIF in Chromium: {}",
        &dom[..dom.len().min(300)]
    );
}
