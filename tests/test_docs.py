"""The documentation: the API reference builds without a warning, covers every module, the tutorial
runs as written, and docs/model.md agrees with the code it describes."""

import importlib.util
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import auv_gym
import baselines
from auv_gym import INTEGRATORS

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def python_blocks(page: Path) -> list[tuple[int, str]]:
    """The ```python fenced blocks of a markdown page, as (first line number, code)."""
    blocks, lines = [], page.read_text().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```python":
            start, i = i + 1, i + 1
            while lines[i].strip() != "```":
                i += 1
            blocks.append((start + 1, "\n".join(lines[start:i])))
        i += 1
    return blocks


@pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings_handlers") is None,
    reason="the docs extra (mkdocs, mkdocstrings-python) is not installed",
)
def test_api_reference_builds_strict(tmp_path):
    """``mkdocs build --strict``: any warning (a docstring griffe cannot parse, an argument without a
    type, a broken link) fails. Measured: 6 s on the 2-core development machine."""
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    warnings = [line for line in result.stderr.splitlines() if "WARNING" in line or "ERROR" in line]
    assert result.returncode == 0, "mkdocs build --strict failed:\n" + "\n".join(warnings or [result.stderr])
    assert (tmp_path / "site/api/envs/index.html").exists()
    # The env classes' docstrings are written at import time: the reference must show them.
    assert "Mission 1 of the thesis" in (tmp_path / "site/api/envs/index.html").read_text()


def test_api_reference_covers_every_public_module():
    """Each public module of auv_gym and baselines has a ``::: module`` directive in docs/api/*.md."""
    documented = set()
    for page in (DOCS / "api").glob("*.md"):
        documented |= set(re.findall(r"^::: ([\w.]+)", page.read_text(), flags=re.MULTILINE))
    missing = []
    for package in (auv_gym, baselines):
        for module in pkgutil.walk_packages(package.__path__, prefix=f"{package.__name__}."):
            if not any(part.startswith("_") for part in module.name.split(".")) and module.name not in documented:
                missing.append(module.name)
    assert not missing, f"add '::: MODULE' for these modules to a page of docs/api/: {missing}"


def test_tutorial_runs(tmp_path, monkeypatch):
    """Every python block of docs/tutorial.md, in order, in one namespace, in a scratch folder (it
    writes runs/). Line numbers in a traceback are the page's. Measured: about 20 s."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    page = DOCS / "tutorial.md"
    blocks = python_blocks(page)
    assert len(blocks) >= 6, "the tutorial lost its code"
    namespace = {"__name__": "__tutorial__"}
    for line, code in blocks:
        exec(compile("\n" * (line - 1) + code, str(page), "exec"), namespace)
    assert (tmp_path / "runs/heave_ppo/model.zip").exists()
    table = namespace["result"]["table"]
    assert "geometric" in table and "pid" in table and "ppo" in table


def test_no_code_cites_a_missing_model_page():
    """The code cites docs/model.md (it exists); no citation of the old MODEL.md is left."""
    assert (DOCS / "model.md").exists()
    stale = [
        f"{path.relative_to(ROOT)}:{i}"
        for folder in ("auv_gym", "baselines", "scripts", "tests")
        for path in (ROOT / folder).rglob("*.py")
        if path != Path(__file__).resolve()  # this test names the old page
        for i, line in enumerate(path.read_text().splitlines(), start=1)
        if re.search(r"(?<![\w/])MODEL\.md", line)
    ]
    assert not stale, f"cite docs/model.md instead of MODEL.md: {stale}"


def test_model_page_lists_every_integrator_with_its_order():
    """docs/model.md's integrator table has one row per registered integrator, with the order the
    registry declares (and tests/test_integrators.py measures)."""
    text = (DOCS / "model.md").read_text()
    rows = dict(re.findall(r"^\| `([\w-]+)`(?: \(default\))? \|[^|]*\|[^|]*\| (\d) \|", text, flags=re.MULTILINE))
    assert rows == {name: str(method.order) for name, method in INTEGRATORS.items()}


def test_readme_opens_with_the_setup_commands():
    """The README's first two code blocks: the main job (quickstart) and the test set-up, the latter
    exactly what .ci/run runs."""
    blocks = re.findall(r"```bash\n(.*?)\n```", (ROOT / "README.md").read_text(), flags=re.DOTALL)
    main_job, tests = blocks[0].strip(), blocks[1].strip()
    assert main_job.startswith("python3 -m venv .venv && ") and main_job.endswith("auv-gym quickstart")
    ci_lines = (ROOT / ".ci/run").read_text().splitlines()
    ci = [line for line in ci_lines if line and not line.startswith(("#", "set ", "cd "))]
    assert ci == [tests]
