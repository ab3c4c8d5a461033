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


def test_installed_package_runs_its_plugin_and_refuses_to_write_models_into_itself(installed, tmp_path):
    """The built package (not the checkout) runs a MuJoCo run on snow with its plugin, writes the model folders
    where it is told, and its snow scene loads in a stock program through the plugin's entry point. The slow
    fresh-venv test below runs ``reproduce`` from the installed package; the studies' tests run it here."""
    env = {**os.environ, "PYTHONPATH": str(installed)}
    where = _run(sys.executable, ["-c", "import snowcontact; print(snowcontact.plugin_path())"], tmp_path, env)
    assert where.stdout.strip().startswith(str(installed)), where.stderr
    run = ["run", "--model", "half-mujoco", "--obstacle", "bump1", "--snow-depth-m", "0.145", "--out", "r.csv"]
    done = _run(sys.executable, ["-m", "snowcontact.cli", *run, "--tire-model", "point"], tmp_path, env)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r.csv").is_file()
    refused = _run(sys.executable, ["-m", "snowcontact.cli", "generate-models"], tmp_path, env)
    assert refused.returncode == 2 and "no source tree" in refused.stderr
    written = _run(sys.executable, ["-m", "snowcontact.cli", "generate-models", "--out", "models"], tmp_path, env)
    assert written.returncode == 0 and (tmp_path / "models" / "hmmwv_half" / "scene.xml").is_file()
    assert not (installed / "models").exists()
    stock = "import mujoco; print(mujoco.MjModel.from_xml_path('models/hmmwv_half/scene_snow_bump1.xml').nplugin)"
    loaded = _run(sys.executable, ["-c", stock], tmp_path, env)
    assert loaded.returncode == 0 and loaded.stdout.strip() == "1", loaded.stderr


@pytest.mark.slow
def test_pip_install_into_a_fresh_venv_runs_reproduce_from_another_folder(tmp_path):
    venv = tmp_path / "venv"
    assert _run(sys.executable, ["-m", "venv", str(venv)], tmp_path).returncode == 0
    installed = _run(str(venv / "bin" / "python"), ["-m", "pip", "install", "-q", str(ROOT)], tmp_path)
    assert installed.returncode == 0, installed.stderr
    done = _run(str(venv / "bin" / "snowcontact"), ["reproduce", "--quick", "--out", "out"], tmp_path)
    assert done.returncode == 0, done.stderr
