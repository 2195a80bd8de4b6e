"""Sweeps and the batch layer (docs/contract.md, batch work; issue 10): grids and field paths, error rows, the
primary circle found by a sweep, local Dask runs through the CLI, and a real Dask cluster
(``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, started here) with a worker
killed mid-run and a CLI killed mid-run then resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pydantic import ValidationError

import problems
from api.testing import DaskCluster as Cluster
from planner.batch.runner import parts_dir, read_rows
from planner.batch.sweep import FieldPathError, SweepSpec, grid, point_at, run_point, set_field
from planner.cli import main
from planner.model.schema import Finger
from planner.solve.catalog import catalog

BIN = Path(sys.executable).parent
PRIMARY = problems.load("primary_2pi3_rho2")
R0 = PRIMARY["object"]["radius"]
C0 = PRIMARY["object"]["center"]


def test_field_paths_indices_stars_and_list_values():
    data = {"hand": {"fingers": [{"omega": 1.0, "base": [0, 0, 0]}, {"omega": 2.0, "base": [1, 0, 0]}]},
            "object": {"center": [0, 0]}}
    set_field(data, "hand.fingers.*.omega", 0.5)
    set_field(data, "hand.fingers.1.base.2", 0.25)
    set_field(data, "object.center", [3.0, 4.0])
    assert [f["omega"] for f in data["hand"]["fingers"]] == [0.5, 0.5]
    assert data["hand"]["fingers"][1]["base"] == [1, 0, 0.25] and data["object"]["center"] == [3.0, 4.0]
    for bad, why in (("hand.fingers.7.omega", "out of range"), ("hand.fingers.x.omega", "not a list index"),
                     ("hand.nope.0", "no such field"), ("object.center.0.1", "cannot go into")):
        with pytest.raises(FieldPathError, match=why):
            set_field(data, bad, 1.0)


def test_grid_order_first_axis_outermost():
    spec = SweepSpec.model_validate({"problem": "primary_2pi3_rho2", "axes": [
        {"field": "object.radius", "values": [0.1, 0.2]}, {"field": "object.center.0", "linspace": [0, 1, 3]}]})
    assert spec.size == 6
    assert grid(spec) == [(0.1, 0.0), (0.1, 0.5), (0.1, 1.0), (0.2, 0.0), (0.2, 0.5), (0.2, 1.0)]
    assert [point_at(spec, i) for i in range(6)] == grid(spec)
    with pytest.raises(ValidationError, match="exactly one of values and linspace"):
        SweepSpec.model_validate({"problem": "x", "axes": [{"field": "a", "values": [1], "linspace": [0, 1, 2]}]})
    with pytest.raises(ValidationError, match="limit"):
        SweepSpec.model_validate({"problem": "x", "axes": [{"field": "a", "linspace": [0, 1, 1001]}] * 2
                                  + [{"field": "b", "linspace": [0, 1, 1001]}]})


def test_an_invalid_point_is_an_error_row():
    spec = SweepSpec.model_validate({"problem": "primary_2pi3_rho2",
                                     "axes": [{"field": "hand.fingers.0.rho", "values": [0.5, 2.0]}]})
    bad, good = run_point(spec, 0), run_point(spec, 1)
    assert bad["status"] is None and "hand.fingers.0.rho" in bad["error"] and "greater than 1" in bad["error"]
    assert good["error"] is None and good["status"] == "optimal" and good["grasp"]["fingers"]


@pytest.mark.parametrize("values", [[0.5, 2.0], [2.0, 0.5], [0.5, 2.0, 0.9]])
def test_an_invalid_first_or_last_point_is_an_error_row_not_a_refusal(tmp_path, capsys, values):
    """A grid point that is not a problem is an error row wherever it lies (the ends too): the
    sweep runs, from the CLI and as a job spec; only an axis no point survives is refused."""
    from api.core.config import Settings
    from api.work.kinds import _sweep_spec
    from planner.batch.sweep import check_ends

    spec = {"problem": "primary_2pi3_rho2", "axes": [{"field": "hand.fingers.0.rho", "values": values}],
            "options": {"time_limit": 5}}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(spec))
    assert main(["sweep", str(path), "-o", str(tmp_path / "s.jsonl"), "--workers", "1"]) == 0, capsys.readouterr().err
    rows = read_rows(tmp_path / "s.jsonl")
    assert [r["hand.fingers.0.rho"] for r in rows] == values
    assert [r["error"] is not None for r in rows] == [v <= 1 for v in values]
    assert all("rho" in r["error"] for r in rows if r["error"])
    assert [r["status"] for r in rows if not r["error"]] == ["optimal"]
    assert _sweep_spec(spec, Settings())["axes"][0]["values"] == values  # a job spec takes it too
    parsed = SweepSpec.model_validate(spec)
    assert len(check_ends(parsed.base(), parsed.axes)) == sum(v > 1 for v in (values[0], values[-1]))


@pytest.mark.parametrize(("axis", "message"), [
    ({"field": "hand.fingers.0.rhoo", "values": [2.0, 0.5]}, "axes.0.field: hand.fingers.0.rhoo at the grid's first "
     "point: Extra inputs are not permitted (did you mean 'rho'?)"),
    ({"field": "hand.fingers.3.rho", "values": [2.0]}, "axes.0.field: hand.fingers: index 3 is out of range"),
    ({"field": "object.center.0.x", "values": [1, 2]}, "axes.0.field: object.center.0: cannot go into a float"),
])
def test_an_axis_no_point_survives_is_refused(tmp_path, capsys, axis, message):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"problem": "primary_2pi3_rho2", "axes": [axis]}))
    assert main(["sweep", str(path), "-o", str(tmp_path / "s.jsonl")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "s.jsonl").exists()


def test_a_sweep_finds_a_grasp_exactly_at_the_primary_circle(tmp_path, capsys):
    sweep = {"problem": "primary_2pi3_rho2", "options": {"time_limit": 10},
             "axes": [{"field": "object.radius", "values": [0.9 * R0, R0, 1.1 * R0]},
                      {"field": "object.center", "values": [C0, [C0[0] + 0.01, C0[1]]]}]}
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(sweep))
    out = tmp_path / "primary.parquet"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1"]) == 0
    rows = read_rows(out)
    assert [r["point"] for r in rows] == list(range(6))
    hit = [r for r in rows if r["status"] == "optimal"]
    assert len(hit) == 1 and hit[0]["object.radius"] == R0 and hit[0]["object.center"] == C0  # nested, as it went in
    assert hit[0]["epsilon_l1"] > 0 and hit[0]["extended_phalanges"] >= 3
    assert "wrote 6 rows" in capsys.readouterr().err
    assert not parts_dir(out).exists()
    csv_out = tmp_path / "primary.csv"  # the same table by extension
    assert main(["sweep", str(path), "-o", str(csv_out), "--workers", "1"]) == 0
    assert [r["status"] or None for r in read_rows(csv_out)] == [r["status"] for r in rows]


# -- a real Dask cluster -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(2)
    yield c
    c.close()


def _cli(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    return subprocess.Popen([str(BIN / "grasp-planner"), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def test_cluster_runs_give_the_local_rows(cluster, tmp_path):
    sweep = {"problem": "primary_2pi3_rho2", "options": {"time_limit": 10},
             "axes": [{"field": "object.radius", "linspace": [0.06, 0.08, 4]},
                      {"field": "hand.fingers.0.rho", "values": [2.0, 0.5, 2.2]}]}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(sweep))
    assert main(["sweep", str(path), "-o", str(tmp_path / "remote.parquet"), "--scheduler", cluster.address]) == 0
    assert main(["sweep", str(path), "-o", str(tmp_path / "local.parquet"), "--workers", "1"]) == 0
    remote, local = read_rows(tmp_path / "remote.parquet"), read_rows(tmp_path / "local.parquet")
    assert len(remote) == 12 and _strip(remote) == _strip(local)
    assert sum(r["error"] is not None for r in remote) == 4  # rho = 0.5: error rows
    finger = tmp_path / "f.json"
    finger.write_text(json.dumps({"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 5}))
    assert main(["catalog", str(finger), "-K", "5", "-o", str(tmp_path / "cat.parquet"),
                 "--scheduler", cluster.address]) == 0
    rows = read_rows(tmp_path / "cat.parquet")
    assert rows == catalog(Finger.model_validate(json.loads(finger.read_text())), 5)
    assert sum(r["kind"] == "circle" for r in rows) == 60


def _wait_for_parts(out: Path, proc: subprocess.Popen, n: int = 3, timeout: float = 120.0) -> None:
    pdir = parts_dir(out)
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pdir.exists() and len(list(pdir.glob("part-*.parquet"))) >= n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    raise AssertionError("no parts were written")


@pytest.mark.slow
def test_a_killed_worker_and_a_killed_cli_lose_nothing(tmp_path):
    """K = 7 catalog (106 tasks): kill -9 one worker mid-run, the result is complete; kill -9 the
    CLI mid-run, --resume finishes from the saved parts: both tables equal the in-process one."""
    finger = {"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 7}
    fpath = tmp_path / "f.json"
    fpath.write_text(json.dumps(finger))
    expected = catalog(Finger.model_validate(finger), 7)
    c = Cluster(2)
    try:
        out = tmp_path / "killed-worker.parquet"
        proc = _cli("catalog", str(fpath), "-K", "7", "-o", str(out), "--scheduler", c.address)
        _wait_for_parts(out, proc)
        c.workers[0].send_signal(signal.SIGKILL)
        c.workers.append(c._worker({**os.environ}))  # the cluster gets a fresh worker, as a deployment would
        _stdout, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
        assert read_rows(out) == expected

        out2 = tmp_path / "killed-cli.parquet"
        proc = _cli("catalog", str(fpath), "-K", "7", "-o", str(out2), "--scheduler", c.address)
        _wait_for_parts(out2, proc, n=5)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        saved = len(list(parts_dir(out2).glob("part-*.parquet")))
        assert saved >= 5 and not out2.exists()
        again = _cli("catalog", str(fpath), "-K", "7", "-o", str(out2), "--scheduler", c.address, "--resume")
        _stdout, err = again.communicate(timeout=600)
        assert again.returncode == 0, err
        assert f"{saved} resumed" in err or "resumed from parts" in err
        assert read_rows(out2) == expected
    finally:
        c.close()


def test_ctrl_c_stops_promptly_and_resume_completes(tmp_path):
    """SIGINT (Ctrl-C) to a local catalog run: the CLI stops within seconds (exit 130), keeps the
    finished parts, and --resume gives the same table as an uninterrupted run."""
    finger = {"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 7}
    fpath = tmp_path / "f.json"
    fpath.write_text(json.dumps(finger))
    out = tmp_path / "c.parquet"
    proc = _cli("catalog", str(fpath), "-K", "7", "-o", str(out), "--workers", "2")
    _wait_for_parts(out, proc, n=3)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 20
    assert "--resume" in err and not out.exists() and list(parts_dir(out).glob("part-*.parquet"))
    again = _cli("catalog", str(fpath), "-K", "7", "-o", str(out), "--workers", "2", "--resume")
    _stdout, err = again.communicate(timeout=600)
    assert again.returncode == 0, err
    assert read_rows(out) == catalog(Finger.model_validate(finger), 7)


def test_bad_sweep_and_catalog_input_exits_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"problem": "primary_2pi3_rho2", "axes": [{"field": "object.radius"}]}))
    assert main(["sweep", str(bad), "-o", str(tmp_path / "o.parquet")]) == 2
    assert "axes.0" in capsys.readouterr().err
    bad.write_text(json.dumps({"problem": "no_such_problem", "axes": [{"field": "object.radius", "values": [1]}]}))
    assert main(["sweep", str(bad), "-o", str(tmp_path / "o.parquet")]) == 2
    assert "no bundled problem named 'no_such_problem'" in capsys.readouterr().err
    bad.write_text(json.dumps({"problem": "primary_2pi3_rho2", "axes": [{"field": "object.radius", "values": [1]}]}))
    assert main(["sweep", str(bad), "-o", str(tmp_path / "o.xlsx")]) == 2
    assert "extension" in capsys.readouterr().err
    finger = tmp_path / "f.json"
    finger.write_text(json.dumps({"name": "f", "rho": 0.5, "omega": 2.0, "phalanges": 3}))
    assert main(["catalog", str(finger), "-K", "3", "-o", str(tmp_path / "c.parquet")]) == 2
    assert "rho" in capsys.readouterr().err
    finger.write_text(json.dumps({"name": "f", "rho": 2.0, "omega": 2.0, "phalanges": 3}))
    assert main(["catalog", str(finger), "-K", "40", "-o", str(tmp_path / "c.parquet")]) == 2
    assert "--phalanges" in capsys.readouterr().err
    assert main(["catalog", str(finger), "-K", "4", "-o", str(tmp_path / "c.parquet")]) == 2
    assert "K = 4 disagrees with the finger's phalanges = 3" in capsys.readouterr().err
    big = tmp_path / "big.json"
    big.write_text(json.dumps({"problem": "primary_2pi3_rho2", "axes": [
        {"field": "object.radius", "linspace": [0.1, 0.2, 2000]}, {"field": "object.center.0",
                                                                  "linspace": [0, 1, 1000]}]}))
    assert main(["sweep", str(big), "-o", str(tmp_path / "s.parquet")]) == 2
    assert "2000000 points, more than the limit of 1000000 (planner.batch.sweep.MAX_POINTS)" in capsys.readouterr().err


def test_the_fast_json_of_number_lists_is_json():
    """planner.batch.runner.dumps (the parts' and outputs' JSON cells) is json.dumps, bit for bit."""
    import random

    from planner.batch.runner import dumps

    rnd = random.Random(4)
    cells = [[], [1, 2], [0.0, -0.0, 1e16, 5e-324, 0.1], [True, 1], [1, 2.0], [float("nan")], [float("inf")],
             [[1]], [{"a": 1}], ["x"], [10 ** 30], {"k": [1.5]}, 3.5, None]
    cells += [[rnd.uniform(-1e9, 1e9) for _ in range(rnd.randint(0, 12))] for _ in range(500)]
    for c in cells:
        assert dumps(c) == json.dumps(c)


def test_a_csv_takes_every_rows_keys(tmp_path):
    """Rows with different keys: the CSV's header is every key, a missing cell empty."""
    from planner.batch.runner import _write_rows

    out = tmp_path / "t.csv"
    _write_rows(out, [{"a": 1, "b": [1.5]}, {"a": 2, "c": "late"}], "csv")
    rows = read_rows(out)
    assert [set(r) for r in rows] == [{"a", "b", "c"}] * 2
    assert rows[1]["c"] == "late" and rows[0]["c"] is None
