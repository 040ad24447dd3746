"""bench/pick_and_place_step_ratio.py: the tight/default step ratio per member of hand-made
convergence tables (only members at both tolerances count)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]


def _load():
    spec = importlib.util.spec_from_file_location(
        "pick_and_place_step_ratio", ROOT / "bench" / "pick_and_place_step_ratio.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _table(d, rows):
    d.mkdir(parents=True)
    pq.write_table(pa.table({k: [r[k] for r in rows] for k in rows[0]}), d / "results.parquet")
    return d


def _row(phase, rtol, steps, wall):
    return {"endeffector.contact_angle": 0.0, "substrate.contact_angle": 0.5,
            "plane.drive_amplitude": 20.0, "drive.phase": phase, "solver.rtol": rtol,
            "steps": steps, "wall_s": wall}


def test_ratios_pair_each_member_at_both_tolerances(tmp_path, capsys):
    mod = _load()
    d = _table(tmp_path / "a", [_row(0.5, 1e-6, 100, 1.0), _row(0.5, 1e-8, 300, 4.0),
                                _row(1.5, 1e-6, 200, 2.0), _row(1.5, 1e-8, 500, 3.0),
                                _row(2.5, 1e-6, 999, 9.0)])   # no tight run: left out
    assert mod.ratios(d, 1e-6, 1e-8) == ([3.0, 2.5], [4.0, 1.5])
    assert mod.main([str(d)]) == 0
    assert "all: 2 members, steps ratio median 2.75" in capsys.readouterr().out
    assert mod.main([str(tmp_path / "missing")]) == 1
    only = _table(tmp_path / "b", [_row(0.5, 1e-6, 100, 1.0)])
    assert mod.main([str(only)]) == 1
    assert "no member at both rtol" in capsys.readouterr().err


def test_pooled_tables_pair_a_member_across_sweeps(tmp_path, capsys):
    mod = _load()
    a = _table(tmp_path / "a", [_row(0.5, 1e-8, 300, 4.0), _row(1.5, 1e-8, 400, 4.0)])
    b = _table(tmp_path / "b", [_row(0.5, 1e-9, 510, 6.0)])
    assert mod.ratios([a, b], 1e-8, 1e-9) == ([1.7], [1.5])
    assert mod.main([str(a), str(b), "--default", "1e-8", "--tight", "1e-9"]) == 1  # apart: none
    assert mod.main(["--pool", str(a), str(b), "--default", "1e-8", "--tight", "1e-9"]) == 0
    assert "1 members, steps ratio median 1.70 (range 1.70-1.70)" in capsys.readouterr().out
