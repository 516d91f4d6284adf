"""Sweep specs: parsing, resolution, identity, and refusal of bad or unsafe input."""

import json
from pathlib import Path

import pytest

from hmadem.errors import InputError, UnsafeStringError
from hmadem.sweep.spec import (ID_LENGTH, canonical_json, config_id, load_spec, parse_spec,
                               point_from_dict)

BASE = """
[base]
protocol = "modulus"
mixture = "ac5_neat"
radius_mm = 0.25
[base.section]
source = "synthetic"
fraction = 0.4
seed = 1
width_mm = 5
height_mm = 10
"""


def write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def base_dict(**over):
    d = {"protocol": "modulus", "mixture": "ac5_neat", "radius_mm": 0.25,
         "section": {"source": "synthetic", "fraction": 0.4, "seed": 1, "width_mm": 5,
                     "height_mm": 10}}
    d.update(over)
    return d


def test_grid_is_the_cartesian_product_in_spec_order(tmp_path):
    s = load_spec(write(tmp_path, 'mode = "grid"\n' + BASE +
                        '[axes]\n"section.seed" = [1, 2, 3]\ne_am_mpa = [391, 679]\n'))
    assert len(s) == 6 and s.mode == "grid" and s.name == "spec"
    got = [(p.section.seed, p.e_am_mpa) for p in s.points]
    assert got == [(1, 391.0), (1, 679.0), (2, 391.0), (2, 679.0), (3, 391.0), (3, 679.0)]
    assert len(set(s.ids)) == 6 and all(len(i) == ID_LENGTH for i in s.ids)


def test_defaults_are_resolved_into_the_config():
    p = parse_spec({"base": base_dict(), "axes": {"section": {"seed": [1]}}}).points[0]
    d = p.to_dict()
    assert d["e_am_mpa"] == 391.0  # the library's E* at 1 Hz
    assert d["materials"]["matrix"]["elastic_modulus_pa"] == 391e6
    assert d["materials"]["matrix"]["name"] == "ac5_neat"
    assert d["micro"]["friction_method"] == "angle"
    assert d["coeffs"]["damping_ratio"] == 0.1
    assert d["loading_rate_m_s"] == 0.05 and d["thickness_m"] == 1.0
    assert d["section"]["px_per_mm"] == 10.0  # a SynthParams default
    json.dumps(d, allow_nan=False)  # plain JSON
    # e_am changes the material snapshot too
    q = parse_spec({"base": base_dict(e_am_mpa=679), "axes": {"section.seed": [1]}}).points[0]
    assert q.materials["matrix"]["elastic_modulus_pa"] == 679e6


def test_same_config_same_id_regardless_of_key_order_and_int_vs_float(tmp_path):
    a = load_spec(write(tmp_path, BASE + '[axes]\n"section.seed" = [1]\n', "a.toml")).points[0]
    text_b = """
[axes]
section.seed = [1]
[base]
radius_mm = 0.25
mixture = "ac5_neat"
[base.section]
height_mm = 10.0
width_mm = 5.0
seed = 1
fraction = 0.4
source = "synthetic"
[base.micro]
friction_method = "angle"
[base.other_unused_table_is_refused_so_not_here]
"""
    text_b = text_b.replace("[base.other_unused_table_is_refused_so_not_here]\n", "")
    text_b = text_b.replace('[base]\n', '[base]\nprotocol = "modulus"\n')
    b = load_spec(write(tmp_path, text_b, "b.toml")).points[0]
    assert a.id == b.id
    assert canonical_json(a.to_dict()) == canonical_json(b.to_dict())
    # the id is the hash of the canonical JSON
    import hashlib

    assert a.id == hashlib.sha256(canonical_json(a.to_dict()).encode()).hexdigest()[:ID_LENGTH]
    shuffled = dict(reversed(list(a.to_dict().items())))
    assert config_id(shuffled) == a.id


