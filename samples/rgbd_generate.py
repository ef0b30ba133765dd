#!/usr/bin/env python3
"""Regenerate samples/rgbd/ (a tiny synthetic RGB-D folder and what track / fuse write for it)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = Path("samples") / "rgbd"     # relative to ROOT: the outputs name no one's checkout


def main() -> int:
    cli = [sys.executable, "-m", "bimclimb.cli"]
    shutil.rmtree(ROOT / HERE / "seq", ignore_errors=True)
    steps = [
        ["rgbd-synth", "-o", HERE / "seq", "--path", "3", "--duration", "0.2", "--depth-size", "256x212",
         "--color-size", "320x180", "--background-frames", "1", "--imu", "hard"],
        ["track", HERE / "seq", "--camera", HERE / "seq/depth_camera.yaml", "--robot", HERE / "robot_box.yaml",
         "-o", HERE / "track.jsonl", "--tum", HERE / "track.tum", "-q"],
        ["fuse", "--imu", HERE / "seq/imu.csv", "--track", HERE / "track.jsonl", "-o", HERE / "fused.jsonl", "-q"],
    ]
    for step in steps:
        subprocess.run([*cli, *map(str, step)], check=True, cwd=ROOT)
    (ROOT / HERE / "seq" / "robot_box.yaml").unlink()   # the sample robot lives beside the folder
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
