"""``bimclimb info MAP.json [--json]``: what a map holds."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("info")
@click.argument("map_path", metavar="MAP.json", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="print the summary as JSON")
def info_cmd(map_path: Path, as_json: bool) -> None:
    """Counts, extents, wall areas and markers per wall of MAP.json."""
    from ..mapinfo import info_lines, map_info
    from ..validate import load_map_file

    climbing_map, _, warns = load_map_file(map_path)
    for w in warns:
        click.echo(f"bimclimb: warning: {w}", err=True)
    info = map_info(climbing_map)
    if as_json:
        click.echo(json.dumps(info, indent=1, ensure_ascii=False))
    else:
        click.echo(f"map: {map_path}")
        for line in info_lines(info):
            click.echo(line)