def test_different_seed_or_value_different_id():
    ids = parse_spec({"base": base_dict(), "axes": {"section.seed": [1, 2]}}).ids
    assert ids[0] != ids[1]
    x = parse_spec({"base": base_dict(), "axes": {"radius_mm": [0.25, 0.2500000001]}}).ids
    assert x[0] != x[1]


def test_canonical_json_sorts_keys_and_uses_repr_floats():
    assert canonical_json({"b": 0.1, "a": [1, 2.5e-10]}) == '{"a":[1,2.5e-10],"b":0.1}'
    assert canonical_json({"x": -0.0}) == canonical_json({"x": 0.0})
    with pytest.raises(InputError, match="finite"):
        canonical_json({"x": float("nan")})


def test_points_mode_overrides_and_crossing_with_axes(tmp_path):
    text = 'mode = "points"\n' + BASE + """
[axes]
"section.seed" = [1, 2]
[[points]]
mixture = "ac5_cnf1_5"
[[points]]
mixture = "ac5_cnf6_5"
e_am_mpa = 500
section.fraction = 0.3
"""
    s = load_spec(write(tmp_path, text))
    assert len(s) == 4
    assert [(p.mixture, p.section.seed) for p in s.points] == [
        ("ac5_cnf1_5", 1), ("ac5_cnf1_5", 2), ("ac5_cnf6_5", 1), ("ac5_cnf6_5", 2)]
    last = s.points[-1]
    assert last.e_am_mpa == 500.0 and last.section.fraction == 0.3 and last.section.width_mm == 5.0
    assert s.points[0].e_am_mpa == 679.0 and s.points[0].cnf_percent == 1.5


def test_image_section_is_resolved_and_hashed(tmp_path):
    import numpy as np

    from hmadem.image.io import write_png

    img = np.zeros((40, 20), np.uint8)
    img[10:25, 5:15] = 220
    write_png(tmp_path / "scan.png", img)
    text = BASE.replace('source = "synthetic"\nfraction = 0.4\nseed = 1\nwidth_mm = 5\nheight_mm = 10',
                        'source = "image"\npath = "scan.png"\nmm_per_px = 0.25\nwindow = [0, 0, 5, 10]'
                        '\n[base.section.segment]\nspecimen_mask = "none"\nmedian_px = 1')
    s = load_spec(write(tmp_path, text + '[axes]\nradius_mm = [0.25]\n'))
    sec = s.points[0].section
    assert sec.source == "image" and Path(sec.path) == (tmp_path / "scan.png").resolve()
    assert len(sec.sha256) == 64 and sec.window == (0.0, 0.0, 5.0, 10.0)
    from hmadem.image.segment import SegmentParams

    assert sec.segment["specimen_mask"] == "none"
    assert sec.segment["threshold"] == SegmentParams().threshold  # a default, filled in
    again = point_from_dict(json.loads(json.dumps(s.points[0].to_dict())))
    assert again.id == s.points[0].id


def test_config_round_trips_through_json():
    s = parse_spec({"base": base_dict(), "axes": {"section.seed": [1, 2]}})
    for p in s.points:
        q = point_from_dict(json.loads(json.dumps(p.to_dict())))
        assert q.id == p.id and q.to_dict() == p.to_dict()


def test_auto_rate_leaves_the_plate_speed_to_the_protocol():
    fixed, auto = (parse_spec({"base": base_dict(loading_rate_m_s=r),
                               "axes": {"section.seed": [1]}}).points[0] for r in (0.05, "auto"))
    assert fixed.loading_rate_m_s == 0.05 and auto.loading_rate_m_s is None
    assert auto.to_dict()["loading_rate_m_s"] == "auto" and auto.id != fixed.id
    again = point_from_dict(json.loads(json.dumps(auto.to_dict())))
    assert again.loading_rate_m_s is None and again.id == auto.id


