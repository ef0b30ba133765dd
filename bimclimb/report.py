"""The compile report (``--report``): counts, warnings with GlobalIds, seconds per stage."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Warning_(BaseModel):
    model_config = ConfigDict(extra="forbid")
    guid: str | None
    ifc_class: str | None
    code: str
    message: str


class CompileReport(BaseModel):
    model_config = ConfigDict(extra="forbid")
    file: str
    counts: dict[str, int]
    ignored_by_class: dict[str, int]
    warnings: list[Warning_]
    stages: dict[str, float]
    total_seconds: float

    def summary_lines(self) -> list[str]:
        c = self.counts
        lines = [
            f"{c['walls']} walls ({c['panels']} panels), {c['markers']} markers, "
            f"{c['frames']} frames, {c['envelopes']} envelopes; "
            f"{c['skipped']} skipped, {c['ignored']} elements ignored",
        ]
        reasons: dict[str, int] = {}
        for w in self.warnings:
            reasons[w.code] = reasons.get(w.code, 0) + 1
        if reasons:
            lines.append("warnings: " + ", ".join(f"{n} {code}" for code, n in sorted(reasons.items())))
            for w in self.warnings[:10]:
                lines.append(f"  {w.guid or '-'} {w.ifc_class or ''}: {w.message}")
            if len(self.warnings) > 10:
                lines.append(f"  ... {len(self.warnings) - 10} more (see --report)")
        stages = ", ".join(f"{k} {v * 1000:.1f} ms" for k, v in self.stages.items())
        lines.append(f"stages: {stages}; total {self.total_seconds * 1000:.1f} ms")
        return lines
