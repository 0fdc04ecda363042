"""Stage: the backend seam. A backend is one module of impactc.export.backends and its templates:
a toy third backend, written in a temporary folder, exports and compiles with nothing of
impactc edited; the backends are chosen by what they declare, not by name."""

from __future__ import annotations

import ctypes
import importlib
import shutil
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import impactc.export.backends as backends_package
from impactc.export.backends import backend_for, backends, exporting
from impactc.registries import SOLVERS

from conftest import nlp_of

TOY = '''
"""A toy backend: it evaluates the objective at the start and stops, never claiming success."""
from pathlib import Path

import casadi as ca

from impactc.export.backends import Backend, CFunction
from impactc.export.codegen import renamed


def functions(nlp):
    f = ca.Function("objective", [nlp.w, nlp.p], [nlp.f], ["w", "p"], ["f"])
    return {"objective": renamed(f, f"{nlp.problem.name}_cg_objective")}


def view(nlp, code):
    return {"nw": nlp.nw, "max_iter": 0, "w_start": ", ".join(repr(float(v)) for v in nlp.w0),
            "statuses": (("IMPACT_MAX_ITER", 1, "the toy never iterates"),),
            "solver_doc": "a toy", "runtime_files": [],
            "solver_manifest": {"name": "toy"}}


BACKEND = Backend(name="toy", solvers=("ipopt",), stands_in=0, fits=lambda nlp: [],
                  functions=functions, view=view, slots=frozenset({"api.h"}),
                  c_api=(CFunction("evaluations", "ctypes.c_int", ("_P",)),),
                  templates=Path(__file__).parent / "templates")
'''

TEMPLATES = {
    "toy_defines.h.j2": "#define {{ NAME }}_TOY_NW {{ nw }}\n",
    "toy_fields.h.j2": "  double toy_w[{{ nw }}];\n  int toy_evaluations;\n",
    "toy_api.h.j2": "/* How often the toy evaluated the objective. */\n"
                    "int {{ name }}_evaluations(const {{ name }}_struct* m);\n",
    "toy.c.j2": """\
static const double toy_start[{{ nw }}] = { {{ w_start }} };

static int backend_initialize({{ name }}_struct* m) {
  (void)x_scale;  /* the toy does not scale: the common tables are the backend's to use */
  (void)u_scale;
  (void)z_scale;
  m->toy_evaluations = 0;
  return 0;
}

static int backend_solve({{ name }}_struct* m) {
  double f = 0;
  memcpy(m->toy_w, toy_start, sizeof(m->toy_w));
  m->arg[0] = m->toy_w;
  m->arg[1] = m->p;
  m->res[0] = &f;
  if ({{ name }}_cg_objective(m->arg, m->res, m->iw, m->work, 0)) return IMPACT_SOLVER_ERROR;
  m->toy_evaluations += 1;
  m->stats.objective = f;
  m->stats.iterations = 0;
  return IMPACT_MAX_ITER;
}

static int backend_objective({{ name }}_struct* m, const double* x_traj,
    const double* u_traj, double* f) {
  (void)m;
  (void)x_traj;
  (void)u_traj;
  *f = 0;
  return 1;  /* the toy cannot evaluate a trajectory: the API says so */
}

int {{ name }}_evaluations(const {{ name }}_struct* m) {
  return m ? m->toy_evaluations : -1;
}
""",
}


@pytest.fixture
def toy_backend(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The toy's module and templates in a folder of their own, found as one more module of
    the backends' package."""
    folder = tmp_path / "toy_backend"
    (folder / "templates" / "c" / "backends").mkdir(parents=True)
    (folder / "toy.py").write_text(textwrap.dedent(TOY))
    for name, text in TEMPLATES.items():
        (folder / "templates" / "c" / "backends" / name).write_text(text)
    monkeypatch.setattr(backends_package, "__path__", [*backends_package.__path__, str(folder)])
    yield folder
    sys.modules.pop(f"{backends_package.__name__}.toy", None)
    importlib.invalidate_caches()


def test_the_backends_are_found_and_chosen_by_what_they_declare() -> None:
    found = backends()
    assert set(found) == {"impactc_sqp", "sqpmethod"}
    assert exporting("impactc_sqp").name == "impactc_sqp"
    assert exporting("sqpmethod").name == "sqpmethod"
    assert exporting("ipopt") is None
    # the registry's exportable solvers are those a backend exports as themselves
    for name, info in SOLVERS.items():
        if info.accepts == "nlp":
            assert (exporting(name) is not None) == info.codegen, name
    nlp = nlp_of("motor", solver="ipopt")
    backend, note = backend_for(nlp)
    assert backend.name == "impactc_sqp" and "exporting impactc_sqp" in note


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_a_third_backend_exports_and_compiles_touching_nothing_else(toy_backend: Path,
                                                                    tmp_path: Path) -> None:
    import casadi as ca

    from impactc.export.build import build

    assert "toy" in backends()
    nlp = nlp_of("motor", solver="ipopt")
    backend, note = backend_for(nlp)
    assert backend.name == "toy" and note == ""
    report = build(nlp, tmp_path / "motor", "motor.yaml", smoke=False)
    folder = report.directory
    header = (folder / "motor.h").read_text()
    assert "int motor_evaluations(const motor_struct* m);" in header
    assert "static int backend_solve(motor_struct* m);" in (folder / "motor.c").read_text()
    # the bindings wrap the toy's extra C API, declared by its c_api alone
    bindings = (folder / "motor.py").read_text()
    assert '"evaluations": (ctypes.c_int, [_P])' in bindings
    assert "def stages" not in bindings  # impactc_sqp's methods are impactc_sqp's
    lib = ctypes.CDLL(str(folder / "libmotor.so"))
    lib.motor_initialize.restype = ctypes.c_void_p
    lib.motor_initialize.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
    lib.motor_solve.argtypes = lib.motor_evaluations.argtypes = [ctypes.c_void_p]
    lib.motor_destroy.argtypes = [ctypes.c_void_p]
    m = lib.motor_initialize(None, None)
    assert m
    try:
        assert lib.motor_solve(m) == 1 and lib.motor_solve(m) == 1  # IMPACT_MAX_ITER: no lie
        assert lib.motor_evaluations(m) == 2
    finally:
        lib.motor_destroy(m)
    # the objective the toy evaluated is CasADi's at the start, evaluated here directly
    expected = float(ca.Function("f", [nlp.w, nlp.p], [nlp.f])(nlp.w0, nlp.p_default))
    assert np.isfinite(expected)
    stats = _stats_objective(folder)
    assert stats == pytest.approx(expected, rel=1e-12)


def _stats_objective(folder: Path) -> float:
    sys.path.insert(0, str(folder))
    try:
        module = importlib.import_module("motor")
        controller = module.Motor()
        controller.solve()
        return controller.stats["objective"]
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop("motor", None)
