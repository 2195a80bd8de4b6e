"""Every README example marked ``<!-- example: ... -->`` runs as written."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from api.testing import serve

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BIN = str(Path(sys.executable).parent)


def example(kind: str) -> str:
    m = re.search(rf"<!-- example: {re.escape(kind)} -->\s*```\w+\n(.*?)```", README, re.S)
    assert m, f"README has no example marked {kind!r}"
    return m.group(1)


def run_shell(script: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PATH": BIN + os.pathsep + os.environ.get("PATH", "")}
    return subprocess.run(["bash", "-e", "-o", "pipefail", "-c", script], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_settings_table_is_the_settings_class():
    from api.core.config import Settings, settings_table

    assert settings_table() in README
    compose = (ROOT / "compose.yaml").read_text()
    for name, field in Settings.model_fields.items():  # compose passes every setting, with its default
        default = "" if field.default is None else str(field.default).removesuffix(".0")
        if name == "data_dir":  # the container's volume
            default = "/data"
        assert f"GRASP_PLANNER_{name.upper()}: ${{GRASP_PLANNER_{name.upper()}:-{default}}}" in compose
    assert "- planner-data:/data" in compose and "ENV GRASP_PLANNER_DATA_DIR=/data" in (ROOT / "Dockerfile").read_text()


def test_the_two_commands_are_the_ci_command():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci in README
    assert "grasp-planner serve --port 8000" in README


def test_cli_examples(tmp_path):
    shutil.copytree(ROOT / "problems", tmp_path / "problems")
    proc = run_shell(example("cli"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "result.json").read_text())["status"] == "optimal"
    svg = (tmp_path / "grasp.svg").read_text()
    assert svg.startswith("<svg") and "class=\"finger\"" in svg
    assert '"exists": true' in proc.stdout


def test_shapes_example(tmp_path):
    shutil.copytree(ROOT / "problems", tmp_path / "problems")
    proc = run_shell(example("shapes"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    square = json.loads((tmp_path / "square.json").read_text())
    assert square["status"] == "optimal" and any(f.get("ends") for f in square["grasps"][0]["fingers"])
    assert json.loads((tmp_path / "ellipse.json").read_text())["status"] == "optimal"
    assert 'data-shape="polygon"' in (tmp_path / "card.svg").read_text()


def test_friction_example(tmp_path):
    proc = run_shell(example("friction"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("infeasible optimal [[0.21255656")
    pushed = json.loads((tmp_path / "pushed.json").read_text())
    assert pushed["status"] == "optimal" and pushed["grasps"][0]["quality"]["load_margin"] > 1.0


def test_batch_example(tmp_path):
    proc = run_shell(example("batch"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    from planner.batch.runner import read_rows

    sweep = read_rows(tmp_path / "sweep.parquet")
    assert len(sweep) == 15 and sum(r["error"] is not None for r in sweep) == 5
    # soft contacts (tolerance 1e-3): the primary circle of rho = 2 and radii within about 1e-3 of it
    assert sorted(r["object.radius"] for r in sweep if r["status"] == "optimal") == [0.0712, 0.0717, 0.0722, 0.0727]
    cat = read_rows(tmp_path / "catalog.csv")
    assert sum(r["kind"] == "circle" for r in cat) == 60 and sum(r["kind"] == "family" for r in cat) == 19
    assert (tmp_path / "catalog.svg").read_text().startswith("<svg")


def test_design_example(tmp_path):
    proc = run_shell(example("design"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    from planner.batch.runner import read_rows

    designs = read_rows(tmp_path / "radii.parquet")
    evaluations = read_rows(tmp_path / "radii.evaluations.parquet")
    assert len(designs) == 30 and len(evaluations) == 30 * 40
    assert any(d["pareto"] for d in designs) and all(d["proven"] == 1.0 for d in designs)  # the catalog decides
    assert (tmp_path / "radii.svg").read_text().count('class="design-point"') == 30


@pytest.fixture(scope="module")
def server():
    with serve(cwd=ROOT) as s:
        yield s


def test_curl_examples(server, tmp_path):
    if shutil.which("curl") is None:
        pytest.fail("curl is needed to run the README's curl examples (apt-get install curl)")
    script = example("curl").replace("http://localhost:8000", server.url)
    proc = run_shell(script, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert '"status":"optimal"' in proc.stdout.replace(" ", "")
    assert json.loads((tmp_path / "problem.json").read_text())["name"] == "primary_2pi3_rho2"


def test_python_client_example(server, capsys):
    code = example("python-client").replace("http://localhost:8000", server.url)
    exec(compile(code, "README:python-client", "exec"), {})
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "optimal enumeration True"


def test_in_process_example(capsys):
    exec(compile(example("python"), "README:python", "exec"), {})
    assert capsys.readouterr().out.splitlines()[0] == "optimal enumeration True"


def test_jobs_curl_example(server, tmp_path):
    script = example("jobs-curl").replace("http://localhost:8000", server.url)
    proc = run_shell(script, tmp_path)
    assert proc.returncode == 0, proc.stderr
    first = [json.loads(line) for line in (tmp_path / "first10.jsonl").read_text().splitlines()]
    assert [r["point"] for r in first] == list(range(10))
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "sweep.parquet").to_pylist()
    assert len(table) == 25 and [r["status"] for r in table].count("optimal") == 1  # the centre: the primary circle
    assert (tmp_path / "sweep.svg").read_text().startswith("<svg")


def test_jobs_client_example(server, capsys):
    code = example("jobs-client").replace("http://localhost:8000", server.url)
    exec(compile(code, "README:jobs-client", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "60 circles" and lines[-2].endswith(" tasks")


def test_free_pose_cli_example(tmp_path):
    proc = run_shell(example("free-cli"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[-0.24999999999999994, -0.288675134594813] 0.01"
    assert "near miss: graspable at (-0.25, -0.288675), 0.01 from the given pose (the nearest)" in proc.stderr


def test_free_pose_curl_example(server, tmp_path):
    script = example("free-curl").replace("http://localhost:8000", server.url)
    proc = run_shell(script, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "optimal 0.01"


def test_free_pose_python_example(capsys):
    exec(compile(example("free-python"), "README:free-python", "exec"), {})
    assert capsys.readouterr().out.splitlines() == ["infeasible 0.001 True", "optimal 0.001 True"]
