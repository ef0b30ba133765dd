"""Stage 2, classify (Algorithm 1's FILTERCOMPONENT): panels, markers, frames, envelopes.

Classification goes by class, predefined type, aggregation and properties, never by name.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import ifcopenshell
import ifcopenshell.util.element as uel

from ..errors import ModelError, RulesError
from ..aruco import DICTIONARIES, canonical_name, dictionary_size
from ..rules import NEVER, Rules
from .load import LoadedModel


CONTEXT_SAMPLES = 256

# positions of IfcRoot / IfcProduct attributes, the same in IFC2X3, IFC4 and IFC4X3 (reading
# by position is about 2.5x faster than by name in ifcopenshell 0.9)
_GLOBAL_ID, _NAME, _PLACEMENT, _REPRESENTATION = 0, 2, 5, 6


@dataclass(frozen=True)
class ElementInfo:
    """An element selected for the map, independent of ifcopenshell objects."""

    step_id: int
    guid: str
    ifc_class: str
    name: str | None
    storey: str | None
    container: str | None = None  # GlobalId of the curtain wall / window it is part of


@dataclass(frozen=True)
class MarkerSpec:
    info: ElementInfo
    marker_id: int
    dictionary: str
    size: float | None  # metres, from the Size property
    pset: str


@dataclass(frozen=True)
class Issue:
    """A warning or a skipped element, keyed by GlobalId."""

    guid: str | None
    ifc_class: str | None
    message: str
    code: str


@dataclass(frozen=True)
class Classification:
    panels: tuple[ElementInfo, ...]
    body_walls: tuple[ElementInfo, ...]
    markers: tuple[MarkerSpec, ...]
    frames: tuple[ElementInfo, ...]
    envelopes: tuple[ElementInfo, ...]
    ignored: dict[str, int] = field(default_factory=dict)  # class -> count
    issues: tuple[Issue, ...] = ()
    #: step ids of unselected building elements (walls, slabs, spaces...), evenly sampled:
    #: their placements tell which side of a panel the building is on.
    context: tuple[int, ...] = ()

    @property
    def selected(self) -> tuple[ElementInfo, ...]:
        return self.panels + self.body_walls + tuple(m.info for m in self.markers) + self.frames + self.envelopes


def classify(model: LoadedModel, rules: Rules) -> Classification:
    """Sort the model's elements into the map's roles (pure: reads ``model.file`` only)."""
    f = model.file
    issues: list[Issue] = []
    storeys = _StoreyLookup(f)

    markers = _find_markers(model, rules, storeys, issues)
    marker_ids = {m.info.step_id for m in markers}

    role: dict[int, str] = {}
    container_of: dict[int, str] = {}

    never = _subtypes(f, NEVER)
    kind = _Kinds(f)

    element_of: dict[int, object] = {}  # step id -> the element (not read again by id)

    def assign(el, r: str, container: str | None = None) -> None:
        eid = el.id()
        if eid in marker_ids or el.is_a() in never:
            return
        role[eid] = r
        element_of[eid] = el
        if container:
            container_of[eid] = container

    for cls in rules.frame_classes:
        for el in _by_type(f, cls):
            assign(el, "frame")
    for cls in rules.envelope_classes:
        for el in _by_type(f, cls):
            assign(el, "envelope")
    def container_guid(el) -> str | None:
        agg = storeys.parent.get(el.id())
        return agg.get_argument(_GLOBAL_ID) if agg is not None and kind(agg, "IfcElement") else None

    plate_types = _PredefinedTypes(f)
    for el in _by_type(f, "IfcPlate"):
        ptype = plate_types(el)
        if ptype and ptype in rules.panel_predefined_types:
            assign(el, "wall", container_guid(el))
    stop = tuple(rules.panel_containers)
    for cls in rules.panel_containers:
        for host in _by_type(f, cls):
            parts = [p for p in storeys.parts(host, stop, kind) if kind(p, "IfcElement")]
            if not parts:
                if rules.body_walls and host.Representation is not None and _has_body(host):
                    assign(host, "body_wall")
                continue
            host_guid = host.get_argument(_GLOBAL_ID)
            for part in parts:
                pid = part.id()
                if pid in storeys.children and part.get_argument(_REPRESENTATION) is None:
                    continue  # a grouping aggregate (e.g. IfcElementAssembly): its parts count
                if kind(part, "IfcPlate"):
                    assign(part, "wall", host_guid)
                elif pid not in role or role[pid] == "envelope":
                    assign(part, "frame", host_guid)
    for r in rules.rule:
        try:
            import ifcopenshell.util.selector as sel

            chosen = sel.filter_elements(f, r.select)
        except Exception as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise RulesError(f"rule select={r.select!r}: invalid selector ({first})") from None
        for el in chosen:
            if not el.is_a("IfcElement"):
                continue
            if r.role == "ignore":
                role.pop(el.id(), None)
            else:
                assign(el, r.role, container_guid(el))

    groups: dict[str, list[ElementInfo]] = {"wall": [], "body_wall": [], "frame": [], "envelope": []}
    for step_id, r in role.items():
        el = element_of[step_id]
        if el.get_argument(_REPRESENTATION) is None:
            issues.append(Issue(el.GlobalId, el.is_a(), "no geometry (no Representation)", "no-geometry"))
            continue
        groups[r].append(_info(el, storeys, container_of.get(step_id)))
    for g in groups.values():
        g.sort(key=lambda i: i.guid)

    selected = set(role) | marker_ids
    ignored: dict[str, int] = {}
    context: list[int] = []
    features = kind.of("IfcFeatureElement")
    for el in f.by_type("IfcElement"):
        eid = el.id()
        if eid not in selected:
            name = el.is_a()
            ignored[name] = ignored.get(name, 0) + 1
            if name not in features and el.get_argument(_PLACEMENT) is not None and eid not in storeys.parent:
                context.append(eid)
    context += [s.id() for s in f.by_type("IfcSpace") if s.ObjectPlacement is not None]
    step = max(1, len(context) // CONTEXT_SAMPLES)
    context = sorted(context)[::step][:CONTEXT_SAMPLES]

    return Classification(
        panels=tuple(groups["wall"]),
        body_walls=tuple(groups["body_wall"]),
        markers=tuple(sorted(markers, key=lambda m: m.info.guid)),
        frames=tuple(groups["frame"]),
        envelopes=tuple(groups["envelope"]),
        ignored=dict(sorted(ignored.items())),
        issues=tuple(issues),
        context=tuple(context),
    )


class _PredefinedTypes:
    """``ifcopenshell.util.element.get_predefined_type`` for many elements, with the type
    assignments read once: the type object's PredefinedType (its ElementType when
    USERDEFINED or absent) first, then the occurrence's (its ObjectType when USERDEFINED or
    absent)."""

    def __init__(self, f: ifcopenshell.file):
        self.type_of: dict[int, object] = {}
        # IfcRelDefinesByType (..., RelatedObjects, RelatingType), by position
        for rel in f.by_type("IfcRelDefinesByType"):
            for el in rel.get_argument(_REL_OBJECTS) or ():  # None: a damaged file
                if isinstance(el, ifcopenshell.entity_instance):
                    self.type_of[el.id()] = rel.get_argument(_REL_OBJECTS + 1)
        self.index: dict[tuple[str, str], int | None] = {}

    def _attribute(self, el, name: str):
        """``getattr(el, name, None)`` by the attribute's position (one look-up per class)."""
        key = (el.is_a(), name)
        i = self.index.get(key, -1)
        if i == -1:
            try:
                i = el.get_argument_index(name)  # 0xFFFFFFFF: no such attribute
            except Exception:
                i = None
            if i is not None and not 0 <= i < len(el):
                i = None
            self.index[key] = i
        return None if i is None else el.get_argument(i)

    def __call__(self, el) -> str | None:
        t = self.type_of.get(el.id())
        if t is not None:
            value = getattr(t, "PredefinedType", None)
            if value == "USERDEFINED" or not value:
                value = getattr(t, "ElementType", None)
            if value and value != "NOTDEFINED":
                return value
        value = self._attribute(el, "PredefinedType")
        if value == "USERDEFINED" or not value:
            value = self._attribute(el, "ObjectType")
        return value


