"""The README's examples stay true: its Python runs, and its commands parse."""

import re
import shlex
from pathlib import Path

import pytest

from snowcontact.cli import build_parser
from snowcontact.multibody.publish import MODELS_DIR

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
def test_readme_command_parses(argv, capsys):
    parser, commands = build_parser()
    if "--help" not in argv:
        parser.parse_args(argv)
        return
    # A help line prints its subcommand's help, every option of it, and exits 0 (a bad subcommand exits 2).
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(argv)
    assert exit_.value.code == 0
    printed = capsys.readouterr().out
    subcommand = next((word for word in argv if not word.startswith("-")), None)
    assert printed.startswith(f"usage: snowcontact {subcommand or ''}".rstrip() + " "), printed[:80]
    if subcommand is not None:
        named = set(re.findall(r"(?<![\w-])--[a-z0-9]+(?:-[a-z0-9]+)*(?![\w-])", printed))
        options = {"--" + name.replace("_", "-") for name in commands[subcommand].types}
        assert options <= named, sorted(options - named)


@pytest.mark.parametrize("code", [code for kind, code in BLOCKS if kind == "python"])
def test_readme_python_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "models").symlink_to(MODELS_DIR)  # the snippets run from a checkout's root
    exec(compile(code, "README.md", "exec"), {})
