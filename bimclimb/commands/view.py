"""``bimclimb view MAP.json``: browse a climbing map in 3D (viser), with optional overlays."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("view")
@click.argument("map_path", metavar="MAP.json", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--host", default="127.0.0.1", show_default=True,
              help="address to listen on (0.0.0.0 shares the view on the network)")
@click.option("--port", default=8080, show_default=True, type=int,
              help="port to listen on (0: any free port)")
@click.option("--poses", "poses_path", type=click.Path(path_type=Path, dir_okay=False), metavar="POSES.jsonl",
              help="overlay localised camera and end poses (the localize command's output)")
@click.option("--plan", "plan_path", type=click.Path(path_type=Path, dir_okay=False), metavar="PLAN.json",
              help="overlay a foothold plan")
def view_cmd(map_path, host, port, poses_path, plan_path):
    """Show MAP.json in the browser: walls, frames, envelopes, markers; Ctrl-C stops."""
    from ..preview import serve, url_of, wait

    server, _ = serve(map_path, host=host, port=port, poses_path=poses_path, plan_path=plan_path, block=False)
    click.echo(url_of(server, host))
    click.echo(f"bimclimb view: serving {map_path}; Ctrl-C to stop", err=True)
    wait(server)