@pytest.mark.parametrize("change, message", [
    ({"colour": "red"}, "unknown key 'colour'"),
    ({"radius_mn": 0.1}, "did you mean 'radius_mm'"),
    ({"radius_mm": "big"}, "radius_mm must be a number"),
    ({"radius_mm": -1}, "radius_mm must be > 0"),
    ({"radius_mm": True}, "radius_mm must be a number"),
    ({"radius_mm": float("inf")}, "must be finite"),
    ({"protocol": "shear"}, "protocol must be one of"),
    ({"mixture": "granite_mix"}, "unknown mixture 'granite_mix'"),
    ({"frequency_hz": 25.0}, "e_am_mpa must be given for frequency_hz = 25"),
    ({"micro": {"friction_method": "magic"}}, "friction_method must be one of"),
    ({"micro": {"radius": 1.0}}, "unknown option 'radius'"),
    ({"coeffs": {"damping_ratio": 2.0}}, "damping_ratio must be a number in"),
    ({"section": {"source": "synthetic", "fraction": 0.4, "seed": 1.5, "width_mm": 5,
                  "height_mm": 10}}, "seed must be an integer"),
    ({"section": {"source": "synthetic", "fraction": 0.4, "seed": 1}}, "needs width_mm"),
    ({"section": {"source": "synthetic", "fraction": 0.9, "seed": 1, "width_mm": 5,
                  "height_mm": 10}}, "not reachable"),
    ({"section": {"source": "synthetic", "fraction": 0.4, "seed": 1, "width_mm": 5,
                  "height_mm": 10, "gradation": "fine"}}, "unknown key 'gradation'"),
    ({"section": {"source": "scan"}}, "section.source must be"),
    ({"section": {"source": "image", "path": "missing.png", "mm_per_px": 0.1}}, "does not exist"),
    ({"loading_rate_m_s": "fast"}, "loading_rate_m_s must be a speed in m/s or 'auto'"),
    ({"loading_rate_m_s": 0}, "loading_rate_m_s must be > 0"),
])
def test_bad_values_are_refused_with_the_key_named(change, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace("[", r"\[")):
        parse_spec({"base": base_dict(**change), "axes": {"thickness_m": [1.0]}})


@pytest.mark.parametrize("doc, message", [
    ({"axes": {"section.seed": [1]}}, r"\[base\] must be a table"),
    ({"base": base_dict()}, "needs a non-empty \\[axes\\]"),
    ({"base": base_dict(), "axes": {"section.seed": []}}, "axis 'section.seed' is empty"),
    ({"base": base_dict(), "axes": {"section.seed": 3}}, "must be a list"),
    ({"base": base_dict(), "axes": {"section.seed": [1, 1]}}, "lists 1 more than once"),
    ({"base": base_dict(), "axes": {"radius_mm": [0.25, 0.25000]}}, "more than once"),
    ({"base": base_dict(), "mode": "random", "axes": {"x": [1]}}, "mode must be one of"),
    ({"base": base_dict(), "mode": "points"}, "needs a non-empty \\[\\[points\\]\\]"),
    ({"base": base_dict(), "mode": "points", "points": []}, "non-empty"),
    ({"base": base_dict(), "axes": {"section.seed": [1]}, "pionts": []}, "unknown top-level key"),
    ({"base": base_dict(), "axes": {"section": [{"seed": 1}], "section.seed": [2]}}, "overlap"),
])
def test_bad_structure_is_refused(doc, message):
    with pytest.raises(InputError, match=message):
        parse_spec(doc)


def test_duplicate_points_are_refused():
    # two explicit points that resolve to the same configuration (one states the default)
    doc = {"base": base_dict(), "mode": "points",
           "points": [{"thickness_m": 1.0}, {"section": {"seed": 1}}]}
    with pytest.raises(InputError, match="resolve to the same configuration"):
        parse_spec(doc)
    # e_am given explicitly as the library value = the default
    doc = {"base": base_dict(), "axes": {"e_am_mpa": [391, 391.0000]}}
    with pytest.raises(InputError, match="more than once|same configuration"):
        parse_spec(doc)
    doc = {"base": base_dict(), "mode": "points", "points": [{}, {"e_am_mpa": 391}]}
    with pytest.raises(InputError, match="same configuration"):
        parse_spec(doc)


