"""``bimclimb track``: a fixed RGB-D camera's frames -> the robot's positions and chassis normals."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click


@click.command("track")
@click.argument("rgbd_dir", type=click.Path(path_type=Path))
@click.option("--camera", "camera_path", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="depth camera calibration (OpenCV FileStorage, ROS camera_info or Kalibr camchain YAML)")
@click.option("--robot", "robot_path", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="robot body description (box: length, width, height H)")
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path, dir_okay=False), help="TRACK.jsonl")
@click.option("--tum", "tum_path", type=click.Path(path_type=Path, dir_okay=False), help="also write T_world_robot as TUM")
@click.option("--map", "map_path", type=click.Path(path_type=Path, dir_okay=False),
              help="climbing map: the chassis normal from the wall the robot is on")
@click.option("--background-frames", "bg_frames", type=click.IntRange(3, 1000),
              help="build the background from the per-pixel median of the first N frames (the robot moving "
                   "through them) instead of the folder's background capture")
@click.option("--no-color", is_flag=True, help="do not read the colour frames")
@click.option("-q", "--quiet", is_flag=True)
def track_cmd(rgbd_dir, camera_path, robot_path, output, tum_path, map_path, bg_frames, no_color, quiet):
    """Track the robot through the RGB-D folder RGBD_DIR (seed 001 §3.2-3.4)."""
    import numpy as np

    from ..camera import read_camera
    from ..errors import InputError
    from ..io import write_atomic
    from ..rgbd.models import read_robot
    from ..rgbd.sequence import Sequence, read_color, read_depth, tum_text
    from ..rgbd.track import Background, RgbdTracker

    t0 = time.perf_counter()
    camera = read_camera(camera_path)
    robot = read_robot(robot_path)
    seq = Sequence(rgbd_dir)
    meta = seq.meta
    size = (camera.width, camera.height)
    if (meta.depth_width, meta.depth_height) != size:
        raise InputError(f"{rgbd_dir / 'sequence.yaml'}: depth frames are {meta.depth_width}x{meta.depth_height}, "
                         f"{camera_path} is calibrated for {size[0]}x{size[1]}")
    for p in (output, tum_path):
        if p is not None and not (p.parent if str(p.parent) else Path(".")).is_dir():
            raise InputError(f"{p}: folder {p.parent} does not exist")
    walls = None
    if map_path is not None:
        from ..fuse.run import walls_from_map
        from ..io import read_map

        if meta.T_world_rgbd is None:
            raise InputError(f"{rgbd_dir / 'sequence.yaml'}: --map needs T_world_rgbd (the camera's pose in the map)")
        walls = walls_from_map(read_map(map_path))
    if bg_frames is not None:
        bg = Background.from_median([read_depth(fr.depth, size).astype(np.float64) * meta.depth_scale
                                     for fr in seq.frames[:bg_frames]], camera)
    elif meta.background:
        bg = Background.from_frames(seq.background_depth_m(size), camera)
    else:
        raise InputError(f"{rgbd_dir / 'sequence.yaml'}: no background capture listed: give --background-frames N")
    color_cam = None
    bg_color = None
    use_color = not no_color and meta.color is not None and meta.background_color is not None
    if use_color:
        from ..camera import Camera

        c = meta.color
        color_cam = Camera(np.array(c.K), np.array(c.dist), c.width, c.height, name="color")
        bg_color = seq.background_color()
    T_depth_color = meta.T_depth_color if meta.T_depth_color is not None else np.eye(4).tolist()
    tracker = RgbdTracker(camera, robot, bg, meta.T_world_rgbd, walls=walls, color_camera=color_cam,
                          T_depth_color=T_depth_color, background_color=bg_color)
    records, lines = [], []
    for fr in seq.frames:
        depth = read_depth(fr.depth, size)
        color = read_color(fr.color, (color_cam.width, color_cam.height)) if use_color and fr.color else None
        rec = tracker.track(depth, meta.depth_scale, name=fr.depth.relative_to(seq.folder).as_posix(), time=fr.time, color=color)
        records.append(rec)
        lines.append(json.dumps(rec.to_json(), separators=(",", ":")))
    write_atomic(output, "".join(line + "\n" for line in lines))
    if tum_path:
        write_atomic(tum_path, tum_text(records, f"bimclimb track: T_{records[0].frame_id if records else 'world'}_robot of {rgbd_dir}"))
    if not quiet:
        ok = sum(r.ok for r in records)
        ms = np.median([r.ms for r in records]) if records else 0.0
        click.echo(f"{rgbd_dir}: robot found in {ok}/{len(records)} frames; median {ms:.1f} ms a frame; "
                   f"{time.perf_counter() - t0:.2f} s", err=True)
