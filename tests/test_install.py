"""A plain, non-editable install works from any folder: the experiments ship inside the package."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _run(python, args, cwd, env=None):
    return subprocess.run([python, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The package as a wheel installs it (no source tree), dependencies from this environment."""
    target = tmp_path_factory.mktemp("site")
    built = _run(sys.executable, ["-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(ROOT)], ROOT)
    assert built.returncode == 0, built.stderr
    return target


def test_installed_package_runs_reproduce_and_refuses_to_write_models_into_itself(installed, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(installed)}
    where = _run(sys.executable, ["-c", "import snowcontact; print(snowcontact.__file__)"], tmp_path, env)
    assert where.stdout.strip().startswith(str(installed))
    done = _run(sys.executable, ["-m", "snowcontact.cli", "reproduce", "--quick", "--out", "out"], tmp_path, env)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "summary.md").is_file()
    refused = _run(sys.executable, ["-m", "snowcontact.cli", "generate-models"], tmp_path, env)
    assert refused.returncode == 2 and "no source tree" in refused.stderr
    written = _run(sys.executable, ["-m", "snowcontact.cli", "generate-models", "--out", "models"], tmp_path, env)
    assert written.returncode == 0 and (tmp_path / "models" / "hmmwv_half" / "scene.xml").is_file()
    assert not (installed / "models").exists()


@pytest.mark.slow
def test_pip_install_into_a_fresh_venv_runs_reproduce_from_another_folder(tmp_path):
    venv = tmp_path / "venv"
    assert _run(sys.executable, ["-m", "venv", str(venv)], tmp_path).returncode == 0
    installed = _run(str(venv / "bin" / "python"), ["-m", "pip", "install", "-q", str(ROOT)], tmp_path)
    assert installed.returncode == 0, installed.stderr
    done = _run(str(venv / "bin" / "snowcontact"), ["reproduce", "--quick", "--out", "out"], tmp_path)
    assert done.returncode == 0, done.stderr
