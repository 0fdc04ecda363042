"""The READMEs are tested: every command in README.md, and in an exported folder's README, runs
as shown in a clean copy of the project.

The extractor reads the fenced blocks: in an ```sh block every line is a command (a trailing
`\\` continues it), expected to exit 0 unless it ends in `# exit N`; a block whose first lines
are `$ command` followed by output is a transcript, and each output line shown must be printed
(`...` ends a line early). A block after `<!-- not run: reason -->` is skipped, saying why: the
set-up commands (`make demo`, `make test`) are the test suite itself.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import ROOT

pytestmark = [pytest.mark.c, pytest.mark.slow, pytest.mark.qemu,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")]

FENCE = re.compile(r"(<!-- not run: [^>]*-->\s*)?```(\w*)\n(.*?)```", re.S)


@dataclass(frozen=True)
class Command:
    line: str
    exit_code: int = 0
    shows: tuple[str, ...] = ()


def commands(markdown: str) -> tuple[list[Command], list[str]]:
    """The commands of the README's runnable blocks, and the skipped blocks' reasons."""
    found, skipped = [], []
    for match in FENCE.finditer(markdown):
        marker, language, body = match.groups()
        if marker:
            skipped.append(marker.strip())
            continue
        lines = re.sub(r"\s*\\\n\s*", " ", body).splitlines()
        if lines and lines[0].startswith("$ "):
            found += _transcript(lines)
        elif language == "sh":
            for line in lines:
                text, _, comment = line.partition("  #")
                if not text.strip() or text.lstrip().startswith("#"):
                    continue
                code = re.search(r"exit (\d+)", comment)
                found.append(Command(text.strip(), int(code[1]) if code else 0))
    return found, skipped


def _transcript(lines: list[str]) -> list[Command]:
    out: list[Command] = []
    for line in lines:
        if line.startswith("$ "):
            text, _, comment = line[2:].partition("  #")
            code = re.search(r"exit (\d+)", comment)
            out.append(Command(text.strip(), int(code[1]) if code else 0))
        elif out and line.strip():
            out[-1] = Command(out[-1].line, out[-1].exit_code, out[-1].shows + (line.strip(),))
    return out


def run(command: Command, cwd: Path) -> None:
    # the commands name .venv/bin/impactc (or impactc, on the PATH): this interpreter's here
    python = shlex.quote(sys.executable)
    line = re.sub(r"(?<![\w/.-])(\.venv/bin/)?(impactc|python3?)\b(?![\w/.-])",
                  lambda m: f"{python} -m impactc" if m[2] == "impactc" else python,
                  command.line)
    result = subprocess.run(["bash", "-c", line], cwd=cwd, capture_output=True, text=True,
                            timeout=900)
    output = result.stdout + result.stderr
    assert result.returncode == command.exit_code, \
        f"`{command.line}` exited {result.returncode}, the README says {command.exit_code}:" \
        f"\n{output[-2000:]}"
    for shown in command.shows:
        expected = shown.split("...")[0].rstrip()
        assert expected in output, f"`{command.line}` did not print `{shown}`:\n{output[-2000:]}"


@pytest.fixture(scope="module")
def clean_copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The project as a fresh clone has it (its tracked files), without build output."""
    copy = tmp_path_factory.mktemp("clone") / "impactc"
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        target = copy / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if (ROOT / name).is_file():
            shutil.copy2(ROOT / name, target)
    return copy


def test_the_extractor_reads_sh_blocks_transcripts_and_skips() -> None:
    text = ("<!-- not run: set-up -->\n```sh\nmake test\n```\n"
            "```sh\nimpactc check a.yaml      # one line\nimpactc solve b.yaml \\\n"
            "  --json   # exit 3\n```\n```\n$ impactc check c.yaml\nc.yaml:1:1: error: x\n```\n")
    found, skipped = commands(text)
    assert skipped == ["<!-- not run: set-up -->"]
    assert found == [Command("impactc check a.yaml"),
                     Command("impactc solve b.yaml --json", 3),
                     Command("impactc check c.yaml", 0, ("c.yaml:1:1: error: x",))]


def test_readme_commands_run_as_shown(clean_copy: Path) -> None:
    found, skipped = commands((ROOT / "README.md").read_text())
    assert len(found) >= 15 and len(skipped) <= 1
    for command in found:
        run(command, clean_copy)


def test_exported_readme_commands_run_as_shown(sqp_folders, tmp_path: Path) -> None:
    folder = tmp_path / "motor"
    shutil.copytree(sqp_folders["motor"], folder)
    found, _ = commands((folder / "README.md").read_text())
    assert found
    for command in found:
        run(command, folder)