def test_the_failing_point_is_named(tmp_path):
    text = BASE + '[axes]\n"section.fraction" = [0.3, 0.8]\n'
    with pytest.raises(InputError, match=r"point \(section.fraction=0.8\)"):
        load_spec(write(tmp_path, text))


# ------------------------------------------------------------------ unsafe strings


def test_crafted_unsafe_spec_is_refused(tmp_path):
    """A spec is data only: shell or LAMMPS syntax in any string that reaches LAMMPS is
    refused at load time, before anything runs."""
    evil_mixture = BASE.replace('mixture = "ac5_neat"', 'mixture = "neat; shell rm -rf ~"')
    with pytest.raises(UnsafeStringError, match="mixture"):
        load_spec(write(tmp_path, evil_mixture + '[axes]\n"section.seed" = [1]\n', "m.toml"))
    # the same in an axis value and in a points override
    with pytest.raises(UnsafeStringError):
        load_spec(write(tmp_path, BASE + '[axes]\nmixture = ["ac5_neat", "x${HOME}"]\n', "ax.toml"))
    with pytest.raises(UnsafeStringError):
        load_spec(write(tmp_path, 'mode = "points"\n' + BASE +
                        '[[points]]\nmixture = "a\\nshell touch pwned"\n', "pt.toml"))
    # image paths with $, spaces, quotes or ; are refused
    (tmp_path / "my scan.png").write_bytes(b"")
    for bad in ("$HOME/scan.png", "my scan.png", "scan.png;shell", "`id`.png", "a'b.png"):
        img = BASE.replace(
            'source = "synthetic"\nfraction = 0.4\nseed = 1\nwidth_mm = 5\nheight_mm = 10',
            f'source = "image"\npath = {json.dumps(bad)}\nmm_per_px = 0.1')
        with pytest.raises(UnsafeStringError, match="path"):
            load_spec(write(tmp_path, img + '[axes]\nradius_mm = [0.25]\n', "img.toml"))
    # run options are names or numbers, never commands
    with pytest.raises(InputError):
        parse_spec({"base": base_dict(run={"style": "nve; shell ls"}),
                    "axes": {"section.seed": [1]}})
    # a materials file whose names are unsafe is refused by the material loader
    (tmp_path / "evil.toml").write_text(
        '[mixture."neat; shell rm"]\naggregate="limestone"\nmatrix="ac5_neat"\n'
        'interface="limestone_ac5_neat"\n')
    with pytest.raises(UnsafeStringError):
        load_spec(write(tmp_path, 'materials = ["evil.toml"]\n' + BASE +
                        '[axes]\n"section.seed" = [1]\n', "mat.toml"))
    # the output folder too
    with pytest.raises(UnsafeStringError, match="output"):
        load_spec(write(tmp_path, 'output = "out dir"\n' + BASE + '[axes]\n"section.seed" = [1]\n',
                        "out.toml"))


def test_config_json_tampered_with_is_refused_on_reload():
    p = parse_spec({"base": base_dict(), "axes": {"section.seed": [1]}}).points[0]
    d = p.to_dict()
    d["materials"]["matrix"]["name"] = "x; shell rm -rf ~"
    with pytest.raises(UnsafeStringError):
        point_from_dict(d)
    d = p.to_dict()
    d["mixture"] = "${evil}"
    with pytest.raises(UnsafeStringError):
        point_from_dict(d)


