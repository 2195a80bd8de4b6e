"""The self-intersection atlas (planner.batch.atlas): exact counts, checked against the verifier's own
rule over every configuration, Theorem 13 reproduced, the CLI and its heat map."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from planner.batch.atlas import self_intersecting
from planner.batch.runner import read_rows
from planner.geometry import self_intersections
from planner.model.schema import Finger

W = 2 * math.pi / 3


def finger(rho: float, omega: float, k: int, **kw: object) -> Finger:
    return Finger.model_validate({"name": "f", "rho": rho, "omega": omega, "phalanges": k, **kw})


def brute(f: Finger, k: int) -> int:
    """The verifier's rule (geometry.self_intersections) on all 4^k configurations."""
    return sum(bool(self_intersections(f, u, v)) for u in itertools.product((0, 1), repeat=k)
               for v in itertools.product((0, 1), repeat=k))


@pytest.mark.parametrize(("rho", "omega", "k", "kw"), [
    (2.0, W, 5, {}), (1.5, W, 5, {}), (1.2, math.pi / 2, 5, {}), (1.1, 2.5, 5, {}), (1.3, 3.0, 6, {}),
    (1.05, 1.4, 6, {}), (1.5, 2.9, 5, {"heading": 0.7, "base": [0.3, -1.0, 0.0]}),
    (1.4, 2.2, 5, {"lengths": [1.0, 0.9, 0.5, 0.45, 0.2]}),
])
def test_counts_are_the_verifiers_rule_over_every_configuration(rho: float, omega: float, k: int, kw: dict) -> None:
    f = finger(rho, omega, k, **kw)
    bad, total, classes = self_intersecting(f, k)
    assert total == 4 ** k and bad == brute(f, k)
    assert classes < total  # classes of invisible rotations, not configurations


def test_theorem_13_no_self_intersection_for_rho_at_least_2_at_omega_2pi3() -> None:
    """Seed 001, Theorem 13: omega = 2 pi / 3 and rho >= 2: no configuration self-intersects;
    below, at rho = 1.5, some do (from K = 3 on: the fold of three phalanges)."""
    for rho, k in ((2.0, 9), (2.0, 4), (2.5, 7), (4.0, 7)):  # every 4^K configuration, counted
        assert self_intersecting(finger(rho, W, k), k)[0] == 0, (rho, k)
    assert self_intersecting(finger(1.5, W, 8), 8)[0] > 0
    fractions = [self_intersecting(finger(1.5, W, k), k)[0] / 4 ** k for k in (4, 6, 8)]
    assert fractions == sorted(fractions) and fractions[0] > 0  # more phalanges, more ways to fold


def test_the_cli_writes_the_table_and_its_heat_map(tmp_path: Path) -> None:
    (tmp_path / "f.json").write_text(json.dumps({"name": "f", "rho": 2.0, "omega": W, "phalanges": 4}))
    run = [sys.executable, "-m", "planner.cli", "atlas", "f.json", "-K", "4", "--rho", "1.5:2.5:3",
           "--omega", f"1.8:{W}:2", "-o", "atlas.parquet", "--workers", "1"]
    done = subprocess.run(run, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = read_rows(tmp_path / "atlas.parquet")
    assert [(r["rho"], round(r["omega"], 6)) for r in rows] == [(rho, round(om, 6)) for rho in (1.5, 2.0, 2.5)
                                                                for om in (1.8, W)]
    for r in rows:
        f = finger(r["rho"], r["omega"], 4)
        assert r["self_intersecting"] == brute(f, 4) and r["configurations"] == 256
        assert r["fraction"] == r["self_intersecting"] / 256
    assert [r["self_intersecting"] == 0 for r in rows if abs(r["omega"] - W) < 1e-12] == [False, True, True]
    drawn = subprocess.run([sys.executable, "-m", "planner.cli", "render", "atlas.parquet", "-o", "atlas.svg"],
                           cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert drawn.returncode == 0, drawn.stderr
    svg = ET.parse(tmp_path / "atlas.svg").getroot()  # well-formed
    cells = [e for e in svg.iter("{http://www.w3.org/2000/svg}rect") if e.get("class") == "atlas-cell"]
    assert len(cells) == 6
    texts = " ".join(e.text or "" for e in svg.iter("{http://www.w3.org/2000/svg}text"))
    assert "rho" in texts and "omega (rad)" in texts and "exactly none" in texts
    bad = subprocess.run([sys.executable, "-m", "planner.cli", "atlas", "f.json", "-K", "4", "--rho", "0.5:2:3",
                          "-o", "x.parquet"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "rho = 0.5" in bad.stderr
