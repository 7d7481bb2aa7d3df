"""fabkit._startup: the command line's start-up measures change no result."""

from __future__ import annotations

import random
import subprocess
import sys

import pytest

from fabkit import _startup


def test_direct_numbers_are_pydantics() -> None:
    """Every number the direct conversion takes, pydantic converts to the same value."""
    pydantic = pytest.importorskip("pydantic")
    floats, ints = pydantic.TypeAdapter(float), pydantic.TypeAdapter(int)
    rng = random.Random(7)
    texts = ["0", "-0", "1", "90", "0.1", "1e-3", "1E5", "-2.5e+10", "1e308", "1e309", "5e-324", "1e-400",
             "123456789012345678901234567890.5", "0.30000000000000004", "007", "+5", " 5", "5.", ".5", "1_0",
             "inf", "nan", "0x10", "", "99999999999999999999"]
    for _ in range(2000):
        texts += [repr(rng.uniform(-1e6, 1e6)), "%.17g" % rng.lognormvariate(0, 30), str(rng.randint(-10**18, 10**18))]
    taken = 0
    for text in texts:
        f = _startup._direct(float, text)
        if f is not NotImplemented:
            assert repr(f) == repr(floats.validate_python(text)), text
            taken += 1
        i = _startup._direct(int, text)
        if i is not NotImplemented:
            assert i == ints.validate_python(text) and type(i) is int, text
    assert taken > 4000
    for text in ("+5", " 5", "1_0", "inf", "0x10", "", "007"):  # left to typer's own conversion
        assert _startup._direct(float, text) is NotImplemented or text == "007"
        assert _startup._direct(int, text) is NotImplemented
    assert _startup._direct(float, 100.0) == 100.0 and _startup._direct(int, True) is NotImplemented


def test_fold_command_imports(tmp_path) -> None:
    """``fabkit fold`` imports neither pydantic nor numpy's unused submodules; scipy's numpy clone
    still resolves them (to numpy's own), and a bad value gets typer's message."""
    probe = (
        "import sys\n"
        "from fabkit.cli import main\n"
        f"pattern, out = {str(tmp_path / 'm.fold')!r}, {str(tmp_path / 'o.fold')!r}\n"
        "for argv in (['pattern', 'miura', '--rows', '2', '--cols', '2', '-o', pattern],\n"
        "             ['fold', pattern, '--percent', '50', '--frames', '2', '-o', out]):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit as e:\n"
        "        assert e.code == 0, e.code\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'pydantic' or m in ('numpy.f2py', 'numpy.testing')))\n"
        "import numpy, scipy._lib.array_api_compat.numpy as clone\n"
        "print(clone.f2py is numpy.f2py, clone.testing is numpy.testing, clone.float64 is numpy.float64)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[-2:] == ["[]", "True True True"]
    bad = subprocess.run(
        [sys.executable, "-m", "fabkit", "fold", str(tmp_path / "m.fold"), "--frames", "2.5", "-o", str(tmp_path / "x.fold")],
        capture_output=True, text=True,
    )
    assert bad.returncode == 2 and bad.stderr.strip() == "fabkit: error: --frames: '2.5' is not an integer"
    assert not (tmp_path / "x.fold").exists()