class _Kinds:
    """``el.is_a(cls)`` through the set of ``cls`` and its subtypes' names, made once per
    class: ``el.is_a()`` and a set look-up cost a third of the schema walk of ``is_a(cls)``."""

    def __init__(self, f: ifcopenshell.file):
        self.f = f
        self.sets: dict[tuple[str, ...], frozenset[str]] = {}

    def of(self, *classes: str) -> frozenset[str]:
        found = self.sets.get(classes)
        if found is None:
            found = self.sets[classes] = _schema_subtypes(self.f.schema_identifier, classes)
        return found

    def __call__(self, el, cls: str) -> bool:
        return el.is_a() in self.of(cls)


def _subtypes(f: ifcopenshell.file, classes) -> set[str]:
    """Names of ``classes`` and all their subtypes in the file's schema (a copy: the
    caller may change it)."""
    return set(_schema_subtypes(f.schema_identifier, tuple(classes)))


@functools.lru_cache(maxsize=256)
def _schema_subtypes(schema_identifier: str, classes: tuple[str, ...]) -> frozenset[str]:
    """:func:`_subtypes`, walked once per schema and classes (a schema never changes)."""
    schema = ifcopenshell.schema_by_name(schema_identifier)
    out: set[str] = set()

    def walk(decl) -> None:
        out.add(decl.name())
        for sub in decl.subtypes():
            walk(sub)

    for cls in classes:
        try:
            walk(schema.declaration_by_name(cls))
        except Exception:
            continue
    return frozenset(out)


