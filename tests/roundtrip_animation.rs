//! `yanimoji roundtrip --sequence seq.jsonl --animation rt.png|.gif`: one frame per line of a
//! `synth` sequence, three panels wide, byte-identical from run to run; a bad line is an error
//! naming file:line that writes nothing.

mod cli_support;

use cli_support::{ok, run, temp_dir};

use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::Output;

use image::AnimationDecoder;

const FRAMES: u32 = 40;
const SIZE: u32 = 96;

/// A two-second synth sequence: a neutral first second, then an expression and a head turn.
fn synth(dir: &Path) -> PathBuf {
    let seq = dir.join("seq.jsonl");
    let frames = FRAMES.to_string();
    ok(&run(&["synth", "--frames", &frames, "--fps", "20", "--seed", "3", "--out", seq.to_str().unwrap()]));
    seq
}

fn roundtrip(seq: &Path, animation: &Path, extra: &[&str]) -> Output {
    let size = SIZE.to_string();
    let mut args = vec![
        "roundtrip",
        "--sequence",
        seq.to_str().unwrap(),
        "--animation",
        animation.to_str().unwrap(),
        "--size",
        &size,
        "--spp",
        "2",
    ];
    args.extend(extra);
    run(&args)
}

/// Three panels side by side, and the grid's gaps around them.
fn assert_three_panels(width: u32, height: u32) {
    assert!((3 * SIZE..3 * SIZE + 16).contains(&width), "width {width}: three {SIZE} px panels");
    assert!((SIZE..SIZE + 16).contains(&height), "height {height}: one row of panels");
}

#[test]
fn the_apng_has_a_frame_per_line_three_panels_wide_and_is_deterministic() {
    let dir = temp_dir("apng");
    let seq = synth(dir.path());
    let apng = dir.path().join("rt.png");
    let out = roundtrip(&seq, &apng, &["--mapper", "solve"]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("40 frames through solve"));
    let decoder = png::Decoder::new(BufReader::new(std::fs::File::open(&apng).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let count = reader.info().animation_control().expect("an APNG has acTL").num_frames;
    assert_eq!(count, FRAMES);
    let (width, height) = (reader.info().width, reader.info().height);
    assert_three_panels(width, height);
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut decoded = 0;
    let mut first: Option<Vec<u8>> = None;
    let mut last = Vec::new();
    for _ in 0..count {
        let info = reader.next_frame(&mut buf).unwrap();
        let fc = reader.info().frame_control().copied().unwrap();
        assert_eq!((fc.width, fc.height), (width, height), "whole frames");
        last = buf[..info.buffer_size()].to_vec();
        first.get_or_insert_with(|| last.clone());
        decoded += 1;
    }
    assert_eq!(decoded, FRAMES);
    assert_ne!(first.unwrap(), last, "the face moves between the neutral start and the end");

    let again = dir.path().join("again.png");
    ok(&roundtrip(&seq, &again, &["--mapper", "solve"]));
    assert_eq!(std::fs::read(&apng).unwrap(), std::fs::read(&again).unwrap(), "byte-identical");
}

#[test]
fn the_gif_has_a_frame_per_line() {
    let dir = temp_dir("gif");
    let seq = synth(dir.path());
    let gif = dir.path().join("rt.gif");
    ok(&roundtrip(&seq, &gif, &["--mapper", "seed"]));
    let decoder =
        image::codecs::gif::GifDecoder::new(BufReader::new(std::fs::File::open(&gif).unwrap())).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), FRAMES as usize);
    let (width, height) = frames[0].buffer().dimensions();
    assert_three_panels(width, height);
}

#[test]
fn a_line_without_truth_is_an_error_naming_its_line_and_writes_nothing() {
    let dir = temp_dir("bad");
    let seq = synth(dir.path());
    let text = std::fs::read_to_string(&seq).unwrap();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, line)| {
            if i == 24 {
                let mut value: serde_json::Value = serde_json::from_str(line).unwrap();
                value.as_object_mut().unwrap().remove("truth");
                value.to_string()
            } else {
                line.to_owned()
            }
        })
        .collect();
    std::fs::write(&seq, lines.join("\n") + "\n").unwrap();
    let apng = dir.path().join("rt.png");
    let out = roundtrip(&seq, &apng, &["--mapper", "solve"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("{}:25", seq.display())), "{stderr}");
    assert!(!apng.exists(), "nothing is written");

    // A line whose landmarks are broken, likewise.
    let broken: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, line)| {
            if i == 30 {
                line.replacen("\"landmarks\":[[", "\"landmarks\":[[\"x\",", 1)
            } else {
                line.to_owned()
            }
        })
        .collect();
    std::fs::write(&seq, broken.join("\n") + "\n").unwrap();
    let out = roundtrip(&seq, &apng, &["--mapper", "solve"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("{}:31", seq.display())), "{stderr}");
    assert!(!apng.exists(), "nothing is written");

    let out = roundtrip(&seq, &apng, &["--landmarks", "detector"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--landmarks detector with --sequence"));
}
