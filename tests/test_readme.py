"""The README's examples stay true: its Python runs, and its commands parse."""

import re
import shlex
from pathlib import Path

import pytest

from snowcontact.cli import build_parser

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()
BLOCKS = re.findall(r"```(sh|python)\n(.*?)```", README, re.S)


def _commands():
    for kind, code in BLOCKS:
        if kind != "sh":
            continue
        for line in code.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip()
            for part in line.split("&&"):
                words = shlex.split(part)
                if words and words[0].endswith("snowcontact"):
                    yield words[1:]


@pytest.mark.parametrize("argv", list(_commands()), ids=lambda argv: " ".join(argv)[:60])
def test_readme_command_parses(argv):
    if "--help" in argv:
        return
    build_parser()[0].parse_args(argv)


@pytest.mark.parametrize("code", [code for kind, code in BLOCKS if kind == "python"])
def test_readme_python_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
