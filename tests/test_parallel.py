"""``--jobs N``: the same map bytes as one job, small models in-process, the pool merge."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import bimclimb.compiler.parallel as parallel
from bimclimb.cli import main
from bimclimb.compiler.pipeline import compile_model
from bimclimb.rules import Rules

from conftest import SAMPLES


def _bytes(path, jobs, **kw) -> str:
    return compile_model(path, allow_empty=True, jobs=jobs, **kw).map.to_json()


def _pool_always(monkeypatch):
    for name in ("MIN_MESHES", "MIN_FRAME_WORK"):
        monkeypatch.setattr(parallel, name, 0)


def test_table1_row5_same_bytes_with_two_jobs(monkeypatch):
    """1,680 members, the pool forced (they share 6 shapes: by default they stay
    in-process): two workers run the frames; the map is byte for byte the one-job map."""
    one = _bytes(SAMPLES / "table1_05.ifc", 1)
    _pool_always(monkeypatch)
    before = parallel.pools_started
    two = _bytes(SAMPLES / "table1_05.ifc", 2)
    assert parallel.pools_started > before
    assert two == one


@pytest.mark.parametrize("name", ["gherkin_grf005_ifc4_27cw.ifc", "revit2021_tested_sample_project.ifc"])
def test_real_export_same_bytes_in_many_chunks(real_dir, name, monkeypatch):
    """Real exports (frames, envelopes, kernel meshes), the pool forced on every stage
    (threshold 0): many chunks, merged back in input order, give the one-job bytes."""
    one = _bytes(real_dir / name, 1)
    kernel = _bytes(real_dir / name, 1, fast_path=False)
    _pool_always(monkeypatch)
    before = parallel.pools_started
    assert _bytes(real_dir / name, 2) == one
    assert _bytes(real_dir / name, 3) == one
    if name.startswith("gherkin"):  # 242 frames of many profiles (Revit 2021's few share one chunk)
        assert parallel.pools_started > before
    before = parallel.pools_started
    assert _bytes(real_dir / name, 2, fast_path=False) == kernel  # the kernel's meshes in worker processes
    assert parallel.pools_started >= before + 1


@pytest.mark.parametrize("name", ["facade_ifc4_m.ifc", "table1_05.ifc"])
def test_small_or_shared_models_stay_in_process(name):
    """91 elements; 1,680 members of 6 shapes: no pool (it would cost more than it saves)."""
    before = parallel.pools_started
    compile_model(SAMPLES / name, jobs=8, allow_empty=True)
    assert parallel.pools_started == before


def test_cli_jobs(tmp_path):
    out1, out2 = tmp_path / "1.json", tmp_path / "2.json"
    for out, jobs in ((out1, "1"), (out2, "2")):
        res = CliRunner().invoke(main, ["compile", str(SAMPLES / "table1_05.ifc"), "-o", str(out), "--allow-empty",
                                        "-q", "--jobs", jobs])
        assert res.exit_code == 0, res.output
    assert out1.read_bytes() == out2.read_bytes()
    res = CliRunner().invoke(main, ["compile", str(SAMPLES / "table1_05.ifc"), "--jobs", "0"])
    assert res.exit_code == 2 and "--jobs" in res.output


def test_run_chunks_keeps_order_and_runs_in_workers():
    import os

    chunks = [list(range(i, i + 5)) for i in range(0, 50, 5)]
    parent = os.getpid()
    out = parallel.run_chunks(lambda c: (sum(c), os.getpid()), chunks, 2)
    assert [s for s, _ in out] == [sum(c) for c in chunks]
    assert all(pid != parent for _, pid in out)
    assert parallel.run_chunks(lambda c: (sum(c), os.getpid()), chunks, 1) == [(sum(c), parent) for c in chunks]


def test_spread_balances_and_keeps_every_index():
    rng = np.random.default_rng(1)
    w = list(rng.exponential(1.0, 200))
    bins = parallel.spread(w, 6)
    assert sorted(i for b in bins for i in b) == list(range(200))
    loads = [sum(w[i] for i in b) for b in bins]
    assert max(loads) - min(loads) <= max(w)  # greedy largest-first: within one item
    assert parallel.spread(w, 6) == bins


def test_jobs_default_is_the_available_cores():
    import os

    assert parallel.resolve_jobs(None) == parallel.available_cores() == len(os.sched_getaffinity(0))
    assert parallel.resolve_jobs(3) == 3


@pytest.mark.slow
def test_tekla_same_bytes_with_two_jobs(real_dir):
    """The Tekla mini project (2,203 members, above every threshold): pool by default."""
    before = parallel.pools_started
    two = _bytes(real_dir / "tekla2019_Mini_Project.ifc", 2)
    assert parallel.pools_started > before
    assert two == _bytes(real_dir / "tekla2019_Mini_Project.ifc", 1)