def test_user_material_file_is_used_and_its_values_enter_the_id(tmp_path):
    mat = tmp_path / "mine.toml"
    mat.write_text(
        "[material.soft]\nkind='matrix'\nelastic_modulus_mpa=200\npoisson_ratio=0.45\n"
        "tensile_strength_kpa=300\ncompressive_strength_mpa=2\ndensity_kg_m3=2200\n"
        "friction_angle_deg=28\n"
        "[interface.lime_soft]\naggregate='limestone'\nmatrix='soft'\nbond_strength_kpa=150\n"
        "[mixture.soft_mix]\naggregate='limestone'\nmatrix='soft'\ninterface='lime_soft'\n")
    text = 'materials = ["mine.toml"]\n' + BASE.replace("ac5_neat", "soft_mix") + \
        '[axes]\n"section.seed" = [1]\n'
    p1 = load_spec(write(tmp_path, text)).points[0]
    assert p1.e_am_mpa == 200.0
    mat.write_text(mat.read_text().replace("bond_strength_kpa=150", "bond_strength_kpa=160"))
    p2 = load_spec(write(tmp_path, text)).points[0]
    assert p1.id != p2.id  # the material snapshot is part of the identity


def test_the_example_specs_load():
    from datafiles import WORKFLOW_SWEEPS

    sizes = {p.name: len(load_spec(p)) for p in sorted(WORKFLOW_SWEEPS.glob("*.toml"))}
    assert sizes == {"eq21_strength.toml": 18, "fig9_modulus.toml": 36, "refit_small.toml": 24,
                     "smoke.toml": 4}


def test_an_override_switches_rectangle_and_disk_and_source(tmp_path):
    text = 'mode = "points"\n' + BASE.replace('protocol = "modulus"', 'protocol = "uniaxial"') + """
[[points]]
protocol = "idt"
section.diameter_mm = 10
[[points]]
section = {source = "synthetic", fraction = 0.3, seed = 2, width_mm = 6, height_mm = 12}
"""
    s = load_spec(write(tmp_path, text))
    disk, rect = s.points
    assert disk.section.diameter_mm == 10.0 and disk.section.width_mm is None
    assert rect.section.width_mm == 6.0 and rect.section.fraction == 0.3


def test_later_run_options_at_their_default_keep_the_point_identity():
    """low_mode_damping came after sweeps had written their points: at its default (0)
    it is not part of the identity, so an older store's points keep their folders; any
    other value is, and reaches the point's run options."""
    axes = {"section.seed": [1]}
    plain_id = parse_spec({"base": base_dict(), "axes": axes}).ids[0]
    zero = parse_spec({"base": base_dict(run={"low_mode_damping": 0.0}), "axes": axes})
    assert zero.ids[0] == plain_id
    assert "low_mode_damping" not in zero.points[0].run
    assert "fundamental_period_s" not in zero.points[0].run
    damped = parse_spec({"base": base_dict(run={"low_mode_damping": 0.2}), "axes": axes})
    assert damped.ids[0] != plain_id
    assert damped.points[0].run["low_mode_damping"] == 0.2


def test_the_lattice_orientation_is_a_base_key_whose_default_keeps_the_ids():
    """lattice = "rows" (the default) is not part of the identity, so points written
    before the choice keep their folders; "columns" is, round-trips, and reaches the
    build (test_point); anything else is refused naming the key."""
    axes = {"section.seed": [1]}
    plain_id = parse_spec({"base": base_dict(), "axes": axes}).ids[0]
    rows = parse_spec({"base": base_dict(lattice="rows"), "axes": axes})
    assert rows.ids[0] == plain_id and "lattice" not in rows.points[0].to_dict()
    cols = parse_spec({"base": base_dict(lattice="columns"), "axes": axes})
    assert cols.ids[0] != plain_id and cols.points[0].lattice == "columns"
    again = point_from_dict(json.loads(json.dumps(cols.points[0].to_dict())))
    assert again == cols.points[0] and again.id == cols.ids[0]
    both = parse_spec({"base": base_dict(), "axes": {"lattice": ["rows", "columns"]}})
    assert [p.lattice for p in both.points] == ["rows", "columns"]
    with pytest.raises(InputError, match="lattice"):
        parse_spec({"base": base_dict(lattice="diagonal"), "axes": axes})
