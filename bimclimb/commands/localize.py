"""``bimclimb localize``: camera images -> poses of the swinging end in the map's world frame."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click


@click.command("localize")
@click.argument("images", type=click.Path(path_type=Path))
@click.option("--map", "map_path", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="climbing map (JSON) whose markers the camera sees")
@click.option("--camera", "camera_path", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="camera calibration: OpenCV FileStorage, ROS camera_info or Kalibr camchain YAML")
@click.option("--hand-eye", "hand_eye_path", type=click.Path(path_type=Path, dir_okay=False),
              help="T_camera_end (YAML/JSON); identity when omitted")
@click.option("--hand-eye-is-camera-to-gripper", "camera_to_gripper", is_flag=True,
              help="the hand-eye file is cv2.calibrateHandEye output (camera-to-gripper): invert it")
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False),
              help="poses as JSON lines (default: stdout)")
@click.option("--tum", "tum_path", type=click.Path(path_type=Path, dir_okay=False),
              help="also write T_world_end in TUM format (t tx ty tz qx qy qz qw)")
@click.option("--fps", type=float,
              help="frame rate: image i is at i / FPS s.  Without it: the timestamps in the file names "
                   "(decimal seconds, or epoch s/ms/us/ns) when every name has one, else i / 30 s "
                   "(frame counters, render's own names); a video keeps its own clock")
@click.option("--report", "report_path", type=click.Path(path_type=Path, dir_okay=False),
              help="write counts and timing as JSON")
@click.option("--method", type=click.Choice(["fused", "nearest"]), default="fused", show_default=True,
              help="fused: every visible map marker in one PnP; nearest: the paper's marker nearest the image centre")
@click.option("--refine", type=click.Choice(["edges", "subpix", "contour", "apriltag", "none"]), default="edges",
              show_default=True, help="corner refinement")
@click.option("--rescale", is_flag=True, help="accept images of another size than the calibration's (scales K)")
@click.option("--max-reprojection-px", type=float, default=2.0, show_default=True,
              help="a pose with a larger RMS reprojection error is not a fix")
@click.option("-q", "--quiet", is_flag=True, help="no summary on stderr")
def localize_cmd(images, map_path, camera_path, hand_eye_path, camera_to_gripper, output, tum_path, fps,
                 report_path, method, refine, rescale, max_reprojection_px, quiet):
    """Locate the camera and the swinging end from IMAGES (a folder, an image or a video)."""
    from ..camera import read_camera, read_hand_eye
    from ..errors import InputError
    from ..io import read_map, write_atomic
    from ..localize import Localizer, PoseRecord, iter_frames, summarize, times_source, tum_text
    from ..report import plural

    if fps is not None and not fps > 0:
        raise click.BadParameter("must be > 0", param_hint="--fps")
    t0 = time.perf_counter()
    climbing_map = read_map(map_path)
    camera = read_camera(camera_path)
    if hand_eye_path is None and camera_to_gripper:
        raise InputError("--hand-eye-is-camera-to-gripper given without --hand-eye")
    T_camera_end = read_hand_eye(hand_eye_path, inverse=camera_to_gripper)
    loc = Localizer(climbing_map, camera, T_camera_end, method=method, refine=refine, rescale=rescale,
                    max_reprojection_px=max_reprojection_px)
    if not quiet:
        for w in loc.map_warnings:
            click.echo(f"bimclimb: warning: {map_path}: {w}", err=True)
    clock = times_source(images, fps)
    if output:
        for p in (output, tum_path, report_path):
            if p is not None and not (p.parent if str(p.parent) else Path(".")).is_dir():
                raise InputError(f"{p}: folder {p.parent} does not exist")
    records: list[PoseRecord] = []
    lines: list[str] = []
    for frame in iter_frames(images, fps):
        if frame.image is None:
            click.echo(f"bimclimb: warning: {frame.name}: {frame.error}", err=True)
            rec = PoseRecord(image=frame.name, ok=False, reason=f"unreadable image: {frame.error}", method=method)
        else:
            rec = loc.locate(frame.image, frame.name)
        rec.time = frame.time
        records.append(rec)
        line = json.dumps(rec.to_json(), separators=(",", ":"))
        if output:
            lines.append(line)
        else:
            click.echo(line)
    if output:
        write_atomic(output, "".join(line + "\n" for line in lines))
    if tum_path:
        write_atomic(tum_path, tum_text(records, comment=f"bimclimb localize: T_world_end, world frame of {map_path.name}"))
    total = time.perf_counter() - t0
    report = summarize(records, total, method=method, refine=refine, map=str(map_path), camera=str(camera_path),
                       images_source=str(images), times=clock)
    if report_path:
        write_atomic(report_path, json.dumps(report, indent=1) + "\n")
    if not quiet:
        ms = report["ms_per_image"]
        click.echo(f"{images}: {report['ok']}/{plural(report['images'], 'image')} located ({method}, {refine}); "
                   f"median {ms['median']} ms, p95 {ms['p95']} ms an image; {total:.2f} s", err=True)
        if tum_path:
            click.echo(f"{tum_path}: T_world_end, times from {clock}", err=True)
