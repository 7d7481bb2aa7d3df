"""`fabkit cut` of a compliant fold: accepted within --panel-tol, refused beyond it in one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import ezdxf
import numpy as np
import pytest

from fabkit.errors import InputError
from fabkit.patterns import miura


@pytest.fixture(scope="module")
def compliant_fold(tmp_path_factory) -> tuple[Path, float]:
    """A 2 x 2 Miura-ori folded to 60% by the bar-and-hinge solver (its panels bend a little)."""
    from fabkit.compliant import fold
    from fabkit.io import write
    from thick_panels.command import panel_fit

    out = tmp_path_factory.mktemp("compliant") / "c.fold"
    motion = fold(miura(2, 2, a=50, b=40, angle=65), 60.0, frames=2, steps=4)
    write(out, motion)
    worst = panel_fit(motion, np.inf)
    assert worst is not None and 1e-4 < worst.max() < 0.1  # bent, but within the default tolerance
    return out, float(worst.max())


def test_cut_takes_a_compliant_fold_within_the_panel_tolerance(compliant_fold, tmp_path) -> None:
    from cutfiles.command import cut_command

    source, worst = compliant_fold
    lines = list(cut_command(source, tmp_path / "j.dxf", percent=60, previews=False))
    assert any(f"within {worst:.3g} mm of rigid (--panel-tol 0.1)" in line for line in lines), lines
    doc = ezdxf.readfile(tmp_path / "j-1.dxf")
    assert len(doc.modelspace().query('LWPOLYLINE[layer=="CUT_OUTER"]')) == 8  # two plies of 4 panels
    # a tolerance below the worst residual refuses, naming the panel and the residual; no output
    with pytest.raises(InputError, match=rf"panel P\d+ is {worst:.3g} mm from its best rigid placement .*"
                                         r"--panel-tol 0.001 mm"):
        list(cut_command(source, tmp_path / "k.dxf", percent=60, previews=False, panel_tol=1e-3))
    assert not list(tmp_path.glob("k*"))
    with pytest.raises(InputError, match="--panel-tol"):
        list(cut_command(source, tmp_path / "k.dxf", percent=60, panel_tol=-1.0))


def test_command_line_panel_tol_refuses_in_one_line(compliant_fold, tmp_path) -> None:
    source, worst = compliant_fold
    run = lambda *a: subprocess.run([sys.executable, "-m", "fabkit", "cut", str(source), *a],  # noqa: E731
                                    capture_output=True, text=True, cwd=tmp_path)
    r = run("-p", "60", "--panel-tol", "0.001", "-o", "bad.dxf")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"is {worst:.3g} mm from its best rigid placement" in r.stderr and "--panel-tol 0.001" in r.stderr
    assert not list(tmp_path.glob("bad*"))
    assert "--panel-tol" in subprocess.run([sys.executable, "-m", "fabkit", "cut", "--help"], capture_output=True,
                                           text=True).stdout
