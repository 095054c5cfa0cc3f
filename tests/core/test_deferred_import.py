"""import_deferring: stand-ins during the import, real modules on first use and afterwards."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from mj_manipulator.core.deferred_import import DeferredModule, import_deferring


def _run(code: str) -> str:
    """Run ``code`` in a fresh interpreter (imports must start from nothing)."""
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


@pytest.fixture
def fake_package(tmp_path, monkeypatch):
    """A package whose import binds names from two 'heavy' modules it never uses at import."""
    pkg = tmp_path / "fakepkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "import heavy_a.sub as sub\nfrom heavy_b import make\n"
        "def use_sub():\n    return sub.VALUE\n"
        "def use_make(x):\n    return make(x)\n"
    )
    (tmp_path / "heavy_a").mkdir()
    (tmp_path / "heavy_a" / "__init__.py").write_text("LOADED = True\n")
    (tmp_path / "heavy_a" / "sub.py").write_text("VALUE = 41\n")
    (tmp_path / "heavy_b.py").write_text("def make(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("fakepkg", "heavy_a", "heavy_a.sub", "heavy_b"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    return pkg


def test_deferred_modules_load_on_first_use(fake_package):
    pkg = import_deferring("fakepkg", ["heavy_a", "heavy_a.sub", "heavy_b"])
    assert "heavy_a" not in sys.modules and "heavy_b" not in sys.modules
    assert isinstance(pkg.sub, DeferredModule)
    assert pkg.use_make(1) == 2  # the placeholder loads heavy_b.make when called
    assert "heavy_b" in sys.modules
    assert pkg.use_sub() == 41  # the stand-in loads heavy_a.sub on attribute access
    import heavy_a.sub  # a later import gets the real module

    assert not isinstance(heavy_a.sub, DeferredModule)


def test_already_imported_package_is_returned(fake_package):
    first = import_deferring("fakepkg", ["heavy_b"])
    assert import_deferring("fakepkg", ["heavy_b"]) is first


def test_toppra_import_skips_plotting_and_splines():
    out = _run(
        """
        import sys
        import mj_manipulator.trajectory.time_law as law
        heavy = [m for m in ("matplotlib", "matplotlib.pyplot", "scipy.interpolate", "scipy.sparse")
                 if m in sys.modules and not type(sys.modules[m]).__name__ == "DeferredModule"]
        print(heavy, law.toppra.algorithm.TOPPRA.__name__)
        """
    )
    assert out == "[] TOPPRA"


def test_retiming_works_after_the_deferred_import():
    out = _run(
        """
        import numpy as np
        from mj_manipulator.core.config import KinematicLimits
        from mj_manipulator.trajectory.trajectory import Trajectory
        path = np.array([[0.0, 0.0], [0.5, 0.2], [0.6, 0.9], [1.0, 1.0]])
        limits = KinematicLimits(velocity=np.ones(2), acceleration=np.ones(2))
        traj = Trajectory.from_path(path, limits)
        print(traj.duration > 0, np.allclose(traj.positions[-1], path[-1]))
        """
    )
    assert out == "True True"


def test_modules_imported_by_the_user_first_are_used_as_they_are():
    out = _run(
        """
        import sys
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import scipy.interpolate, scipy.sparse
        import mj_manipulator.trajectory.time_law as law
        import toppra
        print(toppra.interpolator.CubicSpline is scipy.interpolate.CubicSpline,
              toppra.parametrizer.plt is plt, type(sys.modules["scipy.sparse"]).__name__)
        """
    )
    assert out == "True True module"


def test_modules_imported_by_the_user_afterwards_are_the_real_ones():
    out = _run(
        """
        import sys
        import numpy as np
        import mj_manipulator.trajectory.time_law as law
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.figure import Figure
        import scipy.interpolate as si
        import scipy.sparse as sp
        from scipy.interpolate import CubicSpline
        names = ("matplotlib", "matplotlib.pyplot", "scipy.interpolate", "scipy.sparse")
        real = all(type(sys.modules[n]).__name__ == "module" for n in names)
        fig = plt.figure()
        spline = CubicSpline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
        m = sp.csr_matrix(np.eye(3))
        print(real, isinstance(fig, Figure), isinstance(m, sp.csr_matrix), float(spline(1.0)),
              si.CubicSpline is CubicSpline, sp.issparse(m))
        """
    )
    assert out == "True True True 1.0 True True"


def test_toppra_features_that_use_the_deferred_modules_still_work():
    out = _run(
        """
        import numpy as np
        import mj_manipulator.trajectory.time_law as law
        toppra = law.toppra
        waypoints = np.array([[0.0, 0.0], [0.3, 0.1], [1.0, 1.0]])
        path = toppra.SplineInterpolator([0.0, 0.5, 1.0], waypoints)
        print(path.path_interval.tolist(), path(np.array([1.0])).round(9).tolist())
        """
    )
    assert out == "[0.0, 1.0] [[1.0, 1.0]]"


def test_no_module_outside_toppra_keeps_a_stand_in():
    out = _run(
        """
        import sys
        import mj_manipulator  # the package and everything it imports at start-up
        import mj_manipulator.trajectory.time_law
        from mj_manipulator.core.deferred_import import DeferredModule, _Placeholder
        holders = set()
        for name, module in list(sys.modules.items()):
            try:
                values = list(vars(module).values())
            except TypeError:
                continue
            if any(isinstance(v, (DeferredModule, _Placeholder)) for v in values):
                holders.add(name.split(".")[0])
        print(sorted(holders))
        """
    )
    assert out == "['toppra']"
