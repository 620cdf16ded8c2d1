#!/usr/bin/env python3
"""Reference outputs of dlib's face detector and 68-point shape predictor, for yanimoji's parity tests.

Run once from the repository root, after `cargo build --release`:

    pip install dlib-bin scikit-image      # PyPI; dlib 20.0.1 was used
    apt-get install libdlib-data           # the 68-point model, /usr/share/dlib/
    python3 tools/dlib_fixtures.py

It renders the bundled avatar with yanimoji itself (synth frames rendered through their own camera,
two lighting setups), adds one real photograph (scikit-image's astronaut, public domain), runs dlib
on every image and writes tests/fixtures/detect/: the images as PNG and dlib.json with, per image,
the detections for upsample 0 and 1 (boxes as dlib's inclusive rectangles, scores, filter index) and
the 68 points dlib predicts (integers, dlib's pixel-centre convention) for each detected box and for
one fixed box. The tests read only these files; they never need Python.
"""

import hashlib
import json
import os
import subprocess
import sys
import tempfile

import dlib
import numpy as np
from PIL import Image

OUT = os.path.join("tests", "fixtures", "detect")
BINARY = os.path.join("target", "release", "yanimoji")
MODEL = os.environ.get("YANIMOJI_DLIB_MODEL", "/usr/share/dlib/shape_predictor_68_face_landmarks.dat")

# (preset, yaw, pitch, roll, identity seed or None); yaw spans ±30°.
DEFAULT_LIGHT = [
    ("neutral", 0, 0, 0, None),
    ("smile", 0, 0, 0, None),
    ("surprise", 10, 0, 0, 1),
    ("anger", -10, 5, 0, None),
    ("sadness", 20, -5, 3, 2),
    ("disgust", -20, 0, 0, None),
    ("fear", 30, 0, 0, 3),
    ("wink_left", -30, 0, 0, None),
    ("wink_right", 15, 10, -4, 4),
    ("kiss", -15, -10, 0, None),
    ("jaw_left", 25, 5, 0, 5),
    ("jaw_right", -25, -5, 5, None),
    ("neutral", 30, 0, 0, None),
    ("neutral", -30, 0, 0, 6),
    ("smile", -30, 5, 0, None),
    ("surprise", 30, -10, 0, 7),
]
SIDE_LIGHT = [
    ("neutral", 0, 0, 0, None),
    ("smile", 20, 0, 0, 8),
    ("surprise", -20, 0, 0, None),
    ("anger", 0, 10, 0, 9),
    ("neutral", -30, 0, 0, None),
    ("kiss", 30, 0, 0, 10),
]
SIDE_LIGHT_FLAGS = ["--light-dir", "0.7,0.3,1", "--light-irradiance", "3.2", "--background", "0.18,0.18,0.2"]


def run(args):
    subprocess.run([BINARY] + args, check=True)


def render(name, preset, yaw, pitch, roll, identity_seed, extra):
    with tempfile.TemporaryDirectory() as tmp:
        line = os.path.join(tmp, "frame.jsonl")
        synth = ["synth", "--preset", preset, "--yaw", str(yaw), "--pitch", str(pitch), "--roll", str(roll), "--out", line]
        if identity_seed is not None:
            synth += ["--identity", "random", "--seed", str(identity_seed)]
        run(synth)
        frames = os.path.join(tmp, "frames")
        os.mkdir(frames)
        run(["render", "--sequence", line, "--spp", "16", "--out", frames] + extra)
        Image.open(os.path.join(frames, "frame_00000.png")).convert("RGB").save(os.path.join(OUT, name), optimize=True)


def rect(r):
    return [r.left(), r.top(), r.right(), r.bottom()]


def reference(name, detector, predictor):
    image = np.array(Image.open(os.path.join(OUT, name)).convert("RGB"))
    entry = {"file": name, "width": int(image.shape[1]), "height": int(image.shape[0]), "detections": {}}
    boxes = []
    for upsample in (0, 1):
        found, scores, filters = detector.run(image, upsample, 0.0)
        entry["detections"][str(upsample)] = [
            {"box": rect(r), "score": float(s), "filter": int(f)} for r, s, f in zip(found, scores, filters)
        ]
        boxes += [rect(r) for r in found]
    h, w = image.shape[:2]
    boxes.append([w // 4, h // 5, w - w // 4 - 1, h - h // 5 - 1])  # a fixed box, detector-free
    entry["shapes"] = []
    for box in boxes:
        shape = predictor(image, dlib.rectangle(*box))
        entry["shapes"].append({"box": box, "points": [[p.x, p.y] for p in shape.parts()]})
    return entry


def main():
    if not os.path.exists(BINARY):
        sys.exit(f"{BINARY} is missing: run `cargo build --release` first")
    os.makedirs(OUT, exist_ok=True)
    names = []
    for i, spec in enumerate(DEFAULT_LIGHT):
        names.append(f"render_{i:02}_{spec[0]}.png")
        render(names[-1], *spec, [])
    for i, spec in enumerate(SIDE_LIGHT):
        names.append(f"render_side_{i:02}_{spec[0]}.png")
        render(names[-1], *spec, SIDE_LIGHT_FLAGS)
    from skimage import data

    Image.fromarray(data.astronaut()).save(os.path.join(OUT, "astronaut.png"), optimize=True)
    names.append("astronaut.png")

    detector = dlib.get_frontal_face_detector()
    predictor = dlib.shape_predictor(MODEL)
    with open(MODEL, "rb") as f:
        model_md5 = hashlib.md5(f.read()).hexdigest()
    fixtures = {
        "about": "dlib's own outputs on these images (tools/dlib_fixtures.py); points are dlib's integers",
        "dlib_version": dlib.__version__,
        "model_md5": model_md5,
        "images": [reference(name, detector, predictor) for name in names],
    }
    with open(os.path.join(OUT, "dlib.json"), "w") as f:
        json.dump(fixtures, f, indent=1)
        f.write("\n")
    print(f"wrote {len(names)} images and dlib.json to {OUT}")


if __name__ == "__main__":
    main()
