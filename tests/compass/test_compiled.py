"""compass.compiled: the formulas called in plain Python give the compiled loops' bits; a read-only
install compiles without a cache."""

import json
import math
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import compass
from compass.elementary import sin_cos
from compass.heading import MODE_NUMBERS, heading_of, levelled_xy, sensor_field
from compass.readings import compass_readings, three_headings, upright_level
from compass.sensors import inclinometer_errors, sensor_tuple

FIELD = compass.EarthField.dipole(55.0, 17e-6, declination=-0.2)
MAG = compass.ShipMagnetism.from_parameters(a=0.03, b=-0.02, c=0.04, d=0.01, e=-0.03, f=0.02, g=0.01,
                                            h=-0.02, k=0.06, P=2e-6, Q=-1e-6, R=4e-6)
CAL = compass.ShipMagnetism.from_parameters(a=0.02, e=-0.02, k=0.05, P=1.5e-6, Q=-1e-6, R=3e-6)
SENSOR = compass.Magnetometer(noise=1e-7, bias=(2e-7, -1e-7, 3e-7), matrix=np.eye(3) + 0.003, limit=60e-6,
                              resolution=2e-9)
INCL = compass.Inclinometer(roll_noise=0.004, pitch_noise=0.002, roll_bias=0.01, pitch_bias=-0.005)


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(compass.MODES), st.booleans(), st.integers(0, 2**32 - 1))
def test_three_headings_in_plain_python_equal_the_compiled_loop(mode, inclinometer, seed):
    rng = np.random.default_rng(seed)
    n = 6
    psi, roll, pitch = rng.uniform(-4, 4, n), rng.uniform(-0.6, 0.6, n), rng.uniform(-0.2, 0.2, n)
    z = rng.standard_normal((5, n))
    incl = INCL if inclinometer else None
    cal = CAL if mode == "calibrated" else None
    got = compass_readings(FIELD, MAG, SENSOR, incl, mode, psi, roll, pitch, z, cal)
    inverse = tuple(CAL.inverse_row) if cal else (0.0,) * 12
    up = upright_level(incl) if incl else (1.0, 0.0, 1.0, 0.0)
    for i in range(n):
        m_roll, m_pitch = roll[i], pitch[i]
        if incl:
            m_roll, m_pitch = inclinometer_errors(roll[i], pitch[i], INCL.roll_bias, INCL.pitch_bias,
                                                  INCL.roll_noise, INCL.pitch_noise, z[3, i], z[4, i], True)
            l_roll, l_pitch = inclinometer_errors(roll[i], pitch[i], INCL.roll_bias, INCL.pitch_bias, 0.0,
                                                  0.0, 0.0, 0.0, False)
        noise = [0.0 + SENSOR.noise * z[k, i] for k in range(3)]
        want = three_headings(*FIELD.ned, psi[i], roll[i], pitch[i], m_roll, m_pitch,
                              l_roll if incl else roll[i], l_pitch if incl else pitch[i], *noise,
                              tuple(MAG.poisson_row), True, sensor_tuple(SENSOR.terms), MODE_NUMBERS[mode],
                              inverse, incl is not None and mode in ("tilt-compensated", "calibrated"),
                              incl is not None, up)
        assert (got.heading[i], got.heading_noise_free[i], got.heading_upright[i]) == want[:3]
        assert (got.roll[i], got.pitch[i]) == (m_roll, m_pitch)


def test_compass_heading_is_the_chain_of_formulas():
    rng = np.random.default_rng(2)
    psi, roll, pitch = rng.uniform(-4, 4, 20), rng.uniform(-0.6, 0.6, 20), rng.uniform(-0.2, 0.2, 20)
    biased = compass.Magnetometer(bias=(1e-7, 0.0, 0.0))
    sensor = sensor_tuple(biased.terms)
    for mode in compass.MODES:
        got = compass.compass_heading(FIELD, MAG, biased, mode, psi, roll, pitch, None, roll + 0.01, pitch,
                                      calibration=CAL)
        for i in range(20):
            # compass.elementary.sin_cos (libm's to an ulp: tests/envs/test_elementary.py)
            (sr, cr), (sp, cp), (ss, cs) = sin_cos(roll[i]), sin_cos(pitch[i]), sin_cos(psi[i])
            c = cr, sr, cp, sp
            b = sensor_field(*FIELD.ned, cs, ss, *c, tuple(MAG.poisson_row), True, mode == "gimballed")
            sm, cm = sin_cos(roll[i] + 0.01)
            level = cm, sm, c[2], c[3]
            x, y = levelled_xy(*b, 0.0, 0.0, 0.0, sensor, MODE_NUMBERS[mode], tuple(CAL.inverse_row), True,
                               level)
            assert got[i] == heading_of(x, y)