def _by_type(f: ifcopenshell.file, cls: str):
    try:
        return f.by_type(cls)
    except RuntimeError:
        raise RulesError(f"{cls!r} is not an entity of schema {f.schema}") from None


def _has_body(el) -> bool:
    for rep in el.Representation.Representations:
        if rep.RepresentationIdentifier in ("Body", None, "") and rep.Items:
            return True
    return False


class _StoreyLookup:
    """Storey name of an element, through its aggregate when it is a part (curtain-wall
    parts are never contained in a storey directly) and through the spatial tree when it
    is contained in a space.  The containment and aggregation relations are read once."""

    def __init__(self, f: ifcopenshell.file):
        self.container: dict[int, object] = {}
        # (None and non-entity values: dangling references of a damaged file, left out)
        # IfcRelContainedInSpatialStructure (..., RelatedElements, RelatingStructure) and
        # IfcRelAggregates / IFC2X3 IfcRelDecomposes (..., RelatingObject, RelatedObjects),
        # by position (the same in IFC2X3, IFC4 and IFC4X3)
        for rel in f.by_type("IfcRelContainedInSpatialStructure"):
            structure = rel.get_argument(5)
            if structure is None:
                continue
            for el in rel.get_argument(4) or ():
                if isinstance(el, ifcopenshell.entity_instance):
                    self.container.setdefault(el.id(), structure)
        self.parent: dict[int, object] = {}
        self.children: dict[int, list] = {}
        for rel in f.by_type("IfcRelAggregates"):
            whole = rel.get_argument(4)
            if not isinstance(whole, ifcopenshell.entity_instance):
                continue
            related = rel.get_argument(5)
            for el in (related if isinstance(related, tuple) else (related,) if related is not None else ()):
                if not isinstance(el, ifcopenshell.entity_instance):
                    continue
                self.parent[el.id()] = whole
                self.children.setdefault(whole.id(), []).append(el)
        self.cache: dict[int, str | None] = {}

    def parts(self, whole, stop: tuple[str, ...] = (), kind: "_Kinds | None" = None) -> list:
        """Every part aggregated by ``whole``, at any depth (depth first, by step id),
        without entering parts that are themselves of a ``stop`` class (a curtain wall
        nested in a curtain wall owns its own parts)."""
        out = []
        stack = sorted(self.children.get(whole.id(), ()), key=lambda e: -e.id())
        stopped = kind.of(*stop) if kind is not None else None
        while stack:
            el = stack.pop()
            if (el.is_a() in stopped) if stopped is not None else any(el.is_a(c) for c in stop):
                continue
            out.append(el)
            stack.extend(sorted(self.children.get(el.id(), ()), key=lambda e: -e.id()))
        return out

    def __call__(self, el) -> str | None:
        key = el.id()
        hit = self.cache.get(key, _MISSING)
        if hit is not _MISSING:
            return hit
        path = []
        value = None
        node = el
        for _ in range(32):
            nid = node.id()
            hit = self.cache.get(nid, _MISSING)
            if hit is not _MISSING:
                value = hit
                break
            path.append(nid)
            if node.is_a() == "IfcBuildingStorey":
                value = node.get_argument(_NAME)
                break
            nxt = self.container.get(nid) or self.parent.get(nid)
            if nxt is None:
                break
            node = nxt
        for nid in path:  # every node on the way has the same storey
            self.cache[nid] = value
        return value


