"""hmadem.post.figures: what is drawn, in which units (numbers read back from the artists)."""

import numpy as np
import pytest

from hmadem.errors import InputError
from hmadem.post import figures as F
from hmadem.post.summary import theoretical_bounds


def test_stress_strain_axes_in_mpa_and_percent_or_microstrain():
    e = np.linspace(0, 2e-3, 21)
    s = 3e9 * e
    fig = F.stress_strain({"run a": (e, s), "run b": (e, 0.5 * s)}, lab=(e, 0.8 * s))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "axial strain (%)" and ax.get_ylabel() == "axial stress (MPa)"
    lines = [ln for ln in ax.get_lines() if ln.get_label() in ("run a", "run b", "laboratory")]
    a = lines[0]
    assert np.allclose(a.get_xdata(), e * 100) and np.allclose(a.get_ydata(), s / 1e6)
    assert {ln.get_label() for ln in lines} == {"run a", "run b", "laboratory"}
    fig2 = F.stress_strain([("x", e, s)], strain_unit="microstrain")
    assert fig2.axes[0].get_xlabel() == "axial strain (microstrain)"
    assert np.allclose(fig2.axes[0].get_lines()[0].get_xdata(), e * 1e6)
    with pytest.raises(InputError, match="strain_unit"):
        F.stress_strain({"x": (e, s)}, strain_unit="mm")


def test_force_chains_colour_width_and_order():
    from matplotlib.collections import LineCollection

    seg = np.array([[[0, 0], [1e-3, 0]], [[0, 0], [0, 1e-3]], [[1e-3, 0], [1e-3, 1e-3]],
                    [[0, 1e-3], [1e-3, 1e-3]]])
    f = np.array([10.0, -5.0, 0.5, 2.0])
    fig = F.force_chains(seg, f, max_width=3.0, min_width=0.0, threshold=0.1)
    lc = [c for c in fig.axes[0].collections if isinstance(c, LineCollection)][0]
    widths = lc.get_linewidths()
    colors = lc.get_colors()
    assert len(lc.get_segments()) == 3  # |0.5| < 0.1 * 10 is not drawn
    # weakest first: 2, -5, 10 N; width by |F| / max |F|
    assert np.allclose(widths, [3.0 * 2 / 10, 3.0 * 5 / 10, 3.0])
    assert np.allclose(colors[1][:3], [1, 0, 0]) and np.allclose(colors[2][:3], [0, 0, 0])
    assert np.allclose(lc.get_segments()[2], seg[0] * 1e3)  # in mm
    assert fig.axes[0].get_xlabel() == "x (mm)"
    with pytest.raises(InputError, match="segments must be"):
        F.force_chains(np.zeros((3, 2)), np.zeros(3))


def test_force_chains_window_enlarges_a_part():
    from matplotlib.collections import LineCollection

    seg = np.array([[[0, 0], [1e-3, 0]], [[5e-3, 5e-3], [6e-3, 5e-3]], [[4e-3, 5e-3], [5e-3, 5e-3]]])
    fig = F.force_chains(seg, np.array([100.0, 2.0, -1.0]), window=(4.5e-3, 7e-3, 4e-3, 6e-3),
                         min_width=0.0, max_width=2.0)
    ax = fig.axes[0]
    lc = [c for c in ax.collections if isinstance(c, LineCollection)][0]
    assert len(lc.get_segments()) == 2  # the 100 N pair lies outside
    assert np.allclose(lc.get_linewidths(), [1.0, 2.0])  # scaled by the window's max |F|
    assert ax.get_xlim() == pytest.approx((4.5, 7.0))


def test_force_chains_draws_100k_bonds_as_one_collection():
    # 100k bonds must be one LineCollection (vectorised), not 100k artists
    rng = np.random.default_rng(0)
    seg = rng.uniform(0, 0.05, (100_000, 2, 2))
    f = rng.normal(0, 100, 100_000)
    from matplotlib.collections import LineCollection

    fig = F.force_chains(seg, f)
    ax = fig.axes[0]
    assert len(ax.lines) == 0
    lcs = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(lcs) == 1 and len(lcs[0].get_segments()) == 100_000
    assert F.figure_bytes(fig, "png", dpi=60)[:8] == b"\x89PNG\r\n\x1a\n"