CHILD = r"""
import json, sys, warnings
import numpy as np
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import compass
    h = compass.compass_heading(compass.EarthField.dipole(50.0, 18e-6), compass.ShipMagnetism.none(),
                                compass.Magnetometer.perfect(), "strapdown", np.array([0.3, -1.0]), 0.0, 0.0)
print(json.dumps({"file": compass.__file__, "heading": h.tolist(), "wrap": compass.wrap_angle(7.0),
                  "warnings": [str(w.message) for w in caught]}))
"""
DROP = "-dac_override,-dac_read_search,-fowner"


def _prefix() -> list[str]:
    """The command prefix under which file permissions bind for the child (as root: setpriv)."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv (util-linux): no directory is unwritable for the child")
    probe = subprocess.run([setpriv, f"--bounding-set={DROP}", "--", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"setpriv cannot drop capabilities here: {probe.stderr.decode().strip()}")
    return [setpriv, f"--bounding-set={DROP}", "--"]


def test_a_readonly_install_compiles_without_a_cache(tmp_path: Path):
    site, home = tmp_path / "site", tmp_path / "home"
    shutil.copytree(Path(compass.__file__).parent, site / "compass",
                    ignore=shutil.ignore_patterns("__pycache__"))
    home.mkdir()
    paths = [site, *site.rglob("*"), home]
    for p in paths:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
        env.update(HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"), PYTHONPATH=str(site),
                   PYTHONDONTWRITEBYTECODE="1")
        proc = subprocess.run([*_prefix(), sys.executable, "-c", CHILD], cwd=site, env=env,
                              capture_output=True, text=True, timeout=600)
    finally:
        for p in paths:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["file"] == str(site / "compass" / "__init__.py")  # the read-only copy
    assert out["heading"] == [0.3, -1.0] and out["wrap"] == 7.0 - 2.0 * math.pi
    assert out["warnings"] == []
    assert not list(site.rglob("*.nbi"))  # nothing written beside the sources


RACE_CHILD = r"""
import json
import numpy as np
import compass
from compass.readings import compass_readings
from compass.sensors import magnetometer_apply
field = compass.EarthField.dipole(55.0, 17e-6, declination=-0.2)
mag = compass.ShipMagnetism.from_parameters(a=0.03, e=-0.03, c=0.04, R=4e-6)
sensor = compass.Magnetometer(noise=1e-7, bias=(2e-7, 0.0, 0.0), limit=60e-6, resolution=2e-9)
quiet = compass.Magnetometer(bias=(2e-7, 0.0, 0.0), limit=60e-6, resolution=2e-9)
incl = compass.Inclinometer(roll_noise=0.004, roll_bias=0.01)
psi = np.linspace(-3.0, 3.0, 7)
z = np.linspace(-1.0, 1.0, 35).reshape(5, 7)
out = [compass.wrap_angle(psi * 3.0).tolist(),
       compass.ned_to_body(np.array(field.ned), psi, 0.1, -0.05).tolist(),
       compass.body_to_level(np.ones(3), psi, 0.02).tolist(),
       compass.level_to_body(np.ones(3), psi, 0.02).tolist(),
       [v.tolist() for v in magnetometer_apply(sensor, psi * 1e-5, psi * 2e-5, psi * 3e-5, z[:3])]]
for mode in compass.MODES:
    cal = mag if mode == "calibrated" else None
    out.append(compass.compass_heading(field, mag, quiet, mode, psi, 0.1, -0.05, calibration=cal).tolist())
    out.append([np.asarray(v).tolist() for v in
                compass_readings(field, mag, sensor, incl, mode, psi, 0.1, -0.05, z, cal)])
print(json.dumps(out))
"""


def test_processes_compiling_at_once_share_a_sound_cache(tmp_path: Path):
    # Two processes that build the compass's ufuncs into one cold cache at the same time, then a
    # third that loads what they left: all three give the same headings (numba's gufunc cache, written
    # by two processes at once, used to crash the next process that loaded it).
    site = tmp_path / "site"
    shutil.copytree(Path(compass.__file__).parent, site / "compass",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(site), NUMBA_CACHE_DIR=str(tmp_path / "cache"), TMPDIR=str(tmp_path))
    both = [subprocess.Popen([sys.executable, "-c", RACE_CHILD], cwd=site, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=600) for p in both]
    third = subprocess.run([sys.executable, "-c", RACE_CHILD], cwd=site, env=env, capture_output=True,
                           text=True, timeout=600)
    assert [p.returncode for p in both] == [0, 0], [err for _, err in results]
    assert third.returncode == 0, third.stderr
    headings = [json.loads(out) for out, _ in results] + [json.loads(third.stdout)]
    assert headings[0] == headings[1] == headings[2]
    assert list((tmp_path / "cache").rglob("*.nbi"))  # the cache was written
