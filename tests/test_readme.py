"""Every command block of README.md and docs/*.md runs as written, and shows what it prints.

A ```bash, ```sh, ```console or ```python block is preceded by ``<!-- example: NAME -->`` (it is
run here: shell blocks by bash in a fresh directory holding copies of ``problems/`` and
``docs/*.json``, Python blocks
in this process; ``http://localhost:8000`` is one server shared by the module) or by
``<!-- not-run: REASON -->`` (the set-up commands, which CI runs itself, Docker, a long-running
cluster, the benchmarks). A ```text block right after an example is its output: compared with
what the example prints, times and ids masked. ``CHECKS`` adds what an example leaves in files.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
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
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
README = (ROOT / "README.md").read_text()
BIN = str(Path(sys.executable).parent)
RUNNABLE = {"bash", "sh", "console", "python"}
URL = "http://localhost:8000"

FENCE = re.compile(r"^```(\w*)\n(.*?)^```\n", re.S | re.M)
MARK = re.compile(r"<!-- (example|not-run): ([^>]*?) -->\s*$")


def blocks(path: Path) -> list[dict]:
    """The fenced blocks of a Markdown file, each with its marker and the output block after it."""
    text = path.read_text()
    found = [{"lang": m.group(1), "code": m.group(2), "start": m.start(), "end": m.end(),
              "line": text.count("\n", 0, m.start()) + 1, "file": path.name} for m in FENCE.finditer(text)]
    for i, b in enumerate(found):
        before = text[:b["start"]].rstrip("\n").rsplit("\n", 1)[-1]
        mark = MARK.search(before)
        b["mark"] = (mark.group(1), mark.group(2).strip()) if mark else None
        after = found[i + 1] if i + 1 < len(found) else None
        shown = after and after["lang"] == "text" and not text[b["end"]:after["start"]].strip()
        b["output"] = after["code"] if shown else None
    return found


ALL = [b for path in DOCS for b in blocks(path)]
EXAMPLES = {b["mark"][1]: b for b in ALL if b["mark"] and b["mark"][0] == "example"}


def example(name: str) -> str:
    assert name in EXAMPLES, f"no example marked {name!r}"
    return EXAMPLES[name]["code"]


MASKS = [
    (re.compile(r"\b[0-9a-f]{32}\b"), "<id>"),
    (re.compile(r"\d{4}-\d\d-\d\dT[0-9:.+-]+Z?"), "<time>"),
    (re.compile(r'("[a-z_]*(?:wall_time|_at)":\s*)[0-9.e+-]+'), r"\1<time>"),
    (re.compile(r"\b\d+(?:\.\d+)? (ms|s)\b"), r"<t> \1"),
]


def mask(text: str) -> str:
    for pattern, to in MASKS:
        text = pattern.sub(to, text)
    return text.strip()


def run_shell(script: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PATH": BIN + os.pathsep + os.environ.get("PATH", "")}
    return subprocess.run(["bash", "-e", "-o", "pipefail", "-c", script], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


# --- what the examples leave behind ---------------------------------------------------------

def check_cli(out, tmp):
    assert json.loads((tmp / "result.json").read_text())["status"] == "optimal"
    svg = (tmp / "grasp.svg").read_text()
    assert svg.startswith("<svg") and "class=\"finger\"" in svg
    assert '"exists": true' in out.stdout


def check_shapes(out, tmp):
    square = json.loads((tmp / "square.json").read_text())
    assert square["status"] == "optimal" and any(f.get("ends") for f in square["grasps"][0]["fingers"])
    assert json.loads((tmp / "ellipse.json").read_text())["status"] == "optimal"
    assert 'data-shape="polygon"' in (tmp / "card.svg").read_text()


def check_friction(out, tmp):
    pushed = json.loads((tmp / "pushed.json").read_text())
    assert pushed["status"] == "optimal" and pushed["grasps"][0]["quality"]["load_margin"] > 1.0


def check_batch(out, tmp):
    from planner.batch.runner import read_rows

    sweep = read_rows(tmp / "sweep.parquet")
    assert len(sweep) == 15 and sum(r["error"] is not None for r in sweep) == 5
    # soft contacts (tolerance 1e-3): the primary circle of rho = 2 and radii within about 1e-3 of it
    assert sorted(r["object.radius"] for r in sweep if r["status"] == "optimal") == [0.0712, 0.0717, 0.0722, 0.0727]
    cat = read_rows(tmp / "catalog.csv")
    assert sum(r["kind"] == "circle" for r in cat) == 60 and sum(r["kind"] == "family" for r in cat) == 19
    assert (tmp / "catalog.svg").read_text().startswith("<svg")


def check_design(out, tmp):
    from planner.batch.runner import read_rows

    designs = read_rows(tmp / "radii.parquet")
    evaluations = read_rows(tmp / "radii.evaluations.parquet")
    assert len(designs) == 30 and len(evaluations) == 30 * 40
    assert any(d["pareto"] for d in designs) and all(d["proven"] == 1.0 for d in designs)  # the catalog decides
    assert (tmp / "radii.svg").read_text().count('class="design-point"') == 30


def check_atlas(out, tmp):
    from planner.batch.runner import read_rows

    rows = read_rows(tmp / "atlas.parquet")
    assert len(rows) == 6 and (tmp / "atlas.svg").read_text().startswith("<svg")


def check_curl(out, tmp):
    assert '"status":"optimal"' in out.stdout.replace(" ", "")
    assert json.loads((tmp / "problem.json").read_text())["name"] == "primary_2pi3_rho2"


def check_square_curl(out, tmp):
    result = json.loads(out.stdout)
    assert result["status"] == "optimal" and all(f["ends"] for f in result["grasps"][0]["fingers"])


def check_jobs_curl(out, tmp):
    first = [json.loads(line) for line in (tmp / "first10.jsonl").read_text().splitlines()]
    assert [r["point"] for r in first] == list(range(10))
    import pyarrow.parquet as pq

    table = pq.read_table(tmp / "sweep.parquet").to_pylist()
    assert len(table) == 25 and [r["status"] for r in table].count("optimal") == 1  # the centre: the primary circle
    assert (tmp / "sweep.svg").read_text().startswith("<svg")


def check_jobs_client(out, tmp):
    lines = out.stdout.splitlines()
    assert lines[-1] == "60 circles" and lines[-2].endswith(" configurations")  # a catalog's progress unit


def check_free_cli(out, tmp):
    assert "near miss: graspable at (-0.25, -0.288675), 0.01 from the given pose (the nearest)" in out.stderr


CHECKS = {"cli": check_cli, "shapes": check_shapes, "friction": check_friction, "batch": check_batch,
          "design": check_design, "atlas": check_atlas, "curl": check_curl, "square-curl": check_square_curl,
          "jobs-curl": check_jobs_curl, "jobs-client": check_jobs_client, "free-cli": check_free_cli}


# --- every block is run or says why not ------------------------------------------------------

def test_every_command_block_is_run_or_says_why_not():
    unmarked = [f"{b['file']}:{b['line']}" for b in ALL if b["lang"] in RUNNABLE and not b["mark"]]
    assert not unmarked, f"command blocks neither marked example nor not-run: {unmarked}"
    names = [b["mark"][1] for b in ALL if b["mark"] and b["mark"][0] == "example"]
    assert len(names) == len(set(names)), "two examples share a name"
    assert set(CHECKS) <= set(names), set(CHECKS) - set(names)
    for b in ALL:
        if b["mark"] and b["mark"][0] == "not-run":
            assert b["mark"][1], f"{b['file']}:{b['line']}: a not-run block gives its reason"
        if b["mark"] and b["mark"][0] == "example":
            assert b["lang"] in RUNNABLE, f"{b['file']}:{b['line']}: an example in {b['lang']!r}"


def test_the_benchmark_commands_name_real_modules():
    commands = [line for b in ALL if b["mark"] and b["mark"][1].startswith("benchmark")
                for line in b["code"].splitlines() if " -m " in line]
    assert commands
    for line in commands:
        module = re.search(r"-m (\S+)", line).group(1)
        assert importlib.util.find_spec(module), line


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


def test_no_issue_numbers_or_commit_ids_in_user_facing_text():
    for path in [ROOT / "README.md", ROOT / "docs" / "benchmarks.md"]:
        text = path.read_text()
        assert not re.search(r"\bissues? \d+", text, re.I), path.name
        assert not re.search(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,12}\b", text), path.name


@pytest.fixture(scope="module")
def server():
    with serve(cwd=ROOT) as s:
        yield s


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example(name, request, tmp_path, monkeypatch):
    b = EXAMPLES[name]
    code = b["code"]
    if URL in code:
        code = code.replace(URL, request.getfixturevalue("server").url)
    if b["lang"] == "python":
        monkeypatch.chdir(tmp_path)
        stdout = io.StringIO()
        with contextlib.redirect_stdout(stdout):
            exec(compile(code, f"{b['file']}:{name}", "exec"), {})
        out = subprocess.CompletedProcess([], 0, stdout.getvalue(), "")
    else:
        shutil.copytree(ROOT / "problems", tmp_path / "problems")
        shutil.copytree(ROOT / "docs", tmp_path / "docs", ignore=shutil.ignore_patterns("*.md", "*.svg", "*.png"))
        out = run_shell(code, tmp_path)
        assert out.returncode == 0, out.stderr
    if b["output"] is not None:
        assert mask(out.stdout) == mask(b["output"]), f"{b['file']}:{b['line']}: the shown output differs"
    if name in CHECKS:
        CHECKS[name](out, tmp_path)


def test_the_problem_shown_is_the_bundled_problem_with_its_defaults():
    import problems
    from planner.model.schema import Problem

    shown = [json.loads(b["code"]) for b in blocks(ROOT / "README.md") if b["lang"] == "json"]
    assert len(shown) == 1
    bundled = problems.load(shown[0]["name"])
    bundled.pop("description"), bundled.pop("expected")
    assert Problem.model_validate(shown[0]).model_dump() == Problem.model_validate(bundled).model_dump()
    assert Problem.model_validate(shown[0]).options == Problem.model_validate({**bundled, "options": {}}).options