_MISSING = object()


def _info(el, storeys: _StoreyLookup, container: str | None) -> ElementInfo:
    guid, name = el.get_argument(_GLOBAL_ID), el.get_argument(_NAME)
    return ElementInfo(
        step_id=el.id(),
        guid=guid if isinstance(guid, str) else f"#{el.id()}",  # a damaged file: the STEP id instead
        ifc_class=el.is_a(),
        name=name if name is None or isinstance(name, str) else str(name),
        storey=storeys(el),
        container=container,
    )


# positions, the same in IFC2X3, IFC4 and IFC4X3: IfcPropertySingleValue (Name,
# Description, NominalValue, Unit); IfcPropertySet (GlobalId, OwnerHistory, Name,
# Description, HasProperties); IfcRelDefinesByProperties (..., RelatedObjects,
# RelatingPropertyDefinition)
_PROP_NAME, _PROP_VALUE, _PSET_NAME, _PSET_PROPS, _REL_OBJECTS = 0, 2, 2, 4, 4


def _find_markers(model: LoadedModel, rules: Rules, storeys: _StoreyLookup, issues: list[Issue]) -> list[MarkerSpec]:
    """Elements carrying the marker property in any property set (found from the property
    side, so the cost does not grow with the number of elements)."""
    f = model.file
    prop_name = rules.marker_property
    found: dict[int, MarkerSpec] = {}
    for prop in f.by_type("IfcPropertySingleValue"):
        if prop.get_argument(_PROP_NAME) != prop_name:
            continue
        for pset in f.get_inverse(prop):
            if pset.is_a() != "IfcPropertySet":
                continue
            for rel in f.get_inverse(pset):
                if rel.is_a() != "IfcRelDefinesByProperties":
                    continue
                for el in rel.get_argument(_REL_OBJECTS):
                    if el.id() in found or not el.is_a("IfcElement"):
                        continue
                    found[el.id()] = _marker_spec(model, rules, el, pset, prop, storeys)
    return list(found.values())


def _value(prop):
    v = prop.get_argument(_PROP_VALUE)
    # a defined type (IfcInteger, IfcLabel...) holds its value as its one attribute
    return None if v is None else v.get_argument(0) if isinstance(v, ifcopenshell.entity_instance) else v


def _marker_spec(model: LoadedModel, rules: Rules, el, pset, prop, storeys: _StoreyLookup) -> MarkerSpec:
    raw = _value(prop)
    guid = el.get_argument(_GLOBAL_ID)
    try:
        if isinstance(raw, float) and not raw.is_integer():
            raise ValueError
        marker_id = int(str(raw).strip()) if not isinstance(raw, (int, float)) else int(raw)
    except (TypeError, ValueError):
        raise ModelError(f"marker {guid} ({el.is_a()}): {rules.marker_property} {raw!r} is not an integer") from None
    values = {p.get_argument(_PROP_NAME): p for p in pset.get_argument(_PSET_PROPS) if p.is_a() == "IfcPropertySingleValue"}
    psets = None

    def lookup(name: str):
        nonlocal psets
        if name in values and values[name].get_argument(_PROP_VALUE) is not None:
            return _value(values[name])
        if psets is None:
            psets = uel.get_psets(el)
        for props in psets.values():
            if name in props and props[name] is not None:
                return props[name]
        return None

    dictionary = lookup("Dictionary")
    dictionary = str(dictionary).strip() if dictionary not in (None, "") else rules.default_dictionary
    size_raw = lookup("Size")
    size = None
    if size_raw is not None:
        try:
            size = float(size_raw) * model.unit_scale
        except (TypeError, ValueError):
            raise ModelError(f"marker {guid}: Size {size_raw!r} is not a number") from None
    canonical = canonical_name(dictionary)
    if canonical is None:
        raise ModelError(f"marker {guid}: unknown dictionary {dictionary!r} (valid: {', '.join(DICTIONARIES)})")
    n = dictionary_size(canonical)
    if marker_id < 0 or marker_id >= n:
        raise ModelError(f"marker {guid}: id {marker_id} outside {canonical} (ids 0..{n - 1})")
    return MarkerSpec(_info(el, storeys, None), marker_id, canonical, size, pset.get_argument(_PSET_NAME))
