"""Command line: a thin shell over the library.

Exit codes: 0 success; 1 bad input (one line ``bimclimb: error: ...`` on stderr); 2 bad
usage (click); anything else is a bug and prints a traceback.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from .errors import BimclimbError


#: subcommands that live in their own modules, imported only when used (``--help`` stays
#: instant): name -> "module:attribute".  A module that is not there yet is left out.
LAZY_COMMANDS = {
    "export": "bimclimb.commands.export:export_cmd",
    "info": "bimclimb.commands.info:info_cmd",
    "validate": "bimclimb.commands.validate:validate_cmd",
    "view": "bimclimb.commands.view:view_cmd",
    "markers": "bimclimb.commands.markers:markers_cmd",
    "localize": "bimclimb.commands.localize:localize_cmd",
    "render": "bimclimb.commands.render:render_cmd",
    "plan": "bimclimb.commands.plan:plan_cmd",
    "correct": "bimclimb.commands.correct:correct_cmd",
    "simulate": "bimclimb.commands.simulate:simulate_cmd",
    "rgbd-synth": "bimclimb.commands.rgbd_synth:rgbd_synth_cmd",
    "track": "bimclimb.commands.track:track_cmd",
    "fuse": "bimclimb.commands.fuse:fuse_cmd",
}


class _Group(click.Group):
    def list_commands(self, ctx):
        names = set(super().list_commands(ctx))
        names |= {n for n in LAZY_COMMANDS if self.get_command(ctx, n) is not None}
        return sorted(names)

    def get_command(self, ctx, name):
        cmd = super().get_command(ctx, name)
        if cmd is not None or name not in LAZY_COMMANDS:
            return cmd
        import importlib

        module, attr = LAZY_COMMANDS[name].split(":")
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name == module:
                return None
            raise
        return getattr(mod, attr)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except BimclimbError as exc:
            click.echo(f"bimclimb: error: {exc}", err=True)
            ctx.exit(exc.exit_code)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="bimclimb")
def main() -> None:
    """bimclimb: IFC building models to climbing maps for biped wall-climbing robots."""


@main.command("compile")
@click.argument("model", type=click.Path(path_type=Path, dir_okay=True))
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False),
              help="map file to write (default: MODEL with .map.json beside it)")
@click.option("--rules", "rules_path", type=click.Path(path_type=Path, dir_okay=False),
              help="TOML rules file overriding the default classification")
@click.option("--panels-under", multiple=True, metavar="CLASS",
              help="also take the IfcPlate parts of this class as panels (e.g. IfcWindow); repeatable")
@click.option("--walls", "wall_sel", multiple=True, metavar="SELECTOR",
              help="elements matching this ifcopenshell selector are walls (e.g. IfcWall); repeatable")
@click.option("--frames", "frame_sel", multiple=True, metavar="SELECTOR", help="... are frames; repeatable")
@click.option("--envelopes", "env_sel", multiple=True, metavar="SELECTOR", help="... are enveloped obstacles; repeatable")
@click.option("--ignore", "ignore_sel", multiple=True, metavar="SELECTOR", help="... are left out; repeatable")
@click.option("--mcap", "mcap_path", type=click.Path(path_type=Path, dir_okay=False),
              help="also write the map as MCAP for Foxglove (scene, marker frames, the map itself)")
@click.option("--allow-empty", is_flag=True, help="write a map even when no climbable panel is found")
@click.option("--report", "report_path", type=click.Path(path_type=Path, dir_okay=False),
              help="write counts, warnings and stage times as JSON")
@click.option("--jobs", type=click.IntRange(min=1), default=None, metavar="N",
              help="worker processes for the per-element stages (default: the cores available); same map")
@click.option("--kernel-timeout", type=click.FloatRange(min=0), default=60.0, show_default=True, metavar="SECONDS",
              help="seconds the geometry kernel may spend on one element before it is skipped with a warning "
                   "(0: no limit)")
@click.option("-q", "--quiet", is_flag=True, help="no summary on stderr")
def compile_cmd(model, output, rules_path, panels_under, wall_sel, frame_sel, env_sel, ignore_sel,
                mcap_path, allow_empty, report_path, jobs, kernel_timeout, quiet):
    """Compile an IFC MODEL into a climbing map (walls, markers, frames)."""
    from .compiler.pipeline import compile_model
    from .io import write_atomic, write_map
    from .rules import Rule, check_class, check_selector, load_rules

    for flag, values in (("--walls", wall_sel), ("--frames", frame_sel), ("--envelopes", env_sel),
                         ("--ignore", ignore_sel)):
        for value in values:
            check_selector(value, flag)
    for value in panels_under:
        check_class(value, "--panels-under")
    extra = ([Rule(select=s, role="wall") for s in wall_sel] + [Rule(select=s, role="frame") for s in frame_sel]
             + [Rule(select=s, role="envelope") for s in env_sel] + [Rule(select=s, role="ignore") for s in ignore_sel])
    rules = load_rules(rules_path, extra=extra)
    if panels_under:
        rules = rules.model_copy(update={"panel_containers": list(dict.fromkeys(rules.panel_containers + list(panels_under)))})
    output = output or default_output(model)
    from .io import check_folder

    for path in (output, report_path, mcap_path):  # fail before writing the first of them
        if path is not None:
            check_folder(path)
    t0 = time.perf_counter()  # the report's clock: from opening the file to writing the map
    from .progress import StageProgress

    progress = StageProgress(sys.stderr) if not quiet and sys.stderr.isatty() else None
    try:
        result = compile_model(model, rules, allow_empty=allow_empty, progress=progress, start_time=t0, jobs=jobs,
                               kernel_timeout=kernel_timeout or None)
    finally:
        if progress is not None:
            progress.close()
    write_map(output, result.map)
    report = result.report.model_copy(update={"total_seconds": round(time.perf_counter() - t0, 6)})
    if report_path:
        write_atomic(report_path, report.model_dump_json(indent=1) + "\n")
    if mcap_path:
        from .mcap_export import write_mcap

        write_mcap(result.map, mcap_path)
    if not quiet:
        click.echo(f"{model} -> {output}" + (f" and {mcap_path}" if mcap_path else ""), err=True)
        for line in report.summary_lines():
            click.echo(line, err=True)


def default_output(model: Path) -> Path:
    name = model.name
    stem = name[: -len(".ifc")] if name.lower().endswith(".ifc") else name
    return model.with_name(stem + ".map.json")


@main.command("schema")
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False), help="write here instead of stdout")
def schema_cmd(output):
    """Print the climbing map's JSON Schema (generated from the models)."""
    from .climbmap import json_schema_text
    from .io import write_atomic

    text = json_schema_text()
    if output:
        write_atomic(output, text)
    else:
        click.echo(text, nl=False)


if __name__ == "__main__":  # pragma: no cover
    main()
