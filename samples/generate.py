#!/usr/bin/env python3
"""Write every sample IFC model and its ground truth.

    python samples/generate.py [OUT_DIR]     (default: this samples/ folder)
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bimclimb.samplegen import write_all  # noqa: E402


def main(argv: list[str]) -> int:
    out_dir = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parent
    for path in write_all(out_dir):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
