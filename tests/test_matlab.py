"""The MATLAB wrapper, for real in GNU Octave: MEX built with mkoctfile, closed loops compared
with the Python bindings, two problems in one Octave session."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from c_programs import library_sources

from conftest import require_tool

STEPS = 100

pytestmark = [pytest.mark.c, pytest.mark.octave]


@pytest.fixture(scope="module")
def mex_folders(sqp_folders, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The motor's and the pendulum's folders with their MEX files (in copies of their own:
    the exported folders are shared)."""
    mkoctfile = require_tool("mkoctfile")
    require_tool("octave-cli")
    copies = {}
    for name in ("motor", "pendulum"):
        folder = copies[name] = tmp_path_factory.mktemp("mex") / name
        shutil.copytree(sqp_folders[name], folder)
        result = subprocess.run([mkoctfile, "--mex", "-DMATLAB_MEX_FILE", f"{name}_mex.c",
                                 *library_sources(folder), "-o", f"{name}_mex"],
                                cwd=folder, capture_output=True, text=True, timeout=900)
        assert result.returncode == 0, result.stdout + result.stderr
    return copies


def octave(script: str, cwd: Path) -> str:
    result = subprocess.run(["octave-cli", "--no-gui", "--norc", "--no-history", "--eval", script],
                            cwd=cwd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


LOOP = """
m = {cls}();
x = [{x0}];
out = zeros({steps}, {width});
for k = 1:{steps}
  m.set('x_current', x);
  if m.solve() ~= 0, error('solve failed'); end
  u = m.get('u_opt', '', 0);
  x = m.simulate(x, u);
  out(k, :) = [u(:)', x(:)'];
end
s = m.stats();
fid = fopen('{file}', 'w'); fprintf(fid, '%.17g\\n', out'); fclose(fid);
clear m
"""


def python_loop(folder: Path, name: str, x0: list[float], steps: int) -> np.ndarray:
    cls = "".join(p.title() for p in name.split("_"))
    script = (f"import sys, numpy as np; sys.path.insert(0, {str(folder)!r})\n"
              f"from {name} import {cls}\nm = {cls}()\nx = np.array({x0})\nrows = []\n"
              f"for _ in range({steps}):\n    m.set('x_current', x)\n    assert m.solve() == 0\n"
              "    u = m.get('u_opt', stage=0)\n    x = m.simulate(x, u)\n"
              "    rows.append(np.concatenate([u, x]))\nnp.save(sys.argv[1], np.array(rows))\n")
    out = folder / f"{name}_python_loop.npy"
    subprocess.run([sys.executable, "-c", script, str(out)], check=True, cwd=folder)
    return np.load(out)


def loop_script(name: str, x0: list[float], file: str, width: int) -> str:
    cls = "".join(p.title() for p in name.split("_"))
    return LOOP.format(cls=cls, x0="; ".join(map(str, x0)), steps=STEPS, width=width, file=file)


def read(path: Path, width: int) -> np.ndarray:
    return np.loadtxt(path).reshape(-1, width)


def test_octave_closed_loop_equals_the_python_bindings(mex_folders: dict[str, Path]) -> None:
    folder = mex_folders["motor"]
    octave(loop_script("motor", [0.0, 0.0], "octave_loop.txt", 3), folder)
    np.testing.assert_allclose(read(folder / "octave_loop.txt", 3),
                               python_loop(folder, "motor", [0.0, 0.0], STEPS),
                               rtol=1e-10, atol=1e-10)


def test_two_problems_in_one_octave_session(mex_folders: dict[str, Path], tmp_path: Path) -> None:
    motor, pendulum = mex_folders["motor"], mex_folders["pendulum"]
    script = (f"addpath('{motor}'); addpath('{pendulum}');\n"
              + loop_script("motor", [0.0, 0.0], str(tmp_path / "m.txt"), 3)
              + loop_script("pendulum", [0.5, 0, 0, 0], str(tmp_path / "p.txt"), 5)
              + loop_script("motor", [0.0, 0.0], str(tmp_path / "m2.txt"), 3))
    octave(script, tmp_path)
    motor_alone = python_loop(motor, "motor", [0.0, 0.0], STEPS)
    np.testing.assert_allclose(read(tmp_path / "m.txt", 3), motor_alone, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(read(tmp_path / "m2.txt", 3), motor_alone, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(read(tmp_path / "p.txt", 5),
                               python_loop(pendulum, "pendulum", [0.5, 0, 0, 0], STEPS),
                               rtol=1e-10, atol=1e-10)


def test_octave_wrapper_stats_errors_and_hello_world(mex_folders: dict[str, Path]) -> None:
    folder = mex_folders["motor"]
    out = octave("m = Motor(); m.solve(); s = m.stats(); "
                 "printf('status %d iterations %d\\n', s.status, s.iterations); "
                 "X = m.get('x_opt'); printf('x_opt %d x %d\\n', rows(X), columns(X)); "
                 "try, m.get('x_nope'); catch err, printf('error: %s\\n', err.message); end; "
                 "clear m", folder)
    assert "status 0 iterations 1" in out and "x_opt 2 x 51" in out
    assert "error: motor_mex: bad pool, id or stage (code -1)" in out
    hello = octave("hello_world_motor", folder)
    assert "step  9: status 0" in hello and "final state:" in hello
