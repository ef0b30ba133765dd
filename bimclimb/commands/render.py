"""``bimclimb render``: synthetic camera views of a map's markers, with their ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("render")
@click.argument("map_path", metavar="MAP", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--camera", "camera_path", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="camera calibration (OpenCV FileStorage, ROS camera_info or Kalibr camchain YAML)")
@click.option("--poses", "poses_path", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help='JSON list (or JSONL) of {"name", "T_world_camera"}')
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(path_type=Path, file_okay=False),
              help="folder for <name>.png and truth.jsonl (created)")
@click.option("--hand-eye", "hand_eye_path", type=click.Path(path_type=Path, dir_okay=False),
              help="T_camera_end: also write the true T_world_end")
@click.option("--hand-eye-is-camera-to-gripper", "camera_to_gripper", is_flag=True,
              help="the hand-eye file is cv2.calibrateHandEye output (camera-to-gripper)")
@click.option("--seed", type=int, default=0, show_default=True, help="seed of every random choice (image i uses seed + i)")
@click.option("--supersample", type=click.IntRange(1, 16), default=4, show_default=True, help="sub-samples a pixel per axis")
@click.option("--quiet-zone", type=float, default=1.0, show_default=True, help="white margin, in modules")
@click.option("--blur", type=float, default=0.0, show_default=True, help="Gaussian blur sigma (px)")
@click.option("--motion-blur", nargs=2, type=float, default=(0.0, 0.0), metavar="LENGTH ANGLE",
              help="motion blur length (px) and direction (degrees)")
@click.option("--noise", type=float, default=0.0, show_default=True, help="sensor noise sigma (grey levels)")
@click.option("--gain", type=float, default=1.0, show_default=True, help="exposure x gain (< 1 dims)")
@click.option("--gamma", type=float, default=1.0, show_default=True)
@click.option("--occluders", type=click.IntRange(0), default=0, show_default=True, help="random occluding rectangles")
@click.option("--behind", type=click.Choice(["mirror", "hide"]), default="mirror", show_default=True,
              help="markers seen from behind through the glass: draw mirrored and dimmed, or leave out")
@click.option("--color", is_flag=True, help="write BGR images instead of grey")
@click.option("-q", "--quiet", is_flag=True)
def render_cmd(map_path, camera_path, poses_path, out_dir, hand_eye_path, camera_to_gripper, seed, supersample,
               quiet_zone, blur, motion_blur, noise, gain, gamma, occluders, behind, color, quiet):
    """Render what a camera sees of MAP's markers from each pose of --poses."""
    from ..camera import read_camera, read_hand_eye
    from ..errors import InputError
    from ..io import read_map
    from ..render import RenderOptions, read_poses
    from ..report import plural

    climbing_map = read_map(map_path)
    camera = read_camera(camera_path)
    poses = read_poses(poses_path)
    T_camera_end = read_hand_eye(hand_eye_path, inverse=camera_to_gripper) if hand_eye_path else None
    base = RenderOptions(supersample=supersample, quiet_zone=quiet_zone, blur_sigma=blur,
                         motion_length=motion_blur[0], motion_angle=motion_blur[1], noise_sigma=noise, gain=gain,
                         gamma=gamma, occluders=occluders, behind=behind, color=color, seed=seed)
    base.validate()
    created = not out_dir.exists()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{out_dir}: cannot create the folder ({exc.strerror or exc})") from None
    written: list[Path] = []
    try:
        _render_all(climbing_map, camera, poses, poses_path, base, seed, T_camera_end, out_dir, written)
    except BaseException:  # a failing run leaves no partial output: the files it added go
        for p in written:
            p.unlink(missing_ok=True)
        if created:
            try:
                out_dir.rmdir()
            except OSError:
                pass
        raise
    if not quiet:
        click.echo(f"{plural(len(poses), 'view')} -> {out_dir}", err=True)


def _render_all(climbing_map, camera, poses, poses_path, base, seed, T_camera_end, out_dir: Path,
                written: list[Path]) -> None:
    import dataclasses

    import cv2
    import numpy as np

    from ..errors import InputError
    from ..io import write_atomic
    from ..render import RenderOptions, render_view

    lines = []
    images: list[tuple[Path, bytes]] = []
    for i, pose in enumerate(poses):
        opts = dataclasses.replace(base, seed=seed + i)
        if pose["options"]:
            opts = RenderOptions.from_dict({**dataclasses.asdict(opts), **pose["options"]},
                                           f"{poses_path}: pose {pose['name']}")
        img, truth = render_view(climbing_map, camera, pose["T_world_camera"], opts)
        ok, buf = cv2.imencode(".png", img)
        if not ok:  # pragma: no cover
            raise InputError(f"{pose['name']}: PNG encoding failed")
        file_name = f"{pose['name']}.png"
        images.append((out_dir / file_name, buf.tobytes()))
        entry = {"name": pose["name"], "image": file_name, **truth}
        if T_camera_end is not None:
            entry["T_camera_end"] = T_camera_end.tolist()
            entry["T_world_end"] = (np.asarray(truth["T_world_camera"]) @ T_camera_end).tolist()
        lines.append(json.dumps(entry, separators=(",", ":")))
    # every view is rendered before the first file is written: a failing pose leaves the
    # folder as it was (PNG files are small: they wait in memory)
    images.append((out_dir / "truth.jsonl", "".join(line + "\n" for line in lines).encode()))
    for path, data in images:
        if not path.exists():
            written.append(path)
        write_atomic(path, data)
