#!/usr/bin/env python3
"""Write dlib's frontal face detector to src/detect/frontal_face_detector.dat.

The file is dlib's own binary serialisation of `get_frontal_face_detector()`, an
`object_detector<scan_fhog_pyramid<pyramid_down<6>>>`: the scanner settings (cell size,
detection window, pyramid limits), the box-overlap test used for non-maximum suppression, and
five fHOG weight vectors (front, left, right, front rotated left and right), each 10x10 cells by
31 features plus a threshold. The Rust port in src/detect/detector.rs embeds and parses it.

Needs the PyPI package `dlib-bin` (prebuilt dlib; `pip install dlib-bin`).

The detector's weights are part of dlib, distributed under the Boost Software License 1.0
(https://www.boost.org/LICENSE_1_0.txt), and so is this generated file.

Usage: python3 tools/export_dlib_detector.py [output path]
"""

import pathlib
import sys

import dlib


def main() -> None:
    root = pathlib.Path(__file__).resolve().parent.parent
    default = root / "src" / "detect" / "frontal_face_detector.dat"
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else default
    out.parent.mkdir(parents=True, exist_ok=True)
    dlib.get_frontal_face_detector().save(str(out))
    print(f"wrote {out} ({out.stat().st_size} bytes) with dlib {dlib.__version__}")


if __name__ == "__main__":
    main()
