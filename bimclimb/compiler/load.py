"""Stage 1, load: open an IFC file (IFC2X3, IFC4, IFC4X3), record its source.

Length contract: ``ifc_length * unit_scale = metres`` (``ifcopenshell.util.unit``); the
geometry kernel already yields metres, so the scale is applied only to values read from
properties (a marker's ``Size``).
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import ifcopenshell
import ifcopenshell.util.unit

from ..climbmap import MapConversion, Source
from ..errors import InputError

SUPPORTED_SCHEMAS = ("IFC2X3", "IFC4", "IFC4X3")


@dataclass(frozen=True)
class LoadedModel:
    path: Path
    file: ifcopenshell.file
    source: Source
    unit_scale: float
    #: problems that do not stop the compile: (warning code, message), e.g. an unknown
    #: length unit (``length-unit``), references to missing entities (``dangling-reference``)
    warnings: tuple[tuple[str, str], ...] = ()
    project_guid: str | None = None


def load_model(path: str | Path) -> LoadedModel:
    """Open ``path`` as IFC; one-line :class:`InputError` naming the file on any failure."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    head = data[:4096].lstrip(b"\xef\xbb\xbf").lstrip()
    if not head.startswith(b"ISO-10303-21"):
        if head.startswith(b"PK"):
            raise InputError(f"{path}: a zip archive (IFCZIP?), not an IFC-SPF text file; unzip it first")
        if head.startswith(b"<"):
            raise InputError(f"{path}: XML (ifcXML?), not an IFC-SPF text file")
        raise InputError(f"{path}: not an IFC file (no ISO-10303-21 header)")
    tail = data[-512:].rstrip()
    if not tail.endswith(b"END-ISO-10303-21;"):
        raise InputError(f"{path}: truncated IFC file (no END-ISO-10303-21; at the end)")
    declared = _declared_schema(data[:8192])
    if declared and not declared.upper().startswith(SUPPORTED_SCHEMAS):
        raise InputError(
            f"{path}: IFC schema {declared} is not supported (supported: IFC2X3, IFC4, IFC4X3); "
            "re-export the model as IFC2X3 or IFC4"
        )
    log_before = ifcopenshell.get_log() if hasattr(ifcopenshell, "get_log") else ""
    try:
        f = ifcopenshell.open(str(path))
    except Exception as exc:  # ifcopenshell raises bare exceptions for parse errors
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{path}: cannot parse IFC ({msg})") from None
    if f.schema not in ("IFC2X3", "IFC4", "IFC4X3"):
        raise InputError(f"{path}: IFC schema {f.schema} is not supported")
    if not f.by_type("IfcProject"):
        raise InputError(f"{path}: no IfcProject (not a complete IFC model)")
    scale, unit_warning = _length_unit_scale(f)
    warnings = ((("length-unit", f"{path}: {unit_warning}"),) if unit_warning else ()) + _dangling(
        path, ifcopenshell.get_log() if hasattr(ifcopenshell, "get_log") else "", log_before)
    source = Source(
        file=path.name,
        sha256=hashlib.sha256(data).hexdigest(),
        schema=f.schema_identifier if hasattr(f, "schema_identifier") else f.schema,
        application=_application(f),
        length_unit_scale=scale,
        map_conversion=_map_conversion(f),
    )
    project = f.by_type("IfcProject")[0]
    return LoadedModel(path=path, file=f, source=source, unit_scale=scale, warnings=warnings,
                       project_guid=getattr(project, "GlobalId", None))


_DANGLING = re.compile(r"Instance reference #(\d+) used by instance #(\d+)")


def _dangling(path: Path, log: str, before: str) -> tuple[tuple[str, str], ...]:
    """A ``dangling-reference`` warning when the parser found references to entities the
    file does not hold (a truncated or hand-edited file): the elements using them may lose
    their geometry, and their warnings then say only that the kernel made nothing."""
    text = log.removeprefix(before)  # (the log empties when read: then all of it is new)
    found = _DANGLING.findall(text)
    if not found:
        return ()
    missing = sorted({int(m) for m, _ in found})
    users = sorted({int(u) for _, u in found})
    more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
    message = (f"{path}: {len(found)} reference{'s' if len(found) > 1 else ''} to entities the file does not hold "
               f"(#{', #'.join(map(str, missing[:3]))}{more}, used by #{users[0]}"
               f"{' and others' if len(users) > 1 else ''}): elements using them may have no geometry")
    return (("dangling-reference", message),)


def _length_unit_scale(f: ifcopenshell.file) -> tuple[float, str | None]:
    """``(file length unit x scale = metres, warning)``: a missing or unknown length unit
    is read as metres, with a warning saying so."""
    try:
        unit = ifcopenshell.util.unit.get_project_unit(f, "LENGTHUNIT")
    except Exception:
        unit = None
    if unit is None:
        return 1.0, "no length unit in the project's IfcUnitAssignment; lengths read as metres"
    try:
        scale = float(ifcopenshell.util.unit.calculate_unit_scale(f))
    except Exception:
        scale = float("nan")
    if not (math.isfinite(scale) and scale > 0):
        name = getattr(unit, "Name", None) or unit.is_a()
        return 1.0, f"length unit {name!r} ({unit.is_a()} #{unit.id()}) not understood; lengths read as metres"
    if unit.is_a("IfcSIUnit") and str(getattr(unit, "Name", "")).upper() != "METRE":
        return 1.0, f"length unit {unit.Name!r} (IfcSIUnit #{unit.id()}) is not a length; lengths read as metres"
    return scale, None


def _declared_schema(head: bytes) -> str | None:
    import re

    m = re.search(rb"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", head)
    return m.group(1).decode("ascii", "replace") if m else None


def _application(f: ifcopenshell.file) -> str | None:
    try:
        for app in f.by_type("IfcApplication"):
            parts = [app.ApplicationFullName, app.Version]
            text = " ".join(p for p in parts if p)
            if text:
                return text
    except Exception:
        pass
    try:
        name = f.header.file_name
        for value in (name.originating_system, name.preprocessor_version):
            if value:
                return str(value)
    except Exception:
        pass
    return None


def _map_conversion(f: ifcopenshell.file) -> MapConversion | None:
    if f.schema == "IFC2X3":
        return None
    convs = f.by_type("IfcMapConversion")
    if not convs:
        return None
    c = convs[0]
    crs = getattr(c, "TargetCRS", None)
    return MapConversion(
        eastings=float(c.Eastings or 0.0),
        northings=float(c.Northings or 0.0),
        orthogonal_height=float(c.OrthogonalHeight or 0.0),
        x_axis_abscissa=None if c.XAxisAbscissa is None else float(c.XAxisAbscissa),
        x_axis_ordinate=None if c.XAxisOrdinate is None else float(c.XAxisOrdinate),
        scale=None if c.Scale is None else float(c.Scale),
        target_crs=getattr(crs, "Name", None) if crs is not None else None,
    )