def test_crack_map_points_by_type():
    x = np.array([1e-3, 2e-3, 3e-3, 4e-3, 5e-3])
    y = np.zeros(5)
    t = np.array([1, 2, 2, 3, 9])
    fig = F.crack_map(x, y, t, particles={"x": [0, 1e-3], "y": [0, 0], "radius": 1.27e-4,
                                          "types": [1, 2]}, outline=(0, 6e-3, -1e-3, 1e-3))
    ax = fig.axes[0]
    pts = {c.get_label(): c.get_offsets() for c in ax.collections if c.get_label()[:1] != "_"}
    assert {k: len(v) for k, v in pts.items()} == {"aggregate (1)": 1, "matrix (2)": 2,
                                                  "interface (1)": 1, "unknown type (1)": 1}
    assert np.allclose(pts["matrix (2)"][:, 0], [2.0, 3.0])  # mm


def test_broken_bonds_total_is_the_sum():
    e = np.linspace(0, 0.01, 5)
    fig = F.broken_bonds(e, {1: [0, 0, 1, 1, 2], 2: [0, 1, 2, 3, 5]}, first_crack=0.0025)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert np.allclose(lines["total"].get_ydata(), [0, 1, 3, 4, 7])
    assert "first crack (0.25 %)" in lines
    assert fig.axes[0].get_ylabel() == "broken bonds (count)"


def test_modulus_vs_fraction_fit_recovers_the_exponent():
    v = np.array([0.45, 0.5, 0.55, 0.6, 0.65])
    e = 1.983 * 391 ** 0.787 * np.exp(3.909 * v) * 1e6  # Eq. 18, Pa
    fig = F.modulus_vs_fraction(v, e)
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert "DEM: exp fit, c = 3.91" in labels
    pts = fig.axes[0].get_lines()[0]
    assert np.allclose(pts.get_ydata(), e / 1e6)
    # the fitted curve (hmadem.correction.fit_fraction_exponent) passes through the data
    line = fig.axes[0].get_lines()[1]
    assert np.allclose(line.get_ydata()[[0, -1]], e[[0, -1]] / 1e6, rtol=1e-9)


def test_measured_vs_predicted_has_the_equality_line():
    m = np.array([2.0e9, 3.5e9, 6.0e9])
    fig = F.measured_vs_predicted(m, 0.9 * m, groups=["a", "b", "b"], band=0.2)
    ax = fig.axes[0]
    eq = [ln for ln in ax.get_lines() if ln.get_label() == "line of equality"][0]
    assert np.allclose(eq.get_xdata(), eq.get_ydata())
    assert eq.get_xdata()[1] == pytest.approx(6.6e3)  # 1.1 x max, MPa
    assert ax.get_xlabel() == "measured E* (MPa)" and ax.get_ylabel() == "DEM predicted E* (MPa)"
    with pytest.raises(InputError, match="one label per point"):
        F.measured_vs_predicted(m, m, groups=["a"])


def test_theoretical_bounds_values():
    e_am = np.array([391e6, 679e6])
    b = theoretical_bounds(e_am, 50e9, 0.59)
    lo, up = b["Voigt-Reuss"]
    assert np.allclose(up, 0.41 * e_am + 0.59 * 50e9)
    assert np.allclose(lo, 1 / (0.41 / e_am + 0.59 / 50e9))
    hlo, hup = b["Hashin-Shtrikman"]
    assert np.all(lo < hlo) and np.all(hlo < hup) and np.all(hup <= up * (1 + 1e-12))
    fig = F.bounds(e_am, b, predicted=(e_am, [2e9, 3e9]), measured=(e_am, [2.2e9, 3.1e9]))
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert labels.count("DEM predicted") == 1 and "Voigt-Reuss upper" in labels
    assert fig.axes[0].get_yscale() == "log"


def test_save_png_and_svg(tmp_path):
    fig = F.stress_strain({"a": ([0, 1e-3], [0, 1e6])})
    png = F.save_figure(fig, tmp_path / "a.png")
    svg = F.save_figure(fig, tmp_path / "sub" / "a.svg")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in svg.read_text()[:500]
    with pytest.raises(InputError, match=".png, .svg or .pdf"):
        F.save_figure(fig, tmp_path / "a.jpg")


def test_lazy_imports_and_no_pyplot():
    """Importing hmadem.post loads nothing heavy; drawing never touches pyplot."""
    import subprocess
    import sys

    code = ("import sys, hmadem.post, hmadem.commands.report, hmadem.commands.plot; "
            "print(sorted(m for m in ('pandas', 'MDAnalysis', 'matplotlib') if m in sys.modules)); "
            "from hmadem.post import figures as F; "
            "F.figure_bytes(F.stress_strain({'a': ([0, 1e-3], [0, 1e6])})); "
            "print('matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "False"]
