//! The `render` command end to end: good renders to PNG, EXR and a sharded sequence; bad input
//! exits 2 with a clear message and leaves no file.

mod render_support;

use std::path::Path;
use std::process::Command;

fn yanimoji(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_yanimoji")).args(args).env("RAYON_NUM_THREADS", "2").output().unwrap()
}

/// `yanimoji render --avatar GLB <options> --out OUT`, options split on whitespace.
fn render(glb: &str, options: &str, out: &Path) -> std::process::Output {
    let mut args = vec!["render", "--avatar", glb];
    args.extend(options.split_whitespace());
    args.extend(["--out", out.to_str().unwrap()]);
    yanimoji(&args)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn renders_png_exr_and_sharded_sequences() {
    let dir = render_support::temp_dir("cli-ok");
    let glb = dir.path().join("quad.glb");
    render_support::write_quad_glb(&glb, render_support::QUAD, Some((render_support::DELTA, "JawOpen")));
    let glb = glb.to_str().unwrap();
    let png = dir.path().join("a.png");
    let out = render(glb, "--size 40x30 --spp 2 --weights JawOpen=0.5 --yaw -20", &png);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (40, 30));
    assert!(!image.color().has_alpha());
    let transparent = dir.path().join("t.png");
    let out = render(glb, "--size 16x16 --spp 1 --transparent --tonemap filmic --weights 0=1", &transparent);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rgba = image::open(&transparent).unwrap().to_rgba8();
    assert_eq!(rgba.get_pixel(0, 0)[3], 0, "corner is background");
    assert_eq!(rgba.get_pixel(8, 8)[3], 255, "centre is the quad");
    // `--weights-file` takes target indices as `--weights` does.
    let (by_flag, by_file) = (dir.path().join("index-flag.png"), dir.path().join("index-file.png"));
    let out = render(glb, "--size 16x16 --spp 1 --weights 0=0.7", &by_flag);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let weights_file = dir.path().join("w.json");
    std::fs::write(&weights_file, r#"{"0": 0.7}"#).unwrap();
    let options = format!("--size 16x16 --spp 1 --weights-file {}", weights_file.display());
    let out = render(glb, &options, &by_file);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read(&by_flag).unwrap(), std::fs::read(&by_file).unwrap());
    std::fs::remove_file(&weights_file).unwrap();
    let exr = dir.path().join("a.exr");
    let out = render(glb, "--size 16x12 --spp 1 --exr-float --light-dir 0,0,1 --light-irradiance 2", &exr);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&exr).unwrap().len() > 100);

    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let seq = dir.path().join("seq.jsonl");
    std::fs::write(
        &seq,
        "{\"weights\":{\"JawOpen\":0.0},\"pose\":{\"yaw\":0,\"pitch\":0,\"roll\":0}}\n\
         {\"truth\":{\"JawOpen\":1.0},\"pose\":{\"yaw\":10,\"pitch\":0,\"roll\":5}}\n\
         {\"weights\":{}}\n",
    )
    .unwrap();
    for shard in ["0/2", "1/2"] {
        let options = format!("--size 12x12 --spp 1 --sequence {} --shard {shard}", seq.display());
        let out = render(glb, &options, &frames);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    assert_eq!(files_in(&frames), ["frame_00000.png", "frame_00001.png", "frame_00002.png"]);
    let whole = dir.path().join("whole");
    std::fs::create_dir(&whole).unwrap();
    let out = render(glb, &format!("--size 12x12 --spp 1 --threads 1 --sequence {}", seq.display()), &whole);
    assert!(out.status.success());
    for name in files_in(&whole) {
        assert_eq!(
            std::fs::read(whole.join(&name)).unwrap(),
            std::fs::read(frames.join(&name)).unwrap(),
            "{name}: shards and threads agree"
        );
    }
    assert_ne!(
        std::fs::read(whole.join("frame_00000.png")).unwrap(),
        std::fs::read(whole.join("frame_00001.png")).unwrap()
    );
}

