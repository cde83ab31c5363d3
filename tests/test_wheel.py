"""The package as a pip user gets it: a wheel, installed (not editable) in a fresh venv outside the
repository, with every command and README recipe run from another folder.

A venv with all dependencies would cost minutes to install, so the fresh venv borrows them: a .pth
file puts this interpreter's site-packages on its path as a plain directory. Python processes .pth
files only in site directories, so the editable install's hook (``__editable__*.pth``, which maps
``auv_gym`` back to the repository) stays inert there, and ``auv_gym`` / ``baselines`` can only come
from the wheel: each test checks that they do. The wheel's numba kernels compile afresh (their
cache lives beside the installed modules), which is most of this module's time: about 80 s
measured on the 2-core development machine under a load of 5, hence ``slow``.
"""

import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> dict:
    """Build the wheel from a copy of the sources, install it in a fresh venv; returns its paths."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("auv_gym", "baselines"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    # Without build isolation the build uses this interpreter's setuptools (no download, a few seconds)
    # where it meets pyproject's build requirement; otherwise pip builds in isolation, as a user's would.
    isolation = ["--no-build-isolation"] if _has_setuptools(68) else []
    run([sys.executable, "-m", "pip", "wheel", ".", "--no-deps", *isolation, "-q", "-w", str(tmp / "dist")], cwd=src)
    (wheel,) = (tmp / "dist").glob("auv_gym-*.whl")

    env_dir = tmp / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], cwd=tmp)
    python = env_dir / "bin" / "python"
    site = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], cwd=tmp).strip())
    dependencies = dict.fromkeys(sysconfig.get_path(kind) for kind in ("purelib", "platlib"))  # lib64 on some systems
    (site / "_auv_gym_test_dependencies.pth").write_text("".join(f"{path}\n" for path in dependencies))
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "-q", str(wheel)],
        cwd=tmp)  # fmt: skip
    work = tmp / "elsewhere"
    work.mkdir()
    return {"python": python, "bin": env_dir / "bin", "site": site, "work": work, "wheel": wheel}


def _has_setuptools(major: int) -> bool:
    """Whether this interpreter has setuptools >= ``major`` (the build backend pyproject names)."""
    from importlib import metadata

    try:
        return int(metadata.version("setuptools").split(".")[0]) >= major
    except metadata.PackageNotFoundError:
        return False


def run(cmd, cwd, check=True) -> str:
    """Run ``cmd`` in ``cwd`` with a clean environment (no PYTHONPATH, no user site); its stdout."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(PYTHONNOUSERSITE="1", MPLBACKEND="Agg")
    result = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if check:
        assert result.returncode == 0, f"{cmd} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}"
    return result.stdout


def auv_gym_command(venv, *args) -> str:
    return run([venv["bin"] / "auv-gym", *args], cwd=venv["work"])


def test_packages_come_from_the_wheel(venv):
    """auv_gym, baselines and their package data resolve into the venv, not the repository."""
    out = run([venv["python"], "-c", (
        "import gymnasium as gym, auv_gym, baselines; from auv_gym.control import TUNED_GAINS_FILE; "
        "from importlib import resources; gym.make('AUVHeave-v0'); "
        "print(auv_gym.__file__); print(baselines.__file__); print(TUNED_GAINS_FILE.exists()); "
        "print(resources.files('baselines').joinpath('hyperparams', 'ppo.yml').is_file())"
    )], cwd=venv["work"])  # fmt: skip
    auv_file, baselines_file, gains, hyperparams = out.split()
    for path in (auv_file, baselines_file):
        assert Path(path).is_relative_to(venv["site"]), path
        assert not Path(path).is_relative_to(ROOT), path
    assert gains == "True" and hyperparams == "True"


def test_help_of_every_command(venv):
    """``auv-gym --help`` and ``auv-gym tune --help`` through the console script; every other
    command's help in one process (each start of the command costs seconds of imports)."""
    top = auv_gym_command(venv, "--help")
    commands = re.search(r"\{([\w,-]+)\}", top).group(1).split(",")
    assert {"train", "evaluate", "compare", "tune", "hyperparams", "reproduce", "quickstart"} <= set(commands)
    assert "cross-entropy" in auv_gym_command(venv, "tune", "--help")
    loop = (
        "import contextlib, io, sys; from baselines.cli import main\n"
        "for command in sys.argv[1:]:\n"
        "    out = io.StringIO()\n"
        "    with contextlib.redirect_stdout(out):\n"
        "        assert main([command, '--help']) == 0, command\n"
        "    assert out.getvalue().startswith(f'usage: auv-gym {command}'), command\n"
    )
    run([venv["python"], "-c", loop, *commands], cwd=venv["work"])


def test_hyperparams_file_for_rl_zoo3(venv):
    """``auv-gym hyperparams ppo --out ppo.yml`` writes the shipped file (what the README's rl-zoo3
    recipe passes to --conf-file)."""
    auv_gym_command(venv, "hyperparams", "ppo", "--out", "ppo.yml")
    written = (venv["work"] / "ppo.yml").read_text()
    assert written == (ROOT / "baselines/hyperparams/ppo.yml").read_text()


def test_evaluate_and_compare(venv):
    """The baselines with the shipped tuned gains (package data), from outside the repository."""
    out = auv_gym_command(venv, "evaluate", "--policy", "geometric", "--env", "AUVHeave-v0", "--episodes", "1")
    assert "geometric on AUVHeave-v0" in out
    out = auv_gym_command(venv, "compare", "--env", "AUVHeave-v0", "--policies", "geometric,pid,geometric-tuned",
                          "--episodes", "1", "--out", "compare")  # fmt: skip
    assert all(f"| {label} |" in out for label in ("geometric", "pid", "geometric-tuned"))
    assert (venv["work"] / "compare/AUVHeave-v0_results.json").exists()


def test_readme_python_recipes(venv):
    """Every python block of the README, in order, in one process of the venv's interpreter."""
    from .test_docs import python_blocks

    blocks = python_blocks(ROOT / "README.md")
    assert blocks, "the README lost its code"
    script = venv["work"] / "readme_recipes.py"
    script.write_text("\n\n".join(code for _, code in blocks) + "\n")
    run([venv["python"], script], cwd=venv["work"])


def test_rl_zoo3_recipe(venv):
    """The README's rl-zoo3 recipe with the file ``auv-gym hyperparams`` writes (rl-zoo3 is in the
    ``dev`` extra; skipped without it). 4,096 steps: one PPO update."""
    probe = "import importlib.util; print(importlib.util.find_spec('rl_zoo3') is not None)"
    if run([venv["python"], "-c", probe], cwd=venv["work"]).strip() != "True":
        pytest.skip("rl-zoo3 is not installed (dev extra)")
    auv_gym_command(venv, "hyperparams", "ppo", "--out", "ppo.yml")
    run([venv["python"], "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "AUVHeave-v0", "--gym-packages", "auv_gym",
         "--conf-file", "ppo.yml", "-n", "4096", "--eval-freq", "-1", "-f", "logs"], cwd=venv["work"])  # fmt: skip
    assert (venv["work"] / "logs/ppo/AUVHeave-v0_1/AUVHeave-v0/config.yml").exists()
