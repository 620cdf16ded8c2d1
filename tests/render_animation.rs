//! `yanimoji render --sequence --animation/--video`: the APNG holds every frame with the very
//! pixels of each frame's PNG (its first frame is the single-frame render of that pose), the GIF
//! every frame within its palette's error, and `--video` without `ffmpeg` is a clear error before
//! anything is rendered.

mod cli_support;

use cli_support::{ok, run, temp_dir};

use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use image::AnimationDecoder;

const SMALL: [&str; 6] = ["--size", "48x40", "--spp", "1", "--seed", "3"];

/// Four frames 0.1 s apart, the jaw opening as the head turns.
fn sequence(dir: &Path) -> PathBuf {
    let path = dir.join("seq.jsonl");
    let lines: Vec<String> = (0..4)
        .map(|i| {
            format!(
                "{{\"t\":{},\"weights\":{{\"JawOpen\":{}}},\"pose\":{{\"yaw\":{},\"pitch\":0,\"roll\":0}}}}",
                f64::from(i) * 0.1,
                f64::from(i) * 0.3,
                i * 10
            )
        })
        .collect();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

fn render_sequence(dir: &Path, extra: &[&str]) -> Output {
    let seq = sequence(dir);
    let mut args = vec!["render", "--sequence", seq.to_str().unwrap()];
    args.extend(SMALL);
    args.extend(extra);
    run(&args)
}

fn rgb_of_png(path: &Path) -> Vec<u8> {
    image::open(path).unwrap().to_rgb8().into_raw()
}

/// Every frame of an APNG, RGB, and each frame's delay in seconds.
fn apng_frames(path: &Path) -> (u32, Vec<(Vec<u8>, f64)>) {
    let decoder = png::Decoder::new(BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let count = reader.info().animation_control().expect("an APNG has acTL").num_frames;
    let mut frames = Vec::new();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    for _ in 0..count {
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let fc = reader.info().frame_control().copied().unwrap();
        assert_eq!((fc.width, fc.height, fc.x_offset, fc.y_offset), (48, 40, 0, 0), "whole frames");
        frames.push((buf[..info.buffer_size()].to_vec(), f64::from(fc.delay_num) / f64::from(fc.delay_den)));
    }
    (count, frames)
}

#[test]
fn the_apng_holds_every_frame_with_each_frames_own_pixels() {
    let dir = temp_dir("apng");
    let frames_dir = dir.path().join("frames");
    std::fs::create_dir_all(&frames_dir).unwrap();
    let apng = dir.path().join("preview.png");
    ok(&render_sequence(
        dir.path(),
        &["--out", frames_dir.to_str().unwrap(), "--animation", apng.to_str().unwrap()],
    ));
    let (count, frames) = apng_frames(&apng);
    assert_eq!((count, frames.len()), (4, 4));
    for (i, (pixels, delay)) in frames.iter().enumerate() {
        let png = rgb_of_png(&frames_dir.join(format!("frame_{i:05}.png")));
        assert_eq!(*pixels, png, "frame {i}");
        assert!((delay - 0.1).abs() < 1e-9, "10 fps from the lines' t: {delay}");
    }
    assert_ne!(frames[0].0, frames[3].0, "the frames differ");
    let single = dir.path().join("single.png");
    let mut args = vec!["render", "--weights", "JawOpen=0", "--yaw", "0", "--out", single.to_str().unwrap()];
    args.extend(SMALL);
    ok(&run(&args));
    assert_eq!(frames[0].0, rgb_of_png(&single), "the first frame is the single-frame render");
    // Without --out, only the animation is written.
    let alone = dir.path().join("alone.apng");
    ok(&render_sequence(dir.path(), &["--animation", alone.to_str().unwrap()]));
    assert_eq!(std::fs::read(&alone).unwrap(), std::fs::read(&apng).unwrap(), "deterministic");
}

#[test]
fn the_gif_holds_every_frame_within_its_palette() {
    let dir = temp_dir("gif");
    let frames_dir = dir.path().join("frames");
    std::fs::create_dir_all(&frames_dir).unwrap();
    let gif = dir.path().join("preview.gif");
    ok(&render_sequence(
        dir.path(),
        &["--out", frames_dir.to_str().unwrap(), "--animation", gif.to_str().unwrap()],
    ));
    let decoder =
        image::codecs::gif::GifDecoder::new(BufReader::new(std::fs::File::open(&gif).unwrap())).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 4);
    for (i, frame) in frames.iter().enumerate() {
        assert_eq!(frame.delay().numer_denom_ms(), (100, 1), "10 fps");
        let rgb: Vec<u8> = frame.buffer().pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
        let png = rgb_of_png(&frames_dir.join(format!("frame_{i:05}.png")));
        assert_eq!(rgb.len(), png.len());
        let diffs: Vec<i32> =
            rgb.iter().zip(&png).map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs()).collect();
        let mean = f64::from(diffs.iter().sum::<i32>()) / diffs.len() as f64;
        let mut sorted = diffs.clone();
        sorted.sort_unstable();
        let p99 = sorted[sorted.len() * 99 / 100];
        // Measured: mean 0.76-0.91, 99th percentile 13-22 levels (NeuQuant, 256 colours).
        assert!(mean < 3.0 && p99 < 32, "frame {i}: mean {mean}, 99th percentile {p99}");
        if i == 0 {
            let last = rgb_of_png(&frames_dir.join("frame_00003.png"));
            let other =
                rgb.iter().zip(&last).map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs()).sum::<i32>();
            assert!(f64::from(other) / diffs.len() as f64 > 2.0 * mean, "frame 0 is frame 0, not frame 3");
        }
    }
}

#[test]
fn video_without_ffmpeg_says_how_to_install_it_before_rendering() {
    let dir = temp_dir("video");
    let video = dir.path().join("take.mp4");
    let seq = sequence(dir.path());
    let empty = dir.path().join("no-tools");
    std::fs::create_dir_all(&empty).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_yanimoji"))
        .args(["render", "--sequence", seq.to_str().unwrap(), "--video", video.to_str().unwrap()])
        .env("PATH", &empty)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("ffmpeg is not on PATH") && err.contains("apt-get install ffmpeg"), "{err}");
    assert!(!video.exists());
    let bad = run(&[
        "render",
        "--sequence",
        seq.to_str().unwrap(),
        "--animation",
        dir.path().join("a.webp").to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains(".png, .apng or .gif"));
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 2, "only the input and the empty PATH dir: {leftovers:?}");
}