#[test]
fn bad_input_exits_2_with_a_message_and_no_file() {
    let dir = render_support::temp_dir("cli-bad");
    let glb = dir.path().join("quad.glb");
    render_support::write_quad_glb(&glb, render_support::QUAD, None);
    std::fs::write(dir.path().join("broken.glb"), b"glTF not really").unwrap();
    let glb = glb.to_str().unwrap();
    let broken = dir.path().join("broken.glb");
    let png = dir.path().join("out.png");
    let png = png.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--size", "0x0"], "at least 1"),
        (vec!["--size", "100000x100000"], "too large"),
        (vec!["--size", "banana"], "WIDTHxHEIGHT"),
        (vec!["--spp", "0"], "--spp 0"),
        (vec!["--preset", "grin"], "unknown preset"),
        (vec!["--weights", "NotAShape=1"], "NotAShape"),
        (vec!["--weights", "JawOpen=abc"], "JawOpen"),
        (vec!["--light-dir", "0,0"], "three numbers"),
        (vec!["--background", "-1,0,0"], "cannot be negative"),
        (vec!["--sequence", "x.jsonl", "--yaw", "10"], "cannot be used with"),
        (vec!["--shard", "3/2", "--sequence", "x.jsonl"], "--shard"),
        // Weights the quad (no morph targets) cannot show.
        (vec!["--weights", "0=1"], "has no morph target 0"),
        (vec!["--weights", "JawOpen=1"], "has no morph target for JawOpen"),
        (vec!["--preset", "smile"], "has no morph target for"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["render", "--avatar", glb, "--out", png];
        args.extend(extra.iter().copied());
        let out = yanimoji(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(stderr.contains(expected), "{extra:?}: {stderr}");
    }
    let other: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--avatar", broken.to_str().unwrap(), "--out", png], "broken.glb"),
        (vec!["--avatar", "no/such/avatar.glb", "--out", png], "avatar.glb"),
        (vec!["--avatar", glb, "--out", "/nonexistent-dir-yanimoji/out.png"], "does not exist"),
        (vec!["--avatar", glb, "--out", dir.path().to_str().unwrap()], "is a directory"),
    ];
    for (extra, expected) in other {
        let mut args = vec!["render", "--size", "8x8", "--spp", "1"];
        args.extend(extra.iter().copied());
        let out = yanimoji(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(stderr.contains(expected), "{extra:?}: {stderr}");
    }
    let sequence = dir.path().join("typo.jsonl");
    std::fs::write(&sequence, "{\"wieghts\":{\"JawOpen\":1}}\n").unwrap();
    let out = yanimoji(&[
        "render",
        "--avatar",
        glb,
        "--sequence",
        sequence.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("typo.jsonl:1: the line has no `weights`"));
    std::fs::remove_file(&sequence).unwrap();
    let wrong_ext = dir.path().join("out.jpg");
    let out = render(glb, "--size 8x8", &wrong_ext);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".png or .exr"));
    assert_eq!(files_in(dir.path()), ["broken.glb", "quad.glb"], "no output and no temporary file left");
}

#[test]
fn the_bundled_avatar_renders_from_any_directory() {
    // From the repository root the default avatar is the committed file; anywhere else the
    // program's own copy of it, which must give the same image.
    let dir = render_support::temp_dir("cli-bundled");
    let (here, elsewhere) = (dir.path().join("root.png"), dir.path().join("elsewhere.png"));
    let run = |cwd: &Path, out: &Path| {
        Command::new(env!("CARGO_BIN_EXE_yanimoji"))
            .args([
                "render",
                "--size",
                "48x48",
                "--spp",
                "1",
                "--preset",
                "smile",
                "--out",
                out.to_str().unwrap(),
            ])
            .current_dir(cwd)
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .unwrap()
    };
    let out = run(Path::new(env!("CARGO_MANIFEST_DIR")), &here);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = run(dir.path(), &elsewhere);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read(&here).unwrap(), std::fs::read(&elsewhere).unwrap());
    // Any other missing path is still an error.
    let out = yanimoji(&[
        "render",
        "--avatar",
        "avatars/missing.glb",
        "--out",
        dir.path().join("x.png").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("avatars/missing.glb"));
    assert!(!dir.path().join("x.png").exists());
}
