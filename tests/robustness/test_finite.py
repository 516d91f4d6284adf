"""Issue 15 item 10: every derived micro parameter is finite, and every number written
is finite (elastic_modulus_gpa = 1e300 used to build a model with nan in coeffs.in and
NaN / Infinity in model.json, rc 0)."""

import json
import math
import re

import numpy as np
import pytest

from hmadem.cli import main
from hmadem.errors import InputError
from hmadem.io import write_json

from probes import one_line_error

pytestmark = pytest.mark.robustness

from datafiles import MATERIALS_TOML as LIBRARY

# (material, line of the library, replacement)
HUGE = {
    "E 1e300 GPa (the issue's probe)": ("elastic_modulus_mpa = 50000", "elastic_modulus_gpa = 1e300"),
    "E 1e308 Pa": ("elastic_modulus_mpa = 50000", "elastic_modulus_pa = 1e308"),
    "E 1e20 Pa": ("elastic_modulus_mpa = 50000", "elastic_modulus_pa = 1e20"),
    "E inf": ("elastic_modulus_mpa = 50000", "elastic_modulus_pa = inf"),
    "E nan": ("elastic_modulus_mpa = 50000", "elastic_modulus_pa = nan"),
    "E a string": ("elastic_modulus_mpa = 50000", 'elastic_modulus_pa = "big"'),
    "E negative": ("elastic_modulus_mpa = 50000", "elastic_modulus_mpa = -5"),
    "E zero": ("elastic_modulus_mpa = 50000", "elastic_modulus_mpa = 0"),
    "tensile 1e300 GPa": ("tensile_strength_mpa = 9.2 ", "tensile_strength_gpa = 1e300 "),
    "compressive inf": ("compressive_strength_mpa = 55.1", "compressive_strength_mpa = inf"),
    "density 1e309": ("density_kg_m3 = 2700", "density_kg_m3 = 1e309"),
    "density nan": ("density_kg_m3 = 2700", "density_kg_m3 = nan"),
    "poisson 1e300": ("poisson_ratio = 0.2", "poisson_ratio = 1e300"),
    "friction nan": ("friction_angle_deg = 47", "friction_angle_deg = nan"),
    "cnf inf": ("cnf_percent = 0\nsource = \"Table 2: E, Sr", "cnf_percent = inf\nsource = \"Table 2: E, Sr"),
}


@pytest.mark.parametrize("name", sorted(HUGE))
def test_an_out_of_range_material_builds_no_model(tmp_path, capsys, name):
    old, new = HUGE[name]
    text = LIBRARY.read_text()
    assert old in text
    lib = tmp_path / "m.toml"
    lib.write_text(text.replace(old, new, 1))
    out = tmp_path / "model"
    rc = main(["build", "--single-phase", "limestone", "--materials", str(lib), "--mixture",
               "ac5_neat", "--width-mm", "3", "--height-mm", "3", "--no-figure", "-o", str(out)])
    assert rc == 1
    one_line_error(capsys, "build")
    assert not out.exists()


@pytest.mark.parametrize("flag,value", [("--thickness-m", "inf"), ("--thickness-m", "1e308"),
                                        ("--radius-mm", "1e305"), ("--thickness-m", "nan"),
                                        ("--radius-mm", "nan"), ("--radius-mm", "-1")])
def test_out_of_range_geometry_builds_no_model(tmp_path, capsys, flag, value):
    out = tmp_path / "model"
    rc = main(["build", "--single-phase", "ac5_neat", "--width-mm", "3", "--height-mm", "3",
               "--no-figure", "-o", str(out), flag, value])
    assert rc == 1
    one_line_error(capsys, "build")
    assert not out.exists()


def test_a_built_model_holds_only_finite_numbers(tiny_model):
    text = (tiny_model / "coeffs.in").read_text()
    assert not re.search(r"\b(nan|inf)\b", text, re.I)
    json.loads((tiny_model / "model.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"model.json holds {c}"))


@pytest.mark.parametrize("field", ["kn", "ks", "sn", "ss", "density", "mu"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_phase_micro_with_a_non_finite_value_is_refused(field, value):
    from dataclasses import replace

    from hmadem.materials import load_library
    from hmadem.micro import mixture_micro

    micro = mixture_micro(load_library().mixture("ac5_neat"))
    with pytest.raises(InputError, match=f"derived micro parameter {field}"):
        replace(micro.matrix, **{field: value})


@pytest.mark.parametrize("field", ["kpn", "kps", "sigma_pt", "tau_po", "kn_contact"])
def test_an_interface_micro_with_a_non_finite_value_is_refused(field):
    from dataclasses import replace

    from hmadem.materials import load_library
    from hmadem.micro import mixture_micro

    micro = mixture_micro(load_library().mixture("ac5_neat"))
    with pytest.raises(InputError, match=field):
        replace(micro.interface, **{field: math.inf})


def test_scaling_into_overflow_is_refused():
    from hmadem.materials import load_library
    from hmadem.micro import mixture_micro, scaled

    micro = mixture_micro(load_library().mixture("ac5_neat"))
    with pytest.raises(InputError, match="finite"):
        scaled(micro, stiffness=1e300)


def test_coefficients_that_overflow_are_refused():
    from hmadem.lmp.coeffs import CoeffOptions, coefficients
    from hmadem.materials import load_library
    from hmadem.micro import mixture_micro

    micro = mixture_micro(load_library().mixture("ac5_neat"))
    with pytest.raises(InputError, match="not finite"):
        coefficients(micro, options=CoeffOptions(unbreakable_factor=1e100,
                                                 contact_bending=1e6), density={1: 1e300})


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan"),
                                   np.float32("inf")])
def test_json_never_holds_nan_or_infinity(tmp_path, value):
    f = tmp_path / "x.json"
    write_json(f, {"a": value, "b": [1.0, value], "c": {"d": value}, "e": np.array([value, 1.0])})
    text = f.read_text()
    assert "NaN" not in text and "Infinity" not in text
    d = json.loads(text)
    assert d["a"] is None and d["b"] == [1.0, None] and d["c"]["d"] is None
    assert d["e"] == [None, 1.0]


def test_the_umask_is_never_changed(tmp_path):
    import os
    import threading

    from hmadem.io import atomic_file

    old = os.umask(0o027)
    try:
        errors = []

        def make(i):  # files made by other threads meanwhile keep the process umask
            p = tmp_path / f"f{i}"
            fd = os.open(p, os.O_CREAT | os.O_WRONLY, 0o666)
            os.close(fd)
            if p.stat().st_mode & 0o777 != 0o640:
                errors.append(oct(p.stat().st_mode))

        threads = [threading.Thread(target=make, args=(i,)) for i in range(50)]
        for t in threads:
            t.start()
        for i in range(50):
            with atomic_file(tmp_path / f"a{i}") as fh:
                fh.write("x")
        for t in threads:
            t.join()
        assert not errors
        assert (tmp_path / "a0").stat().st_mode & 0o777 == 0o640
        assert os.umask(0o027) == 0o027
    finally:
        os.umask(old)
